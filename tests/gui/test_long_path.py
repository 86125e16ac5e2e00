"""A long modified path costs each tab the same to draw however long it grows (issue 17,
item 5): from PATH_IMAGE_MIN_SIDE only the last PATH_LIVE_MAX segments are line segments,
and the older ones are painted into one image, which shows every one of them."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from app.scene.geometry import WORLD
from app.scene.palette import PATH_RGB
from app.scene.path_image import PATH_IMAGE_MIN_SIDE, PATH_LIVE_MAX


def _painted(view) -> np.ndarray:
    """The path image as sent: (H, W) bool, [y, x], True where it is opaque red."""
    img = Image.open(io.BytesIO(view.path_image.last_png))
    assert img.mode == "P"
    pal = np.asarray(img.getpalette()[:6], np.uint8).reshape(2, 3)
    assert (pal == PATH_RGB).all()
    # index 0 is see-through, 1 the opaque path (PIL names a lone see-through index by
    # its number)
    assert img.info["transparency"] in (0, b"\x00\xff")
    return np.asarray(img) == 1


def _texels(view, mask: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The mask's texel under each scene point (k, 2), by where the image node lies
    (False off the image)."""
    h = view.path_image.handle
    assert h.render_width == h.render_height
    texel = h.render_width / mask.shape[1]
    xy = np.floor((points - (np.asarray(h.position[:2]) - h.render_width / 2)) / texel)
    xy = xy.astype(int)
    inside = ((xy >= 0) & (xy < mask.shape[0])).all(axis=1)
    out = np.zeros(len(xy), bool)
    out[inside] = mask[xy[inside, 1], xy[inside, 0]]
    return out


def _at_centres(view, mask: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """The mask's texel at each given waypoint's centre."""
    return _texels(view, mask, view._centres[cells, :2])


def _lines(view) -> np.ndarray:
    """Every line segment the path layer has drawn (live nodes), ordered by start."""
    layer = view.path
    parts = [(start, items) for _, items, start in layer._all_nodes()]
    parts += [si[::-1] for si in layer.slot_items if si is not None]
    parts.sort(key=lambda p: p[0])
    return np.concatenate([it for _, it in parts]) if parts else np.zeros((0, 2, 3))


def _check(view, snap) -> None:
    path = np.asarray(snap.path)
    img = view.path_image
    assert view.path.count <= PATH_LIVE_MAX
    assert img.baked + view.path.count == len(path) - 1  # every step, once
    seg = _lines(view)
    assert len(seg) == view.path.count
    # The lines are exactly the steps after the painted ones.
    tail = path[img.baked:]
    np.testing.assert_allclose(seg[:, 0, :2], view._centres[tail[:-1], :2], atol=1e-5)
    np.testing.assert_allclose(seg[:, 1, :2], view._centres[tail[1:], :2], atol=1e-5)
    if img.baked:
        mask = _painted(view)
        head = path[: img.baked + 1]
        assert _at_centres(view, mask, head).all()  # every painted waypoint is red
        # ... and so is the middle of every painted step (the line, not just its ends)
        mid = (view._centres[head[:-1], :2] + view._centres[head[1:], :2]) / 2
        assert _texels(view, mask, mid).all()
        # The line is half a cell wide, through the centres: the texel on a cell's corner,
        # which no step between side neighbours crosses, stays clear.
        corner = view._centres[head, :2] + 0.5 * WORLD / view.side  # a cell's corner
        assert not _texels(view, mask, corner).any()
        # Nothing else: no waypoint off the painted part is painted at its centre.
        off = np.setdiff1d(np.arange(len(snap.cells)), head)
        assert not _at_centres(view, mask, off).any()


def test_a_long_path_is_lines_then_an_image_and_its_nodes_stay_few(app) -> None:
    c, view = app.controller, app.view
    c.set_iteration(8)
    c.set_random(0.25, 0.6, 7)
    app.refresh()
    assert view.side >= PATH_IMAGE_MIN_SIDE and view.path_image_on()
    c.set_speed(10_000)
    c.play()
    frames, most_nodes = 0, 0
    while c.snapshot().mode.value == "running":
        c.tick(1 / 30)
        snap = c.snapshot()
        app.refresh(snap)
        frames += 1
        if frames % 40 == 0:
            _check(view, snap)
        most_nodes = max(most_nodes, view.path.nodes + (view.path_image.handle is not None))
    snap = c.snapshot()
    _check(view, snap)
    assert len(snap.path) > 50_000 and view.path_image.baked > 40_000
    # What a tab draws for the path stays small though the path has ~100k steps: a few
    # line nodes holding at most PATH_LIVE_MAX segments, and one image.
    assert most_nodes <= 64, most_nodes
    assert "painted into an image" in view.notice
    # Scrubbing back into the painted part paints it again, without the steps cut away.
    t = len(snap.path) // 3
    c.scrub(t)
    app.refresh()
    _check(view, c.snapshot())
    assert view.path_image.baked <= len(c.snapshot().path) - 1
    # Back to the start: nothing painted, and the image sent again, empty.
    c.scrub(0)
    app.refresh()
    assert view.path_image.baked == 0 and view.path.count == len(c.snapshot().path) - 1
    assert not _painted(view).any()


def test_small_grids_keep_the_whole_path_as_lines(app) -> None:
    c, view = app.controller, app.view
    c.set_iteration(6)
    c.set_random(0.25, 0.6, 7)
    app.refresh()
    assert not view.path_image_on()
    c.set_speed(10_000)
    c.play()
    while c.snapshot().mode.value == "running":
        c.tick(1 / 30)
        app.refresh(c.snapshot())
    path = c.snapshot().path
    assert len(path) - 1 > PATH_LIVE_MAX  # long enough that iteration 8 would paint it
    assert view.path.count == len(path) - 1 and view.path_image.handle is None
    assert "painted into an image" not in (view.notice or "")

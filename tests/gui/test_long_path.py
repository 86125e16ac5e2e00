"""A long modified path costs each tab the same to draw however long it grows (issue 17,
item 5), and reads well on a big grid (issue 22 §5): from PATH_IMAGE_MIN_SIDE only its
recent tail, between PATH_LIVE_MAX / 2 and PATH_LIVE_MAX segments, is line segments; the
older part is carried by the visited cells' shading (no image: a texture would reach a tab
frames after the lines it replaced went, issue 22 §1)."""

from __future__ import annotations

import numpy as np

from app.scene.path_image import PATH_IMAGE_MIN_SIDE, PATH_LIVE_MAX


def _lines(view) -> np.ndarray:
    """Every line segment the path layer has drawn (live nodes), ordered by start."""
    layer = view.path
    parts = [(start, items) for _, items, start in layer._all_nodes()]
    parts += [si[::-1] for si in layer.slot_items if si is not None]
    parts.sort(key=lambda p: p[0])
    return np.concatenate([it for _, it in parts]) if parts else np.zeros((0, 2, 3))


def _check(view, snap) -> None:
    path = np.asarray(snap.path)
    left_out = view.path_image.baked
    total = len(path) - 1
    assert view.path.count <= PATH_LIVE_MAX
    assert left_out + view.path.count == total  # the tail runs to the agent
    # Long enough to read where the agent came from.
    assert view.path.count >= min(total, PATH_LIVE_MAX // 2)
    seg = _lines(view)
    assert len(seg) == view.path.count
    # The lines are exactly the last steps.
    tail = path[left_out:]
    np.testing.assert_allclose(seg[:, 0, :2], view._centres[tail[:-1], :2], atol=1e-5)
    np.testing.assert_allclose(seg[:, 1, :2], view._centres[tail[1:], :2], atol=1e-5)
    # What is left out is shown by the visit shading: every waypoint of it is visited.
    assert (np.asarray(snap.visit_count)[path[: left_out + 1]] > 0).all()


def test_a_long_path_is_its_tail_and_its_nodes_stay_few(app) -> None:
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
        most_nodes = max(most_nodes, view.path.nodes)
    snap = c.snapshot()
    _check(view, snap)
    assert len(snap.path) > 50_000 and view.path_image.baked > 40_000
    # What a tab draws for the path stays small though the path has ~100k steps.
    assert most_nodes <= 64, most_nodes
    assert "visited cells' shading" in view.notice
    # Scrubbing back: the tail ends at the agent again, without the steps cut away.
    t = len(snap.path) // 3
    c.scrub(t)
    app.refresh()
    _check(view, c.snapshot())
    # Back to the start: nothing left out.
    c.scrub(0)
    app.refresh()
    assert view.path_image.baked == 0 and view.path.count == len(c.snapshot().path) - 1


def test_small_grids_keep_the_whole_path_as_lines(app) -> None:
    c, view = app.controller, app.view
    c.set_iteration(5)
    c.set_random(0.1, 0.0, 3)
    app.refresh()
    assert not view.path_image_on()
    c.set_speed(10_000)
    c.play()
    while c.snapshot().mode.value == "running":
        c.tick(1 / 30)
        app.refresh(c.snapshot())
    path = c.snapshot().path
    assert len(path) - 1 > PATH_LIVE_MAX // 2  # long enough that iteration 8 would cut it
    assert view.path.count == len(path) - 1 and view.path_image.baked == 0
    assert "shading shows where it went" not in (view.notice or "")

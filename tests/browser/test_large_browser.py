"""Large grids read well (issue 22 §5), seen in real Chromium with software GL: the agent,
the start and the target p stay at least 12 px on screen at 256 x 256 (a cell is about
3 px); the View tab's Zoom brings the grid closer; with "Follow the agent" the view goes
with the agent.  Everything is measured from screenshots, not from the server's idea of
the camera."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.palette import AGENT_RGB, START_RGB, TARGET_RGB

pytestmark = pytest.mark.browser

MIN_PX = 12


@pytest.fixture(scope="module")
def page(browser, viewer):
    """The suite's page at 1280 x 800, the size the 12 px floor is set for."""
    from conftest import Page

    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    p = Page(ctx.new_page(), viewer)
    p.open()
    yield p
    ctx.close()


def _mask(img: np.ndarray, rgb, tol: int = 40) -> np.ndarray:
    return np.abs(img - np.asarray(rgb, np.int16)).sum(axis=2) < tol


def _erode(m: np.ndarray, r: int) -> np.ndarray:
    """Pixels whose whole (2r+1)-square is in ``m``: thin lines go, discs and bands stay."""
    out = m.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out &= np.roll(np.roll(m, dy, axis=0), dx, axis=1)
    return out


def _disc(img: np.ndarray, r: int = 3, grid_right: int | None = None
          ) -> tuple[float, float, float] | None:
    """The agent's disc: (x, y, width in px) of the agent-coloured blob that survives an
    erosion thicker than the path's lines (its width measured across its middle row);
    ``grid_right``: only left of it (the legend drawn beside the grid has a red disc of
    its own, "agent c", which this once measured instead)."""
    red = _mask(img, AGENT_RGB)
    if grid_right is not None:
        red[:, grid_right:] = False
    core = _erode(red, r)
    if not core.any():
        return None
    ys, xs = np.nonzero(core)
    y, x = int(np.median(ys)), int(np.median(xs))
    row = red[y]
    x0 = x1 = x
    while x0 > 0 and row[x0 - 1]:
        x0 -= 1
    while x1 < len(row) - 1 and row[x1 + 1]:
        x1 += 1
    return float(x), float(y), float(x1 - x0 + 1)


def _settled(page, r: int = 3, timeout: float = 60.0):
    """Screenshots until the disc stands still in two in a row; (image, disc)."""
    deadline = time.time() + timeout
    last = None
    side = page.snapshot().side
    box = page.canvas_box()
    while time.time() < deadline:
        # the grid's right edge, with the camera as it is now (the legend may reframe it)
        x0, x1 = page.cell_xy(side - 2, 0)[0], page.cell_xy(side - 1, 0)[0]
        right = int(x1 - box["x"] + 0.5 * abs(x1 - x0)) + 1
        img = page.canvas_pixels()
        d = _disc(img, r, right)
        if d is not None and last is not None and abs(d[0] - last[0]) < 1.5 \
                and abs(d[1] - last[1]) < 1.5:
            return img, d
        last = d
        time.sleep(0.6)
    from PIL import Image

    Image.fromarray(img.astype(np.uint8)).save("/tmp/sfc-viewer-shots/large_unsettled.png")
    raise AssertionError(f"no agent's disc at least {2 * r + 1} px wide stood still on screen "
                         f"(last {last}; the picture: large_unsettled.png in the shots folder)")


def _random_map(page, iteration: int) -> None:
    c = page.app.controller
    c.set_iteration(iteration)
    c.set_random(0.2, 0.0, 1)
    page.wait_server(lambda s: s.iteration == iteration and s.t == 0, what="the random map")


def test_markers_are_12_px_at_256(page, shots_dir, docs_shot) -> None:
    _random_map(page, 8)
    page.page.get_by_role("tab", name="View").click()
    c = page.app.controller
    c.step(600)
    page.wait_server(lambda s: s.target is not None or s.t >= 600, what="steps")

    def apart(s) -> bool:  # p set, and far enough from c that the disc does not cover it
        if s.target is None:
            return False
        (x0, y0), (x1, y1) = s.cells[s.current], s.cells[s.target]
        return abs(int(x0) - int(x1)) + abs(int(y0) - int(y1)) >= 6

    for _ in range(5000):
        if apart(page.snapshot()):
            break
        c.step(1)
    assert apart(page.snapshot()), "no step with p away from c"
    img, disc = _settled(page)
    page.page.screenshot(path=str(shots_dir / "large_markers_256.png"))
    assert disc[2] >= MIN_PX, f"the agent's disc is {disc[2]:.0f} px wide at 256 x 256"
    start = _mask(img, START_RGB, 30)
    ys, xs = np.nonzero(start)
    assert len(xs), "no start marker on screen"
    assert xs.max() - xs.min() + 1 >= MIN_PX and ys.max() - ys.min() + 1 >= MIN_PX, \
        f"the start is {xs.max() - xs.min() + 1} x {ys.max() - ys.min() + 1} px"
    # p's square, found near p's cell (its colour blended at its edges).
    snap = page.snapshot()
    tx, ty = (int(v) for v in snap.cells[snap.target])
    x, y = page.cell_xy(tx, ty)
    box = page.canvas_box()
    x, y = int(x - box["x"]), int(y - box["y"])
    win = _mask(img, TARGET_RGB, 90)[y - 20:y + 21, x - 20:x + 21]
    ys, xs = np.nonzero(win)
    assert len(xs), "no target square on screen"
    assert xs.max() - xs.min() + 1 >= MIN_PX and ys.max() - ys.min() + 1 >= MIN_PX, \
        f"p's square is {xs.max() - xs.min() + 1} x {ys.max() - ys.min() + 1} px"


def _choose_zoom(page, label: str) -> None:
    p = page.page
    p.get_by_role("tab", name="View").click()
    box = p.get_by_label("Zoom")
    box.click()
    p.get_by_role("option", name=label, exact=True).click()
    page.wait_server(lambda s: page.app.view.camera_follow.zoom == (
        1 if label == "whole grid" else int(label.rstrip("×"))), what=f"zoom {label}")


def test_zoom_and_follow_move_the_view_with_the_agent(page, shots_dir, docs_shot) -> None:
    _random_map(page, 6)
    c = page.app.controller
    view = page.app.view
    c.step(40)  # off the start, whose marker lies over the agent's at t = 0
    try:
        _, whole = _settled(page)
        page.page.get_by_role("tab", name="View").click()
        page.page.get_by_label("Follow the agent").check()
        page.wait_server(lambda s: view.camera_follow.follow, what="follow on")
        _choose_zoom(page, "4×")
        # saved with the view settings (the next start opens so)
        saved = page.app.panel.view_settings.settings
        assert (saved.zoom, saved.follow) == (4, True), saved
        img, near = _settled(page)
        # Zoom 4: a quarter of the grid's side fills the view, so the disc (a fixed size
        # in the scene) is about four times as wide on screen.
        assert 3.0 <= near[2] / whole[2] <= 5.0, (whole, near)
        h, w = img.shape[:2]
        half_cells = 64 * 0.56 / 4  # the view's half-height in cells at zoom 4

        def inside(s) -> bool:  # far enough from the edges that the view is not held back
            x, y = s.cells[s.current]
            return bool(half_cells + 2 < x < 64 - half_cells - 2
                        and half_cells + 2 < y < 64 - half_cells - 2)

        seen = []
        while len(seen) < 2:
            c.step(20)
            s = page.snapshot()
            assert s.mode.value != "finished", "the run ended before the agent crossed"
            if not inside(s):
                continue
            cell = tuple(int(v) for v in s.cells[s.current])
            if seen and abs(cell[0] - seen[0][0][0]) + abs(cell[1] - seen[0][0][1]) < 6:
                continue
            img, disc = _settled(page)
            page.page.screenshot(path=str(shots_dir / f"large_follow_{len(seen)}.png"))
            seen.append((cell, disc, img))
        (a, da, ia), (b, db, ib) = seen
        cell_px = near[2] / 1.3  # the disc is about 1.3 cells wide at this size
        for d in (da, db):  # the agent stays in the middle of the view ...
            assert abs(d[0] - w / 2) < 2 * cell_px and abs(d[1] - h / 2) < 2 * cell_px, \
                (d, w, h)
        # ... while the grid under it moved: most of the picture changed.
        changed = (np.abs(ia - ib).sum(axis=2) > 30).mean()
        assert changed > 0.2, f"only {changed:.0%} of the view changed while following"
        docs_shot(page.page, "large_follow")
    finally:
        view.set_follow(False)
        view.set_zoom(1)
        vt = page.app.panel.view_tab
        vt.follow.value = False
        vt.zoom.value = "whole grid"
        page.app.panel.save_view_settings()

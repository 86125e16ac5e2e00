"""Compare side by side in real headless Chromium (software GL): hilbert against moore on
Example 1, paused at step 30 where the runs differ.  Two grids are on the canvas, B's to the
right of A's and both in view, and each cell of each grid, read back from a screenshot, is
in the colour of its own run's state at that step (where the runs differ, B's grid shows B's
visits and A's grid A's), at 1280 x 800.  Saves docs/screenshots/compare.png (``make
screenshots``)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.compare_grid import OFFSET
from app.scene.geometry import WORLD
from app.scene.palette import HEAT, PALETTE, VISIT0
from app.scene.texture import cell_states

pytestmark = [pytest.mark.browser, pytest.mark.screenshots]

STEPS = 30
PROBE = (0.78, 0.22)  # where in a cell its colour is read: clear of the path (through the
#                       centre), the curve, the waypoint number (top left) and the grid lines


def _probe_points(cells: np.ndarray, side: int, x0: float) -> np.ndarray:
    c = WORLD / side
    pts = np.zeros((len(cells), 3))
    pts[:, 0] = x0 + (cells[:, 0] + PROBE[0]) * c
    pts[:, 1] = (cells[:, 1] + PROBE[1]) * c
    return pts


def _states_seen(page, img: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """The palette index nearest to the screenshot's colour at each world point."""
    cam = page.client().camera
    u, v, depth = page.app.view.project(cam, pts)
    assert (depth > 0).all()
    h, w = img.shape[:2]
    assert ((u > 0) & (u < 1) & (v > 0) & (v < 1)).all(), "a grid is out of the view"
    px = img[(v * h).astype(int), (u * w).astype(int)].astype(np.int32)
    pal = np.asarray(PALETTE, np.int32)
    return np.argmin(((px[:, None, :] - pal[None, :, :]) ** 2).sum(axis=2), axis=1)


def test_compare_side_by_side_two_grids_each_shaded_by_its_own_run(class_page, docs_shot,
                                                                     shots_dir):
    page = class_page
    app = page.app
    c = app.controller
    page.load_example1("Run")
    c.set_compare("moore", None)
    c.step(STEPS)
    snap = page.wait_server(lambda s: s.compare is not None and s.t == STEPS
                            and s.compare.t == STEPS, what="hilbert vs moore at step 30")
    cmp = snap.compare
    # The tab's camera goes wide to frame both grids.
    deadline = time.time() + 30
    while time.time() < deadline:
        cam = page.client().camera
        if abs(float(cam.look_at[0]) - (OFFSET + WORLD) / 2) < 0.05:
            break
        time.sleep(0.1)
    assert abs(float(page.client().camera.look_at[0]) - (OFFSET + WORLD) / 2) < 0.05
    page.page.get_by_label("Compare layout").wait_for(state="visible")
    page.wait_frames(5)
    time.sleep(1.0)  # the cell textures decode after their message
    page.wait_frames(5)

    want_a = cell_states(snap, app.view.show_truth)
    want_b = cell_states(cmp, app.view.show_truth)
    pts_a = _probe_points(np.asarray(snap.cells), snap.side, 0.0)
    pts_b = _probe_points(np.asarray(cmp.cells), cmp.side, OFFSET)
    deadline = time.time() + 30
    while True:
        img = page.canvas_pixels()
        seen_a = _states_seen(page, img, pts_a)
        seen_b = _states_seen(page, img, pts_b)
        ok_a, ok_b = (seen_a == want_a).mean(), (seen_b == want_b).mean()
        if (ok_a >= 0.95 and ok_b >= 0.95) or time.time() > deadline:
            break
        time.sleep(0.5)
    page.page.screenshot(path=str(shots_dir / "compare_side_by_side.png"))
    docs_shot(page.page, "compare")
    assert ok_a >= 0.95 and ok_b >= 0.95, (ok_a, ok_b)

    # Where the runs differ, each grid shows its own: every cell (x, y) whose state differs
    # between the runs (visited in one, frontier or unknown in the other, ...) is in A's
    # colour on A's grid and in B's on B's (not the cells under the agents' and the
    # start's discs).
    marked = {tuple(np.asarray(s.cells)[v].tolist()) for s in (snap, cmp)
              for v in (s.current, s.start)}
    index_b = {tuple(xy): i for i, xy in enumerate(np.asarray(cmp.cells).tolist())}
    differ = [(i, index_b[tuple(xy)]) for i, xy in enumerate(np.asarray(snap.cells).tolist())
              if tuple(xy) not in marked and want_a[i] != want_b[index_b[tuple(xy)]]]
    assert len(differ) >= 5, differ
    for i, j in differ:
        assert (seen_a[i], seen_b[j]) == (want_a[i], want_b[j]), snap.cells[i]
    # ... among them cells B has visited and A has not.
    assert any(VISIT0 <= want_b[j] < VISIT0 + HEAT and want_a[i] < VISIT0 for i, j in differ)

    # Side by side: B's grid is wholly right of A's on the screen.
    cam = page.client().camera
    ua, _, _ = app.view.project(cam, np.array([[WORLD, 0.0, 0.0]]))
    ub, _, _ = app.view.project(cam, np.array([[OFFSET, 0.0, 0.0]]))
    assert ub[0] > ua[0]

    # Each grid's lines stay over and under their own grid: no text in the gap between
    # them (one long title ran across it into B's at 1280 x 800 once both had finished, its
    # longest).  The bands: 20 px over the grids' top edge, 20 px under their bottom edge.
    app.controller.step(10_000)
    page.wait_server(lambda s: s.finished and s.compare.finished and s.compare.t == s.compare.total,
                     what="both runs finished")
    page.wait_frames(5)
    time.sleep(1.0)
    page.wait_frames(3)
    img = page.canvas_pixels()
    page.page.screenshot(path=str(shots_dir / "compare_finished.png"))
    cam = page.client().camera
    h, w = img.shape[:2]
    _, (top, bottom), _ = app.view.project(cam, np.array([[WORLD, WORLD, 0.0],
                                                         [WORLD, 0.0, 0.0]]))
    x0, x1 = int(ua[0] * w) + 3, int(ub[0] * w) - 3
    y_top, y_bottom = int(top * h), int(bottom * h)
    dark = img.sum(axis=-1) < 400
    for name, rows in (("over", slice(max(y_top - 20, 0), y_top - 2)),
                       ("under", slice(y_bottom + 2, min(y_bottom + 20, h)))):
        assert dark[rows, x0:x1].sum() == 0, f"text in the gap between the grids, {name} them"
    assert dark[max(y_top - 20, 0):y_top - 2, :x0].sum() > 50, "A's title is not drawn"
    assert dark[y_bottom + 2:y_bottom + 20, :x0].sum() > 50, "A's numbers are not drawn"

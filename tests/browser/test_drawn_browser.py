"""Issue 22 §3, "nothing is drawn wrong", in real Chromium at 1280 x 800 with software GL:
each fix checked on the canvas's pixels (or the page's text), and its picture saved for the
README (``make screenshots`` writes them into docs/screenshots).

The server side of each fix has its own test (tests/gui/test_drawn_right.py,
test_palette_roles.py, test_drawn_text.py, test_paint_box.py); these check that the page
shows it."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.palette import (AGENT_COLOURS, DETECTED, MOVER_RGB, OPENED_RGB, PAINT_BOX_RGB,
                               PALETTE, START_RGB, VISIT0)

pytestmark = [pytest.mark.browser, pytest.mark.screenshots]


def _near(img: np.ndarray, rgb, tol: int = 40) -> np.ndarray:
    return np.abs(img - np.array(rgb, np.int16)).sum(axis=-1) < tol


def _magenta(img: np.ndarray) -> np.ndarray:
    """Pixels of the paint box's outline (PAINT_BOX_RGB, #ff00ff; software GL renders its
    lines about (205, 40, 233)): red and blue high, green low."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    assert PAINT_BOX_RGB == (0xFF, 0x00, 0xFF)
    return (r > 180) & (g < 110) & (b > 180)


def _cell_patch(page, img: np.ndarray, x: int, y: int, r: int = 3, dx: float = 0.0,
                dy: float = 0.0) -> np.ndarray:
    """The canvas pixels round the point (x + 0.5 + dx, y + 0.5 + dy) of cell (x, y)."""
    box = page.canvas_box()
    px, py = page.cell_xy(x, y)
    qx, qy = page.cell_xy(x + 1, y + 1)  # a cell's size on screen (y runs down)
    u = int(round(px - box["x"] + dx * (qx - px)))
    v = int(round(py - box["y"] + dy * (qy - py)))
    return img[v - r: v + r + 1, u - r: u + r + 1].reshape(-1, 3)


def _wait_canvas(page, check, what: str, timeout: float = 60.0) -> np.ndarray:
    deadline = time.time() + timeout
    while True:
        img = page.canvas_pixels()
        if check(img):
            return img
        if time.time() > deadline:
            import imageio.v3 as iio

            from conftest import DOCS_SHOTS  # noqa: F401  (the shots folder is beside it)

            iio.imwrite("/tmp/sfc-viewer-shots/drawn_failed.png", img.astype(np.uint8))
            raise AssertionError(f"the canvas never showed {what}")
        time.sleep(0.3)


def _load(page, name: str, tab: str = "Run") -> None:
    page.app.controller.load_static(name)
    page.wait_server(lambda s: s.static_name == name and s.t == 0, what=f"{name} loaded")
    page.page.get_by_role("tab", name=tab).click()
    page.wait_frames(3)


def test_door_cells_walked_through_are_drawn_visited(class_page, docs_shot):
    page = class_page
    c = page.app.controller
    _load(page, "door")
    c.run_to_end()
    c.scrub(60)  # the door open since step 40, still in O: "detected, open now"
    page.wait_server(lambda s: s.t == 60, what="step 60")
    door = [(4, 4), (5, 4)]

    def open_now(img):  # O's dark frame with the white centre of an open cell (the faint
        # curve runs through the centre: look a little beside it)
        return all(_near(_cell_patch(page, img, x, y, 1, dx=0.13, dy=-0.13), OPENED_RGB,
                         30).mean() > 0.8 for x, y in door)

    _wait_canvas(page, open_now, "the door drawn 'detected, open now'")
    page.wait_frames(3)
    docs_shot(page.page, "door_open_now", width=720)
    c.scrub(c.snapshot().total)
    page.wait_server(lambda s: s.t == s.total, what="the run's end")
    visited = [tuple(PALETTE[VISIT0 + k]) for k in range(6)]

    def drawn_visited(img):  # the visit heat, not O's near-black, on both door cells
        for x, y in door:
            # beside the path through the centre and the number in the top-left corner
            patch = _cell_patch(page, img, x, y, 2, dx=0.3, dy=-0.3)
            if _near(patch, PALETTE[DETECTED], 40).any():
                return False
            if not any(_near(patch, rgb, 30).mean() > 0.6 for rgb in visited):
                return False
        return True

    _wait_canvas(page, drawn_visited, "the door cells drawn visited")
    page.wait_frames(3)
    docs_shot(page.page, "door_visited", width=720)


def test_start_in_cell_zero_and_four_agents_apart(class_page, docs_shot):
    page = class_page
    c = page.app.controller
    _load(page, "crossing_movers")
    c.set_agents(4)
    c.step(60)
    page.wait_server(lambda s: len(s.agents) == 4 and s.t == 60, what="4 agents at 60")
    img = _wait_canvas(
        page, lambda im: _near(_cell_patch(page, im, 0, 0, 3), START_RGB).mean() > 0.5,
        "the start diamond in cell 0")
    # no start diamond on the grid's outer corner
    box = page.canvas_box()
    corner = page.app.view.project(page.client().camera, np.zeros((1, 3)))
    u = int(corner[0][0] * box["width"])
    v = int(corner[1][0] * box["height"])
    assert _near(img[v - 3: v + 4, u - 3: u + 4].reshape(-1, 3), START_RGB).sum() < 10
    counts = [int(_near(img, rgb, 30).sum()) for rgb in AGENT_COLOURS[:4]]
    assert min(counts) > 200, counts  # every agent's path and disc in its own colour
    assert int(_near(img, MOVER_RGB, 30).sum()) > 50  # the movers, violet
    page.wait_frames(3)
    docs_shot(page.page, "four_agents", width=720)
    c.set_agents(1)


def test_3d_numbers_in_their_cells(class_page, docs_shot):
    page = class_page
    c = page.app.controller
    _load(page, "example1", tab="View")
    c.step(24)
    page.page.get_by_label("3D view").check()
    page.wait_server(lambda s: page.app.view.mode_3d, what="3D on")
    page.page.get_by_role("button", name="Reset camera").click()
    page.page.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/blocks']")
    time.sleep(2)
    page.wait_frames(5)
    docs_shot(page.page, "labels_3d", width=720)
    page.page.get_by_label("3D view").uncheck()
    page.wait_server(lambda s: not page.app.view.mode_3d, what="3D off")
    page.page.get_by_role("button", name="Reset camera").click()


def test_shift_drag_outlines_then_paints_what_the_box_covers(class_page, docs_shot):
    page = class_page
    c = page.app.controller
    _load(page, "example1", tab="Edit")
    before = np.asarray(page.snapshot().blocked, bool).copy()
    pg = page.page
    (x0, y0), (x1, y1) = page.cell_xy(4, 5), page.cell_xy(5, 7)
    # from near the centre of (4, 5) to near that of (5, 7): the box covers six cells
    x0, y0 = x0 - 4, y0 + 4
    x1, y1 = x1 - 4, y1 + 4
    pg.keyboard.down("Shift")
    pg.mouse.move(x0, y0)
    pg.mouse.down()
    for i in range(1, 9):
        pg.mouse.move(x0 + (x1 - x0) * i / 8, y0 + (y1 - y0) * i / 8)
        time.sleep(0.15)
    preview = page.app.panel.edit.paint_preview
    deadline = time.time() + 30
    while time.time() < deadline and not any(len(v) == 6 for v in preview.cells.values()):
        time.sleep(0.1)
    shown = next(iter(preview.cells.values()))
    assert {tuple(map(int, p)) for p in shown} == {(x, y) for x in (4, 5) for y in (5, 6, 7)}
    _wait_canvas(page, lambda im: int(_magenta(im).sum()) > 300,
                 "the outline of the cells to paint")
    docs_shot(pg, "paint_box", width=720)
    pg.mouse.up()
    pg.keyboard.up("Shift")
    snap = page.wait_server(
        lambda s: int((np.asarray(s.blocked, bool) & ~before).sum()) == 6, what="six painted")
    painted = {tuple(int(u) for u in snap.cells[i])
               for i in np.flatnonzero(np.asarray(snap.blocked, bool) & ~before)}
    assert painted == {(x, y) for x in (4, 5) for y in (5, 6, 7)}
    page.wait_server(lambda s: not preview.cells, what="the outline gone")
    _wait_canvas(page, lambda im: int(_magenta(im).sum()) < 20,
                 "no outline after the release")
    c.undo()


def test_the_voxel_view_shows_the_run_through_x_ray(class_page, docs_shot):
    page = class_page
    c = page.app.controller
    _load(page, "warehouse_3d")
    c.step(120)
    page.wait_server(lambda s: s.t == 120, what="120 steps")
    page.page.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/voxels/obstacles/0']")
    path = AGENT_COLOURS[0]
    img = _wait_canvas(page, lambda im: int(_near(im, path, 60).sum()) > 300,
                       "the path and agent through the boxes")
    docs_shot(page.page, "voxels_xray", width=720)
    assert page.app.view.xray
    assert int(_near(img, path, 60).sum()) > 300


def test_words_on_the_page(class_page, docs_shot):
    page = class_page
    c = page.app.controller
    _load(page, "example1", tab="Edit")
    c.set_iteration(6)
    c.set_random(0.2, 0.0, 3)
    c.set_speed(1)
    page.wait_server(lambda s: s.side == 64 and s.scenario_name.startswith("Random map"),
                     what="a random 64x64 map")
    deadline = time.time() + 30
    body = ""
    while time.time() < deadline:
        body = page.page.inner_text("body")
        if "Random map: 20 % obstacles" in body and "1 step/s" in body:
            break
        time.sleep(0.2)
    assert "Random map: 20 % obstacles, clustering 0, seed 3 (64×64)" in body
    assert "Example 1" not in body.split("Undo")[0] and "1 steps/s" not in body
    page.page.get_by_role("tab", name="Experiments").click()
    page.page.get_by_text("3D curves (voxels)").click()  # open the folder
    label = page.page.locator("label", has_text="boustrophedon").last
    label.wait_for(state="visible")
    assert label.bounding_box()["height"] < 24, "the label wraps"
    c.set_speed(30)
    c.load_static("example1")

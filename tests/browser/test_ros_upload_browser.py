"""Issue 15 in real headless Chromium: a ROS map_server yaml + PGM pair uploaded through
the Files tab is drawn the right way up: the image's top-left corner is the grid's top-left
(x = 0, the largest y), not its bottom-left."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.browser

YAML = b"image: floor.pgm\nresolution: 0.05\norigin: [-0.2, -0.2, 0.0]\n"


def _pgm() -> bytes:
    """8 x 8, free but for a 2 x 2 occupied block in the image's top-left corner."""
    img = np.full((8, 8), 254, dtype=np.uint8)
    img[:2, :2] = 0
    return b"P5\n8 8\n255\n" + img.tobytes()


def _colour(page, x: float, y: float) -> np.ndarray:
    """A 5 x 5 patch's median colour a quarter cell off cell (x, y)'s centre (clear of the
    curve through the centres), read once two screenshots in a row agree."""
    view = page.app.view
    box = page.canvas_box()
    u, v, _ = view.project(page.client().camera, view.cell_centres_world([(x + 0.3, y - 0.3)]))
    px, py = int(u[0] * box["width"]), int(v[0] * box["height"])
    prev = None
    for _ in range(40):
        page.wait_frames(2)
        img = page.canvas_pixels()
        now = np.median(img[py - 2:py + 3, px - 2:px + 3].reshape(-1, 3), axis=0)
        if prev is not None and np.abs(now - prev).max() <= 8:
            return now
        prev = now
    return prev


def test_a_ros_yaml_and_pgm_upload_is_drawn_the_right_way_up(page, tmp_path):
    page.load_example1("Files")
    (tmp_path / "floor.yaml").write_bytes(YAML)
    (tmp_path / "floor.pgm").write_bytes(_pgm())
    upload = page.page.locator("input[type=file]").first
    upload.set_input_files(str(tmp_path / "floor.yaml"))
    page.page.get_by_text("now upload its image, floor.pgm", exact=False).first.wait_for(
        state="attached")
    before = page.canvas_pixels()
    upload.set_input_files(str(tmp_path / "floor.pgm"))
    snap = page.wait_server(lambda s: s.scenario_name == "floor", what="floor.yaml loaded")
    page.wait_pixels_change(before, min_changed=200)
    order = page.app.view._order
    assert snap.blocked[order[7, 0]] and snap.blocked[order[6, 1]]  # the server's side
    assert not snap.blocked[order[0, 0]] and not snap.blocked[order[1, 1]]

    free = _colour(page, 4, 4)
    top_left = _colour(page, 1, 6)  # the image's top-left 2 x 2 block: y = 7 and 6
    mirror = _colour(page, 1, 1)  # where an image read top row first would have put it
    assert np.abs(top_left - free).max() > 60, (top_left, free)
    assert np.abs(mirror - free).max() <= 24, (mirror, free)
    assert all(u.startswith("http://127.0.0.1:") or u.startswith("ws://127.0.0.1:")
               or u.startswith("data:") or u.startswith("blob:") for u in page.requests), \
        page.requests


def test_the_edit_tabs_generate_button_lays_the_seeded_maze(page):
    from sfc_core.map.generate import generate_grid

    page.load_example1("Edit")
    page.page.get_by_label("Maze seed", exact=True).first.fill("3")
    page.page.get_by_label("Maze seed", exact=True).first.press("Enter")
    page.wait_frames(2)
    page.page.get_by_role("button", name="Generate", exact=True).click()
    want = generate_grid("maze", 8, 3, 1)
    order = page.app.view._order
    snap = page.wait_server(lambda s: bool((s.blocked[order] == want).all()),
                            what="the seed-3 maze laid")
    assert snap.undo_label == "maze seed 3, corridor 1"
    page.page.get_by_role("button", name="Undo maze seed 3, corridor 1").first.wait_for(
        state="attached")
    assert not snap.blocked[snap.start]

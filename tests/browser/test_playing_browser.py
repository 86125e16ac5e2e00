"""While playing at a teaching speed, the page keeps up with the agent (issue 9, item 2: on
sparse_300 at 5 steps/s the visited shading once stood still for 44 s while the agent moved
on).  Screenshots a couple of seconds apart, in real Chromium, while the run plays."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.geometry import WORLD
from app.scene.palette import HEAT, PALETTE, VISIT0

pytestmark = pytest.mark.browser


def _visited_pixels(img: np.ndarray) -> int:
    """Pixels in one of the visit-heat shades (the image is drawn unlit, so they are exact
    up to a little blending at cell edges)."""
    shades = PALETTE[VISIT0:VISIT0 + HEAT].astype(np.int16)
    d = np.abs(img[:, :, None, :] - shades[None, None, :, :]).sum(axis=3)
    return int((d.min(axis=2) < 12).sum())


def _play_and_count(page, shots_dir, label: str, shots: int = 4) -> None:
    """Play at 5 steps/s from t = 0; screenshots a couple of seconds apart, each once V has
    grown; the visited shading must grow with V."""
    c = page.app.controller
    c.set_speed(5)
    page.page.get_by_role("tab", name="Run").click()
    page.wait_frames(3)
    # One cell's area on screen, from the camera (cells (0, 0) and (1, 1)).
    x0, y0 = page.cell_xy(0, 0)
    x1, y1 = page.cell_xy(1, 1)
    cell_area = abs(x1 - x0) * abs(y1 - y0)
    assert cell_area > 100, "cells too small on screen to count"
    page.page.get_by_role("button", name="Play").click()
    try:
        page.wait_server(lambda s: s.metrics["moves"] >= 5, what="the run to start")
        counts, visited = [], []
        for k in range(shots):
            if k:  # a couple of seconds on, and V has grown (a detour through V adds none)
                # by more than the agent's disc (about 4 cells at this zoom) can hide when it
                # moves onto shaded cells: V grown by 4 once read as 99 pixels fewer
                time.sleep(2.0)
                page.wait_server(lambda s: int((s.visit_count > 0).sum()) >= visited[-1][1] + 12,
                                 what="V to grow")
            before = int((page.snapshot().visit_count > 0).sum())
            img = page.canvas_pixels()
            after = int((page.snapshot().visit_count > 0).sum())
            page.page.screenshot(path=str(shots_dir / f"playing_5_steps_{label}_{k}.png"))
            counts.append(_visited_pixels(img))
            visited.append((before, after))
    finally:
        c.pause()
    assert page.snapshot().mode.value != "finished", "the run ended: the test saw too little"
    # The shading grows between every pair of screenshots, as V does ...
    for k in range(1, len(counts)):
        assert counts[k] > counts[k - 1], (counts, visited)
    # ... by about as much as V: the curve, the path and R cover over half of each cell at
    # this size, and a screenshot may trail the server by a step or two.
    grown = counts[-1] - counts[0]
    assert grown >= 0.3 * cell_area * (visited[-1][0] - visited[0][1] - 2), \
        (counts, visited, cell_area)
    for n, (_, after) in zip(counts, visited):
        assert n <= 1.1 * cell_area * after, (counts, visited, cell_area)


def test_visited_shading_grows_while_playing_sparse_300_at_5_steps_per_second(page, shots_dir):
    c = page.app.controller
    c.load_static("sparse_300")
    page.wait_server(lambda s: s.scenario_name.startswith("Sparse") and s.t == 0,
                     what="sparse_300 loaded")
    _play_and_count(page, shots_dir, "sparse_300")


def test_every_frame_is_one_state_on_a_big_grid_at_5_steps_per_second(page, shots_dir,
                                                                     tmp_path):
    """Iteration 8: the cell texture is over the old byte budget's 8 KB from the first step,
    so it used to stop after two refreshes while the agent went on, and later trailed it
    (issue 29: V grown by 4 read as 99 pixels fewer).  Now each frame the tab renders is
    read cell by cell and must be one event prefix of run --json (framecheck.py).  The
    camera looks at the start's corner (about 40 x 40 cells, the corner a few cells in
    from the canvas' edge, so the agent's disc is never cut), where the run begins, so the
    cells are big enough on screen to read; cells off screen are not read."""
    from framecheck import play, run_cli

    c, view = page.app.controller, page.app.view
    c.load_static("sparse_300")
    c.set_iteration(8)
    c.set_random(0.25, 0.6, 7)
    page.wait_server(lambda s: s.iteration == 8 and s.t == 0, what="iteration 8")
    run = run_cli(c.scenario_json(), tmp_path)
    assert run.side == 256
    cam = page.client().camera
    pose = view.camera_pose_for(False)
    zoom = 6.0
    cx = cy = WORLD / 16
    h = pose["position"][2] / zoom
    cam.fov = pose["fov"]
    cam.position = (cx, cy - 1e-3 * h, h)  # viser moves look_at with the position: first
    cam.look_at = (cx, cy, 0.0)
    page.wait_frames(5)
    deadline = time.time() + 30
    while time.time() < deadline and np.abs(
            np.asarray(page.client().camera.look_at)[:2] - (cx, cy)).max() > 1e-3:
        time.sleep(0.1)
    page.page.get_by_role("tab", name="Run").click()
    try:
        seen = play([page], run, shots_dir, "iteration_8_5_steps", 5, min_frames=10,
                    finish=False, max_seconds=20)
    finally:
        view.apply_camera(page.client().camera)
    # The run went on while the frames were read, and they followed it.
    assert max(seen) >= 40 and len(set(seen)) >= 10, seen

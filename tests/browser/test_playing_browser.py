"""While playing at a teaching speed, the page keeps up with the agent (issue 9, item 2: on
sparse_300 at 5 steps/s the visited shading once stood still for 44 s while the agent moved
on).  Every frame the tab renders while the run plays is read, in real Chromium.

(A second test here counted the visited shade's pixels in screenshots of sparse_300 two
seconds apart.  The frame check below is stronger: every frame must be one prefix of the
run, and the frames must follow it.  That test cost about 55 s a CI, so it was dropped.)"""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.geometry import WORLD

pytestmark = pytest.mark.browser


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
    # The Run tab first: its transport moves the panel's layout, which may move the scene's
    # legend and so frame the cameras again (a late frame in the CI of 9fdbda8 put the
    # camera back after it was set, and no frame then found the disc where it was read).
    page.page.get_by_role("tab", name="Run").click()
    page.wait_frames(5)
    pose = view.camera_pose_for(False)
    zoom = 6.0
    cx = cy = WORLD / 16
    h = pose["position"][2] / zoom

    def at_corner() -> bool:
        return bool(np.abs(np.asarray(page.client().camera.look_at)[:2] - (cx, cy)).max()
                    <= 1e-3)

    # Sent again each 2 s until it has held for 1 s: a framing of the cameras that the
    # layout asked for earlier can still arrive after it (at load, in the CI of cdeb8a9
    # the camera never came to the corner in 60 s).
    deadline, sent, held = time.time() + 90, 0.0, None
    while held is None or time.time() - held < 1.0:
        assert time.time() < deadline, "the tab's camera never stayed at the corner"
        if not at_corner():
            held = None
            if time.time() - sent > 2.0:
                cam = page.client().camera
                cam.fov = pose["fov"]
                cam.position = (cx, cy - 1e-3 * h, h)  # viser moves look_at with it: first
                cam.look_at = (cx, cy, 0.0)
                sent = time.time()
        elif held is None:
            held = time.time()
        time.sleep(0.1)
    try:
        seen = play([page], run, shots_dir, "iteration_8_5_steps", 5, min_frames=10,
                    finish=False, max_seconds=12)
    finally:
        view.apply_camera(page.client().camera)
    # The run went on while the frames were read, and they followed it.
    assert max(seen) >= 40 and len(set(seen)) >= 10, seen

"""Every frame is one state (issue 22 §1) with several markers: every agent's, every
mover's, and Compare's run B on its own grid, each from one step of the shared clock (the
checks are framecheck.py's; one agent's cases are test_frames_browser.py, a file apart so
that the two longest browser files run on two workers)."""

from __future__ import annotations

import time

import pytest
from framecheck import (CompareCheck, CompareTeamCheck, TeamCheck, play, run_cli,
                        run_cli_on_curve)

from app.scene.compare_grid import OFFSET
from app.scene.geometry import WORLD

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def page(frame_page):
    return frame_page


def _wait_camera(page, look_x: float) -> None:
    """Until the tab's camera looks at ``look_x`` (the grids' middle), or, with the legend
    in the scene beside the grid (a window too short for the panel's transport), until
    it has stopped moving."""
    deadline = time.time() + 30
    last, still = None, 0
    while True:
        x = float(page.client().camera.look_at[0])
        if abs(x - look_x) <= 0.05:
            break
        still = still + 1 if last is not None and abs(x - last) < 1e-6 else 0
        if page.app.view.scene_legend.enabled and still >= 10:
            break
        last = x
        assert time.time() < deadline, "the tab's camera did not move"
        time.sleep(0.1)
    page.wait_frames(5)


def test_every_frame_is_one_state_with_three_agents_against_compare(page, tmp_path,
                                                                    shots_dir):
    """Three agents, and Compare's run B (moore) with three agents of its own side by side:
    every agent's marker, p and R, and the visited cells, of A and of B, from one step of
    the shared clock (one page and one play for both, the suite's time)."""
    c = page.app.controller
    c.load_static("example1")
    c.set_agents(3)
    c.set_compare("moore", None)
    try:
        page.wait_server(lambda s: len(s.agents) == 3 and s.t == 0 and s.compare is not None
                         and len(s.compare.agents) == 3, what="three agents against three")
        run_a = run_cli(c.scenario_json(), tmp_path)
        run_b = run_cli_on_curve(run_a, "moore", tmp_path, agents=3)
        assert len(run_a.json["agents"]) == len(run_b.json["agents"]) == 3
        _wait_camera(page, (OFFSET + WORLD) / 2)
        time.sleep(1.0)  # B's base texture decodes after its message
        seen = play([page], run_a, shots_dir, "three_agents", 5, min_frames=5,
                    check=CompareTeamCheck(run_a, run_b, OFFSET))
        assert len(set(seen)) >= 5
    finally:
        c.pause()
        c.set_compare("off")
        c.set_agents(1)


def test_every_frame_is_one_state_with_movers(page, tmp_path, shots_dir):
    """crossing_movers.json: the agent's marker, both movers' markers and the visited cells
    from one step of the changing map's clock."""
    c = page.app.controller
    c.load_static("crossing_movers")
    page.wait_server(lambda s: s.side == 16 and s.t == 0 and s.movers is not None,
                     what="crossing movers")
    run = run_cli(c.scenario_json(), tmp_path)
    assert len(run.json["movers"][5]) == 2
    _wait_camera(page, WORLD / 2)
    # 60 steps/s: the 494 events in about 8 s (at 30, 16 s of a saturated software-GL tab)
    seen = play([page], run, shots_dir, "movers", 60, min_frames=10,
                check=TeamCheck(run, run.json, movers=True), max_seconds=60)
    assert len(set(seen)) >= 10


def test_every_frame_is_one_state_in_compare_side_by_side(page, tmp_path, shots_dir):
    """Compare, hilbert against moore side by side: A's grid and agent, and B's grid and
    agent, each from its own run at one step of the shared clock."""
    c = page.app.controller
    c.load_static("example1")
    c.set_compare("moore", None)
    try:
        page.wait_server(lambda s: s.compare is not None and s.t == 0, what="compare on")
        run_a = run_cli(c.scenario_json(), tmp_path)
        run_b = run_cli_on_curve(run_a, "moore", tmp_path)
        assert run_b.events != run_a.events or (run_b.cell != run_a.cell).any()
        _wait_camera(page, (OFFSET + WORLD) / 2)
        time.sleep(1.0)  # B's base texture decodes after its message
        check = CompareCheck(run_a, run_b, OFFSET)
        seen = play([page], run_a, shots_dir, "compare", 10, min_frames=5, check=check)
        assert len(set(seen)) >= 5
    finally:
        c.pause()
        c.set_compare("off")

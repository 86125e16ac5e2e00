"""The session on a 3D curve (issue 13): the voxel map, its edits and the way back to 2D."""

from __future__ import annotations

import numpy as np
import pytest

from app.session import UserError
from sfc_core.curves import CURVES

pytestmark = pytest.mark.skipif("hilbert3d" not in CURVES,
                                reason="needs the 3D curves (branch h1, '3d curves:')")


def test_3d_curve_runs_the_same_planner_and_back_to_2d(ctl):
    before = ctl.snapshot()
    blocked_2d = np.asarray(before.blocked).copy()
    ctl.set_curve("hilbert3d")
    s = ctl.snapshot()
    assert s.dim == 3 and s.cells.shape == (16 ** 3, 3) and s.side == 16
    ctl.step(20)
    s = ctl.snapshot()
    assert s.t == 20 and len(s.path) > 1
    # consecutive path voxels are face neighbours (the planner's moves, replayed)
    steps = np.abs(np.diff(s.cells[s.path], axis=0)).sum(axis=1)
    assert set(steps.tolist()) <= {1}
    # a paused edit goes to the live planner; the run keeps its steps
    grid = np.asarray(s.voxel_grid)
    x, y, z = 15, 15, 15
    was = bool(s.blocked[grid[z, y, x]])
    ctl.toggle_cell(x, y, z)
    s2 = ctl.snapshot()
    assert bool(s2.blocked[grid[z, y, x]]) != was and s2.t == 20
    assert ctl.undo().startswith("toggle (15, 15, 15)")
    ctl.paint_box(0, 8, 8, 3, 9, 8, True)
    assert np.asarray(ctl.snapshot().blocked)[grid[8, 8:10, 0:4].ravel()].all()
    with pytest.raises(UserError, match="toggle: a 3D curve needs a z"):
        ctl.toggle_cell(1, 1)
    with pytest.raises(UserError, match="outside the 16x16x16"):
        ctl.toggle_cell(1, 1, 16)
    with pytest.raises(UserError, match="iteration 7 has 2,097,152 voxels"):
        ctl.set_iteration(7)
    ctl.set_agents(2)  # a team on voxels (issue 26), split as in 2D
    team = ctl.snapshot()
    assert team.k == 2 and len(team.agents) == 2 and team.t == 0
    assert len({int(a.current) for a in team.agents}) == 2
    ctl.set_agents(1)
    with pytest.raises(UserError, match="compare: B's curve moore is 2D"):
        ctl.set_compare("moore")  # B runs on the same voxels: a 3D curve (issue 26)
    ctl.set_curve(before.curve)
    back = ctl.snapshot()
    assert back.dim == 2 and back.side == before.side
    assert np.array_equal(np.asarray(back.blocked), blocked_2d)


# ------------------------------------------------------------ 3D scenarios: load, save, autosave

STATIC_3D = ("warehouse_3d", "two_floors_3d")


@pytest.mark.parametrize("name", STATIC_3D)
def test_loading_a_3d_scenario_shows_its_voxels_and_keeps_the_2d_map(ctl, name):
    from helpers import STATIC

    from sfc_core.scenario import load_scenario

    before = ctl.snapshot()
    ctl.toggle_cell(7, 7)  # the user's 2D work, which the 3D load must not lose
    blocked_2d = np.asarray(ctl.snapshot().blocked).copy()
    sc = load_scenario(STATIC / f"{name}.json")
    ctl.load_static(name)
    s = ctl.snapshot()
    assert s.dim == 3 and (s.curve, s.iteration, s.scenario_name) == (sc.curve, sc.iteration,
                                                                     sc.name)
    assert s.static_name == name and not s.edited
    np.testing.assert_array_equal(s.blocked, sc.blocked_mask())
    ctl.step(10)
    assert ctl.snapshot().t == 10
    ctl.set_curve(before.curve)
    back = ctl.snapshot()
    assert back.dim == 2
    np.testing.assert_array_equal(back.blocked, blocked_2d)


def test_a_3d_upload_and_its_scenario_download_round_trip(ctl):
    from helpers import STATIC

    from sfc_core.scenario import parse_scenario

    content = (STATIC / "warehouse_3d.json").read_bytes()
    ctl.load_upload("warehouse_3d.json", content)
    s = ctl.snapshot()
    assert s.dim == 3 and s.static_name == ""
    grid = np.asarray(s.voxel_grid)
    free = [(x, y, z) for z in range(16) for y in range(16) for x in range(16)
            if not s.blocked[grid[z, y, x]]][-1]
    ctl.toggle_cell(*free)  # an edit: the file must say it too
    ctl.set_start(2, 0, 0)
    s = ctl.snapshot()
    assert s.edited
    back = parse_scenario(ctl.scenario_json())
    assert (back.curve, back.iteration, back.start) == (s.curve, s.iteration, s.start)
    np.testing.assert_array_equal(back.blocked_mask(), s.blocked)
    # The run download describes the voxels too: its scenario and cells are 3D.
    import json

    ctl.step(5)
    doc = json.loads(ctl.run_json())
    assert doc["dim"] == 3 and doc["scenario"]["curve"] == "hilbert3d"
    assert all(len(c) == 3 for c in doc["scenario"]["obstacles"]["cells"])
    np.testing.assert_array_equal(parse_scenario(json.dumps(doc["scenario"]).encode())
                                  .blocked_mask(), s.blocked)
    # and loading the download back gives the same voxels
    ctl.load_upload("scenario.json", ctl.scenario_json())
    np.testing.assert_array_equal(ctl.snapshot().blocked, s.blocked)


def test_a_3d_scenario_with_a_team_runs_its_team(ctl):
    """Issue 26: a 3D file's "agents" set the Agents control and run the team on voxels,
    as the CLI plans it (same split, same finish)."""
    from sfc_core.run import run_scenario
    from sfc_core.scenario import parse_scenario

    doc = b'{"curve": "hilbert3d", "iteration": 2, "agents": 2}'
    ctl.load_upload("team.json", doc)
    snap = ctl.snapshot()
    assert snap.dim == 3 and snap.k == 2 and ctl.agents == 2
    ctl.run_to_end()
    cli = run_scenario(parse_scenario(doc)).planner
    assert ctl.run.planner.time == cli.time
    for i in range(2):
        np.testing.assert_array_equal(ctl.run.planner.path(i), cli.path(i))


def test_the_3d_map_is_autosaved_and_restored(tmp_path):
    from helpers import STATIC

    from app.session import Controller

    path = tmp_path / "autosave.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(7, 7)
    blocked_2d = np.asarray(a.snapshot().blocked).copy()
    a.load_static("warehouse_3d")
    a.toggle_cell(15, 15, 15)
    a.flush_autosave()
    want = a.snapshot()
    a.close()
    b = Controller(autosave_path=path)
    s = b.snapshot()
    assert s.dim == 3 and (s.curve, s.iteration, s.start) == (want.curve, want.iteration,
                                                             want.start)
    np.testing.assert_array_equal(s.blocked, want.blocked)
    assert s.static_name == "warehouse_3d" and s.edited  # the session keeps where it came from
    b.set_curve("hilbert")  # and the 2D map under it came back as it was
    np.testing.assert_array_equal(b.snapshot().blocked, blocked_2d)
    b.close()
    del STATIC

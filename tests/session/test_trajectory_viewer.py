"""The viewer's trajectories (issue 14), without a browser: the settings' checks name the
field, the viewer smooths what the CLI's ``smooth_run`` smooths (same certificate on a
finished run), a paused run's path so far, one trajectory per agent, the lazy recompute
(never while playing when smoothing is dear), and the CSV / JSON downloads."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.session import UserError
from app.session.trajectory import (
    PLAY_BUDGET_S,
    TrajectoryOverlay,
    TrajectorySettings,
    check_settings,
    smooth_snapshot,
    trajectory_csv,
    trajectory_json,
)
from helpers import STATIC, run_cli
from sfc_core.run import run_scenario
from sfc_core.scenario import load_scenario
from sfc_core.trajectory import smooth_run


@pytest.mark.parametrize("args, field", [
    (("arc", -1, 0.25), "R (turning radius)"),
    (("arc", 0, 0.25), "R (turning radius)"),
    (("arc", float("nan"), 0.25), "R (turning radius)"),
    (("arc", "wide", 0.25), "R (turning radius)"),
    (("arc", 0.5, -0.1), "a (robot radius)"),
    (("arc", 0.5, float("inf")), "a (robot radius)"),
    (("arc", 0.5, True), "a (robot radius)"),
    (("bezier", 0.5, 0.25), "trajectory method"),
])
def test_bad_settings_are_one_message_naming_the_field(args, field) -> None:
    with pytest.raises(UserError) as e:
        check_settings(*args)
    assert str(e.value).startswith(field + ":"), str(e.value)


def test_the_cores_refusal_names_the_viewers_field_and_keeps_the_settings() -> None:
    ov = TrajectoryOverlay()
    ov.set_settings(turning_radius=0.4, robot_radius=0.2)
    with pytest.raises(UserError) as e:
        ov.set_settings(turning_radius=0.7)  # arc needs r <= d/2
    assert str(e.value).startswith("R (turning radius): 0.7"), str(e.value)
    assert ov.settings == TrajectorySettings("arc", 0.4, 0.2)


def _finished(app, name: str = "example1"):
    c = app.controller
    c.load_static(name)
    assert c.run_to_end() == "finished"
    return c.snapshot()


def test_a_finished_run_gets_the_clis_certificate(app) -> None:
    """The viewer hands the core what ``smooth_run`` (the CLI's call) reads off the same
    finished run: the same samples and the same certificate."""
    snap = _finished(app)
    res = smooth_snapshot(snap, TrajectorySettings("arc", 0.5, 0.25))
    assert not res.error and len(res.agents) == 1
    mine = res.agents[0]
    scen = load_scenario(STATIC / "example1.json")
    [(traj, cert)] = smooth_run(run_scenario(scen), method="arc", turning_radius=0.5,
                                robot_radius=0.25)
    np.testing.assert_array_equal(mine.trajectory.samples, traj.samples)
    assert mine.certificate.as_dict() == cert.as_dict()
    assert mine.waypoints == len(snap.path)


def test_a_paused_run_is_smoothed_as_far_as_it_went(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.step(9)
    snap = c.snapshot()
    ov = TrajectoryOverlay()
    ov.set_enabled(True)
    res = ov.update(snap)
    assert res is not None and res.t == snap.t
    [a] = res.agents
    np.testing.assert_array_equal(a.trajectory.path, np.asarray(snap.cells)[snap.path] + 0.5)
    # The curve starts on the start's centre and ends on the agent's.
    np.testing.assert_allclose(a.trajectory.samples[0, :2], snap.cells[snap.start] + 0.5)
    np.testing.assert_allclose(a.trajectory.samples[-1, :2], snap.cells[snap.current] + 0.5)
    assert ov.update(snap) is res and ov.computations == 1  # nothing changed: no work
    c.step(1)
    later = ov.update(c.snapshot())
    assert later is not res and ov.computations == 2
    assert later.agents[0].waypoints == a.waypoints + 1
    ov.set_settings(robot_radius=0.1)  # the settings are part of what is smoothed
    assert ov.update(c.snapshot()).settings.robot_radius == 0.1 and ov.computations == 3


def test_an_edit_changes_the_certificate_it_is_checked_against(app) -> None:
    """Blocking a cell next to the path while paused: the truth moves closer."""
    c = app.controller
    c.load_static("example1")
    c.step(6)
    ov = TrajectoryOverlay()
    ov.set_enabled(True)
    before = ov.update(c.snapshot())
    snap = c.snapshot()
    path_cells = {tuple(map(int, snap.cells[v])) for v in snap.path}
    x, y = (int(v) for v in snap.cells[snap.current])
    free_nb = next((x + dx, y + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= x + dx < snap.side and 0 <= y + dy < snap.side
                   and (x + dx, y + dy) not in path_cells
                   and not snap.blocked[c.waypoint_at(x + dx, y + dy)])
    c.toggle_cell(*free_nb)
    after = ov.update(c.snapshot())
    assert after is not before
    assert after.agents[0].certificate.min_clearance_truth == 0.5  # a cell away, centre path
    assert ov.computations == 2


def test_while_playing_a_dear_smoothing_waits_until_the_run_stops(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.step(3)
    ov = TrajectoryOverlay()
    ov.set_enabled(True)
    first = ov.update(c.snapshot())
    # Cheap as said, not as measured: Example 1's smoothing takes a few ms, but the time
    # it took is a wall clock, over the 30 ms budget under a loaded CI (35e2e70's), which
    # made this "cheap" case a dear one.
    ov.result = first = type(first)(first.settings, first.key, first.t, first.agents, 0.0)
    c.set_speed(100)
    c.play()
    c.tick(0.05)
    playing = c.snapshot()
    assert playing.mode.value == "running" and playing.t > first.t
    # Cheap and just done: not again within PLAY_REFRESH_S.
    assert not ov.due(playing)
    ov.clock = lambda: 1e9  # long after
    assert ov.due(playing)
    # Dear (the last one took longer than the budget): not while playing, however long ago.
    ov.result = type(first)(first.settings, first.key, first.t, first.agents,
                            PLAY_BUDGET_S * 2)
    assert not ov.due(playing)
    assert ov.update(playing) is ov.result
    c.pause()
    paused = c.snapshot()
    assert ov.due(paused)
    assert ov.update(paused).t == paused.t


def test_several_agents_get_one_trajectory_each(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.set_agents(3)
    c.run_to_end()
    snap = c.snapshot()
    res = smooth_snapshot(snap, TrajectorySettings())
    assert [a.agent for a in res.agents] == [0, 1, 2]
    for a, view in zip(res.agents, snap.agents):
        np.testing.assert_array_equal(a.trajectory.path,
                                      np.asarray(snap.cells)[view.path] + 0.5)
    doc = json.loads(trajectory_json(res))
    assert [len(d["samples"]) for d in doc["agents"]] == [
        len(a.trajectory.samples) for a in res.agents]
    rows = trajectory_csv(res).decode().splitlines()
    assert rows[0] == "agent,x,y,heading,curvature,s,gear"
    assert len(rows) - 1 == sum(len(a.trajectory.samples) for a in res.agents)
    assert {r.split(",")[0] for r in rows[1:]} == {"0", "1", "2"}


def test_downloads_are_what_the_cli_writes_for_the_same_run(app, tmp_path) -> None:
    """A finished Example 1: the trajectory CSV is byte for byte ``sfc-viewer smooth -o``'s
    and the JSON is ``smooth --json``'s document."""
    snap = _finished(app)
    res = smooth_snapshot(snap, TrajectorySettings("arc", 0.5, 0.25))
    out = tmp_path / "traj.csv"
    ran = run_cli("smooth", "static_scenarios/example1.json", "-o", str(out))
    assert ran.returncode == 0, ran.stderr
    assert trajectory_csv(res) == out.read_bytes()
    ran = run_cli("smooth", "static_scenarios/example1.json", "--json")
    assert ran.returncode == 0, ran.stderr
    assert json.loads(trajectory_json(res)) == json.loads(ran.stdout)
    doc = json.loads(trajectory_json(res))
    [a] = res.agents
    np.testing.assert_array_equal(np.array(doc["samples"]), a.trajectory.samples)
    assert len(doc["fallbacks"]) == len(a.trajectory.fallbacks) > 0


def test_nothing_to_smooth_says_so(app) -> None:
    c = app.controller
    c.load_static("example1")
    res = smooth_snapshot(c.snapshot(), TrajectorySettings())  # t = 0: the start alone
    assert res.agents == () and "one waypoint" in res.note
    with pytest.raises(UserError, match="^download trajectory CSV: the path has one"):
        trajectory_csv(res)


def test_voxels_get_a_drones_trajectory_as_smooth_gives_it(app) -> None:
    """On voxels (issue 26) the folder smooths a drone's trajectory (arc fillets in 3D):
    at the end of the run its samples and certificate are ``smooth_run``'s (the CLI's);
    a ground robot's method is refused in one line naming the field; the CSV download has
    the 3D columns."""
    snap = _finished(app, "warehouse_3d")
    res = smooth_snapshot(snap, TrajectorySettings())
    assert not res.error and not res.note and len(res.agents) == 1
    mine = res.agents[0]
    (traj, cert), = smooth_run(run_scenario(load_scenario(STATIC / "warehouse_3d.json")))
    np.testing.assert_array_equal(mine.trajectory.samples, traj.samples)
    assert mine.trajectory.samples.shape[1] == 8
    assert mine.certificate.as_dict() == cert.as_dict()
    assert trajectory_csv(res).decode().splitlines()[0] == "x,y,z,tx,ty,tz,curvature,s,gear"
    doc = json.loads(trajectory_json(res))
    assert doc["dim"] == 3 and len(doc["samples"]) == len(traj.samples)
    bad = smooth_snapshot(snap, TrajectorySettings(method="dubins", turning_radius=0.6))
    assert not bad.agents and bad.error.startswith("trajectory method: dubins is a ground")

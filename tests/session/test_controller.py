"""The viewer's controller, driven headless: the state machine, the timeline, editing, files,
bad input, many clients and autosave.  The planner is the reference: the controller's state
at t must equal a fresh planner stepped t events (with the same ground-truth edits)."""

from __future__ import annotations

import json
import math
import threading

import numpy as np
import pytest
from helpers import STATIC

from app.session import Controller, Mode, Snapshot, UserError
from sfc_core.curves import curve_cells
from sfc_core.grid import graph_for, index_grid
from sfc_core.map import build_mask
from sfc_core.metrics import compute_metrics
from sfc_core.planner import OnlineEvasionPlanner, plan
from sfc_core.scenario import load_scenario, parse_scenario

EXAMPLE1 = [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]


def scenario_bytes(**kw) -> bytes:
    base = {"name": "t", "curve": "hilbert", "iteration": 3, "start": 0, "obstacles": {}}
    base.update(kw)
    return json.dumps(base).encode()


def blocked_cells(snap: Snapshot) -> set[tuple[int, int]]:
    return {tuple(map(int, snap.cells[i])) for i in np.flatnonzero(snap.blocked)}


def reference(curve, k, mask, start, t, edits=()):
    """A fresh planner stepped t events, with ground-truth edits [(t_i, mask_i)] applied."""
    p = OnlineEvasionPlanner(graph_for(curve, k), mask, start)
    for te, m in edits:
        if te > t:
            break
        p.advance(te - len(p.log))
        p.set_blocked(m)
    p.advance(t - len(p.log))
    assert len(p.log) == t
    return p


def assert_matches(snap: Snapshot, p: OnlineEvasionPlanner) -> None:
    assert snap.t == len(p.log)
    np.testing.assert_array_equal(snap.visit_count, p.visit_count)
    np.testing.assert_array_equal(snap.detected, p.detected)
    np.testing.assert_array_equal(snap.blocked, p.blocked)
    np.testing.assert_array_equal(snap.frontier, p.frontier)
    np.testing.assert_array_equal(snap.path, p.path)
    assert snap.current == p.current
    assert snap.target == p.target
    assert snap.route == p.route
    ref = compute_metrics(p).as_dict()
    got = dict(snap.metrics)
    assert got.pop("events") == snap.t
    assert got.pop("length") == pytest.approx(ref.pop("length"), abs=1e-9)
    got.pop("seconds"), ref.pop("seconds")
    assert got == ref


# --------------------------------------------------------------------------- loading


def test_opens_on_example1(ctl: Controller) -> None:
    s = ctl.snapshot()
    assert (s.curve, s.iteration, s.side, s.start, s.mode) == ("hilbert", 3, 8, 0, Mode.READY)
    assert np.flatnonzero(s.blocked).tolist() == EXAMPLE1
    assert (s.t, s.total, s.path.tolist(), s.log) == (0, 0, [0], [])
    assert s.frontier.tolist() == [1, 3]  # A(V,G) - O at the start (4-neighbour G)
    assert "example1" in ctl.static_names()


MOSAICS = {"nonuniform_mosaic"}


def test_a_mosaic_loads_with_its_geometry(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")  # more in tests/test_mosaic_viewer.py
    s = ctl.snapshot()
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    assert s.scenario_name == sc.name and s.mode == Mode.READY
    assert len(s.regions) == 4 and s.side == 32
    np.testing.assert_array_equal(s.blocked, sc.blocked_mask())


# A voxel map with a clock: the viewer refuses it in one line (docs/guide/map-kinds.md).
CLOCKED_VOXELS = {"warehouse_forklifts_3d"}


@pytest.mark.parametrize("name", sorted(p.stem for p in STATIC.glob("*.json")
                                        if p.stem not in MOSAICS | CLOCKED_VOXELS))
def test_every_static_scenario_loads(ctl: Controller, name: str) -> None:
    ctl.load_static(name)
    s = ctl.snapshot()
    sc = load_scenario(STATIC / f"{name}.json")
    assert (s.curve, s.iteration, s.start, s.scenario_name) == (
        sc.curve, sc.iteration, sc.start, sc.name)
    np.testing.assert_array_equal(s.blocked, sc.blocked_mask())
    assert s.mode == Mode.READY


def test_a_voxel_map_with_a_clock_is_refused_by_name(ctl: Controller) -> None:
    before = ctl.snapshot().scenario_name
    for name in sorted(CLOCKED_VOXELS):
        with pytest.raises(UserError, match=r"^scenario: .* has obstacles that move, and the "
                           r"viewer draws voxels without a clock"):
            ctl.load_static(name)
    assert ctl.snapshot().scenario_name == before  # the map shown stays


def test_unknown_static_name(ctl: Controller) -> None:
    with pytest.raises(UserError, match=r"^load: no static scenario '\.\./etc'"):
        ctl.load_static("../etc")


# --------------------------------------------------------------------------- the planner


def test_run_to_end_example1_matches_planner(ctl: Controller) -> None:
    ctl.run_to_end()
    s = ctl.snapshot()
    p = plan(graph_for("hilbert", 3), np.isin(np.arange(64), EXAMPLE1))
    assert s.mode == Mode.FINISHED and s.finished
    assert s.metrics["moves"] == 56 == p.moves
    assert s.t == s.total == len(p.log)
    assert_matches(s, p)
    assert s.metrics["coverage"] == 100.0 and s.metrics["undetected"] == 4
    assert s.coverage_series[0] == (0, pytest.approx(100 / 51))
    assert s.coverage_series[-1] == (56, 100.0)
    moves = [m for m, _ in s.coverage_series]
    assert moves == sorted(moves)


def test_step_play_tick_pause_reset(ctl: Controller) -> None:
    ctl.step()
    s = ctl.snapshot()
    assert (s.t, s.mode, s.current, s.path.tolist()) == (1, Mode.PAUSED, 1, [0, 1])
    ctl.step(4)
    assert ctl.snapshot().t == 5
    ctl.set_speed(100)
    ctl.play()
    assert ctl.snapshot().mode == Mode.RUNNING
    ctl.tick(0.05)  # 100 steps/s * 0.05 s = 5 events
    assert ctl.snapshot().t == 10
    ctl.tick(0.004)
    ctl.tick(0.004)  # fractions accumulate: 0.4 + 0.4 events -> 0
    assert ctl.snapshot().t == 10
    ctl.tick(0.004)  # 1.2 -> 1
    assert ctl.snapshot().t == 11
    ctl.pause()
    assert ctl.snapshot().mode == Mode.PAUSED
    ctl.tick(1.0)  # ignored while paused
    assert ctl.snapshot().t == 11
    ctl.play()
    for _ in range(100):
        ctl.tick(0.5)
    s = ctl.snapshot()
    assert s.mode == Mode.FINISHED and s.metrics["moves"] == 56
    ctl.play()  # finished: nothing to play
    assert ctl.snapshot().mode == Mode.FINISHED
    ctl.reset()
    s = ctl.snapshot()
    assert (s.t, s.total, s.mode, s.current) == (0, 0, Mode.READY, 0)
    np.testing.assert_array_equal(s.visit_count, np.eye(1, 64, 0, dtype=np.int32)[0])


def test_log_lines_in_the_papers_words(ctl: Controller) -> None:
    ctl.run_to_end()
    ctl.scrub(24)  # 21 visits, 22 sensed from 21, back to 20, 23 sensed from 20
    s = ctl.snapshot()
    assert s.log[-3:] == [
        "from 21: 22 is blocked; frontier {23, 29, 30, 31, 53, 54, …}; next target 23",
        "21 -> 20 on the route to 23",
        "from 20: 23 is blocked; frontier {29, 30, 31, 53, 54, 57, …}; next target 29",
    ]
    assert len(s.log) == 24 and s.log_first == 0
    # (the paper narrates {2, 3, 13}; with 4-neighbour G the exact set has 14, not 13)
    assert s.log[0] == "from 0: 1 is free; moved to 1; frontier {2, 3, 14}; next target 2"
    ctl.scrub(s.total)
    s = ctl.snapshot()
    assert s.log[-1] == "at cell 58: A(V, G) - O is empty; finished"
    # "next target" is what the planner chose next
    full = plan(graph_for("hilbert", 3), np.isin(np.arange(64), EXAMPLE1)).log
    for i, line in enumerate(s.log[:-1]):
        if "next target" in line:
            assert line.endswith(f"next target {full[i + 1].target}")


def test_log_keeps_the_last_200_lines(ctl: Controller) -> None:
    ctl.set_iteration(5)
    ctl.run_to_end()
    s = ctl.snapshot()
    assert len(s.log) == 200 and s.log_first == s.total - 200
    ctl.scrub(s.total - 500)
    back = ctl.snapshot()
    ctl.scrub(s.total)
    assert ctl.snapshot().log == s.log  # rebuilt after the jump back and forth
    assert len(back.log) == 200 and back.log_first == s.total - 700


def test_scrub_back_and_forth_equals_planner_after_t_events(ctl: Controller) -> None:
    ctl.run_to_end()
    total = ctl.snapshot().total
    mask = np.isin(np.arange(64), EXAMPLE1)
    order = [0, total, 5, 6, 4, 30, 29, 31, total - 1, 1, 26, 25, 27, 60, 2]
    for t in order + list(range(total, -1, -1)):
        ctl.scrub(t)
        s = ctl.snapshot()
        assert s.mode == (Mode.FINISHED if t == total else Mode.PAUSED)
        assert_matches(s, reference("hilbert", 3, mask, 0, t))


def test_stepping_after_scrubbing_back_continues_from_there(ctl: Controller) -> None:
    ctl.run_to_end()
    end = ctl.snapshot()
    ctl.scrub(10)
    ctl.step(3)
    s = ctl.snapshot()
    assert (s.t, s.total, s.mode) == (13, end.total, Mode.PAUSED)
    assert_matches(s, reference("hilbert", 3, end.blocked, 0, 13))
    ctl.play()
    ctl.set_speed(10_000)
    ctl.tick(0.5)
    assert_matches(ctl.snapshot(), reference("hilbert", 3, end.blocked, 0, end.total))


def test_iteration_5_random_run_with_edits_matches_planner(ctl: Controller) -> None:
    ctl.set_iteration(5)
    ctl.set_random(0.25, 0.5, 3)
    base = ctl.snapshot().blocked.copy()
    ctl.step(150)
    s = ctl.snapshot()
    unsensed = np.flatnonzero(~base & (s.visit_count == 0) & ~s.detected)
    free_cell = tuple(s.cells[unsensed[-1]])
    ctl.toggle_cell(*free_cell)  # online edit at t=150
    m1 = ctl.snapshot().blocked.copy()
    assert m1[unsensed[-1]] and not base[unsensed[-1]]
    ctl.step(200)
    blocked_unsensed = np.flatnonzero(m1 & ~ctl.snapshot().detected)
    ctl.toggle_cell(*tuple(ctl.snapshot().cells[blocked_unsensed[0]]))  # freed at t=350
    m2 = ctl.snapshot().blocked.copy()
    ctl.run_to_end()
    total = ctl.snapshot().total
    edits = [(150, m1), (350, m2)]
    for t in [total, 0, 149, 150, 151, 349, 350, 351, total // 2, 700, 699, total - 1, 3]:
        ctl.scrub(t)
        assert_matches(ctl.snapshot(), reference("hilbert", 5, base, 0, t, edits))
    final = reference("hilbert", 5, base, 0, total, edits)
    assert final.finished


def test_iteration_8_long_jumps_match_planner_and_incremental_logs(ctl: Controller) -> None:
    """Jumps longer than the incremental walk rebuild V, O and the frontier vectorised;
    they must agree with the planner and with the lines of a step-by-step walk."""
    ctl.set_iteration(8)
    ctl.set_random(0.2, 0.5, 1)
    base = ctl.snapshot().blocked.copy()
    assert ctl.snapshot().metrics["reachable"] > 40_000
    ctl.step(20_000)
    s = ctl.snapshot()
    far = np.flatnonzero(~base & (s.visit_count == 0) & ~s.detected)[-40:]
    ctl.set_cells([tuple(s.cells[v]) for v in far], True)  # online, at t=20000
    m1 = ctl.snapshot().blocked.copy()
    assert m1[far].all()
    ctl.run_to_end()
    total = ctl.snapshot().total
    assert total > 60_000
    edits = [(20_000, m1)]
    for t in (total, 3, 40_000, 19_999, 20_000, 20_001, 55_555, 7_000, total - 1):
        ctl.scrub(t)
        assert_matches(ctl.snapshot(), reference("hilbert", 8, base, 0, t, edits))
    # the same window of log lines, reached by stepping one event at a time
    ctl.scrub(55_555)
    jumped = ctl.snapshot().log
    ctl.scrub(55_555 - 250)
    ctl.step(1)
    for _ in range(249):
        ctl.step(1)
    assert ctl.snapshot().t == 55_555 and ctl.snapshot().log == jumped
    assert len(jumped) == 200


# --------------------------------------------------------------------------- editing


def test_toggle_cells_before_a_run(ctl: Controller) -> None:
    ctl.toggle_cell(3, 3)  # free -> blocked
    s = ctl.snapshot()
    wp = int(index_grid(s.cells)[3, 3])
    assert s.blocked[wp] and s.mode == Mode.READY
    ctl.toggle_cell(3, 3)
    ctl.toggle_cell(1, 7)  # waypoint 22, blocked -> free
    s = ctl.snapshot()
    assert np.flatnonzero(s.blocked).tolist() == [e for e in EXAMPLE1 if e != 22]
    with pytest.raises(UserError, match=r"^toggle: cell \(0, 0\) is the start"):
        ctl.toggle_cell(0, 0)


def test_paint_rect_and_set_cells(ctl: Controller) -> None:
    ctl.clear_obstacles()
    ctl.paint_rect(5, 6, 3, 4, True)  # corners in any order, inclusive
    s = ctl.snapshot()
    assert blocked_cells(s) == {(x, y) for x in range(3, 6) for y in range(4, 7)}
    ctl.paint_rect(-5, -5, 0, 1, True)  # clipped; the start (0, 0) stays free
    assert blocked_cells(ctl.snapshot()) >= {(0, 1)} and (0, 0) not in blocked_cells(ctl.snapshot())
    ctl.paint_rect(0, 0, 100, 100, False)
    assert not ctl.snapshot().blocked.any()
    ctl.set_cells([(1, 1), (2, 2.9)], True)  # a float inside a cell means that cell
    assert blocked_cells(ctl.snapshot()) == {(1, 1), (2, 2)}
    with pytest.raises(UserError, match=r"^paint: rectangle .* is outside the 8x8 grid"):
        ctl.paint_rect(9, 9, 12, 12, True)
    with pytest.raises(UserError, match=r"^paint: cells\[1\] \(8, 0\) is outside"):
        ctl.set_cells([(1, 2), (8, 0)], True)
    assert blocked_cells(ctl.snapshot()) == {(1, 1), (2, 2)}  # untouched


def test_edit_while_paused_takes_effect_online(ctl: Controller) -> None:
    mask = np.isin(np.arange(64), EXAMPLE1)
    ctl.step(10)  # the agent is on 10, heading up the curve
    ctl.toggle_cell(*curve_cells("hilbert", 3)[14])  # 14 is not sensed yet: blocks it
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total) == (Mode.PAUSED, 10, 10)
    m = mask.copy()
    m[14] = True
    assert s.blocked[14]
    ctl.run_to_end()
    s = ctl.snapshot()
    ref = reference("hilbert", 3, mask, 0, s.total, [(10, m)])
    assert ref.finished and s.detected[14]
    assert_matches(s, ref)
    assert s.path.tolist() != plan(graph_for("hilbert", 3), mask).path.tolist()


def test_sensed_cells_do_not_change_the_outcome(ctl: Controller) -> None:
    mask = np.isin(np.arange(64), EXAMPLE1)
    before = plan(graph_for("hilbert", 3), mask).path.tolist()
    ctl.step(26)  # 22 and 23 detected
    s = ctl.snapshot()
    assert s.detected[22] and s.detected[23]
    ctl.toggle_cell(1, 7)  # free the detected 22: the agent already knows it as blocked
    assert not ctl.snapshot().blocked[22]
    with pytest.raises(UserError, match=r"^toggle: cell \(0, 1\) was already visited"):
        ctl.toggle_cell(0, 1)  # waypoint 1
    ctl.paint_rect(0, 0, 1, 3, True)  # all visited (0..15 region): nothing to change
    assert not ctl.snapshot().blocked[:16].any()
    ctl.run_to_end()
    assert ctl.snapshot().path.tolist() == before


def test_edit_while_running_pauses_first(ctl: Controller) -> None:
    ctl.set_speed(200)
    ctl.play()
    ctl.tick(0.05)
    assert ctl.snapshot().mode == Mode.RUNNING and ctl.snapshot().t == 10
    ctl.toggle_cell(7, 7)
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total) == (Mode.PAUSED, 10, 10)
    assert s.blocked[int(index_grid(s.cells)[7, 7])]


def test_edit_after_finishing_resets_to_ready(ctl: Controller) -> None:
    ctl.run_to_end()
    ctl.toggle_cell(7, 7)
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total) == (Mode.READY, 0, 0)


def test_edit_after_scrubbing_back_branches_from_t(ctl: Controller) -> None:
    mask = np.isin(np.arange(64), EXAMPLE1)
    ctl.step(12)
    ctl.toggle_cell(*curve_cells("hilbert", 3)[40])  # edit at t=12
    ctl.run_to_end()
    ctl.scrub(5)
    s = ctl.snapshot()
    np.testing.assert_array_equal(s.blocked, mask)  # the map as it was at t=5
    ctl.toggle_cell(*curve_cells("hilbert", 3)[30])  # branch at t=5: the later edit is gone
    s = ctl.snapshot()
    assert (s.t, s.total, s.mode) == (5, 5, Mode.PAUSED)
    m = mask.copy()
    m[30] = True
    np.testing.assert_array_equal(s.blocked, m)
    ctl.run_to_end()
    assert_matches(ctl.snapshot(), reference("hilbert", 3, mask, 0, ctl.snapshot().total, [(5, m)]))
    ctl.reset()  # the branch's map is now the scenario
    np.testing.assert_array_equal(ctl.snapshot().blocked, m)


def test_clear_and_random(ctl: Controller) -> None:
    ctl.clear_obstacles()
    assert not ctl.snapshot().blocked.any()
    ctl.set_random(0.3, 0.0, 7)
    a = ctl.snapshot().blocked.copy()
    assert a.sum() == round(0.3 * 64) and not a[0]
    ctl.set_random(0.3, 0.0, 8)
    assert not np.array_equal(ctl.snapshot().blocked, a)
    ctl.set_random(0.3, 0.0, 7)
    np.testing.assert_array_equal(ctl.snapshot().blocked, a)  # same seed, same map
    ctl.set_start(7, 7)
    ctl.set_random(0.99, 0.5, 1)
    s = ctl.snapshot()
    assert not s.blocked[s.start] and s.blocked.sum() == 63
    for args, field in [((math.nan, 0, 1), "fraction"), ((1.5, 0, 1), "fraction"),
                        ((0.1, 1.0, 1), "clustering"), ((0.1, 0, -1), "seed"),
                        ((0.1, 0, 1.5), "seed"), (("0.1", 0, 1), "fraction")]:
        with pytest.raises(UserError, match=rf"^random: {field}"):
            ctl.set_random(*args)


def test_choose_start(ctl: Controller) -> None:
    ctl.step(3)
    ctl.set_start(4, 4)
    s = ctl.snapshot()
    assert s.start == int(index_grid(s.cells)[4, 4]) and (s.mode, s.t) == (Mode.READY, 0)
    assert s.path.tolist() == [s.start] and s.visit_count[s.start] == 1
    with pytest.raises(UserError, match=r"^start: cell \(1, 7\) is blocked"):
        ctl.set_start(1, 7)
    with pytest.raises(UserError, match=r"^start: cell \(8, 0\) is outside the 8x8 grid"):
        ctl.set_start(8, 0)
    assert ctl.snapshot().start == s.start


# --------------------------------------------------------------------------- layout changes


def test_iteration_change_carries_hand_edits_by_area(ctl: Controller) -> None:
    ex1 = blocked_cells(ctl.snapshot())
    assert (1, 7) in ex1 and (5, 0) in ex1  # waypoints 22 and 59
    ctl.set_iteration(4)
    s = ctl.snapshot()
    assert (s.iteration, s.side, s.mode) == (4, 16, Mode.READY)
    children = {(2 * x + dx, 2 * y + dy) for x, y in ex1 for dx in (0, 1) for dy in (0, 1)}
    assert blocked_cells(s) == children
    assert {(2, 14), (3, 14), (2, 15), (3, 15)} <= blocked_cells(s)
    ctl.set_iteration(3)
    assert blocked_cells(ctl.snapshot()) == ex1  # back again: the same map
    # coarsening: a coarse cell is blocked when at least half of its area was (a map
    # drawn at iteration 4: clear draws a new one where it happens)
    ctl.set_iteration(4)
    ctl.clear_obstacles()
    ctl.set_cells([(8, 8), (9, 8)], True)  # half of coarse cell (4, 4)
    ctl.set_cells([(12, 12)], True)  # a quarter of coarse cell (6, 6)
    ctl.set_iteration(3)
    assert blocked_cells(ctl.snapshot()) == {(4, 4)}
    ctl.set_iteration(2)
    assert blocked_cells(ctl.snapshot()) == set()  # (4, 4) is a quarter of (2, 2)
    ctl.set_iteration(4)  # the drawn map again, exactly
    assert blocked_cells(ctl.snapshot()) == {(8, 8), (9, 8), (12, 12)}


def test_iteration_change_erased_cells_carry_too(ctl: Controller) -> None:
    ctl.load_static("annulus")  # shapes at iteration 4
    ctl.toggle_cell(*next(iter(sorted(blocked_cells(ctl.snapshot())))))  # erase a shape cell
    erased = (3, 3)
    assert erased not in blocked_cells(ctl.snapshot())
    ctl.set_iteration(5)
    cells5 = blocked_cells(ctl.snapshot())
    assert not {(6, 6), (7, 6), (6, 7), (7, 7)} & cells5  # its four children stay free


def test_iteration_change_rerasterises_shapes(ctl: Controller) -> None:
    ctl.load_static("annulus")
    sc = load_scenario(STATIC / "annulus.json")
    for k in (5, 2, 6, 4):
        ctl.set_iteration(k)
        s = ctl.snapshot()
        want = build_mask("hilbert", k, sc.obstacles)
        if k == 2:  # on the 4 x 4 grid the ring covers the start cell: it is kept free
            assert want[0] and s.start == 0
            want[0] = False
        np.testing.assert_array_equal(s.blocked, want)
    # The shapes survive the JSON export: reloading at another iteration re-rasterises.
    ctl.load_upload("annulus_again.json", ctl.scenario_json())
    ctl.set_iteration(6)
    np.testing.assert_array_equal(ctl.snapshot().blocked, build_mask("hilbert", 6, sc.obstacles))


def test_curve_change_keeps_the_same_map(ctl: Controller) -> None:
    ex1 = blocked_cells(ctl.snapshot())
    grid_version = ctl.snapshot().grid_version
    for name in ("moore", "zorder", "boustrophedon", "gilbert", "hilbert"):
        ctl.set_curve(name)
        s = ctl.snapshot()
        assert (s.curve, s.iteration) == (name, 3)
        assert blocked_cells(s) == ex1
        assert s.start == 0  # the curve's own start
        assert s.grid_version > grid_version
        grid_version = s.grid_version
    ctl.set_curve("peano")  # 9 x 9 is the grid nearest 8 x 8
    s = ctl.snapshot()
    assert (s.curve, s.iteration, s.side) == ("peano", 2, 9)
    peano = blocked_cells(s)
    # cell (1, 7) of the 8 x 8 grid covers [1/8, 2/8] x [7/8, 1]: more than half of the
    # 9 x 9 cell (1, 8) ([1/9, 2/9] x [8/9, 1]) lies inside it; the whole free left column
    # (x < 1/8) keeps cell (0, 4) free.
    assert (1, 8) in peano and (0, 4) not in peano
    assert not s.blocked[s.start]


def test_curve_change_keeps_a_moved_start_in_place(ctl: Controller) -> None:
    ctl.set_start(3, 3)
    ctl.set_curve("moore")
    s = ctl.snapshot()
    assert tuple(s.cells[s.start]) == (3, 3)
    ctl.set_iteration(4)
    s = ctl.snapshot()
    assert tuple(s.cells[s.start]) in {(6, 6), (7, 6), (6, 7), (7, 7)}


def test_bad_curve_and_iteration(ctl: Controller) -> None:
    for bad in ("nope", 3, None, ""):
        with pytest.raises(UserError, match=r"^curve: .* is not one of"):
            ctl.set_curve(bad)
    for bad, msg in [(0, "outside 1..10"), (11, "outside 1..10"), (math.nan, "finite"),
                     (2.5, "whole number"), ("4", "number")]:
        with pytest.raises(UserError, match=rf"^iteration.*{msg}"):
            ctl.set_iteration(bad)
    ctl.set_curve("peano")
    with pytest.raises(UserError, match=r"^iteration: 7 is outside 1..6"):
        ctl.set_iteration(7)
    assert ctl.snapshot().curve == "peano"


# --------------------------------------------------------------------------- files


def _state(ctl: Controller):
    s = ctl.snapshot()
    return (s.version, s.curve, s.iteration, s.start, s.scenario_name, s.blocked.tobytes(),
            s.t, s.total, s.mode)


@pytest.mark.parametrize(
    "filename, content, message",
    [
        ("x.json", b"{not json", r"^upload x\.json: scenario: not valid JSON"),
        ("x.json", b"\xff\xfe{}", r"^upload x\.json: scenario: not UTF-8"),
        ("x.json", scenario_bytes(colour="red"), r"^upload x\.json: .*unknown field 'colour'"),
        ("x.json", scenario_bytes(obstacles={"indices": [3, 64]}),
         r"^upload x\.json: obstacles\.indices\[1\]: 64 is outside 0\.\.63"),
        ("x.json", scenario_bytes(obstacles={"indices": [0]}),
         r"^upload x\.json: start: .*blocked"),
        ("x.json", scenario_bytes(curve="spiral"), r"^upload x\.json: curve: 'spiral'"),
        ("x.json", scenario_bytes(obstacles={"map": "/etc/passwd"}),
         r"^upload x\.json: obstacles\.map: '/etc/passwd' must be a path relative to "
         r"static_scenarios/"),
        ("x.json", b"[]", r"^upload x\.json: "),
        ("x.json", b"   ", r"^upload: x\.json is empty"),
        ("bad.map", b"type octile\nheight 2\nwidth 3\nmap\n...\n..\n",
         r"^upload bad\.map: map: row 2"),
        ("bad.map", b"type octile\nheight 1\nwidth 2\nmap\n.X\n",
         r"^upload bad\.map: map: .*invalid character"),
        ("bad.map", b"hello", r"^upload bad\.map: map: "),
        ("bad.map", b"\xff\xff", r"^upload: bad\.map is not UTF-8"),
        ("notes.txt", b"hello", r"^upload: 'notes\.txt' is neither"),
        ("", b"{}", r"^upload: the file has no name"),
    ],
)
def test_bad_uploads_leave_the_state_untouched(ctl: Controller, filename, content, message) -> None:
    ctl.step(7)
    ctl.toggle_cell(7, 7)
    before = _state(ctl)
    with pytest.raises(UserError, match=message):
        ctl.load_upload(filename, content)
    assert _state(ctl) == before


def test_bad_upload_content_types(ctl: Controller) -> None:
    before = _state(ctl)
    with pytest.raises(UserError, match=r"^upload: expected the file's bytes"):
        ctl.load_upload("x.json", "{}")
    with pytest.raises(UserError, match=r"^upload: the file has no name"):
        ctl.load_upload(None, b"{}")
    assert _state(ctl) == before


def test_good_uploads(ctl: Controller) -> None:
    ctl.load_upload("mine.json",
                    scenario_bytes(iteration=4, start=5, obstacles={"cells": [[3, 3]]}))
    s = ctl.snapshot()
    assert (s.iteration, s.start, blocked_cells(s)) == (4, 5, {(3, 3)})
    text = b"type octile\nheight 3\nwidth 4\nmap\n@...\n.@..\n....\n"
    ctl.load_upload("tiny.map", text)
    s = ctl.snapshot()
    assert (s.iteration, s.side, s.scenario_name) == (2, 4, "tiny")
    assert blocked_cells(s) == {(0, 2), (1, 1), (0, 3), (1, 3), (2, 3), (3, 3)}  # top row padded
    assert any("padded" in w for w in s.warnings)
    ctl.load_upload("demo.json", (STATIC / "movingai_demo.json").read_bytes())  # maps/ is fine
    np.testing.assert_array_equal(
        ctl.snapshot().blocked, load_scenario(STATIC / "movingai_demo.json").blocked_mask())


def test_scenario_json_reloads_to_the_same_map(ctl: Controller) -> None:
    ctl.load_static("annulus")
    ctl.toggle_cell(3, 3)  # erase a shape cell: exported as plain cells
    ctl.toggle_cell(8, 8)
    ctl.set_start(1, 0)
    want = ctl.snapshot()
    data = ctl.scenario_json()
    sc = parse_scenario(data)
    np.testing.assert_array_equal(sc.blocked_mask(), want.blocked)
    assert (sc.curve, sc.iteration, sc.start) == ("hilbert", 4, want.start)
    assert sc.name == want.scenario_name
    ctl.load_static("example1")
    ctl.load_upload("back.json", data)
    np.testing.assert_array_equal(ctl.snapshot().blocked, want.blocked)


def test_run_json_and_path_csv(ctl: Controller) -> None:
    ctl.run_to_end()
    doc = json.loads(ctl.run_json())
    p = plan(graph_for("hilbert", 3), np.isin(np.arange(64), EXAMPLE1))
    assert doc["path"] == p.path.tolist()
    assert doc["events"]["kind"] == p.log.kind.tolist()
    assert doc["events"]["cell"] == p.log.cell.tolist()
    assert doc["events"]["kinds"][:4] == ["move", "visit", "detect", "finish"]
    assert doc["detected"] == [22, 23, 24, 25, 49, 50, 55, 56, 59]
    assert doc["metrics"]["moves"] == 56 and doc["finished"] is True
    assert doc["initial_blocked"] == EXAMPLE1 and doc["edits"] == []
    rows = ctl.path_csv().decode().splitlines()
    assert rows[0] == "step,waypoint,x,y"
    assert len(rows) == 1 + len(p.path)
    cells = curve_cells("hilbert", 3)
    for i in (0, 22, 25, len(p.path) - 1):
        w = int(p.path[i])
        assert rows[1 + i] == f"{i},{w},{cells[w][0]},{cells[w][1]}"
    assert rows[1] == "0,0,0,0"


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda c: c.toggle_cell(9, 2), r"^toggle: cell \(9, 2\) is outside the 8x8 grid"),
        (lambda c: c.toggle_cell(-1, 0), r"^toggle: cell \(-1, 0\) is outside"),
        (lambda c: c.toggle_cell(math.nan, 0), r"^toggle: x must be a finite number"),
        (lambda c: c.toggle_cell(0, math.inf), r"^toggle: y must be a finite number"),
        (lambda c: c.toggle_cell("1", 0), r"^toggle: x must be a number"),
        (lambda c: c.toggle_cell(True, 0), r"^toggle: x must be a number"),
        (lambda c: c.toggle_cell(None, 0), r"^toggle: x must be a number"),
        (lambda c: c.paint_rect(0, 0, math.nan, 1, True), r"^paint: x1"),
        (lambda c: c.paint_rect(0, 0, 1, 1, "yes"), r"^paint: blocked must be true or false"),
        (lambda c: c.set_cells(5, True), r"^paint: cells must be a list"),
        (lambda c: c.set_cells([(1, 2, 3)], True), r"^paint: cells\[0\] must be an \(x, y\) pair"),
        (lambda c: c.set_start(math.nan, 1), r"^start: x must be a finite number"),
        (lambda c: c.step(0), r"^step: n must be at least 1"),
        (lambda c: c.step(1.5), r"^step: n must be a whole number"),
        (lambda c: c.step(math.nan), r"^step: n must be a finite number"),
        (lambda c: c.scrub(1), r"^scrub: t=1 is outside 0\.\.0"),
        (lambda c: c.scrub(-1), r"^scrub: t=-1 is outside"),
        (lambda c: c.set_speed(0), r"^speed: 0 is outside 1\.\.10000"),
        (lambda c: c.set_speed(20_000), r"^speed: 20000 is outside"),
        (lambda c: c.set_speed(math.nan), r"^speed must be a finite number"),
        (lambda c: c.tick(-1), r"^tick: dt must be >= 0"),
        (lambda c: c.tick(math.nan), r"^tick: dt must be a finite number"),
        (lambda c: c.waypoint_at(8, 8), r"^cell: cell \(8, 8\) is outside"),
    ],
)
def test_bad_input_is_a_user_error_naming_the_action(ctl: Controller, call, message) -> None:
    before = _state(ctl)
    with pytest.raises(UserError, match=message) as info:
        call(ctl)
    assert type(info.value) is UserError and "internal error" not in str(info.value)
    assert _state(ctl) == before


def test_a_flood_of_clicks_outside_and_inside(ctl: Controller) -> None:
    rng = np.random.default_rng(0)
    errors = 0
    for x, y in rng.integers(-4, 12, size=(300, 2)):
        try:
            ctl.toggle_cell(int(x), int(y))
        except UserError as e:
            errors += 1
            assert str(e).startswith("toggle: ") and "internal error" not in str(e)
    assert errors > 0
    s = ctl.snapshot()
    assert not s.blocked[s.start]
    ctl.run_to_end()
    assert ctl.snapshot().mode == Mode.FINISHED


# --------------------------------------------------------------------------- many clients


def test_threads_toggling_distinct_cells_all_land(ctl: Controller) -> None:
    ctl.load_upload("empty.json", scenario_bytes(iteration=5))
    cells = [(x, y) for x in range(32) for y in range(32) if (x, y) != (0, 0)][:400]
    groups = [cells[i::8] for i in range(8)]
    barrier = threading.Barrier(9)
    errors: list[BaseException] = []

    def client(group):
        barrier.wait()
        try:
            for x, y in group:
                ctl.toggle_cell(x, y)
                ctl.snapshot()
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    def viewer():
        barrier.wait()
        for _ in range(200):
            s = ctl.snapshot()
            assert s.blocked.sum() <= len(cells)

    threads = [threading.Thread(target=client, args=(g,)) for g in groups]
    threads.append(threading.Thread(target=viewer))
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    assert blocked_cells(ctl.snapshot()) == set(cells)


def test_two_clients_edit_while_one_runs(ctl: Controller) -> None:
    """One tab plays and steps while another paints: every edit lands online or resets,
    and the final state is a consistent finished run of the final map."""
    ctl.set_iteration(5)
    done = threading.Event()

    def player():
        while not done.is_set():
            ctl.play()
            ctl.tick(0.05)

    th = threading.Thread(target=player)
    th.start()
    try:
        for i in range(40):
            ctl.paint_rect(20 + i % 10, 20, 20 + i % 10, 25, bool(i % 2 == 0))
    finally:
        done.set()
        th.join()
    ctl.run_to_end()
    s = ctl.snapshot()
    assert s.mode == Mode.FINISHED
    assert s.metrics["unique"] == s.metrics["reachable"]  # Lemma 1 on the final map


def test_run_to_end_off_thread_with_progress_and_cancel(ctl: Controller) -> None:
    ctl.set_iteration(7)
    ctl.set_random(0.2, 0.5, 11)
    seen: list[float] = []
    cancel = threading.Event()

    def progress(f):
        seen.append(f)
        cancel.set()

    th = threading.Thread(target=ctl.run_to_end, args=(progress, cancel))
    th.start()
    th.join()
    s = ctl.snapshot()
    assert s.mode == Mode.PAUSED and not s.finished and 0 < s.t == s.total
    assert seen and 0 < seen[0] < 1 and not s.busy
    seen.clear()
    ctl.run_to_end(progress=seen.append)
    s = ctl.snapshot()
    assert s.mode == Mode.FINISHED and seen[-1] == 1.0 and seen == sorted(seen)
    ref = plan(graph_for("hilbert", 7), s.blocked)
    np.testing.assert_array_equal(s.path, ref.path)


def test_pause_from_another_tab_stops_run_to_end(ctl: Controller) -> None:
    ctl.set_iteration(8)

    def progress(_):
        ctl.pause()  # as if another tab pressed Pause

    ctl.run_to_end(progress=progress)
    s = ctl.snapshot()
    assert s.mode == Mode.PAUSED and not s.finished and not s.busy


def test_subscribers_get_every_change_in_order(ctl: Controller) -> None:
    got: list[int] = []
    ctl.subscribe(lambda s: got.append(s.version))

    def broken(_):
        raise RuntimeError("a broken view")

    ctl.subscribe(broken)
    ctl.step()
    ctl.toggle_cell(7, 7)
    ctl.set_speed(77)
    with pytest.raises(UserError):
        ctl.toggle_cell(99, 0)
    assert len(got) == 3 and got == sorted(got)
    assert got[-1] == ctl.snapshot().version


# --------------------------------------------------------------------------- autosave


def test_autosave_written_and_restored(tmp_path) -> None:
    path = tmp_path / "sub" / "last.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(7, 7)
    a.set_iteration(4)
    a.flush_autosave()
    assert path.exists()
    want = a.snapshot()
    a.close()
    b = Controller(autosave_path=path)
    s = b.snapshot()
    assert (s.iteration, s.start) == (4, want.start)
    np.testing.assert_array_equal(s.blocked, want.blocked)
    b.close()
    c = Controller(STATIC / "annulus.json", autosave_path=path)  # an explicit scenario wins
    assert c.snapshot().scenario_name.startswith("Annulus")
    c.close()


def test_autosave_happens_without_flush(tmp_path) -> None:
    path = tmp_path / "last.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(6, 6)
    done = threading.Event()
    for _ in range(100):  # the debounce is 0.3 s; wait up to 10 s
        if path.exists():
            break
        done.wait(0.1)
    sc = parse_scenario(path.read_bytes())
    np.testing.assert_array_equal(sc.blocked_mask(), a.snapshot().blocked)
    a.close()


@pytest.mark.parametrize("junk", [b"{half", b"\x00\xff\xfe", b'{"curve": "nope"}', b""])
def test_corrupt_autosave_is_ignored_with_a_warning(tmp_path, junk) -> None:
    path = tmp_path / "last.json"
    path.write_bytes(junk)
    c = Controller(autosave_path=path)
    s = c.snapshot()
    assert s.scenario_name.startswith("Example 1")
    assert any(w.startswith("autosave: ignored") for w in c.startup_warnings)
    assert any(w.startswith("autosave: ignored") for w in s.warnings)
    c.close()


def test_autosave_can_be_disabled(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("SFC_VIEWER_AUTOSAVE", "off")
    c = Controller()
    assert c.autosave_path is None
    c.toggle_cell(7, 7)
    c.close()
    assert Controller(autosave=False).autosave_path is None


# --------------------------------------------------------------------------- helpers


def test_snapshot_is_cached_and_read_only(ctl: Controller) -> None:
    ctl.step(5)
    a, b = ctl.snapshot(), ctl.snapshot()
    assert a is b
    for arr in (a.blocked, a.detected, a.visit_count, a.frontier, a.path):
        with pytest.raises(ValueError):
            arr[0] = 1
    ctl.step(5)
    assert a.path.tolist() == ctl.snapshot().path[:len(a.path)].tolist()  # unchanged


@pytest.mark.parametrize("strategy", ["nearest", "ba-star"])
def test_log_lines_name_the_next_target_the_strategy_chose(ctl: Controller, strategy) -> None:
    ctl.set_strategy(strategy)
    ctl.step(30)  # stepped, so the last line's next target is not in the log yet
    ctl.step(15)
    ctl.run_to_end()
    s = ctl.snapshot()
    full = plan(graph_for("hilbert", 3), np.isin(np.arange(64), EXAMPLE1), 0, strategy).log
    assert len(s.log) == len(full)
    checked = 0
    for i, line in enumerate(s.log[:-1]):
        if "next target" in line:
            assert line.endswith(f"next target {full[i + 1].target}"), (i, line)
            checked += 1
    assert checked > 20


def test_a_snapshot_read_late_shows_its_own_step_after_the_past_was_rewritten(tmp_path) -> None:
    """A snapshot's metrics and coverage series are computed when first read (issue 28):
    read after an edit made the run branch at an earlier step and step on again, they are
    still those of the step the snapshot was built at, equal to a twin session's read at
    once (the run settles its waiting snapshots before its past is rewritten)."""
    twins = [Controller(autosave=False) for _ in range(2)]
    snaps = []
    try:
        for eager, c in zip((True, False), twins):
            c.set_iteration(5)
            c.set_random(0.2, 0.5, 3)
            c.step(120)
            s = c.snapshot()  # at t=120; the eager twin reads it now
            if eager:
                snaps.append((dict(s.metrics), list(s.coverage_series)))
            c.scrub(40)
            s40 = c.snapshot()
            free = np.flatnonzero(~s40.blocked & (s40.visit_count == 0) & ~s40.detected)
            c.set_cells([tuple(s40.cells[v]) for v in free[:40]], True)  # branches at 40
            c.step(80)  # back at 120, on another path
            assert c.snapshot().t == 120
            if not eager:
                snaps.append((dict(s.metrics), list(s.coverage_series)))
        (m_now, cov_now), (m_late, cov_late) = snaps
        m_now.pop("seconds"), m_late.pop("seconds")
        assert m_late == m_now
        assert cov_late == cov_now
        # the branch did change what step 120 is, so a late read from today's run differs
        now = twins[1].snapshot()
        assert (dict(now.metrics)["moves"], dict(now.metrics)["reachable"]) != (
            m_now["moves"], m_now["reachable"])
    finally:
        for c in twins:
            c.close()

"""The strategy choice and compare mode, driven headless through the controller and through
the real viser server (view + panel, no browser).  The planner is the reference: run B's
state at t must equal a fresh planner with B's curve and strategy stepped t events on the
same map, and its final metrics a direct ``plan()`` run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.session import Controller, Mode, UserError
from sfc_core.grid import graph_for, index_grid
from sfc_core.layout import lattice_layout as _layout
from sfc_core.map import MapLayers
from sfc_core.metrics import compute_metrics
from sfc_core.planner import OnlineEvasionPlanner, plan
from app.scene.markers import point_of

EXAMPLE1 = [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]
EXAMPLE1_EVENTS = {"paper": 66, "ba-star": 79}  # moves 56 and 69


# --------------------------------------------------------------------------- references


def grid_of(snap) -> np.ndarray:
    """A's ground truth as a (side, side) [y, x] grid."""
    g = np.zeros((snap.side, snap.side), bool)
    cells = snap.cells[np.flatnonzero(snap.blocked)]
    g[cells[:, 1], cells[:, 0]] = True
    return g


def b_setup(snap, curve: str, k: int):
    """B's map and start, derived independently of the controller: the same cells on the
    same lattice, else carried by area (a cell of B is blocked when at least half of its
    area is); B starts on A's start cell (the lowest free waypoint of B on its area)."""
    a_grid = grid_of(snap)
    lay = _layout(curve, k)
    side = lay.side
    if side == snap.side:
        grid = a_grid
    else:
        grid = MapLayers.from_blocked((), a_grid).carried(side).grid()
    mask = grid.ravel()[lay.flat]
    x, y = (int(v) for v in snap.cells[snap.start])
    order = index_grid(lay.cells)
    a = snap.side
    x0, x1 = (x * side) // a, max((x * side) // a + 1, -((-(x + 1) * side) // a))
    y0, y1 = (y * side) // a, max((y * side) // a + 1, -((-(y + 1) * side) // a))
    cand = order[y0:y1, x0:x1].ravel()
    free = cand[~mask[cand]]
    start = int(free.min() if free.size else cand.min())
    mask = mask.copy()
    mask[start] = False
    return lay, mask, start


def stepped(curve, k, mask, start, strategy, t) -> OnlineEvasionPlanner:
    p = OnlineEvasionPlanner(graph_for(curve, k), mask, start, strategy)
    p.advance(t)
    return p


def metrics_equal(got: dict, p: OnlineEvasionPlanner) -> None:
    ref = compute_metrics(p).as_dict()
    got = dict(got)
    assert got.pop("events") == len(p.log)
    assert got.pop("length") == pytest.approx(ref.pop("length"), abs=1e-9)
    got.pop("seconds"), ref.pop("seconds")
    assert got == ref


def assert_b_matches(snap, p: OnlineEvasionPlanner) -> None:
    cmp = snap.compare
    assert cmp is not None
    assert cmp.t == len(p.log)
    np.testing.assert_array_equal(cmp.path, p.path)
    assert cmp.current == p.current
    assert (cmp.finished and cmp.t == cmp.total) == p.finished  # finished: at its FINISH
    metrics_equal(cmp.metrics, p)


def a_reference(snap, strategy: str, t: int) -> OnlineEvasionPlanner:
    return stepped(snap.curve, snap.iteration, np.asarray(snap.blocked), snap.start, strategy, t)


# --------------------------------------------------------------------------- strategy


def test_strategy_changes_the_run(ctl: Controller) -> None:
    assert ctl.snapshot().strategy == "paper"
    ctl.set_strategy("ba-star")
    ctl.run_to_end()
    s = ctl.snapshot()
    assert s.strategy == "ba-star" and s.mode == Mode.FINISHED
    assert s.metrics["moves"] == 69  # Example 1 with BA*
    p = plan(graph_for("hilbert", 3), np.isin(np.arange(64), EXAMPLE1), 0, "ba-star")
    np.testing.assert_array_equal(s.path, p.path)
    metrics_equal(s.metrics, p)
    ctl.set_strategy("paper")
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total, s.strategy) == (Mode.READY, 0, 0, "paper")
    ctl.run_to_end()
    assert ctl.snapshot().metrics["moves"] == 56  # the paper's Example 1


def test_strategy_change_mid_run_resets_to_ready_and_keeps_the_map(ctl: Controller) -> None:
    ctl.toggle_cell(4, 4)  # a hand edit before the run
    blocked = ctl.snapshot().blocked.copy()
    ctl.step(7)
    ctl.play()
    ctl.set_strategy("nearest")
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total) == (Mode.READY, 0, 0)
    np.testing.assert_array_equal(s.blocked, blocked)
    ctl.step(20)
    p = a_reference(ctl.snapshot(), "nearest", 20)
    np.testing.assert_array_equal(ctl.snapshot().path, p.path)
    ctl.set_strategy("nearest")  # the same: nothing happens
    assert ctl.snapshot().t == 20


def test_strategy_survives_scrub_back_and_an_online_edit(ctl: Controller) -> None:
    """Branching after a scrub rebuilds the planner by replay: with the same strategy."""
    ctl.set_strategy("ba-star")
    ctl.step(30)
    ctl.scrub(12)
    ctl.toggle_cell(7, 7)  # unsensed at t = 12: an online edit, the run branches at 12
    ctl.run_to_end()
    s = ctl.snapshot()
    assert s.mode == Mode.FINISHED
    init = np.isin(np.arange(64), EXAMPLE1)
    p = OnlineEvasionPlanner(graph_for("hilbert", 3), init, 0, "ba-star")
    p.advance(12)
    p.set_blocked(np.asarray(s.blocked))
    p.run_to_end()
    np.testing.assert_array_equal(s.path, p.path)


def test_strategy_is_in_the_run_json_not_the_scenario_file(ctl: Controller) -> None:
    ctl.set_strategy("ba-star")
    ctl.run_to_end()
    run = json.loads(ctl.run_json())
    assert run["strategy"] == "ba-star" and run["metrics"]["moves"] == 69
    assert "compare" not in run
    assert "strategy" not in json.loads(ctl.scenario_json())
    ctl.toggle_cell(7, 0)  # an edit schedules an autosave: it stays a plain scenario
    ctl.flush_autosave()
    assert "strategy" not in json.loads(Path(ctl.autosave_path).read_text())


@pytest.mark.parametrize("bad", ["astar", "", None, 3, ["paper"], "PAPER"])
def test_bad_strategy_is_a_user_error_naming_the_field(ctl: Controller, bad) -> None:
    ctl.step(3)
    with pytest.raises(UserError, match=r"^strategy: ") as info:
        ctl.set_strategy(bad)
    assert type(info.value) is UserError and "internal error" not in str(info.value)
    s = ctl.snapshot()
    assert (s.t, s.strategy) == (3, "paper")


# --------------------------------------------------------------------------- compare: results


@pytest.mark.parametrize("curve, strategy", [
    (None, "ba-star"), (None, "nearest"), ("moore", None), ("zorder", "ba-star"),
    ("peano", None), ("peano", "nearest"), ("boustrophedon", "paper"),
])
def test_b_final_metrics_equal_a_direct_plan(ctl: Controller, curve, strategy) -> None:
    ctl.set_compare(curve, strategy)
    ctl.run_to_end()
    s = ctl.snapshot()
    cmp = s.compare
    want_curve, want_strategy = curve or "hilbert", strategy or "paper"
    assert (cmp.curve, cmp.strategy) == (want_curve, want_strategy)
    k = 2 if want_curve == "peano" else 3  # 9 x 9 is the peano side nearest 8 x 8
    assert cmp.iteration == k
    lay, mask, start = b_setup(s, want_curve, k)
    assert cmp.start == start and cmp.side == lay.side
    assert tuple(cmp.cells[cmp.start]) == tuple(s.cells[s.start])  # the same start cell
    p = plan(graph_for(want_curve, k), mask, start, want_strategy)
    assert_b_matches(s, p)
    assert cmp.finished and cmp.total == len(p.log)
    # A is untouched by B: still the paper's Example 1.
    assert s.metrics["moves"] == 56 and s.finished
    assert s.mode == Mode.FINISHED and s.clock == s.clock_total == max(s.total, cmp.total)


def test_b_on_a_random_iteration_5_map_and_a_moved_start(ctl: Controller) -> None:
    ctl.set_iteration(5)
    ctl.set_start(13, 20)
    ctl.set_random(0.25, 0.5, 7)
    ctl.set_compare("peano", "ba-star")
    s = ctl.snapshot()
    assert s.compare.iteration == 3  # 27 x 27 is nearest 32 x 32
    ctl.run_to_end()
    s = ctl.snapshot()
    lay, mask, start = b_setup(s, "peano", 3)
    x, y = (int(v) for v in lay.cells[start])  # B's start cell overlaps A's (13, 20)
    assert x / 27 < 14 / 32 and (x + 1) / 27 > 13 / 32
    assert y / 27 < 21 / 32 and (y + 1) / 27 > 20 / 32
    assert_b_matches(s, plan(graph_for("peano", 3), mask, start, "ba-star"))
    metrics_equal(s.metrics, plan(graph_for("hilbert", 5), np.asarray(s.blocked), s.start))


# --------------------------------------------------------------------------- compare: playback


def test_stepping_drives_both_one_event_each(ctl: Controller) -> None:
    ctl.set_compare(None, "ba-star")
    s = ctl.snapshot()
    assert (s.mode, s.t, s.compare.t, s.compare.total, s.clock_total) == (Mode.READY, 0, 0, 0, 0)
    assert s.compare.path.tolist() == [0]
    ctl.step()
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.clock) == (1, 1, 1)
    ctl.step(10)
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.mode) == (11, 11, Mode.PAUSED)
    assert_b_matches(s, stepped("hilbert", 3, np.isin(np.arange(64), EXAMPLE1), 0, "ba-star", 11))
    # A (66 events) finishes first and stays on its FINISH event while B goes on.
    ctl.step(60)
    s = ctl.snapshot()
    assert (s.t, s.total, s.finished) == (66, 66, True)
    assert (s.compare.t, s.compare.finished, s.clock) == (71, False, 71)
    assert s.mode == Mode.PAUSED and s.metrics["moves"] == 56
    ctl.step(100)
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.clock, s.clock_total) == (66, 79, 79, 79)
    assert s.mode == Mode.FINISHED and s.compare.metrics["moves"] == 69
    ctl.play()  # both finished: nothing to play
    assert ctl.snapshot().mode == Mode.FINISHED


def test_b_may_finish_before_a(ctl: Controller) -> None:
    ctl.set_strategy("ba-star")
    ctl.set_compare(None, "paper")
    ctl.step(70)
    s = ctl.snapshot()
    assert (s.t, s.finished, s.compare.t, s.compare.finished) == (70, False, 66, True)
    assert s.mode == Mode.PAUSED and s.compare.metrics["moves"] == 56
    ctl.run_to_end()
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.mode, s.metrics["moves"]) == (79, 66, Mode.FINISHED, 69)


def test_play_and_tick_drive_both(ctl: Controller) -> None:
    ctl.set_compare("moore", "nearest")
    ctl.set_speed(100)
    ctl.play()
    ctl.tick(0.05)  # 5 events each
    s = ctl.snapshot()
    assert (s.mode, s.t, s.compare.t) == (Mode.RUNNING, 5, 5)
    for _ in range(100):
        ctl.tick(0.5)
    s = ctl.snapshot()
    assert s.mode == Mode.FINISHED and s.finished and s.compare.finished
    assert s.clock == max(s.total, s.compare.total)
    lay, mask, start = b_setup(s, "moore", 3)
    assert_b_matches(s, plan(graph_for("moore", 3), mask, start, "nearest"))


def test_scrub_applies_to_both_b_clamped(ctl: Controller) -> None:
    ctl.set_compare(None, "ba-star")
    ctl.run_to_end()
    init = np.isin(np.arange(64), EXAMPLE1)
    for t in (30, 0, 66, 70, 79, 5):
        ctl.scrub(t)
        s = ctl.snapshot()
        assert s.clock == t and s.t == min(t, 66) and s.compare.t == t
        assert_b_matches(s, stepped("hilbert", 3, init, 0, "ba-star", t))
        a = stepped("hilbert", 3, init, 0, "paper", min(t, 66))
        np.testing.assert_array_equal(s.path, a.path)
        metrics_equal(s.metrics, a)
        assert s.mode == (Mode.FINISHED if t == 79 else Mode.PAUSED)
    ctl.scrub(79)
    assert ctl.snapshot().mode == Mode.FINISHED
    ctl.scrub(66)
    assert ctl.snapshot().mode == Mode.PAUSED  # A is at its end, B is not
    with pytest.raises(UserError, match=r"^scrub: t=80 is outside 0\.\.79"):
        ctl.scrub(80)
    # B shorter than A: B clamped to its own total.
    ctl.set_strategy("ba-star")
    ctl.set_compare(None, "paper")
    ctl.run_to_end()
    ctl.scrub(72)
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.compare.total) == (72, 66, 66)
    # Stepping after scrubbing back continues both from there.
    ctl.scrub(10)
    ctl.step(3)
    s = ctl.snapshot()
    assert (s.t, s.compare.t) == (13, 13)
    assert_b_matches(s, stepped("hilbert", 3, init, 0, "paper", 13))


def test_reset_resets_both(ctl: Controller) -> None:
    ctl.set_compare("peano", None)
    ctl.step(25)
    ctl.reset()
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total, s.clock_total) == (Mode.READY, 0, 0, 0)
    assert (s.compare.t, s.compare.total, s.compare.curve) == (0, 0, "peano")
    assert s.compare.path.tolist() == [s.compare.start]
    ctl.step(4)
    assert ctl.snapshot().compare.t == 4


def test_run_to_end_off_thread_reports_both_and_can_be_cancelled(ctl: Controller) -> None:
    import threading

    ctl.set_iteration(7)
    ctl.set_random(0.2, 0.3, 3)
    ctl.set_compare(None, "nearest")
    seen: list[float] = []
    th = threading.Thread(target=lambda: ctl.run_to_end(progress=seen.append))
    th.start()
    th.join(120)
    assert not th.is_alive()
    s = ctl.snapshot()
    assert s.mode == Mode.FINISHED and s.finished and s.compare.finished
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)
    lay, mask, start = b_setup(s, "hilbert", 7)
    assert_b_matches(s, plan(graph_for("hilbert", 7), mask, start, "nearest"))
    # Cancelled straight away: both stop on one shared cursor.
    ctl.reset()
    cancel = threading.Event()
    cancel.set()
    ctl.run_to_end(cancel=cancel)
    s = ctl.snapshot()
    assert s.mode in (Mode.PAUSED, Mode.READY) and s.t == s.compare.t == s.clock


# --------------------------------------------------------------------------- compare: resets


def test_an_edit_resets_both_even_when_paused(ctl: Controller) -> None:
    ctl.set_compare(None, "ba-star")
    ctl.step(10)
    v = ctl.waypoint_at(4, 4)  # free, unsensed at t = 10
    assert not ctl.snapshot().blocked[v]
    ctl.toggle_cell(4, 4)
    s = ctl.snapshot()
    assert (s.mode, s.t, s.total, s.compare.t, s.compare.total) == (Mode.READY, 0, 0, 0, 0)
    assert s.blocked[v]
    ctl.run_to_end()
    s = ctl.snapshot()
    lay, mask, start = b_setup(s, "hilbert", 3)
    assert mask[v]  # B sees the edit too
    assert_b_matches(s, plan(graph_for("hilbert", 3), mask, start, "ba-star"))
    # A restarted on the edited map (no online edit recorded).
    assert json.loads(ctl.run_json())["edits"] == []
    for edit in (lambda: ctl.paint_rect(5, 5, 6, 6, True), ctl.clear_obstacles,
                 lambda: ctl.set_random(0.1, 0.0, 1), lambda: ctl.set_cells([(3, 3)], True)):
        ctl.step(5)
        edit()
        s = ctl.snapshot()
        assert (s.t, s.compare.t, s.mode) == (0, 0, Mode.READY)


def test_curve_iteration_start_strategy_and_load_reset_both(ctl: Controller) -> None:
    ctl.set_compare(None, "nearest")  # B follows A's curve
    ctl.step(5)
    ctl.set_curve("zorder")
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.compare.curve, s.compare.follows_curve) == (0, 0, "zorder", True)
    ctl.step(5)
    ctl.set_iteration(4)
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.compare.iteration, s.compare.side) == (0, 0, 4, 16)
    ctl.step(5)
    ctl.set_start(3, 3)
    s = ctl.snapshot()
    assert s.compare.t == 0 and tuple(s.compare.cells[s.compare.start]) == (3, 3)
    ctl.step(5)
    ctl.set_strategy("ba-star")  # B's strategy was explicit: it stays
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.strategy, s.compare.strategy) == (0, 0, "ba-star", "nearest")
    ctl.step(5)
    ctl.load_static("example1")
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.compare.curve, s.compare.iteration) == (0, 0, "hilbert", 3)
    assert s.compare is not None  # compare stays on across a load
    ctl.set_compare(None, None)  # off
    assert ctl.snapshot().compare is None


def test_b_follows_a_strategy_when_left_unset(ctl: Controller) -> None:
    ctl.set_compare("peano", None)
    ctl.set_strategy("ba-star")
    s = ctl.snapshot()
    assert (s.compare.strategy, s.compare.follows_strategy) == ("ba-star", True)


def test_turning_compare_on_restarts_and_off_keeps_a(ctl: Controller) -> None:
    ctl.step(20)
    ctl.set_compare(None, "ba-star")
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.mode) == (0, 0, Mode.READY)
    ctl.set_compare(None, "ba-star")  # unchanged: no restart
    ctl.step(3)
    ctl.set_compare(None, "ba-star")
    assert ctl.snapshot().t == 3
    ctl.step(100)  # A ends at 66, B at 79
    ctl.set_compare("off", None)
    s = ctl.snapshot()
    assert s.compare is None and (s.t, s.clock, s.clock_total) == (66, 66, 66)
    assert s.mode == Mode.FINISHED
    ctl.set_compare(None, "nearest")
    ctl.step(10)
    ctl.set_compare(None, "off")
    s = ctl.snapshot()
    assert s.compare is None and s.t == 10 and s.mode == Mode.PAUSED
    # Online edits work again once compare is off.
    ctl.toggle_cell(7, 0)
    assert ctl.snapshot().t == 10


@pytest.mark.parametrize("call, message", [
    (lambda c: c.set_compare("nope", None), r"^compare: curve 'nope' is not one of"),
    (lambda c: c.set_compare(None, "nope"), r"^compare: strategy 'nope' is not one of"),
    (lambda c: c.set_compare(5, "paper"), r"^compare: curve 5"),
    (lambda c: c.set_compare("hilbert", ["paper"]), r"^compare: strategy \['paper'\]"),
    (lambda c: c.set_compare(np.array([1, 2]), None), r"^compare: curve"),
    (lambda c: c.set_strategy("nope"), r"^strategy: 'nope' is not one of paper, nearest"),
])
def test_bad_compare_names_are_user_errors_naming_the_field(ctl: Controller, call,
                                                            message) -> None:
    ctl.set_compare(None, "nearest")
    ctl.step(4)
    with pytest.raises(UserError, match=message) as info:
        call(ctl)
    assert type(info.value) is UserError and "internal error" not in str(info.value)
    s = ctl.snapshot()
    assert (s.t, s.compare.t, s.compare.strategy) == (4, 4, "nearest")


def test_run_json_has_both_runs(ctl: Controller) -> None:
    ctl.set_compare("peano", "ba-star")
    ctl.run_to_end()
    doc = json.loads(ctl.run_json())
    s = ctl.snapshot()
    assert doc["strategy"] == "paper" and doc["metrics"]["moves"] == 56
    b = doc["compare"]
    assert (b["curve"], b["strategy"], b["iteration"], b["side"]) == ("peano", "ba-star", 2, 9)
    assert b["path"] == s.compare.path.tolist() and b["finished"] is True
    assert b["metrics"]["moves"] == s.compare.metrics["moves"]
    assert b["cells_of_path"][0] == [0, 0]


# --------------------------------------------------------------------------- server level


def test_overlay_view_and_panel_show_both_runs(app) -> None:
    from app.scene.geometry import WORLD
    from app.scene.palette import COMPARE_RGB
    from app.scene.path import COMPARE_OFFSET

    c, view, panel = app.controller, app.view, app.panel
    view.set_compare_layout("overlay")  # side by side is the default (test_compare_grid.py)
    panel.compare_strategy.value = "ba-star"
    panel.compare_on.value = True
    panel.run.apply_compare()  # what the checkbox's callback does
    assert c.compare == (None, "ba-star")
    c.step(5)
    app.refresh()
    s = c.snapshot()
    assert view.path_b.count == 5 and view.agent_b.visible
    x, y = s.compare.cells[s.compare.current]
    # B's path and agent sit a fifth of a cell up and right of A's (both lines show)
    np.testing.assert_allclose(point_of(view.agent_b)[:2],
                               ((x + 0.5 + COMPARE_OFFSET) * WORLD / 8,
                                (y + 0.5 + COMPARE_OFFSET) * WORLD / 8), atol=1e-6)
    assert tuple(view.path_b.style["color"]) == COMPARE_RGB
    c.run_to_end()
    app.refresh()
    s = c.snapshot()
    assert view.path_b.count == len(s.compare.path) - 1 == 69
    assert view.path.count == len(s.path) - 1 == 56
    md = panel.metrics_md.content
    assert "**A**: hilbert, paper · **B**: hilbert, ba-star" in md and "| metric | A | B |" in md
    assert "| moves | 56 | 69 |" in md
    assert "compare" in panel.status.content and panel.timeline.max == 79
    assert panel.compare_on.value is True and panel.compare_strategy.value == "ba-star"
    # Scrubbing back cuts B's layer too; turning compare off removes it.
    c.scrub(20)
    app.refresh()
    assert view.path_b.count == len(c.snapshot().compare.path) - 1
    panel.compare_on.value = False
    panel.run.apply_compare()
    app.refresh()
    assert c.snapshot().compare is None and view.path_b.count == 0
    assert not view.agent_b.visible
    assert "| metric | value |" in panel.metrics_md.content


def test_overlay_draws_b_on_another_lattice_over_the_same_square(app) -> None:
    from app.scene.geometry import WORLD
    from app.scene.path import COMPARE_OFFSET

    c, view = app.controller, app.view
    view.set_compare_layout("overlay")
    c.set_compare("peano", None)
    c.run_to_end()
    app.refresh()
    s = c.snapshot()
    assert s.compare.side == 9 and view.path_b.count == len(s.compare.path) - 1
    pts = np.concatenate([items for _, items, _ in view.path_b._all_nodes()]
                         + [si[0] for si in view.path_b.slot_items if si is not None])
    # B's cell centres, a fifth of a (B) cell up and right (beside A's line): in the square
    assert pts[..., :2].min() >= (0.5 + COMPARE_OFFSET) * WORLD / 9 - 1e-5
    assert pts[..., :2].max() <= WORLD - (0.5 - COMPARE_OFFSET) * WORLD / 9 + 1e-5
    # The strategy dropdown is in the panel and follows the controller.
    c.set_strategy("nearest")
    app.refresh()
    assert app.panel.strategy.value == "nearest"


def test_b_path_is_sent_in_chunks_not_resent_per_frame(app) -> None:
    """At 128 x 128, frames of a few dozen moves: B's path bytes stay a small multiple of
    its segments (a segment is sent about twice), never the whole path per frame."""
    c, view = app.controller, app.view
    c.set_iteration(7)
    c.set_random(0.15, 0.5, 2)
    c.set_compare(None, "ba-star")
    app.refresh()
    view.traffic.reset()
    for _ in range(400):
        c.step(40)
        app.refresh()
    segs = view.path_b.count
    assert segs > 10_000
    sent = view.traffic.bytes["/path/b"]
    assert sent < 3.5 * 24 * segs + 300 * 600, (sent, segs)
    assert view.path_b.nodes < 120


def test_b_path_lines_are_left_out_on_big_grids(app) -> None:
    c, view = app.controller, app.view
    c.set_iteration(9)
    c.set_compare(None, "nearest")
    c.step(2000)
    app.refresh()
    assert view.path_b.count == 0 and view.agent_b.visible
    assert "run B's path is drawn up to 256" in (view.notice or "")

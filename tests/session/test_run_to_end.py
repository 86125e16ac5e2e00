"""Run to end plans headless (issue 9 item 5): the planner runs on a private copy, off the
controller's lock, and its log is then loaded into the timeline.  These tests hold the
viewer to what that promises without timing anything: the log equals the one from
stepping, the lock is free while the planner runs, other calls are served within the
chunk they arrive in, and Cancel pauses at the next chunk boundary in a consistent state."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import app.session.bulk as controller_mod
from app.session import Controller, Mode
from sfc_core.grid import graph_for
from sfc_core.metrics import block_length_turns, count_turns, path_length
from sfc_core.planner import OnlineEvasionPlanner, plan

CHUNK = 1024


@pytest.fixture
def small_chunks(monkeypatch):
    """Every headless chunk exactly CHUNK events, so tests can count chunks."""
    monkeypatch.setattr(controller_mod, "BULK_CHUNK_MIN", CHUNK)
    monkeypatch.setattr(controller_mod, "BULK_CHUNK_MAX", CHUNK)


def _new(tmp_path, name: str = "c") -> Controller:
    return Controller(autosave_path=tmp_path / f"{name}.json")


def _random_map(c: Controller, k: int = 7, fraction: float = 0.3, seed: int = 3) -> None:
    c.set_iteration(k)
    c.set_random(fraction, 0.0, seed)


def _step_to_end(c: Controller, n: int = 997) -> None:
    while c.snapshot().mode != Mode.FINISHED:
        c.step(n)


def _assert_same_timeline(a: Controller, b: Controller) -> None:
    """Two controllers hold the same runs: logs, bookkeeping and the snapshot at the end."""
    for ra, rb in zip(a.runs(), b.runs(), strict=True):
        la, lb = ra.planner.log, rb.planner.log
        for x, y in ((la.kind, lb.kind), (la.cell, lb.cell), (la.source, lb.source),
                     (la.target, lb.target)):
            np.testing.assert_array_equal(x, y)
        n = ra.total
        np.testing.assert_array_equal(ra.moves_cum[:n], rb.moves_cum[:n])
        np.testing.assert_array_equal(ra.visits_cum[:n], rb.visits_cum[:n])
        np.testing.assert_array_equal(ra.path_at(n), rb.path_at(n))
        assert ra.finished and rb.finished
        assert ra.handovers == rb.handovers and ra.sweep_from == rb.sweep_from
    sa, sb = a.snapshot(), b.snapshot()
    assert sa.mode == sb.mode == Mode.FINISHED
    assert (sa.t, sa.total, sa.clock, sa.clock_total) == (sb.t, sb.total, sb.clock,
                                                         sb.clock_total)
    np.testing.assert_array_equal(sa.visit_count, sb.visit_count)
    np.testing.assert_array_equal(sa.detected, sb.detected)
    np.testing.assert_array_equal(sa.frontier, sb.frontier)
    assert sa.log == sb.log and sa.coverage_series == sb.coverage_series
    ma, mb = dict(sa.metrics), dict(sb.metrics)
    assert ma.pop("length") == pytest.approx(mb.pop("length"), rel=1e-12)
    ma.pop("seconds"), mb.pop("seconds")
    assert ma == mb
    if sa.compare is not None:
        ca, cb = dict(sa.compare.metrics), dict(sb.compare.metrics)
        assert ca.pop("length") == pytest.approx(cb.pop("length"), rel=1e-12)
        ca.pop("seconds"), cb.pop("seconds")
        assert ca == cb
        np.testing.assert_array_equal(sa.compare.path, sb.compare.path)


SETUPS = {
    "lattice": lambda c: _random_map(c),
    "nearest": lambda c: (_random_map(c, seed=5), c.set_strategy("nearest")),
    "compare": lambda c: (_random_map(c, seed=8), c.set_compare("peano", "ba-star")),
    "mosaic": lambda c: c.load_static("nonuniform_mosaic"),
    "handover": lambda c: (c.load_static("nonuniform_mosaic"), c.set_crossing("handover")),
    "handover-compare": lambda c: (c.load_static("nonuniform_mosaic"),
                                   c.set_compare(None, None, "handover")),
}


@pytest.mark.parametrize("setup", sorted(SETUPS))
def test_headless_log_equals_stepping(tmp_path, small_chunks, setup) -> None:
    a, b = _new(tmp_path, "a"), _new(tmp_path, "b")
    try:
        for c in (a, b):
            SETUPS[setup](c)
        assert a.run_to_end() == "finished"
        _step_to_end(b)
        _assert_same_timeline(a, b)
    finally:
        a.close()
        b.close()


def test_headless_after_steps_and_an_online_edit_equals_stepping(tmp_path, small_chunks):
    a, b = _new(tmp_path, "a"), _new(tmp_path, "b")
    try:
        for c in (a, b):
            _random_map(c, seed=4)
            c.step(700)
            s = c.snapshot()
            # A cell the agent has not sensed yet, so the edit changes what it does later.
            far = int(np.flatnonzero(~s.blocked & (s.visit_count == 0) & ~s.detected)[-1])
            c.toggle_cell(*(int(v) for v in s.cells[far]))
            assert c.snapshot().mode == Mode.PAUSED and c.run.edits
        a.run_to_end()
        _step_to_end(b)
        _assert_same_timeline(a, b)
    finally:
        a.close()
        b.close()


def test_the_planner_runs_off_the_lock_and_other_calls_are_served(tmp_path, monkeypatch,
                                                                   small_chunks) -> None:
    c = _new(tmp_path)
    _random_map(c)
    before = c.snapshot()
    real = OnlineEvasionPlanner.advance
    chunks = {"n": 0, "locked": 0}
    served: dict = {}

    def other_tab() -> None:
        s = c.snapshot()  # takes the lock
        c.set_speed(123)
        served.update(chunk=chunks["n"], snap=s)

    def advance(self, k):
        if threading.current_thread().name == "bulk":
            chunks["n"] += 1
            chunks["locked"] += c.lock._is_owned()  # held by this thread?
            if chunks["n"] == 2:
                th = threading.Thread(target=other_tab)
                th.start()
                th.join(30)  # with the lock held here, this would time out
        return real(self, k)

    monkeypatch.setattr(OnlineEvasionPlanner, "advance", advance)
    out = []
    th = threading.Thread(target=lambda: out.append(c.run_to_end()), name="bulk")
    th.start()
    th.join(120)
    assert out == ["finished"]
    assert chunks["n"] > 3 and chunks["locked"] == 0
    # The other tab got the lock within the chunk it asked in, and saw the run as it was
    # when Run to end began (the timeline shows nothing half-loaded).
    assert served["chunk"] == 2
    snap = served["snap"]
    assert snap.busy and snap.mode == Mode.RUNNING
    assert (snap.t, snap.total) == (before.t, before.total) == (0, 0)
    s = c.snapshot()
    assert s.speed == 123 and s.mode == Mode.FINISHED and not s.busy
    c.close()


def test_cancel_from_another_thread_pauses_at_the_next_chunk(tmp_path, monkeypatch,
                                                            small_chunks) -> None:
    c = _new(tmp_path)
    _random_map(c)
    cancel = threading.Event()
    real = OnlineEvasionPlanner.advance
    calls = {"n": 0}

    def advance(self, k):
        calls["n"] += 1
        if calls["n"] == 3:  # a Cancel click, from viser's thread pool
            th = threading.Thread(target=cancel.set)
            th.start()
            th.join()
        return real(self, k)

    monkeypatch.setattr(OnlineEvasionPlanner, "advance", advance)
    assert c.run_to_end(cancel=cancel) == "cancelled"
    monkeypatch.setattr(OnlineEvasionPlanner, "advance", real)
    s = c.snapshot()
    assert s.mode == Mode.PAUSED and not s.busy and not s.finished
    assert s.t == s.total == s.clock == 3 * CHUNK  # the chunk in progress, no more
    # The paused state is the planner's own after those events.
    ref = OnlineEvasionPlanner(graph_for("hilbert", 7), s.blocked, s.start)
    ref.advance(s.t)
    np.testing.assert_array_equal(s.path, ref.path)
    np.testing.assert_array_equal(s.visit_count, ref.visit_count)
    np.testing.assert_array_equal(s.detected, ref.detected)
    np.testing.assert_array_equal(s.frontier, ref.frontier)
    assert (s.current, s.target, s.route) == (ref.current, ref.target, ref.route)
    assert s.metrics["moves"] == ref.moves and len(s.log) == 200
    # Stepping and running on from the pause give the rest of the same run.
    c.step(5)
    assert c.snapshot().t == 3 * CHUNK + 5
    assert c.run_to_end() == "finished"
    full = plan(graph_for("hilbert", 7), s.blocked, s.start)
    np.testing.assert_array_equal(c.snapshot().path, full.path)
    c.close()


def test_an_edit_during_run_to_end_discards_the_plan(tmp_path, monkeypatch,
                                                     small_chunks) -> None:
    """An edit from another tab mid-plan: the plan is dropped, the edit stands."""
    c = _new(tmp_path)
    _random_map(c)
    real = OnlineEvasionPlanner.advance
    calls = {"n": 0}

    def advance(self, k):
        calls["n"] += 1
        if calls["n"] == 2:
            th = threading.Thread(target=lambda: c.toggle_cell(100, 100))
            th.start()
            th.join(30)  # with the lock held here, this would time out
        return real(self, k)

    monkeypatch.setattr(OnlineEvasionPlanner, "advance", advance)
    blocked_before = bool(c.snapshot().blocked[c.waypoint_at(100, 100)])
    assert c.run_to_end() == "stopped"
    s = c.snapshot()
    assert not s.busy and s.total == 0 and s.mode == Mode.READY
    assert bool(s.blocked[c.waypoint_at(100, 100)]) != blocked_before
    c.close()


def test_block_length_turns_equals_the_metrics_per_block() -> None:
    g = graph_for("hilbert", 5)
    blocked = np.random.default_rng(1).random(g.n) < 0.2
    blocked[0] = False
    path = plan(g, blocked).path
    B = 64
    j = (len(path) - 1) // B
    assert j >= 10
    lengths, turns = block_length_turns(g.centres, path, 1, j, B)
    for k in range(1, j + 1):
        a = (k - 1) * B
        seg_t = path[a - 1: k * B + 1] if k >= 2 else path[: k * B + 1]
        assert lengths[k - 1] == pytest.approx(path_length(g.centres, path[a: k * B + 1]))
        assert turns[k - 1] == count_turns(g.centres, seg_t)
    assert turns.sum() > 0


def test_cancel_in_compare_mode_keeps_both_runs_in_step(tmp_path, monkeypatch,
                                                        small_chunks) -> None:
    a, b = _new(tmp_path, "a"), _new(tmp_path, "b")
    try:
        for c in (a, b):
            _random_map(c, seed=8)
            c.set_compare("peano", "ba-star")
        cancel = threading.Event()
        real = OnlineEvasionPlanner.advance
        calls = {"n": 0}

        def advance(self, k):
            calls["n"] += 1
            if calls["n"] == 5:  # run B's third chunk: A and B take turns
                cancel.set()
            return real(self, k)

        monkeypatch.setattr(OnlineEvasionPlanner, "advance", advance)
        assert a.run_to_end(cancel=cancel) == "cancelled"
        monkeypatch.setattr(OnlineEvasionPlanner, "advance", real)
        s = a.snapshot()
        assert s.mode == Mode.PAUSED and not s.busy
        assert s.t == s.total == s.compare.t == s.compare.total == s.clock == 3 * CHUNK
        b.step(3 * CHUNK)  # the same cursor, stepped
        sb = b.snapshot()
        np.testing.assert_array_equal(s.path, sb.path)
        np.testing.assert_array_equal(s.compare.path, sb.compare.path)
        assert a.run_to_end() == "finished"
        _step_to_end(b)
        _assert_same_timeline(a, b)
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("setup", ["paper", "nearest", "agents", "mosaic", "door"])
def test_the_detached_planner_copies_no_compiled_function(tmp_path, monkeypatch, setup):
    """Run to end deep-copies the live planner.  A numba dispatcher held in its state was
    reduced by that copy, and numba sets a dispatcher's uuid on its first reduce without a
    lock: two class sessions' first Run to end at once raised AssertionError (issue 28's
    benchmark, a tab's "internal error").  The copy must never reduce one."""
    from numba.core.dispatcher import Dispatcher

    c = _new(tmp_path)
    if setup == "nearest":
        c.set_strategy("nearest")
    elif setup == "agents":
        c.set_agents(3)
    elif setup == "mosaic":
        c.load_static("nonuniform_mosaic")
    elif setup == "door":
        c.load_static("door")
    c.step(5)

    def refuse(self):
        raise AssertionError(f"deepcopy reduced the compiled {self.py_func.__name__}")

    monkeypatch.setattr(Dispatcher, "_reduce_states", refuse)
    for run in c.runs():
        copy = run.detached_planner()
        assert copy is not run.planner
    assert c.run_to_end() == "finished"

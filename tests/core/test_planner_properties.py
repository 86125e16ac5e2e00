"""Lemma 1 and the rules of Algorithm 1 as properties, over seeded random maps on every curve,
plus agreement with the naive igraph transcription in tests/oracle.py."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from helpers import graph_for
from hypothesis import given, settings
from hypothesis import strategies as st
from oracle import algorithm1

from sfc_core.curves import CURVES
from sfc_core.planner import EventKind, OnlineEvasionPlanner, plan
from sfc_core.strategies import STRATEGIES

PLANAR = sorted(name for name, c in CURVES.items() if c.dim == 2)  # voxels: *_properties3d.py


def random_map(n: int, rng: np.random.Generator, start: int) -> np.ndarray:
    blocked = rng.random(n) < rng.uniform(0.0, 0.6)
    blocked[start] = False
    return blocked


def check_properties(graph, blocked, start, planner, min_rule=True):
    log = planner.log
    # Termination: the run ended with FINISH, and nothing comes after it.
    assert planner.finished and log.kind[-1] == EventKind.FINISH
    assert (log.kind == EventKind.FINISH).sum() == 1
    path = planner.path
    # Lemma 1: V is exactly the free component reachable from the start.
    assert np.array_equal(planner.visited, graph.reachable(start, blocked))
    # Moves only between 4-neighbours.
    steps = np.abs(np.diff(graph.cells[path].astype(int), axis=0)).sum(axis=1)
    assert (steps == 1).all()
    # Never into a blocked cell.
    assert not blocked[path].any()
    # O is a subset of the blocked cells.
    assert not (planner.detected & ~blocked).any()
    if min_rule:
        check_min_rule(graph, start, log)


def check_min_rule(graph, start, log):
    """Every target is the minimum of A(V,G) - O at the time it is chosen."""
    visited, detected = np.zeros(graph.n, bool), np.zeros(graph.n, bool)
    visited[start] = True
    heap = [int(w) for w in graph.neighbours(start)]
    heapq.heapify(heap)
    for kind, cell in zip(log.kind.tolist(), log.cell.tolist()):
        if kind == EventKind.MOVE:
            assert visited[cell]
            continue
        while heap and (visited[heap[0]] or detected[heap[0]]):
            heapq.heappop(heap)
        if kind == EventKind.FINISH:
            assert not heap
            break
        assert heap[0] == cell
        if kind == EventKind.DETECT:
            detected[cell] = True
        else:
            visited[cell] = True
            for w in graph.neighbours(cell):
                if not visited[w] and not detected[w]:
                    heapq.heappush(heap, int(w))


def sweep_cases():
    """>= 2,000 seeded maps: every curve, iterations 1-6 (peano 1-3)."""
    cases = []
    for name, curve in CURVES.items():
        if curve.dim != 2:
            continue
        top = 3 if curve.base == 3 else 6
        for k in range(curve.min_iteration, top + 1):
            cases.append((name, k, 80 if k <= 4 else 30))
    return cases


@pytest.mark.parametrize("curve,iteration,runs", sweep_cases())
def test_lemma1_and_rules_on_random_maps(curve, iteration, runs):
    graph = graph_for(curve, iteration)
    rng = np.random.default_rng([iteration, len(curve), runs])
    for _ in range(runs):
        start = int(rng.integers(graph.n))
        blocked = random_map(graph.n, rng, start)
        check_properties(graph, blocked, start, plan(graph, blocked, start))


@pytest.mark.parametrize("strategy", [s for s in STRATEGIES if s != "paper"])
@pytest.mark.parametrize("curve,iteration,runs", sweep_cases())
def test_every_strategy_keeps_lemma1(strategy, curve, iteration, runs):
    """Completeness, no blocked entry, neighbour moves, termination for every rule."""
    graph = graph_for(curve, iteration)
    rng = np.random.default_rng([iteration, len(curve), runs, len(strategy)])
    for _ in range(max(10, runs // 3)):
        start = int(rng.integers(graph.n))
        blocked = random_map(graph.n, rng, start)
        planner = plan(graph, blocked, start, strategy)
        check_properties(graph, blocked, start, planner, min_rule=False)


def test_sweep_covers_at_least_2000_maps():
    assert sum(runs for _, _, runs in sweep_cases()) >= 2000


def agree_with_oracle(curve, iteration, seed, strategy="paper"):
    graph = graph_for(curve, iteration)
    rng = np.random.default_rng(seed)
    start = int(rng.integers(graph.n))
    blocked = random_map(graph.n, rng, start)
    fast = plan(graph, blocked, start, strategy)
    first, detections, moves = algorithm1(graph.igraph, blocked, start, strategy, graph.cells)
    assert fast.first_visits.tolist() == first
    assert fast.detections.tolist() == [list(d) for d in detections]
    assert fast.moves == moves


@settings(max_examples=150, deadline=None)
@given(curve=st.sampled_from(PLANAR), iteration=st.integers(1, 3),
       seed=st.integers(0, 2**32 - 1))
def test_fast_planner_agrees_with_naive_algorithm1(curve, iteration, seed):
    agree_with_oracle(curve, iteration, seed)


@pytest.mark.parametrize("strategy", sorted(STRATEGIES))
@pytest.mark.parametrize("curve", PLANAR)
def test_agrees_with_oracle_on_larger_maps(curve, strategy):
    iteration = 2 if curve == "peano" else 4
    for seed in range(15 if strategy == "paper" else 6):
        agree_with_oracle(curve, iteration, seed, strategy)


@settings(max_examples=60, deadline=None)
@given(strategy=st.sampled_from(["nearest", "ba-star"]), curve=st.sampled_from(PLANAR),
       iteration=st.integers(1, 3), seed=st.integers(0, 2**32 - 1))
def test_other_strategies_agree_with_their_naive_rule(strategy, curve, iteration, seed):
    agree_with_oracle(curve, iteration, seed, strategy)


def test_stepping_equals_run_to_end():
    graph = graph_for("hilbert", 5)
    blocked = random_map(graph.n, np.random.default_rng(3), 0)
    stepped = OnlineEvasionPlanner(graph, blocked)
    events = []
    while (e := stepped.step()) is not None:
        events.append(e)
    whole = plan(graph, blocked)
    assert len(events) == len(whole.log)
    assert [e.cell for e in events] == whole.log.cell.tolist()
    assert [int(e.kind) for e in events] == whole.log.kind.tolist()
    assert stepped.step() is None


def test_readable_state_mid_route():
    graph = graph_for("hilbert", 3)
    blocked = np.zeros(64, bool)
    blocked[[22, 23, 24, 25]] = True
    p = OnlineEvasionPlanner(graph, blocked)
    while p.step().kind != EventKind.DETECT or p.current != 20:
        pass
    # At 20, 23 is blocked; next target 29, reached through 19 and 18.
    p.step()
    assert p.target == 29 and p.current == 19 and p.route == [19, 18, 29]
    assert p.frontier[0] == 29


def edit_mid_run(graph, blocked, start, at, cell, value):
    p = OnlineEvasionPlanner(graph, blocked, start)
    p.advance(at)
    new = blocked.copy()
    new[cell] = value
    p.set_blocked(new)
    p.run_to_end()
    return p, new


def test_an_edit_to_an_unsensed_cell_is_seen_online():
    graph = graph_for("hilbert", 4)
    rng = np.random.default_rng(11)
    blocked = random_map(graph.n, rng, 0)
    for at in (5, 40, 120):
        probe = OnlineEvasionPlanner(graph, blocked)
        probe.advance(at)
        unsensed = np.flatnonzero(~probe.visited & ~probe.detected)
        for cell in rng.choice(unsensed, 5):
            p, new = edit_mid_run(graph, blocked, 0, at, cell, not blocked[cell])
            fresh = plan(graph, new)
            # The agent's first `at` events read only sensed cells, so continuing online
            # is indistinguishable from having had the edited map all along.
            assert np.array_equal(p.path, fresh.path)
            assert np.array_equal(p.visited, graph.reachable(0, new))


def test_an_edit_to_a_sensed_cell_changes_nothing():
    graph = graph_for("hilbert", 4)
    blocked = random_map(graph.n, np.random.default_rng(5), 0)
    before = plan(graph, blocked)
    probe = OnlineEvasionPlanner(graph, blocked)
    probe.advance(60)
    sensed = np.flatnonzero(probe.detected)
    assert len(sensed)
    p, _ = edit_mid_run(graph, blocked, 0, 60, sensed[0], False)
    # O is the agent's memory: a cell it already found blocked stays blocked to it.
    assert np.array_equal(p.path, before.path)


def test_bad_start_is_rejected():
    graph = graph_for("hilbert", 2)
    blocked = np.zeros(16, bool)
    blocked[3] = True
    with pytest.raises(ValueError, match="start: waypoint 3 is blocked"):
        OnlineEvasionPlanner(graph, blocked, 3)
    with pytest.raises(ValueError, match="start: 16 is outside 0..15"):
        OnlineEvasionPlanner(graph, blocked, 16)

"""Lemma 1 and agreement with the naive transcription (tests/oracle.py) on random voxel maps:
the planner, the rules and the oracle are the 2D ones, run unchanged on the 6-neighbour G."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import graph_for
from oracle import algorithm1
from test_planner_properties import check_properties

from sfc_core.curves import CURVES
from sfc_core.planner import plan
from sfc_core.strategies import STRATEGIES

THREE_D = sorted(name for name, c in CURVES.items() if c.dim == 3)
# maps per iteration: many small cubes, where the oddities live, and some larger ones
LEMMA_MAPS = {1: 30, 2: 120, 3: 70, 4: 8}
ORACLE_MAPS = {1: 20, 2: 40, 3: 3}


def voxel_map(graph, rng: np.random.Generator, start: int) -> np.ndarray:
    """Uniform clutter, or floors: whole layers (or x / y walls) blocked but for a few holes,
    so that every route between them has to find a hole, with clutter on top."""
    n = graph.n
    blocked = rng.random(n) < rng.uniform(0.0, 0.6)
    if rng.random() < 0.5:
        side = int(graph.cells.max()) + 1
        for _ in range(int(rng.integers(1, 4))):
            axis, at = int(rng.integers(3)), int(rng.integers(side))
            wall = graph.cells[:, axis] == at
            holes = rng.random(n) < rng.uniform(0.0, 0.2)
            blocked = np.where(wall, ~holes, blocked & (rng.random(n) < 0.3))
    blocked[start] = False
    return blocked


def cases(per_iteration: dict[int, int]) -> list[tuple[str, str, int, int]]:
    return [(curve, strategy, k, runs) for curve in THREE_D for strategy in sorted(STRATEGIES)
            for k, runs in per_iteration.items()]


def test_at_least_2000_voxel_maps_for_lemma_1():
    assert sum(runs for *_, runs in cases(LEMMA_MAPS)) >= 2000


@pytest.mark.parametrize("curve,strategy,iteration,runs", cases(LEMMA_MAPS))
def test_lemma1_on_random_voxel_maps(curve, strategy, iteration, runs):
    """Complete (V is the free component of the start), only 6-neighbour moves, no blocked
    voxel entered, terminates; the paper's rule also picks min(A(V, G) - O) every time."""
    graph = graph_for(curve, iteration)
    assert graph.dim == 3
    rng = np.random.default_rng([iteration, len(curve), len(strategy), 3])
    for _ in range(runs):
        start = int(rng.integers(graph.n))
        blocked = voxel_map(graph, rng, start)
        planner = plan(graph, blocked, start, strategy)
        check_properties(graph, blocked, start, planner, min_rule=strategy == "paper")


@pytest.mark.parametrize("curve,strategy,iteration,runs", cases(ORACLE_MAPS))
def test_agrees_with_the_naive_rules_on_voxel_maps(curve, strategy, iteration, runs):
    graph = graph_for(curve, iteration)
    rng = np.random.default_rng([iteration, len(curve), len(strategy), 7])
    for _ in range(runs):
        start = int(rng.integers(graph.n))
        blocked = voxel_map(graph, rng, start)
        fast = plan(graph, blocked, start, strategy)
        first, detections, moves = algorithm1(graph.igraph, blocked, start, strategy,
                                              graph.cells)
        assert fast.first_visits.tolist() == first
        assert fast.detections.tolist() == [list(d) for d in detections]
        assert fast.moves == moves


def test_ba_star_covers_a_free_layer_before_it_changes_layer():
    # BA*'s 3D motion order is layer by layer: on a free cube it climbs only when the layer
    # it is on is done, so the path visits the layers in order 0, 1, ..., never back.
    graph = graph_for("hilbert3d", 3)
    path = plan(graph, np.zeros(graph.n, bool), 0, "ba-star").path
    z = graph.cells[path, 2]
    assert (np.diff(z) >= 0).all() and (np.diff(z) <= 1).all()
    assert len(path) == graph.n  # a lawnmower per layer: no revisits at all

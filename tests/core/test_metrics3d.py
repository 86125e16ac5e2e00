"""The metrics on voxel paths: length and turns count all three coordinates."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import graph_for

from sfc_core.metrics import block_length_turns, compute_metrics, count_turns, path_length
from sfc_core.planner import plan


def test_length_and_turns_of_a_hand_made_voxel_path():
    centres = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [1, 0, 2], [1, 1, 2], [2, 2, 3]],
                       dtype=float)
    path = np.arange(6)
    # four unit steps and one (1, 1, 1) diagonal; x -> z -> z -> y -> diagonal: 3 turns
    assert path_length(centres, path) == pytest.approx(4 + np.sqrt(3))
    assert count_turns(centres, path) == 3
    # a move that only changes z after one that changes only x is a turn: 2D would miss it
    assert count_turns(centres, np.array([0, 1, 2])) == 1
    lengths, turns = block_length_turns(centres, path, 1, 1, 5)
    assert lengths[0] == pytest.approx(4 + np.sqrt(3)) and turns[0] == 3


@pytest.mark.parametrize("curve", ["hilbert3d", "boustrophedon3d"])
def test_a_free_run_along_the_curve_has_the_curves_length_and_turns(curve):
    g = graph_for(curve, 3)
    p = plan(g, np.zeros(g.n, bool))
    m = compute_metrics(p)
    assert m.moves == g.n - 1 and m.revisits == 0
    assert m.length == pytest.approx((g.n - 1) / 8)  # unit-cube voxels of side 1/8
    steps = np.diff(g.cells[p.path].astype(int), axis=0)
    assert m.turns == int((np.abs(steps[1:] - steps[:-1]).sum(axis=1) > 0).sum())
    if curve == "boustrophedon3d":  # per layer: 7 rows -> 14 turns; 7 layer changes -> 14
        assert m.turns == 8 * 14 + 7 * 2


def test_block_length_turns_equals_the_metrics_per_block_in_3d():
    g = graph_for("hilbert3d", 4)
    blocked = np.random.default_rng(1).random(g.n) < 0.2
    blocked[0] = False
    path = plan(g, blocked).path
    size = 64
    j = (len(path) - 1) // size
    assert j >= 10
    lengths, turns = block_length_turns(g.centres, path, 1, j, size)
    for k in range(1, j + 1):
        a = (k - 1) * size
        seg = path[a - 1: k * size + 1] if k >= 2 else path[: k * size + 1]
        assert lengths[k - 1] == pytest.approx(path_length(g.centres, path[a: k * size + 1]))
        assert turns[k - 1] == count_turns(g.centres, seg)

"""G, the 4-neighbour cell graph, in its two forms."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import graph_for

from sfc_core.curves import CURVES
from sfc_core.map import random_mask


@pytest.mark.parametrize("curve", sorted(c for c in CURVES if CURVES[c].dim == 2))
def test_neighbours_share_a_side_and_agree_with_igraph(curve):
    g = graph_for(curve, 2)
    for v in range(g.n):
        nb = g.neighbours(v)
        assert list(nb) == sorted(nb)  # ascending: the planner's tie-break relies on it
        assert (np.abs(g.cells[nb] - g.cells[v]).sum(axis=1) == 1).all()
        assert sorted(g.igraph.neighbors(v)) == list(nb)
    side = int(np.sqrt(g.n))
    assert len(g.edges) == 2 * side * (side - 1)


def test_compass_order_is_north_south_east_west():
    g = graph_for("hilbert", 2)
    v = int(np.flatnonzero((g.cells == [1, 1]).all(axis=1))[0])
    ordered = g.nbr_idx_by_direction[g.nbr_ptr[v]:g.nbr_ptr[v + 1]]
    assert g.cells[ordered].tolist() == [[1, 2], [1, 0], [2, 1], [0, 1]]


@pytest.mark.parametrize("k, fraction", [(4, 0.3), (6, 0.45)])
def test_reachable_count_matches_igraph(k, fraction):
    g = graph_for("hilbert", k)
    for seed in range(5):
        mask = random_mask(g.n, fraction=fraction, seed=seed, clustering=0.3, cells=g.cells)
        assert g.reachable_count(0, mask) == int(g.reachable(0, mask).sum())
        start = int(np.flatnonzero(~mask)[-1])
        np.testing.assert_array_equal(g.reachable_mask(start, mask), g.reachable(start, mask))
    blocked = np.zeros(g.n, bool)
    blocked[0] = True
    assert g.reachable_count(0, blocked) == 0
    assert not g.reachable_mask(0, blocked).any()


def test_reachable_mask_matches_igraph_on_mosaics():
    from sfc_core.mosaic import Region, build_mosaic

    m = build_mosaic([Region((0, 0, .5, .5), 4), Region((0, .5, .5, 1), 1),
                      Region((.5, .5, 1, 1), 3), Region((.5, 0, 1, .5), 2)])
    rng = np.random.default_rng(5)
    for _ in range(10):
        mask = rng.random(m.graph.n) < 0.35
        start = int(np.flatnonzero(~mask)[rng.integers(0, (~mask).sum())])
        np.testing.assert_array_equal(m.graph.reachable_mask(start, mask),
                                      m.graph.reachable(start, mask))

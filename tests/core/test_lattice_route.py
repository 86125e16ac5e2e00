"""Issue 27: the paper's route searched from both ends over the row-major lattice
(``sfc_core.kernels.lattice``) gives the very runs of the CSR search (``route.route_bfs``,
still the search on a mosaic), event for event, on seeded random maps of every 2D curve; and
so do nearest's and BA*'s one-ended searches over it (``sfc_core.kernels.near_lattice``)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import claim, graph_for

from sfc_core.kernels.lattice import no_lattice
from sfc_core.mosaic import Region, build_mosaic
from sfc_core.planner import OnlineEvasionPlanner

CURVES = ("hilbert", "moore", "peano", "zorder", "boustrophedon", "gilbert")


def _log(planner: OnlineEvasionPlanner) -> tuple[np.ndarray, ...]:
    planner.run_to_end()
    log = planner.log
    return log.kind, log.cell, log.source, log.target


def _routes_on_random_maps(seed: int, *strategy: str) -> int:
    """120 seeded random maps of every 2D curve, each run on the lattice and again on the
    CSR search (the lattice taken away), every event equal; the routes the runs took."""
    rng = np.random.default_rng(seed)
    routed = 0
    for i in range(120):
        curve = CURVES[i % len(CURVES)]
        graph = graph_for(curve, int(rng.integers(2, 5 if curve == "peano" else 7)))
        blocked = rng.random(graph.n) < rng.uniform(0.0, 0.45)
        start = int(rng.integers(graph.n)) if i % 2 else 0
        blocked[start] = False
        fast = OnlineEvasionPlanner(graph, blocked, start, *strategy)
        assert fast._lattice.width == int(graph.cells[:, 0].max()) + 3  # the lattice is used
        slow = OnlineEvasionPlanner(graph, blocked, start, *strategy)
        slow._lattice = no_lattice()
        a, b = _log(fast), _log(slow)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y), (curve, i)
        routed += int((a[0] == 0).sum())
    return routed


def test_the_lattice_route_gives_the_csr_routes_runs_on_120_random_maps():
    routed = _routes_on_random_maps(2027)
    claim(120)
    assert routed > 10_000  # the maps needed routes, not only steps along the curve


@pytest.mark.parametrize("strategy", ["nearest", "ba-star"])
def test_nearest_and_ba_star_on_the_lattice_give_the_csr_runs_on_120_random_maps(strategy):
    searched = _routes_on_random_maps(2028, strategy)
    claim(120)
    assert searched > 5_000  # the maps needed searches, not only steps to a neighbour


def test_only_a_full_lattice_gets_the_row_major_view():
    assert graph_for("hilbert", 3).lattice_codes is not None
    assert graph_for("hilbert3d", 2).lattice_codes is None  # voxels: the CSR search
    quads = [(0, 0, .5, .5), (.5, 0, 1, .5), (0, .5, .5, 1), (.5, .5, 1, 1)]
    mosaic = build_mosaic([Region(q, k) for q, k in zip(quads, (3, 1, 2, 1), strict=True)])
    assert mosaic.graph.lattice_codes is None

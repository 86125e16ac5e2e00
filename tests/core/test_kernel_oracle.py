"""Issue 27: the planner's new kernel against the old one (``tests/old_kernel.py``, the heap
and BFS kernel before issue 27), event for event, on seeded random maps: every curve, 2D and
3D, a mosaic, each strategy, random starts, 0-50 % clutter.  SFC_ORACLE_MAPS=2000 runs the
full check that allows the old kernel's deletion."""

from __future__ import annotations

import os

import numpy as np
import pytest
from old_kernel import old_plan

from sfc_core.grid import graph_for
from sfc_core.mosaic import Region, build_mosaic
from sfc_core.run import plan_reserved

CURVES = [("hilbert", 2, 6), ("moore", 2, 6), ("peano", 1, 4), ("zorder", 2, 6),
          ("boustrophedon", 2, 6), ("gilbert", 2, 6), ("hilbert3d", 1, 3),
          ("boustrophedon3d", 1, 3)]
STRATEGIES = ("paper", "nearest", "ba-star")
MAPS = int(os.environ.get("SFC_ORACLE_MAPS", "240"))


def _mosaic_graph():
    return build_mosaic([Region((0, 0, .5, .5), 4), Region((0, .5, .5, 1), 2),
                         Region((.5, .5, 1, 1), 3), Region((.5, 0, 1, .5), 1)]).graph


def _case(i: int):
    rng = np.random.default_rng(1000 + i)
    if i % 25 == 24:
        graph = _mosaic_graph()
    else:
        curve, lo, hi = CURVES[i % len(CURVES)]
        graph = graph_for(curve, int(rng.integers(lo, hi + 1)))
    blocked = rng.random(graph.n) < rng.uniform(0, 0.5)
    start = int(rng.integers(graph.n)) if i % 2 else 0
    blocked[start] = False
    return graph, blocked, start, STRATEGIES[(i // 7) % 3]


@pytest.mark.parametrize("chunk", range(8))
def test_the_new_kernel_logs_what_the_old_one_did(chunk):
    for i in range(chunk, MAPS, 8):
        graph, blocked, start, strategy = _case(i)
        run = plan_reserved(graph, blocked, start, strategy)
        kind, cell, source, target = old_plan(graph, blocked, start, strategy)
        assert len(run.log) == len(kind), (i, strategy)
        for a, b in ((run.log.kind, kind), (run.log.cell, cell), (run.log.source, source),
                     (run.log.target, target)):
            assert np.array_equal(a, b), (i, strategy)

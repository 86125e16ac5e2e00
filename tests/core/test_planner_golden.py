"""Golden results from the paper (Wakode & Sinha) and its authors' investigation maps:
Hilbert curve, start 0."""

from __future__ import annotations

import numpy as np
from helpers import graph_for, mask

from sfc_core.metrics import compute_metrics
from sfc_core.planner import EventKind, OnlineEvasionPlanner, plan

EXAMPLE1 = [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]


def run(iteration, obstacles, start=0):
    g = graph_for("hilbert", iteration)
    return plan(g, mask(g.n, obstacles), start)


def test_example1_matches_the_paper():
    p = run(3, EXAMPLE1)
    assert p.moves == 56
    assert p.first_visits.tolist() == [*range(22), 29, 28, 27, 26, *range(30, 49), 51, 52, 53,
                                       54, 57, 58]
    det = p.detections.tolist()
    assert det[:4] == [[22, 21], [23, 20], [24, 29], [25, 26]]  # as narrated in Sec. V
    assert [d for d, _ in det] == [22, 23, 24, 25, 49, 50, 55, 56, 59]
    assert not p.detected[60:64].any()  # enclosed, never sensed
    m = compute_metrics(p)
    assert (m.unique, m.reachable, m.coverage, m.undetected) == (51, 51, 100.0, 4)


def test_example1_narrated_frontiers():
    """Sec. V narrates A(V,G) - O at each stage of Example 1; replay the stepper and compare.

    The narration's sets are loose in the large waypoints: they list cells that touch V only
    at a corner (2 at the start, diagonal to 0; 32 throughout, diagonal to 10) and leave out
    35-37, which share a side with 28, 27 and 26.  G is 4-neighbour (the paper's dual graph;
    every move count the paper reports holds only with it), so the exact sets are asserted,
    and the narrated sets agree on the minimum, which is all the min rule reads."""
    g = graph_for("hilbert", 3)
    p = OnlineEvasionPlanner(g, mask(g.n, EXAMPLE1))
    assert p.frontier.tolist() == [1, 3]  # narrated: {1, 2, 3}
    seen = {}
    while (e := p.step()) is not None and e.kind != EventKind.FINISH:
        if e.kind != EventKind.MOVE:
            seen[e.cell] = (e.source, p.frontier.tolist())
    narrated = {  # cell -> (sensed from, A(V,G) - O after it), from Sec. V
        22: (21, [23, 29, 30, 31, 32, 53, 54, 57, 58]),
        23: (20, None),
        29: (18, [24, 28, 30, 31, 32, 53, 54, 57, 58]),
        24: (29, None),
        28: (29, [27, 30, 31, 32, 53, 54, 57, 58]),
        26: (27, [25, 30, 31, 32, 53, 54, 57, 58]),
        25: (26, None),
    }
    for cell, (source, frontier) in narrated.items():
        assert seen[cell][0] == source
        if frontier is not None:
            assert seen[cell][1][0] == frontier[0]
    assert seen[22][1] == [23, 29, 30, 31, 53, 54, 57, 58]
    assert seen[29][1] == [24, 28, 30, 31, 53, 54, 57, 58]
    assert seen[28][1] == [27, 30, 31, 35, 53, 54, 57, 58]
    assert seen[26][1] == [25, 30, 31, 35, 36, 37, 53, 54, 57, 58]


def test_only_22_to_25_blocked():
    p = run(3, [22, 23, 24, 25])
    assert p.moves == 65
    assert p.path.tolist() == [*range(22), 20, 19, 18, 29, 28, 27, 26, 27, 28, 29, *range(30, 64)]


def test_investigation_maps():
    assert run(3, [32, 33, 46, 47, 48, 51, 52, 53]).moves == 67
    obstacles = [130, 134, 135, 184, 185, *range(188, 196), 204, 205, 209, 210, 212, 215, 216]
    p = run(5, obstacles)
    assert (p.moves, int(p.visited.sum())) == (1049, 1004)


def test_non_uniform_parts():
    obstacles = [*range(40, 44), *range(52, 56), *range(92, 96), *range(164, 178), 209, 210,
                 221, 222, 240, 241, 242, *range(252, 256)]
    assert run(4, obstacles).moves == 282
    assert run(2, [12, 15]).path.tolist() == [*range(12), 8, 13, 14]
    assert run(1, [1]).path.tolist() == [0, 3, 2]


def test_free_grid_follows_the_curve_exactly():
    p = run(4, [])
    assert p.path.tolist() == list(range(256))
    assert p.moves == 255 and len(p.detections) == 0
    assert np.array_equal(p.first_visits, p.path)

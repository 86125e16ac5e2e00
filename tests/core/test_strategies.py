"""The next-waypoint rules other than the paper's, on maps small enough to check by hand."""

from __future__ import annotations

import pytest
from helpers import graph_for, mask

from sfc_core.planner import OnlineEvasionPlanner, plan


def test_ba_star_hand_checked_4x4():
    """Hilbert iteration 2 (4 x 4), start 0 at (0, 0), waypoints 4 = (0, 2) and 9 = (2, 3)
    blocked.  BA* senses north, south, east, west in turn and ignores the waypoint order:

    - (0,0) north to (0,1) [3]; north (0,2) is 4: blocked, detected from 3; east to (1,1) [2];
      north to (1,2) [7], north to (1,3) [6].
    - At (1,3): east (2,3) is 9: blocked, detected from 6; west to (0,3) [5].
    - (0,3) is a critical point (south is 4, detected; east visited).  The nearest visited
      cell with an unsensed neighbour is (1,2) [7], two moves back through 6; its first open
      neighbour by priority is east, (2,2) [8].
    - From (2,2): south to (2,1) [13], (2,0) [14]; east to (3,0) [15]; north to (3,1) [12],
      (3,2) [11], (3,3) [10]: a critical point again.
    - Only (1,0) [1] is left.  Its visited neighbours (1,1) [2] and (2,0) [14] are both four
      moves from (3,3); the lower index wins: 2, via 11, 8, 7; then south onto 1.
    """
    g = graph_for("hilbert", 2)
    p = plan(g, mask(16, [4, 9]), 0, "ba-star")
    assert p.path.tolist() == [0, 3, 2, 7, 6, 5, 6, 7, 8, 13, 14, 15, 12, 11, 10, 11, 8, 7, 2, 1]
    assert p.detections.tolist() == [[4, 3], [9, 6]]
    assert p.moves == 19


def test_nearest_cuts_revisits_on_the_non_uniform_map():
    """The authors' iteration-4 non-uniform map: the paper's rule takes 282 moves (the
    golden); the nearest rule, which the oracle checks step by step, visits the same cells in
    fewer moves, while following the SFC exactly up to the first obstacle."""
    obstacles = [*range(40, 44), *range(52, 56), *range(92, 96), *range(164, 178), 209, 210,
                 221, 222, 240, 241, 242, *range(252, 256)]
    g = graph_for("hilbert", 4)
    paper = plan(g, mask(256, obstacles), 0, "paper")
    nearest = plan(g, mask(256, obstacles), 0, "nearest")
    assert paper.moves == 282
    assert nearest.moves < paper.moves
    assert (nearest.visited == paper.visited).all()
    assert nearest.path[:40].tolist() == list(range(40))


def test_unknown_strategy_is_named():
    g = graph_for("hilbert", 1)
    with pytest.raises(ValueError, match="strategy: 'bogus' is not one of paper, nearest"):
        OnlineEvasionPlanner(g, mask(4, []), 0, "bogus")

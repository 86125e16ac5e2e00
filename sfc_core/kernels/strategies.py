"""The next-waypoint rules, for numba.  Each shares the grid, the sensing model (sense p from
the cell before it), the event log and the metrics; only the choice of p differs.  Their
names, codes and descriptions are in ``sfc_core.strategies``.

``paper`` (Wakode & Sinha, "Online Obstacle evasion with Space-Filling Curves", Sec. IV-A,
Algorithm 1, line 5): p = min(A(V, G) - O), the lowest waypoint index in the frontier, so
that the SFC is followed wherever there is no obstacle.  The loop reads it off the frontier's
bit tree itself (``counts.bits_first``) and routes to R[-2] with ``route.route_bfs``: this
rule is the hot path.

``nearest``: the nearest frontier cell by route length, ties broken by waypoint index.  The
paper's Remark (Sec. IV-A) notes that "there can be multiple strategies to select the next
waypoint among the connected waypoints", and its Conclusion that the strategy "can be
optimised to reduce the total number of visits"; this greedy rule is the obvious such
optimisation.  It follows the SFC only while the curve's next cell is also the nearest.

``ba-star``: BA*, online boustrophedon coverage with A*-style backtracking, after H. H. Viet,
V.-H. Dang, M. N. U. Laskar and T. Chung, "BA*: an online complete coverage algorithm for
cleaning robots", Applied Intelligence 38 (2013) 217-235.  Boustrophedon motion: from the
current cell, sense the neighbours in the priority north, south, east, west and go to the
first free unvisited one.  At a critical point (no such neighbour), the backtracking points
are the visited cells next to an unvisited, unsensed cell; go to the nearest by route length
through visited cells (ties: lowest waypoint index) and resume boustrophedon motion there.
The grid is known-free only where visited, so A* over visited cells reduces to the
breadth-first search shared with the other rules, and the route needs no smoothing on a
4-neighbour grid.  The waypoint order of the SFC plays no part: BA* covers the same
reachable set, in its own order.  On voxels (6 neighbours) the priority goes on with up,
then down (``CellGraph.nbr_idx_by_direction``): a layer is covered before the agent climbs.
"""

from __future__ import annotations

import numba as nb

from .bfs import nearest_open, penultimate, walk_back
from .codes import Strategy


@nb.njit(cache=True, inline="always")
def first_open(ptr, order, visits, detected, v):
    """The first neighbour of v in ``order`` (``idx``: ascending; ``by_direction``: BA*'s
    compass) that is neither visited nor detected, or -1.  Branch-free: whether a neighbour
    is open is a coin toss on a cluttered map, which the CPU would mispredict."""
    p = -1
    for k in range(ptr[v], ptr[v + 1]):
        w = order[k]
        p = w if (p < 0) & (visits[w] == 0) & (not detected[w]) else p
    return p


# A call, not inlined: inlined, its search made the whole loop slower, the paper's rule
# included (iteration 8, empty map: 2.8 -> 4.3 ms).
@nb.njit(cache=True)
def search_near(strategy, ptr, idx, didx, visits, detected, c, stamp, route, seen, parent,
                dist, queue):
    """``nearest`` and BA* when c has no open neighbour: (p, route length), the route in
    ``route``; p = -1 when A(V, G) - O is empty.  nearest: the open cell nearest by route
    (lowest index), reached from its lowest-index visited neighbour at that distance; BA*:
    the nearest backtracking point (lowest index) and its first open neighbour by compass."""
    q, p, d = nearest_open(ptr, idx, visits, detected, c, stamp, seen, parent, dist, queue)
    if q < 0:
        return -1, 0
    if strategy == Strategy.NEAREST:
        q = penultimate(ptr, idx, visits, p, d, stamp, seen, dist)
    else:
        p = first_open(ptr, didx, visits, detected, q)
    return p, walk_back(q, d, parent, route)

"""The next-waypoint rules, for numba.  Each shares the grid, the sensing model (sense p from
the cell before it), the event log and the metrics; only the choice of p differs.  Their
names, codes and descriptions are in ``sfc_core.strategies``.

``paper`` (Wakode & Sinha, "Online Obstacle evasion with Space-Filling Curves", Sec. IV-A,
Algorithm 1, line 5): p = min(A(V, G) - O), the lowest waypoint index in the frontier, so
that the SFC is followed wherever there is no obstacle.  The loop calls ``lowest_open``
straight from its body, then routes to R[-2] with ``bfs.route_to_sense``: this rule is the
hot path, and going through ``select`` costs a reference count per array on every step.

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

from .bfs import is_open, nearest_open, penultimate, walk_back
from .codes import Strategy
from .heap import heap_pop


@nb.njit(cache=True, inline="always")
def lowest_open(size, heap, visits, detected):
    """The paper's rule: drop the heap's visited or detected cells from the top (lazy
    deletion); return the new size.  heap[0] is then p = min(A(V, G) - O), unless the heap
    is empty.  (Arrays one by one, by keyword, as on every hot path: see ``arrays``.)"""
    while size > 0 and (visits[heap[0]] > 0 or detected[heap[0]]):
        size = heap_pop(heap, size)
    return size


@nb.njit(cache=True, inline="always")
def nearest_select(adj, cells, size, c, search, stamp):
    ptr, idx, visits, detected = adj.ptr, adj.idx, cells.visits, cells.detected
    seen, parent, dist = search.seen, search.parent, search.dist
    q, p, d = nearest_open(ptr, idx, visits, detected, c, stamp, seen=seen, parent=parent,
                           dist=dist, queue=search.queue)
    if p < 0:
        return -1, 0, size
    if d == 0:
        return p, 0, size
    q = penultimate(ptr, idx, visits, p, d, stamp, seen=seen, dist=dist)
    return p, walk_back(q, d, parent=parent, route=search.route), size


@nb.njit(cache=True, inline="always")
def _first_open(adj, visits, detected, v):
    ptr, didx = adj.ptr, adj.by_direction
    for k in range(ptr[v], ptr[v + 1]):
        w = didx[k]
        if is_open(visits, detected, w):
            return w
    return -1


@nb.njit(cache=True, inline="always")
def bastar_select(adj, cells, size, c, search, stamp):
    visits, detected = cells.visits, cells.detected
    p = _first_open(adj, visits, detected, c)
    if p >= 0:
        return p, 0, size
    s, _, d = nearest_open(adj.ptr, adj.idx, visits, detected, c, stamp, seen=search.seen,
                           parent=search.parent, dist=search.dist, queue=search.queue)
    if s < 0:
        return -1, 0, size
    return (_first_open(adj, visits, detected, s),
            walk_back(s, d, parent=search.parent, route=search.route), size)


@nb.njit(cache=True, inline="always")
def select(strategy, adj, cells, size, c, search, stamp):
    """The rules other than the paper's (which the loop runs inline): (p, route length,
    heap size), with p = -1 when A(V, G) - O is empty and the route in ``search.route``."""
    if strategy == Strategy.NEAREST:
        return nearest_select(adj, cells, size, c, search, stamp)
    return bastar_select(adj, cells, size, c, search, stamp)

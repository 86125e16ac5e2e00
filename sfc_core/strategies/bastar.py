"""``ba-star``: BA*, online boustrophedon coverage with A*-style backtracking, after
H. H. Viet, V.-H. Dang, M. N. U. Laskar and T. Chung, "BA*: an online complete coverage
algorithm for cleaning robots", Applied Intelligence 38 (2013) 217-235.

Boustrophedon motion: from the current cell, sense the neighbours in the priority north,
south, east, west and go to the first free unvisited one.  At a critical point (no such
neighbour), the backtracking points are the visited cells next to an unvisited, unsensed
cell; go to the nearest by route length through visited cells (ties: lowest waypoint
index) and resume boustrophedon motion there.  The grid is known-free only where visited, so
A* over visited cells reduces to the breadth-first search shared with the other rules, and
the route needs no smoothing on a 4-neighbour grid.  The waypoint order of the SFC plays no
part: BA* covers the same reachable set, in its own order."""

from __future__ import annotations

import numba as nb

from ..routes import is_open, nearest_open, walk_back


@nb.njit(cache=True, inline="always")
def _first_open(dptr, didx, visits, detected, v):
    for k in range(dptr[v], dptr[v + 1]):
        w = didx[k]
        if is_open(visits, detected, w):
            return w
    return -1


@nb.njit(cache=True, inline="always")
def select(ptr, idx, dptr, didx, visits, detected, heap, size, c, route, seen, stamp, parent,
           dist, queue):
    p = _first_open(dptr, didx, visits, detected, c)
    if p >= 0:
        return p, 0, size
    s, _, d = nearest_open(ptr, idx, visits, detected, c, seen, stamp, parent, dist, queue)
    if s < 0:
        return -1, 0, size
    return _first_open(dptr, didx, visits, detected, s), walk_back(s, d, parent, route), size

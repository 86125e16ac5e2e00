"""``nearest``: the nearest frontier cell by route length, ties broken by waypoint index.

The paper's Remark (Sec. IV-A) notes that "there can be multiple strategies to select the next
waypoint among the connected waypoints", and its Conclusion that the strategy "can be
optimised to reduce the total number of visits"; this greedy rule is the obvious such
optimisation.  It follows the SFC only while the curve's next cell is also the nearest."""

from __future__ import annotations

import numba as nb

from ..routes import nearest_open, penultimate, walk_back


@nb.njit(cache=True, inline="always")
def select(ptr, idx, dptr, didx, visits, detected, heap, size, c, route, seen, stamp, parent,
           dist, queue):
    q, p, d = nearest_open(ptr, idx, visits, detected, c, seen, stamp, parent, dist, queue)
    if p < 0:
        return -1, 0, size
    if d == 0:
        return p, 0, size
    q = penultimate(ptr, idx, visits, p, d, seen, stamp, dist)
    return p, walk_back(q, d, parent, route), size

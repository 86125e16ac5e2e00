"""``paper``: the next-waypoint rule of Algorithm 1 (Wakode & Sinha, "Online Obstacle evasion
with Space-Filling Curves", Sec. IV-A, line 5): p = min(A(V, G) - O), the lowest waypoint
index in the frontier, so that the SFC is followed wherever there is no obstacle."""

from __future__ import annotations

import numba as nb

from ..heap import heap_pop
from ..routes import route_to_sense


@nb.njit(cache=True, inline="always")
def select(ptr, idx, dptr, didx, visits, detected, heap, size, c, route, seen, stamp, parent,
           dist, queue):
    """Return (p, route length, heap size); p = -1 when nothing is left to choose."""
    while size > 0 and (visits[heap[0]] > 0 or detected[heap[0]]):
        size = heap_pop(heap, size)  # lazy deletion
    if size == 0:
        return -1, 0, size
    p = heap[0]
    return p, route_to_sense(ptr, idx, visits, c, p, route, seen, stamp, parent, dist, queue), size

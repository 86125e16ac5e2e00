"""``paper``: the next-waypoint rule of Algorithm 1 (Wakode & Sinha, "Online Obstacle evasion
with Space-Filling Curves", Sec. IV-A, line 5): p = min(A(V, G) - O), the lowest waypoint
index in the frontier, so that the SFC is followed wherever there is no obstacle.

The planner calls ``lowest_open`` straight from its loop, then routes to R[-2] with
``routes.route_to_sense``: this rule is the hot path, and going through the generic
``select`` signature costs a reference count per array argument on every step."""

from __future__ import annotations

import numba as nb

from ..heap import heap_pop


@nb.njit(cache=True, inline="always")
def lowest_open(heap, size, visits, detected):
    """Drop the heap's visited or detected cells from the top (lazy deletion); return the new
    size.  heap[0] is then p = min(A(V, G) - O), unless the heap is empty."""
    while size > 0 and (visits[heap[0]] > 0 or detected[heap[0]]):
        size = heap_pop(heap, size)
    return size

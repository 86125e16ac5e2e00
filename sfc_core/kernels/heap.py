"""A binary min-heap of waypoint indices on a preallocated int32 array, for numba.

The frontier A(V, G) - O of Algorithm 1 (Wakode & Sinha, Sec. IV-A) lives here with lazy
deletion: a cell that joins V or O stays in the heap until it reaches the top and is dropped
there (``strategies.lowest_open``), which keeps every update O(log n)."""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, inline="always")
def heap_push(heap, size, v):
    """Push v; return the new size."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap[parent] <= v:
            break
        heap[i] = heap[parent]
        i = parent
    heap[i] = v
    return size + 1


@nb.njit(cache=True, inline="always")
def heap_pop(heap, size):
    """Drop the minimum heap[0]; return the new size."""
    size -= 1
    last = heap[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] < heap[child]:
            child += 1
        if heap[child] >= last:
            break
        heap[i] = heap[child]
        i = child
    if size > 0:
        heap[i] = last
    return size

"""A count tree over waypoint indices, for numba: which cells of an index range are set, how
many, and the first one at or after an index, each in O(log n).

The several-agent planner keeps two of them: A(V, G) - O (the frontier, so an agent finds
p = min of it inside its own segment of the curve, Wakode & Sinha, Algorithm 1 line 5) and
the unknown cells (neither visited nor detected, so a thief finds the segment with the most
work left).  A heap cannot answer "the least frontier cell in [lo, hi]" for many segments at
once; this tree can.  ``tree[size + v]`` is cell v's flag, every inner node the sum of its
two children, ``size`` a power of two."""

from __future__ import annotations

import numba as nb
import numpy as np


def count_tree(flags: np.ndarray) -> np.ndarray:
    """The tree of a bool array (its leaves are the flags)."""
    n = len(flags)
    size = 1
    while size < max(n, 1):
        size *= 2
    tree = np.zeros(2 * size, np.int32)
    tree[size: size + n] = flags
    for i in range(size - 1, 0, -1):  # numpy per level would be faster; n log n is cheap here
        tree[i] = tree[2 * i] + tree[2 * i + 1]
    return tree


@nb.njit(cache=True, inline="always")
def tree_set(tree, v, on):
    """Set (on=1) or clear (on=0) cell v's flag."""
    size = len(tree) // 2
    i = size + v
    delta = on - tree[i]
    if delta == 0:
        return
    while i >= 1:
        tree[i] += delta
        i >>= 1


@nb.njit(cache=True)
def tree_next(tree, x):
    """The first set cell at or after x, or -1."""
    size = len(tree) // 2
    if x >= size:
        return -1
    if x < 0:
        x = 0
    i = size + x
    if tree[i] > 0:
        return x
    while True:
        if i == 1:
            return -1
        if i & 1 == 0 and tree[i + 1] > 0:
            i += 1
            break
        i >>= 1
    while i < size:
        i = 2 * i if tree[2 * i] > 0 else 2 * i + 1
    return i - size


@nb.njit(cache=True)
def tree_sum(tree, lo, hi):
    """How many cells of lo..hi (inclusive) are set."""
    size = len(tree) // 2
    total = 0
    a = lo + size
    b = hi + size + 1
    while a < b:
        if a & 1:
            total += tree[a]
            a += 1
        if b & 1:
            b -= 1
            total += tree[b]
        a >>= 1
        b >>= 1
    return total

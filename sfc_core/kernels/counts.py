"""A count tree over waypoint indices, for numba: which cells of an index range are set, how
many, and the first one at or after an index, each in O(log n).

The several-agent planner keeps two of them: A(V, G) - O (the frontier, so an agent finds
p = min of it inside its own segment of the curve, Wakode & Sinha, Algorithm 1 line 5) and
the unknown cells (neither visited nor detected, so a thief finds the segment with the most
work left).  A heap cannot answer "the least frontier cell in [lo, hi]" for many segments at
once; this tree can.  ``tree[size + v]`` is cell v's flag, every inner node the sum of its
two children, ``size`` a power of two."""

from __future__ import annotations

from typing import Any

import numba as nb
from numba.cpython.unsafe.numbers import trailing_zeros as _tz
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


# -- a 64-ary bit tree: set, clear and "first set cell at or after x" only -----------------
# The frontier is read and written on every visit, and only asked "the least cell from x";
# a count tree costs 21 levels a write, this tree 1 level for most writes and 3 or 4 in all.

_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)
trailing_zeros: Any = _tz  # a numba intrinsic (its typing stub wants a typing context)
# the CLI's fast start on small maps runs the kernels as Python, where an intrinsic cannot
if nb.config.DISABLE_JIT:  # type: ignore[attr-defined]
    def trailing_zeros(word: Any) -> int:
        word = int(word)
        return (word & -word).bit_length() - 1


def bit_tree(n: int) -> tuple[np.ndarray, np.ndarray]:
    """An empty bit tree over n cells: its words, and each level's first word (the last
    entry: the words in all)."""
    offsets = [0]
    size = max(n, 1)
    while True:
        words = (size + 63) // 64
        offsets.append(offsets[-1] + words)
        if words == 1:
            break
        size = words
    return np.zeros(offsets[-1], np.uint64), np.asarray(offsets, np.int64)


@nb.njit(cache=True)
def bits_set(bits, offsets, v):
    for level in range(len(offsets) - 1):
        w = v >> 6
        old = bits[offsets[level] + w]
        bits[offsets[level] + w] = old | (np.uint64(1) << np.uint64(v & 63))
        if old != 0:
            return
        v = w


@nb.njit(cache=True)
def bits_clear(bits, offsets, v):
    for level in range(len(offsets) - 1):
        w = v >> 6
        new = bits[offsets[level] + w] & ~(np.uint64(1) << np.uint64(v & 63))
        bits[offsets[level] + w] = new
        if new != 0:
            return
        v = w


@nb.njit(cache=True)
def bits_next(bits, offsets, x):
    """The first set cell at or after x, or -1."""
    levels = len(offsets) - 1
    level = 0
    i = max(x, 0)
    while True:
        w = i >> 6
        if offsets[level] + w >= offsets[level + 1]:
            return -1
        word = bits[offsets[level] + w] & (_ONES << np.uint64(i & 63))
        if word != 0:
            i = (w << 6) | trailing_zeros(word)
            break
        level += 1
        if level == levels:
            return -1
        i = w + 1
    while level > 0:
        level -= 1
        i = (i << 6) | trailing_zeros(bits[offsets[level] + i])
    return i

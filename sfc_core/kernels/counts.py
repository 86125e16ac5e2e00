"""A 64-ary bit tree over waypoint indices, for numba: set a cell, clear it, and find the first
set cell at or after an index, each in one to four word reads.

The several-agent planner keeps A(V, G) - O in one, so an agent finds p = min of it inside its
own segment of the curve (Wakode & Sinha, Algorithm 1 line 5) from the segment's first
index.  A heap cannot answer "the least frontier cell in [lo, hi]" for many segments at once,
and a binary count tree costs 21 levels a write at a million cells; here most writes touch
one word.  Level 0 holds a bit per cell, each level above a bit per non-zero word below."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros as _tz

_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)
trailing_zeros: Any = _tz  # a numba intrinsic (its typing stub wants a typing context)
# The CLI's fast start on small maps runs the kernels as Python (NUMBA_DISABLE_JIT, read by
# numba once, at import), where an intrinsic cannot; callers that pick a numpy path for
# that mode read it here.
INTERPRETED: bool = bool(nb.config.DISABLE_JIT)  # type: ignore[attr-defined]
if INTERPRETED:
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


@nb.njit(cache=True, inline="always")
def bits_first(bits, offsets):
    """The least set cell, or -1: one word read a level, from the top (the single planner's
    p = min(A(V, G) - O))."""
    i = 0
    for level in range(len(offsets) - 2, -1, -1):
        word = bits[offsets[level] + i]
        if word == 0:
            return -1  # only the top word can be 0: each bit above a word says it is not
        i = (i << 6) | trailing_zeros(word)
    return i


def tree_from_mask(mask: np.ndarray) -> np.ndarray:
    """The words of the bit tree (``bit_tree(len(mask))``'s layout) holding the cells of
    ``mask``, by numpy: a frontier rebuilt at once (``resume_from``)."""
    words: list[np.ndarray] = []
    level = np.asarray(mask, np.bool_)
    while True:
        nw = max((len(level) + 63) // 64, 1)
        padded = np.zeros(nw * 64, np.bool_)
        padded[: len(level)] = level
        w = np.packbits(padded, bitorder="little").view("<u8").astype(np.uint64)
        words.append(w)
        if nw == 1:
            return np.concatenate(words)
        level = w != 0


def tree_cells(bits: np.ndarray, n: int) -> np.ndarray:
    """The set cells at level 0, ascending (int32)."""
    level0 = bits[: (max(n, 1) + 63) // 64].astype("<u8").view(np.uint8)
    return np.flatnonzero(np.unpackbits(level0, bitorder="little")[:n]).astype(np.int32)

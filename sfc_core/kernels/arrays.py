"""The arrays the kernels share, grouped by role into NamedTuples that numba passes as one
argument each.  A kernel's entry point (``step.advance``, ``bfs.bfs_visited``, ``bfs.reach``)
reads ``search.parent``, never "the ninth int32 array", so two arrays of the same dtype
cannot be swapped by a call.  Inside the compiled code the hot helpers take the arrays one by
one, by keyword (``route=route, seen=seen``): a tuple read or passed inside the loop costs a
reference count per array each time, measured at a quarter of the loop's speed."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Adjacency(NamedTuple):
    """G in CSR form: the neighbours of v are ``idx[ptr[v]:ptr[v + 1]]``, ascending;
    ``by_direction`` holds the same entries in the order a compass rule reads them (BA*:
    north, south, east, west), or ``idx`` itself for rules that do not."""

    ptr: np.ndarray  # (n + 1,) int32
    idx: np.ndarray  # (2E,) int32
    by_direction: np.ndarray  # (2E,) int32

    @classmethod
    def of(cls, ptr: np.ndarray, idx: np.ndarray,
           by_direction: np.ndarray | None = None) -> Adjacency:
        return cls(ptr, idx, idx if by_direction is None else by_direction)


class Cells(NamedTuple):
    """One run's per-waypoint arrays: the truth it senses, what it knows and its frontier."""

    blocked: np.ndarray  # (n,) bool: the ground truth, read only when a cell is sensed
    visits: np.ndarray  # (n,) int32: visit counts; V is visits > 0
    detected: np.ndarray  # (n,) bool: O
    front: np.ndarray  # uint64 words of a 64-ary bit tree (``counts``): A(V, G) - O exactly
    front_offsets: np.ndarray  # int64: each level's first word in ``front``

    @classmethod
    def empty(cls, blocked: np.ndarray) -> Cells:
        from .counts import bit_tree

        n = len(blocked)
        return cls(blocked, np.zeros(n, np.int32), np.zeros(n, np.bool_), *bit_tree(n))


class Search(NamedTuple):
    """Scratch of the breadth-first searches through V.  ``seen[v] == stamp`` marks what the
    search with that stamp discovered, so nothing is cleared between searches."""

    route: np.ndarray  # (n,) int32: the route found, c excluded
    seen: np.ndarray  # (n,) int32: stamps
    parent: np.ndarray  # (n,) int32: BFS tree parents
    dist: np.ndarray  # (n,) int32: BFS distances from the source
    queue: np.ndarray  # (n,) int32: the BFS queue

    @classmethod
    def empty(cls, n: int) -> Search:
        return cls(np.empty(n, np.int32), np.zeros(n, np.int32), np.empty(n, np.int32),
                   np.empty(n, np.int32), np.empty(n, np.int32))


class Events(NamedTuple):
    """Buffers the loop writes its events into, one entry per event."""

    kind: np.ndarray  # int8 EventKind
    cell: np.ndarray  # int32: the cell moved onto, detected, or finished on
    source: np.ndarray  # int32: where the agent was
    target: np.ndarray  # int32: the target p pursued (-1 at FINISH)

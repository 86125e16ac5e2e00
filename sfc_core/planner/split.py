"""The split of one curve among K agents (issue 11): the index range 0..n-1 cut into K
contiguous segments, agent i owning the i-th in curve order, and each agent's start.

``equal`` cuts K equal index ranges.  ``balanced`` (the default) cuts so that every agent has
the same number of free cells *of the map as drawn* (the equal cut itself when that is within
1 % of it, so that cuts fall where the curve's squares begin): the scenario's map is read
once, before the run, as a prior (as MSTC* reads its map, Tang et al., ICRA 2021).  The
agents still sense every cell on the way as the paper's agent does; the prior only places
the cuts, and a wrong prior costs time (work stealing evens it out), never coverage.

When starts are given, ``balanced`` also weighs each agent's travel: an agent's cost is the
distance from its start to its segment's first free cell (by BFS over the free cells of the
prior) plus the segment's free cells, and the cuts are searched for the least maximum cost
as MSTC* does: a binary search on the bound C, each bound tried by greedy cuts in curve order
(every agent in turn takes as much as keeps its cost within C).  The result is never worse
than the free-cell cut it starts from.

Default starts: each agent at the first free waypoint of its segment that lies in the
largest free area the segment touches (the first free waypoint itself could be a sealed
pocket, and an agent started there does nothing: at iteration 10 with 30 % obstacles one of
eight did, and the team's speed-up fell from 7.5 to 6.6); agent 0 at the scenario's start
when that lies in its segment; no two agents share a start.  A segment
whose free cells are all taken (or that has none) gets the nearest free unused waypoint by
index, which lies outside the segment: that agent starts by walking to its work, or stealing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numba as nb
import numpy as np

from ..grid import CellGraph

__all__ = ["SPLITS", "Split", "segment_costs", "split_curve"]

SPLITS = ("balanced", "equal")


class Split(NamedTuple):
    segments: np.ndarray  # (K, 2) int32, [first, last] inclusive, covering 0..n-1 in order
    starts: np.ndarray  # (K,) int32, agent i's start waypoint


@nb.njit(cache=True)
def _flood(ptr, idx, blocked, source, dist, queue):
    """BFS from ``source`` through free cells: hops into ``dist`` (which holds -1 where not
    yet reached), the cells reached into ``queue``; returns how many."""
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        for e in range(ptr[u], ptr[u + 1]):
            w = idx[e]
            if not blocked[w] and dist[w] < 0:
                dist[w] = dist[u] + 1
                queue[tail] = w
                tail += 1
    return tail


@nb.njit(cache=True)
def _free_areas(ptr, idx, blocked):
    """Each cell's free area (connected through free cells) as a label, and each label's size
    (a blocked cell: label -1): one flood per area."""
    n = len(ptr) - 1
    label = np.full(n, -1, np.int32)
    sizes = np.zeros(n, np.int64)
    dist = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int32)
    areas = 0
    for s in range(n):
        if blocked[s] or label[s] >= 0:
            continue
        reached = _flood(ptr, idx, blocked, s, dist, queue)
        label[queue[:reached]] = areas
        sizes[areas] = reached
        areas += 1
    return label, sizes[:areas]


def _travel(graph: CellGraph, blocked: np.ndarray, source: int) -> np.ndarray:
    """Hops from ``source`` to each cell; 2n (more than any real cost) where unreachable."""
    dist = np.full(graph.n, -1, np.int64)
    _flood(graph.nbr_ptr, graph.nbr_idx, blocked, int(source), dist,
           np.empty(graph.n, np.int32))
    dist[dist < 0] = 2 * graph.n
    return dist


def segment_costs(graph: CellGraph, blocked: np.ndarray, segments: np.ndarray,
                  starts: Sequence[int] | np.ndarray) -> np.ndarray:
    """(K,) int64: each agent's cost on the prior map, travel from its start to its segment's
    first free cell plus the segment's free cells (0 for a segment without free cells)."""
    blocked = np.asarray(blocked, bool)
    free_before = np.concatenate([[0], np.cumsum(~blocked)])
    out = np.zeros(len(segments), np.int64)
    for i, (a, b) in enumerate(np.asarray(segments)):
        count = int(free_before[b + 1] - free_before[a])
        if count:
            first = a + int(np.argmax(~blocked[a:b + 1]))
            out[i] = count + _travel(graph, blocked, int(starts[i]))[first]
    return out


def _check(n: int, free: np.ndarray, k: int, split: str, starts: Sequence[int]) -> None:
    if split not in SPLITS:
        raise ValueError(f"split: {split!r} must be one of {', '.join(SPLITS)}")
    if not 1 <= k <= n:
        raise ValueError(f"agents: {k} must be within 1..{n}")
    if k > int(free.sum()):
        raise ValueError(f"agents: {k} agents but only {int(free.sum())} free cells")
    if len(starts) > k:
        raise ValueError(f"starts: {len(starts)} starts for {k} agents")
    seen: dict[int, int] = {}
    for i, s in enumerate(starts):
        if not 0 <= s < n:
            raise ValueError(f"starts[{i}]: {s} is outside 0..{n - 1}")
        if not free[s]:
            raise ValueError(f"starts[{i}]: waypoint {s} is blocked")
        if s in seen:
            raise ValueError(f"starts[{i}]: waypoint {s} is agent {seen[s]}'s start too")
        seen[s] = i


BALANCE = 0.01  # the equal cut counts as balanced when its free cells are this close


def _balanced_enough(cuts: list[int], free_before: np.ndarray, n: int, total: int,
                     k: int) -> bool:
    """Each segment of ``cuts`` holds the free cells of an equal share, within BALANCE."""
    counts = np.diff(free_before[[0, *cuts, n]])
    return bool(np.abs(counts - total / k).max() <= max(1.0, BALANCE * total / k))


def _cuts_to_segments(cuts: Sequence[int], n: int) -> np.ndarray:
    """Segment i is [cuts[i - 1], cuts[i] - 1], with 0 before the first cut and n after."""
    bounds = np.array([0, *cuts, n], np.int64)
    return np.stack([bounds[:-1], bounds[1:] - 1], axis=1).astype(np.int32)


def _min_max_cuts(n: int, k: int, free_before: np.ndarray, free_idx: np.ndarray,
                  next_free: np.ndarray, travel: list[np.ndarray | None],
                  hi: int) -> list[np.ndarray]:
    """Every cut the binary search on the bound C found feasible, the tightest last."""
    total = int(free_before[n])

    def greedy(bound: int) -> np.ndarray | None:
        a, cuts = 0, []
        for i in range(k - 1):
            last_ok = n - 1 - (k - 1 - i)  # leave one waypoint to each agent after this one
            first = int(next_free[a])
            if first > last_ok:
                b = last_ok
            else:
                d = 0 if travel[i] is None else int(travel[i][first])  # type: ignore[index]
                allowed = bound - d  # free cells within the bound
                if allowed < 1:
                    if first == a:
                        return None
                    b = first - 1  # only the blocked cells before its first free one
                else:
                    rank = int(free_before[a]) + allowed  # the first free cell left out
                    b = int(free_idx[rank]) - 1 if rank < total else n - 1
                    b = min(b, last_ok)
            cuts.append(b + 1)
            a = b + 1
        first = int(next_free[a])
        if first < n:
            d = 0 if travel[k - 1] is None else int(travel[k - 1][first])  # type: ignore[index]
            if d + int(free_before[n] - free_before[a]) > bound:
                return None
        return np.array(cuts, np.int64)

    found = []
    lo = -(-total // k)
    while lo <= hi:
        mid = (lo + hi) // 2
        cuts = greedy(mid)
        if cuts is None:
            lo = mid + 1
        else:
            found.append(cuts)
            hi = mid - 1
    return found


def _default_starts(segments: np.ndarray, free: np.ndarray, free_before: np.ndarray,
                    free_idx: np.ndarray, start: int, given: Sequence[int],
                    area_size: np.ndarray) -> np.ndarray:
    """``area_size``: each cell's free area's size (0 for a blocked cell)."""
    used = {int(s) for s in given}
    out = np.empty(len(segments), np.int32)
    for i, (a, b) in enumerate(segments):
        if i < len(given):
            out[i] = given[i]
            continue
        choice = -1
        if i == 0 and not given and a <= start <= b and free[start]:
            choice = start
        else:
            own = free_idx[free_before[a]:free_before[b + 1]]
            own = own[~np.isin(own, list(used))]
            if len(own):  # the first one in the largest area (argmax: the first of equals)
                choice = int(own[np.argmax(area_size[own])])
        if choice < 0:  # no free unused cell of its own: the nearest one by index
            gap = np.maximum(a - free_idx, 0) + np.maximum(free_idx - b, 0)
            gap[[j for j, v in enumerate(free_idx) if int(v) in used]] = np.iinfo(np.int64).max
            choice = int(free_idx[int(np.argmin(gap))])
        out[i] = choice
        used.add(choice)
    return out


def split_curve(graph: CellGraph, blocked: np.ndarray, k: int, split: str = "balanced",
                start: int = 0, starts: Sequence[int] | None = None) -> Split:
    """Cut the curve 0..n-1 into ``k`` segments and place the agents (module docstring).

    ``blocked`` is the prior map (the scenario's, read once before the run); ``start`` the
    scenario's start, agent 0's when no ``starts`` are given and it lies in segment 0;
    ``starts`` the waypoints of the first len(starts) agents (the rest take defaults).
    ValueError naming the field ("agents: ...", "starts[2]: ...") on bad input."""
    n = graph.n
    blocked = np.asarray(blocked, bool)
    if blocked.shape != (n,):
        raise ValueError(f"blocked: expected {n} cells, got shape {blocked.shape}")
    given = [int(s) for s in (starts or ())]
    free = ~blocked
    _check(n, free, int(k), split, given)
    k = int(k)
    free_before = np.concatenate([[0], np.cumsum(free)]).astype(np.int64)
    free_idx = np.flatnonzero(free)
    total = len(free_idx)
    if split == "equal":
        cuts = [(i * n) // k for i in range(1, k)]
    else:
        cuts = [(i * n) // k for i in range(1, k)]
        # The equal cut falls where the curve's own squares begin; a cut inside a square
        # hands each agent a sliver of its neighbour's, which costs long trips back at the
        # end (iteration 10, 30 %, 8 agents: 3.5x the single agent's planning time against
        # 2.9x).  So it is kept when it is balanced within BALANCE; else segment i begins at
        # the free cell of rank i * total // k.
        if not _balanced_enough(cuts, free_before, n, total, k):
            cuts = [int(free_idx[(i * total) // k]) for i in range(1, k)]
    segments = _cuts_to_segments(cuts, n)
    if split == "balanced" and given and k > 1:
        segments = _rebalanced(graph, blocked, segments, free, free_before, free_idx, given)
    label, sizes = _free_areas(graph.nbr_ptr, graph.nbr_idx, blocked)
    area_size = np.where(label >= 0, sizes[np.maximum(label, 0)], 0)
    return Split(segments, _default_starts(segments, free, free_before, free_idx, int(start),
                                           given, area_size))


def _rebalanced(graph: CellGraph, blocked: np.ndarray, segments: np.ndarray, free: np.ndarray,
                free_before: np.ndarray, free_idx: np.ndarray,
                given: Sequence[int]) -> np.ndarray:
    """The free-cell cut, or the min-max cost cut the search finds when it costs less."""
    n, k = graph.n, len(segments)
    travel: list[np.ndarray | None] = [_travel(graph, blocked, s) for s in given]
    travel += [None] * (k - len(given))  # a default start stands on its segment's first cell
    next_free = np.full(n + 1, n, np.int64)
    next_free[free_idx] = free_idx
    next_free = np.minimum.accumulate(next_free[::-1])[::-1]

    def costs(segs: np.ndarray) -> np.ndarray:
        out = np.zeros(k, np.int64)
        for i, (a, b) in enumerate(segs):
            count = int(free_before[b + 1] - free_before[a])
            if count:
                t = travel[i]
                out[i] = count + (0 if t is None else int(t[next_free[a]]))
        return out

    base = costs(segments)
    best, best_key = segments, (int(base.max()), int(base.sum()))
    for cuts in _min_max_cuts(n, k, free_before, free_idx, next_free, travel, best_key[0]):
        segs = _cuts_to_segments(cuts.tolist(), n)
        c = costs(segs)
        key = (int(c.max()), int(c.sum()))
        if key < best_key:
            best, best_key = segs, key
    return best

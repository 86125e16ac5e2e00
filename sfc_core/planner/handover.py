"""Region-by-region coverage of a mosaic with the paper's handover (Sec. V, Remark under
"Non-Uniform Coverage"):

    "In certain situations, agent is unable to get to the last point of the SFC ... The agent
    ends his journey at point A. ... agent can be moved to a waypoint (B) on the shared edge
    closest to A.  Eventually, moving to the closest waypoint on the next SFC and start using
    the proposed strategy."

Each region is covered with the strategy on its own curve, from where the agent entered it,
in visiting order from the start's region (wrapping round to the regions before it).  At the
end of region i (at A) the agent takes B, the visited cell of region i on the border with the
next region that is nearest to A through visited cells (lowest index on a tie), and C, the
cell of the next region next to B nearest to B's centre; it senses C from B and, if C is
blocked, tries the next pair.  Reaching C, it starts the strategy there; under the min rule
its first targets are that region's lowest-numbered frontier cells, so it works its way to
the region's first waypoint when C connects to it, as the paper asks (an online agent cannot
plan a route to it through cells it has never sensed).  If region i offers no way in, B may
lie in any region covered so far; a region that no visited cell borders is skipped, and a
last pass of Algorithm 1 over the whole mosaic, starting from everything already known,
picks up whatever the region-by-region order could not reach, so the run is complete
(Lemma 1) like the unified one.

``HandoverPlanner`` is a resumable stepper with the interface of ``OnlineEvasionPlanner``:
one global event log in the mosaic's numbering, ``advance``/``step``/``run_to_end``, the state
readable between steps and the ground truth editable between them (``set_blocked``), so the
viewer's timeline can replay it.  The crossing logic is plain Python: a handover is rare and
short, while the per-region coverage and the sweep-up run in the numba planner.  (Wakode &
Sinha, "Online Obstacle evasion with Space-Filling Curves"; Algorithm 1 and Lemma 1 are in
Sec. IV-A.)
"""

from __future__ import annotations

import functools
import time
from collections import deque
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np

from ..grid import CellGraph, graph_for
from ..kernels.arrays import Adjacency, Search
from ..kernels.bfs import bfs_visited
from ..strategies import strategy_code
from .events import EventKind
from .stepper import OnlineEvasionPlanner, Stepper, frontier_mask

if TYPE_CHECKING:  # the planner reads a mosaic's arrays; building one is the map's business
    from ..mosaic import Mosaic


@dataclass(frozen=True)
class Handover:
    region: int  # the region entered
    a: int  # where the coverage of the region before ended (the crossing began there)
    b: int  # the cell on the shared border the agent went to
    c: int  # the first cell of the next region, sensed from b
    t_a: int  # len(log) when the agent was at a, that coverage done
    t_b: int  # len(log) when the agent stood on b, just before sensing c
    t_c: int  # len(log) right after c's VISIT event (the VISIT is log[t_c - 1])


class _Phase(IntEnum):
    REGION = 0  # an inner planner covers one region on its own curve
    CROSS = 1  # walking to B and sensing C, one event per step
    SWEEP = 2  # Algorithm 1 over the whole mosaic from everything known
    DONE = 3


class HandoverPlanner(Stepper):
    """The region-by-region run as a resumable stepper over a mosaic.

    ``blocked`` is the ground truth over the mosaic's waypoints, read only when the agent
    senses a cell; ``start`` is the waypoint the agent starts on; ``strategy`` names the rule
    each region is covered with (the sweep-up always uses the paper's).
    """

    def __init__(self, mosaic: Mosaic, blocked: np.ndarray, start: int = 0,
                 strategy: str = "paper") -> None:
        strategy_code(strategy)  # a bad name fails here, not at the first region's start
        graph = mosaic.graph
        n = graph.n
        super().__init__(graph, blocked, start, strategy)
        self.mosaic = mosaic
        self.handovers: list[Handover] = []
        # len(log) when the closing pass of Algorithm 1 over the whole mosaic began (None
        # before); what it adds are the cells the region-by-region order could not reach.
        self.sweep_from: int | None = None
        self._cur = int(start)
        self._moves = 0
        self._phase = _Phase.REGION
        # The inner planner in progress and the offset of its numbering.
        self._inner: OnlineEvasionPlanner | None = None
        self._lo = 0
        # The crossing in progress: the region entered, the pass (0: B in the region just
        # covered, 1: B anywhere else, 2: no way in), the sorted (b, c) pairs of the pass
        # (None until the pass begins), the pair being tried and the walk left to its b.
        self._prev = int(mosaic.region[start])
        # The regions in the order they are covered: from the start's region on, wrapping
        # round to the first ones, so no region is left to the sweep-up for coming before
        # the start's.
        k, count = self._prev, len(mosaic.regions)
        self._order = [*range(k, count), *range(k)]
        self._into = -1
        self._into_pos = 0  # the position in _order of the region entered, or being crossed to
        self._pass = 0
        self._pairs: list[tuple[int, int]] | None = None
        self._pair_i = 0
        self._pair: tuple[int, int] | None = None
        self._walk: deque[int] = deque()
        self._a = self._t_a = -1
        self._bfs: int | None = None  # the source the search's dist and parent are from
        self._adj = Adjacency.of(graph.nbr_ptr, graph.nbr_idx)
        self._search = Search.empty(n)
        # Per region, the CSR entries (b -> c) that enter it from another region: the only
        # candidates for a handover into it.
        src = graph.sources
        dst = graph.nbr_idx
        entering = mosaic.region[dst] != mosaic.region[src]
        by_region = mosaic.region[dst[entering]]
        order = np.argsort(by_region, kind="stable")
        cut = np.searchsorted(by_region[order], np.arange(len(mosaic.regions) + 1))
        ends = (src[entering][order], dst[entering][order])
        self._entering = [(ends[0][cut[r]:cut[r + 1]], ends[1][cut[r]:cut[r + 1]])
                          for r in range(len(mosaic.regions))]
        self._start_region(self._prev)

    # -- state, as the planner shows it ----------------------------------------------------
    @property
    def current(self) -> int:
        return self._cur

    @property
    def target(self) -> int | None:
        """p: the cell the agent is on its way to sense (C during a crossing)."""
        if self._phase == _Phase.CROSS:
            return None if self._pair is None else self._pair[1]
        if self._phase in (_Phase.REGION, _Phase.SWEEP) and self._inner is not None:
            t = self._inner.target
            return None if t is None else t + self._lo
        return None

    @property
    def route(self) -> list[int]:
        """The cells still to walk, then p, after the current cell; [] without a target."""
        if self._phase == _Phase.CROSS:
            return [] if self._pair is None else [self._cur, *self._walk, self._pair[1]]
        if self._phase in (_Phase.REGION, _Phase.SWEEP) and self._inner is not None:
            return [v + self._lo for v in self._inner.route]
        return []

    @property
    def frontier(self) -> np.ndarray:
        """A(V, G) - O over the whole mosaic, ascending."""
        return np.flatnonzero(frontier_mask(self.graph, self.visited,
                                            self._detected)).astype(np.int32)

    @property
    def finished(self) -> bool:
        return self._phase == _Phase.DONE

    @property
    def moves(self) -> int:
        return self._moves

    # -- driving ---------------------------------------------------------------------------
    def set_blocked(self, blocked: np.ndarray) -> None:
        """Replace the ground truth mid-run (an edit while paused).  What the agent has
        already sensed stays known; the region in progress, the crossings and the regions
        after it all read the new mask when they sense."""
        super().set_blocked(blocked)
        blocked = self._blocked
        if self._inner is not None and not self._inner.finished:
            self._inner.set_blocked(blocked[self._lo:self._lo + self._inner.graph.n])

    def advance(self, max_events: int) -> int:
        """Advance exactly ``max_events`` events, or fewer if the run finishes; return how
        many were emitted."""
        if max_events <= 0 or self.finished:
            return 0
        t0 = time.perf_counter()
        begin = len(self.log)
        self.log.reserve(max_events)
        # Stop right after the last event asked for: the silent transitions that follow
        # (a region's end, a new pass) wait for the next call, so the state at any event
        # count, and what an edit there changes, do not depend on the chunk sizes.
        while (left := max_events - (len(self.log) - begin)) > 0 and not self.finished:
            if self._phase == _Phase.CROSS:
                self._cross_step()
            else:
                self._inner_step(left)
        self.seconds += time.perf_counter() - t0
        return len(self.log) - begin

    # -- the phases ------------------------------------------------------------------------
    def _start_region(self, r: int) -> None:
        lo, hi = int(self.mosaic.offsets[r]), int(self.mosaic.offsets[r + 1])
        reg = self.mosaic.regions[r]
        self._start_inner(graph_for(reg.curve, reg.iteration), lo, hi, self.strategy)
        self._phase = _Phase.REGION
        self._prev = r

    def _start_sweep(self) -> None:
        self.sweep_from = len(self.log)
        self._start_inner(self.graph, 0, self.graph.n, "paper")
        self._phase = _Phase.SWEEP

    def _start_inner(self, graph: CellGraph, lo: int, hi: int, strategy: str) -> None:
        visited = self.visited[lo:hi]
        # Visited cells are never sensed again, and the inner planner refuses a blocked
        # start: an edit that blocks the cell the agent stands on must not stop the run.
        truth = self._blocked[lo:hi] & ~visited
        inner = OnlineEvasionPlanner(graph, truth, self._cur - lo, strategy)
        # What the agent already knows there (a C sensed blocked on the way in) stays known,
        # so it is not sensed a second time.
        inner.resume_from(visited, self._detected[lo:hi])
        self._inner, self._lo = inner, lo

    def _begin_crossing(self, pos: int) -> None:
        """Cross into the region at position ``pos`` of the covering order (the sweep-up
        after the last)."""
        self._inner = None
        self._bfs = None  # V grew since the last search
        if pos >= len(self._order):
            self._start_sweep()
            return
        self._phase = _Phase.CROSS
        self._into_pos = pos
        self._into, self._pass, self._pairs, self._pair = self._order[pos], 0, None, None

    def _inner_step(self, left: int) -> None:
        inner, lo = self._inner, self._lo
        assert inner is not None, "a region or the sweep-up is in progress"
        got = inner.advance(left)
        a, b = len(inner.log) - got, len(inner.log)
        kind, cell = inner.log.kind[a:b], inner.log.cell[a:b]
        src, tgt = inner.log.source[a:b], inner.log.target[a:b]
        if inner.finished and self._phase == _Phase.REGION:
            # The run has one FINISH, the sweep-up's, at the very end.
            kind, cell, src, tgt = kind[:-1], cell[:-1], src[:-1], tgt[:-1]
        k = len(kind)
        if k:
            ek, ec, es, et = self.log.buffers()
            ek[:k] = kind
            ec[:k] = cell + lo
            es[:k] = src + lo
            et[:k] = np.where(tgt >= 0, tgt + lo, tgt)
            self.log.size += k
            moved = kind <= EventKind.VISIT
            np.add.at(self.visit_count, ec[:k][moved], 1)
            self._detected[ec[:k][kind == EventKind.DETECT]] = True
            self._moves += int(moved.sum())
            self._cur = inner.current + lo
        if inner.finished:
            if self._phase == _Phase.SWEEP:
                self._phase = _Phase.DONE
            else:
                # A: where this region's coverage ended, kept through the passes and any
                # region skipped before a way in is found.
                self._a, self._t_a = self._cur, len(self.log)
                self._begin_crossing(self._into_pos + 1)

    def _emit(self, kind: EventKind, cell: int, source: int, target: int) -> None:
        ek, ec, es, et = self.log.buffers()
        ek[0], ec[0], es[0], et[0] = kind, cell, source, target
        self.log.size += 1
        if kind == EventKind.DETECT:
            self._detected[cell] = True
        else:
            self.visit_count[cell] += 1
            self._moves += 1
            self._cur = cell

    def _parents_from(self, source: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances (-1: not reached) and BFS parents from ``source`` through V."""
        if self._bfs != source:
            bfs_visited(self._adj, self.visit_count, source, self._search)
            self._bfs = source
        return self._search.dist, self._search.parent

    def _cross_step(self) -> None:
        """One step of the crossing into ``self._into``: either silent bookkeeping (a pass
        begins, the next pair is chosen, the region is given up) or exactly one event."""
        if self._pairs is None:
            if self._pass == 2:  # no visited cell borders the region: skip it
                self._begin_crossing(self._into_pos + 1)
                return
            self._pairs = self._sorted_pairs()
            self._pair_i = 0
            return
        if self._pair is None:
            while (self._pair_i < len(self._pairs)
                   and self._detected[self._pairs[self._pair_i][1]]):
                self._pair_i += 1
            if self._pair_i == len(self._pairs):
                self._pass += 1
                self._pairs = None
                return
            self._pair = self._pairs[self._pair_i]
            b = self._pair[0]
            self._pair_i += 1
            parent = self._parents_from(self._cur)[1]
            back = []
            while b != self._cur:
                back.append(b)
                b = int(parent[b])
            self._walk = deque(reversed(back))
            return
        b, c = self._pair
        if self._walk:
            self._emit(EventKind.MOVE, self._walk.popleft(), self._cur, c)
            return
        # On B: C is sensed now, from the mask as it is now (an edit while paused counts).
        self._pair = None
        if self._blocked[c]:
            self._emit(EventKind.DETECT, c, b, c)
            return
        t_b = len(self.log)
        self._emit(EventKind.VISIT, c, b, c)
        self.handovers.append(Handover(self._into, self._a, b, c, self._t_a, t_b,
                                       len(self.log)))
        self._bfs = None  # V grew
        self._start_region(self._into)

    def _sorted_pairs(self) -> list[tuple[int, int]]:
        """The (b, c) pairs of this pass, B a visited cell reachable through visited cells,
        C its unvisited, undetected neighbour in the region entered, nearest B first (then
        lowest b, then C nearest B's centre, then lowest c)."""
        region = self.mosaic.region
        dist = self._parents_from(self._cur)[0]
        b, c = self._entering[self._into]
        ok = ((dist[b] >= 0) & ((region[b] == self._prev) == (self._pass == 0))
              & (self.visit_count[c] == 0) & ~self._detected[c])
        b, c = b[ok], c[ok]
        centres = self.graph.centres
        gap = functools.reduce(np.hypot, (centres[c] - centres[b]).T)  # any dimension
        order = np.lexsort((c, gap, b, dist[b]))
        return list(zip(b[order].tolist(), c[order].tolist()))


def plan_handover(mosaic: Mosaic, blocked: np.ndarray, start: int = 0,
                  strategy: str = "paper") -> HandoverPlanner:
    """Run the region-by-region handover to the end and return it, finished."""
    run = HandoverPlanner(mosaic, blocked, start, strategy)
    run.run_to_end()
    return run

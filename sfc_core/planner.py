"""Online obstacle evasion on a space-filling curve: Algorithm 1 of Wakode & Sinha,
"Online Obstacle evasion with Space-Filling Curves" (Sec. IV-A).

    V = visited waypoints, O = detected obstacles, A(V, G) = cells next to V not in V.
    while A(V, G) - O is not empty:
        p = min(A(V, G) - O)                  # the target, by waypoint index
        R = shortest route from c to p        # inner cells all visited: known free
        walk R up to R[-2] and sense p
        if p is blocked: O |= {p}; c = R[-2]  # and choose again
        else:            move onto p; V |= {p}

The planner is a resumable stepper: each ``step()`` advances one move or one detection and
returns it as an ``Event``; ``run_to_end()`` runs the rest in one go.  The state (c, V, O, the
frontier, the target p and the route R) is readable between steps, and the ground truth may be
edited between steps: only cells the agent has not sensed yet can change what it does.

Ties between shortest routes are broken so that every implementation agrees: the cell R[-2]
is the visited neighbour of p nearest to c, lowest waypoint index first, and the route to it
is the BFS tree path that expands neighbours in ascending index order (``routes.py``).

The choice of p is a strategy (``strategies/``): ``paper`` is the rule above; ``nearest`` and
``ba-star`` share everything else.  The frontier is a binary min-heap with lazy deletion
(``heap.py``) and the route a BFS over visited cells from c, all in a numba-compiled loop: in
plain Python the per-step overhead alone would put an iteration-10 run (1M cells) at several
seconds, and no graph library offers an incremental "min frontier + route through known
cells" search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import IntEnum

import numba as nb
import numpy as np

from .grid import CellGraph
from .heap import heap_push
from .routes import route_to_sense
from .strategies import bastar, nearest, paper, strategy_code


class EventKind(IntEnum):
    MOVE = 0  # a step along the route, onto a cell already visited
    VISIT = 1  # p was sensed free and the agent moved onto it: a first visit
    DETECT = 2  # p was sensed blocked from the current cell and joins O
    FINISH = 3  # A(V, G) - O is empty: every reachable waypoint is visited


@dataclass(frozen=True)
class Event:
    index: int  # position in the run's event log
    kind: EventKind
    cell: int  # the cell moved onto, the cell detected, or where the agent finished
    source: int  # where the agent was when it moved or sensed
    target: int  # the target p being pursued (-1 at FINISH)

    def describe(self) -> str:
        if self.kind == EventKind.DETECT:
            return f"from {self.source}: {self.cell} is blocked"
        if self.kind == EventKind.VISIT:
            return f"from {self.source}: {self.cell} is free; moved to {self.cell}"
        if self.kind == EventKind.MOVE:
            return f"{self.source} -> {self.cell} on the route to {self.target}"
        return f"at cell {self.cell}: A(V, G) - O is empty; finished"


# Indices into the planner's int64 scalar state array.
_CUR, _TGT, _RLEN, _RPOS, _HEAP, _STAMP, _DONE, _MOVES, _STRATEGY = range(9)
_NO_TARGET = -1


@nb.njit(cache=True, inline="always")
def _select(strategy, ptr, idx, dptr, didx, visits, detected, heap, size, c, route, seen,
            stamp, parent, dist, queue):
    """The rules other than the paper's (which ``_advance`` runs inline)."""
    if strategy == 1:
        return nearest.select(ptr, idx, dptr, didx, visits, detected, heap, size, c, route,
                              seen, stamp, parent, dist, queue)
    return bastar.select(ptr, idx, dptr, didx, visits, detected, heap, size, c, route, seen,
                         stamp, parent, dist, queue)


@nb.njit(cache=True)
def _advance(ptr, idx, didx, blocked, visits, detected, queued, heap, route, seen, parent,
             dist, queue, st, max_events, ev_kind, ev_cell, ev_src, ev_tgt):
    """Run until ``max_events`` events are emitted or the run finishes; return the count."""
    n_ev = 0
    while n_ev < max_events and st[_DONE] == 0:
        c = st[_CUR]
        if st[_TGT] == _NO_TARGET:
            st[_STAMP] += 1
            if st[_STRATEGY] == 0:
                # The paper's rule, unrolled here: it is the hot path, and an inlined call
                # costs a reference count per array argument on every step.
                size = paper.lowest_open(heap, st[_HEAP], visits, detected)
                p = heap[0] if size > 0 else -1
                rlen = 0 if p < 0 else route_to_sense(ptr, idx, visits, c, p, route, seen,
                                                      st[_STAMP], parent, dist, queue)
            else:
                p, rlen, size = _select(st[_STRATEGY], ptr, idx, ptr, didx, visits, detected,
                                        heap, st[_HEAP], c, route, seen, st[_STAMP], parent,
                                        dist, queue)
            st[_HEAP] = size
            if p < 0:
                st[_DONE] = 1
                ev_kind[n_ev] = 3
                ev_cell[n_ev] = c
                ev_src[n_ev] = c
                ev_tgt[n_ev] = -1
                n_ev += 1
                break
            st[_TGT] = p
            st[_RLEN] = rlen
            st[_RPOS] = 0
        p = st[_TGT]
        if st[_RPOS] < st[_RLEN]:
            nxt = route[st[_RPOS]]
            st[_RPOS] += 1
            visits[nxt] += 1
            st[_CUR] = nxt
            st[_MOVES] += 1
            ev_kind[n_ev] = 0
            ev_cell[n_ev] = nxt
        elif blocked[p]:
            detected[p] = True
            st[_TGT] = _NO_TARGET
            ev_kind[n_ev] = 2
            ev_cell[n_ev] = p
        else:
            visits[p] += 1
            st[_CUR] = p
            st[_MOVES] += 1
            st[_TGT] = _NO_TARGET
            size = st[_HEAP]
            for k in range(ptr[p], ptr[p + 1]):
                w = idx[k]
                if not queued[w] and visits[w] == 0 and not detected[w]:
                    queued[w] = True
                    size = heap_push(heap, size, w)
            st[_HEAP] = size
            ev_kind[n_ev] = 1
            ev_cell[n_ev] = p
        ev_src[n_ev] = c
        ev_tgt[n_ev] = p
        n_ev += 1
    return n_ev


class EventLog:
    """The run's events as growing parallel numpy arrays (kind, cell, source, target)."""

    def __init__(self, capacity: int = 1024) -> None:
        self.size = 0
        self._kind = np.empty(capacity, np.int8)
        self._cell = np.empty(capacity, np.int32)
        self._src = np.empty(capacity, np.int32)
        self._tgt = np.empty(capacity, np.int32)

    def reserve(self, extra: int) -> None:
        need = self.size + extra
        if need <= len(self._kind):
            return
        cap = max(need, 2 * len(self._kind))
        for name in ("_kind", "_cell", "_src", "_tgt"):
            old = getattr(self, name)
            new = np.empty(cap, old.dtype)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)

    def buffers(self):
        s = self.size
        return self._kind[s:], self._cell[s:], self._src[s:], self._tgt[s:]

    @property
    def kind(self) -> np.ndarray:
        return self._kind[: self.size]

    @property
    def cell(self) -> np.ndarray:
        return self._cell[: self.size]

    @property
    def source(self) -> np.ndarray:
        return self._src[: self.size]

    @property
    def target(self) -> np.ndarray:
        return self._tgt[: self.size]

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, i: int) -> Event:
        if i < 0:
            i += self.size
        if not 0 <= i < self.size:
            raise IndexError(i)
        return Event(i, EventKind(int(self._kind[i])), int(self._cell[i]), int(self._src[i]),
                     int(self._tgt[i]))


_compiled = False


def _warm_up() -> None:
    """Compile (or load from numba's cache) the hot loop once, outside any timed region, so
    the planner's wall time measures planning only."""
    global _compiled
    if not _compiled:
        _compiled = True
        ptr = np.array([0, 1, 2], np.int32)
        idx = np.array([1, 0], np.int32)
        for code in range(3):
            st = np.zeros(9, np.int64)
            st[_TGT] = _NO_TARGET
            st[_STRATEGY] = code
            z = [np.zeros(2, np.int32) for _ in range(7)]
            b = [np.zeros(2, np.bool_) for _ in range(3)]
            ev = [np.zeros(4, np.int8)] + [np.zeros(4, np.int32) for _ in range(3)]
            z[0][0] = 1
            _advance(ptr, idx, idx, b[0], z[0], b[1], b[2], z[1], z[2], z[3], z[4], z[5], z[6],
                     st, 4, *ev)


class Stepper:
    """What every planner's state and event log give, for a planner with ``log``,
    ``start``, ``visit_count``, ``_detected``, ``_blocked``, ``finished`` and
    ``advance(max_events)`` (this one, and ``handover.HandoverPlanner``)."""

    log: EventLog
    start: int
    visit_count: np.ndarray
    _detected: np.ndarray
    _blocked: np.ndarray

    @property
    def visited(self) -> np.ndarray:
        """V as a boolean mask."""
        return self.visit_count > 0

    @property
    def detected(self) -> np.ndarray:
        """O as a boolean mask."""
        return self._detected.copy()

    @property
    def blocked(self) -> np.ndarray:
        """The ground truth the agent senses (a copy)."""
        return self._blocked.copy()

    @property
    def finished(self) -> bool:
        raise NotImplementedError

    def advance(self, max_events: int) -> int:
        raise NotImplementedError

    def step(self) -> Event | None:
        """One move or one detection (or the final FINISH); None once finished."""
        return self.log[-1] if self.advance(1) else None

    def run_to_end(self, chunk: int = 1 << 16) -> None:
        while not self.finished:
            self.advance(min(chunk, max(1024, 2 * len(self.log))))

    # -- results ---------------------------------------------------------------------------
    @property
    def path(self) -> np.ndarray:
        """The waypoints the agent occupies, in order, start first, revisits included."""
        moved = self.log.kind <= EventKind.VISIT
        return np.concatenate([[self.start], self.log.cell[moved]]).astype(np.int32)

    @property
    def first_visits(self) -> np.ndarray:
        new = self.log.kind == EventKind.VISIT
        return np.concatenate([[self.start], self.log.cell[new]]).astype(np.int32)

    @property
    def detections(self) -> np.ndarray:
        """(k, 2): each detected cell, in sensing order, and the cell it was sensed from."""
        det = self.log.kind == EventKind.DETECT
        return np.stack([self.log.cell[det], self.log.source[det]], axis=1)



def checked_truth(n: int, blocked: np.ndarray, start: int) -> np.ndarray:
    """``blocked`` as a bool array over n waypoints, after the checks every planner makes
    on its inputs (ValueError naming the field)."""
    if not 0 <= start < n:
        raise ValueError(f"start: {start} is outside 0..{n - 1}")
    blocked = np.asarray(blocked, dtype=bool)
    if blocked.shape != (n,):
        raise ValueError(f"blocked: expected {n} cells, got shape {blocked.shape}")
    if blocked[start]:
        raise ValueError(f"start: waypoint {start} is blocked")
    return blocked


class OnlineEvasionPlanner(Stepper):
    """Algorithm 1 as a resumable stepper over any CellGraph.

    ``blocked`` is the ground truth, read only when the agent senses a cell; ``start`` is the
    waypoint index the agent starts on; ``strategy`` names the next-waypoint rule (``paper``,
    ``nearest`` or ``ba-star``).
    """

    def __init__(self, graph: CellGraph, blocked: np.ndarray, start: int = 0,
                 strategy: str = "paper") -> None:
        code = strategy_code(strategy)
        _warm_up()
        n = graph.n
        blocked = checked_truth(n, blocked, start)
        self.graph = graph
        self.start = int(start)
        self.strategy = strategy
        self._ptr = graph.nbr_ptr
        self._idx = graph.nbr_idx
        self._didx = graph.nbr_idx_by_direction if code == 2 else graph.nbr_idx
        self._blocked = blocked.copy()
        self.visit_count = np.zeros(n, np.int32)
        self._detected = np.zeros(n, np.bool_)
        self._queued = np.zeros(n, np.bool_)
        self._heap = np.empty(n, np.int32)
        self._route = np.empty(n, np.int32)
        self._seen = np.zeros(n, np.int32)
        self._parent = np.empty(n, np.int32)
        self._dist = np.empty(n, np.int32)
        self._queue = np.empty(n, np.int32)
        self._st = np.zeros(9, np.int64)
        self._st[_STRATEGY] = code
        self._st[_CUR] = start
        self._st[_TGT] = _NO_TARGET
        self.log = EventLog()
        self.seconds = 0.0  # wall time spent inside the planner
        self.visit_count[start] = 1
        self._queued[start] = True
        size = 0
        for w in graph.neighbours(start):
            self._queued[w] = True
            size = heap_push(self._heap, size, np.int32(w))
        self._st[_HEAP] = size

    def resume_from(self, visited: np.ndarray, detected: np.ndarray) -> None:
        """Start from what an earlier run already knows: V and O as masks (the agent is on
        ``start``, which must be in V).  Used to finish a region-by-region run on the whole
        graph; must be called before the first step."""
        visited = np.asarray(visited, dtype=bool)
        detected = np.asarray(detected, dtype=bool)
        if len(self.log) or not visited[self.start]:
            raise ValueError("resume_from: call it before stepping, with the start in V")
        self.visit_count[visited] = np.maximum(self.visit_count[visited], 1)
        self._detected[:] = detected
        # A(V, G) - O: every unvisited, undetected neighbour of V.
        src = np.repeat(np.arange(self.graph.n), np.diff(self._ptr))
        front = np.zeros(self.graph.n, dtype=bool)
        front[self._idx[visited[src]]] = True
        front &= ~visited & ~detected
        cells = np.flatnonzero(front).astype(np.int32)  # ascending: already a valid heap
        self._queued[:] = visited | front
        self._heap[: len(cells)] = cells
        self._st[_HEAP] = len(cells)

    # -- state, in the paper's words -------------------------------------------------------
    @property
    def current(self) -> int:
        """c: the cell the agent is on."""
        return int(self._st[_CUR])

    @property
    def target(self) -> int | None:
        """p, while the agent is on its way to sense it."""
        t = int(self._st[_TGT])
        return None if t == _NO_TARGET else t

    @property
    def route(self) -> list[int]:
        """The rest of R: the cells still to walk, then p."""
        if self.target is None:
            return []
        rest = self._route[self._st[_RPOS] : self._st[_RLEN]].tolist()
        return [self.current, *rest, self.target]

    @property
    def frontier(self) -> np.ndarray:
        """A(V, G) - O, ascending."""
        cand = self._heap[: self._st[_HEAP]]
        keep = (self.visit_count[cand] == 0) & ~self._detected[cand]
        return np.sort(cand[keep])

    @property
    def finished(self) -> bool:
        return bool(self._st[_DONE])

    @property
    def moves(self) -> int:
        return int(self._st[_MOVES])

    # -- driving ---------------------------------------------------------------------------
    def set_blocked(self, blocked: np.ndarray) -> None:
        """Replace the ground truth mid-run (an edit while paused).  What the agent has
        already sensed stays known: visited cells stay free to it and O stays blocked."""
        blocked = np.asarray(blocked, dtype=bool)
        if blocked.shape != self._blocked.shape:
            raise ValueError(f"blocked: expected {len(self._blocked)} cells")
        self._blocked[:] = blocked

    def advance(self, max_events: int) -> int:
        """Advance up to ``max_events`` events; return how many were emitted."""
        if max_events <= 0 or self.finished:
            return 0
        self.log.reserve(max_events)
        t0 = time.perf_counter()
        got = _advance(self._ptr, self._idx, self._didx, self._blocked, self.visit_count,
                       self._detected, self._queued, self._heap, self._route, self._seen,
                       self._parent, self._dist, self._queue, self._st, max_events,
                       *self.log.buffers())
        self.seconds += time.perf_counter() - t0
        self.log.size += got
        return got


def plan(graph: CellGraph, blocked: np.ndarray, start: int = 0,
         strategy: str = "paper") -> OnlineEvasionPlanner:
    """Run the planner to the end and return it, finished."""
    planner = OnlineEvasionPlanner(graph, blocked, start, strategy)
    planner.run_to_end()
    return planner

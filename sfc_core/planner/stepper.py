"""Online obstacle evasion on a space-filling curve: Algorithm 1 of Wakode & Sinha,
"Online Obstacle evasion with Space-Filling Curves" (Sec. IV-A), as a resumable stepper.

    V = visited waypoints, O = detected obstacles, A(V, G) = cells next to V not in V.
    while A(V, G) - O is not empty:
        p = min(A(V, G) - O)                  # the target, by waypoint index
        R = shortest route from c to p        # inner cells all visited: known free
        walk R up to R[-2] and sense p
        if p is blocked: O |= {p}; c = R[-2]  # and choose again
        else:            move onto p; V |= {p}

Each ``step()`` advances one move or one detection and returns it as an ``Event``;
``run_to_end()`` runs the rest in one go.  The state (c, V, O, the frontier, the target p and
the route R) is readable between steps, and the ground truth may be edited between steps:
only cells the agent has not sensed yet can change what it does.  The loop ends when
A(V, G) - O is empty, with every free cell connected to the start visited (Lemma 1).

Ties between shortest routes are broken so that every implementation agrees: the cell R[-2]
is the visited neighbour of p nearest to c, lowest waypoint index first, and the route to it
is the BFS tree path that expands neighbours in ascending index order (``kernels.bfs``).

The choice of p is a strategy (``sfc_core.strategies``): ``paper`` is the rule above;
``nearest`` and ``ba-star`` share everything else.  The frontier is a bit tree with
find-first-set and the route a BFS over visited cells from c, all in the numba-compiled loop
``kernels.step.advance``.
"""

from __future__ import annotations

import time

import numpy as np

from ..grid import CellGraph
from ..kernels.arrays import Adjacency, Cells, Search
from ..kernels.codes import NO_TARGET, SLOTS, EventKind, Slot, Strategy
from ..kernels.counts import INTERPRETED, bit_tree, bits_set, tree_cells, tree_from_mask
from ..kernels.lattice import CLOSED, VISITED, lattice_for, no_lattice
from ..kernels.near_lattice import compass_fits
from ..kernels.step import advance
from ..kernels.step_near import advance_near
from ..strategies import strategy_code
from .events import Event, EventLog

_compiled = False


def _warm_up() -> None:
    """Compile (or load from numba's cache) the hot loop once, outside any timed region, so
    the planner's wall time measures planning only."""
    global _compiled
    if not _compiled:
        _compiled = True
        ptr = np.array([0, 1, 2], np.int32)
        idx = np.array([1, 0], np.int32)
        for code in Strategy:
            state = np.zeros(SLOTS, np.int64)
            state[Slot.TARGET] = NO_TARGET
            state[Slot.STRATEGY] = code
            cells = Cells.empty(np.zeros(2, np.bool_))
            cells.visits[0] = 1
            log = EventLog(4)
            loop = advance if code == Strategy.PAPER else advance_near
            loop(Adjacency.of(ptr, idx), cells, Search.empty(2), no_lattice(), state, 4,
                 log.buffers())


def frontier_mask(graph: CellGraph, visited: np.ndarray, detected: np.ndarray) -> np.ndarray:
    """A(V, G) - O from masks of V and O: every unvisited, undetected neighbour of V."""
    front = np.zeros(graph.n, dtype=bool)
    front[graph.nbr_idx[visited[graph.sources]]] = True
    front &= ~visited
    front &= ~detected
    return front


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


class Stepper:
    """What every planner's state and event log give: V, O, the truth, the path and the
    detections, stepping and running to the end.  A subclass (this module's planner, and
    ``handover.HandoverPlanner``) adds ``finished``, ``advance(max_events)`` and c, p, R and
    A(V, G) - O as it keeps them."""

    def __init__(self, graph: CellGraph, blocked: np.ndarray, start: int,
                 strategy: str) -> None:
        n = graph.n
        blocked = checked_truth(n, blocked, start)
        self.graph = graph
        self.start = int(start)
        self.strategy = strategy
        self._blocked = blocked.copy()  # the truth, read when a cell is sensed
        self.visit_count = np.zeros(n, np.int32)
        self.visit_count[start] = 1
        self._detected = np.zeros(n, np.bool_)
        self.log = EventLog()
        self.seconds = 0.0  # wall time spent inside advance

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

    def set_blocked(self, blocked: np.ndarray) -> None:
        """Replace the ground truth mid-run (an edit while paused).  What the agent has
        already sensed stays known: visited cells stay free to it and O stays blocked."""
        blocked = np.asarray(blocked, dtype=bool)
        if blocked.shape != self._blocked.shape:
            raise ValueError(f"blocked: expected {len(self._blocked)} cells, got shape "
                             f"{blocked.shape}")
        self._blocked[:] = blocked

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
        super().__init__(graph, blocked, start, strategy)
        self._adj = Adjacency.of(graph.nbr_ptr, graph.nbr_idx,
                                 graph.nbr_idx_by_direction if code == Strategy.BA_STAR
                                 else None)
        self._cells = Cells(self._blocked, self.visit_count, self._detected,
                            *bit_tree(graph.n))
        self._search = Search.empty(graph.n)
        # The searches run row-major on a full 2D lattice (``kernels.lattice``,
        # ``kernels.near_lattice``); interpreted (a small map's fast start), the CSR's
        # searches cost nothing to set up.
        codes = None if INTERPRETED else graph.lattice_codes
        if codes is not None and code == Strategy.BA_STAR and not compass_fits(
                graph.nbr_ptr, graph.nbr_idx_by_direction, codes[0], codes[1], codes[3]):
            codes = None
        self._lattice = lattice_for(codes, self.visit_count)
        # the paper's loop carries none of the other rules' code (``kernels.step_near``);
        # which one is a flag, not the compiled function: a deepcopy (Run to end's detached
        # planner) reduced numba's dispatcher, which sets its uuid on first use without a
        # lock, and two class sessions' first Run to end at once raised AssertionError
        self._near = code != Strategy.PAPER
        self._state = np.zeros(SLOTS, np.int64)
        self._state[Slot.STRATEGY] = code
        self._state[Slot.CURRENT] = start
        self._state[Slot.TARGET] = NO_TARGET
        for w in graph.neighbours(start):
            bits_set(self._cells.front, self._cells.front_offsets, int(w))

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
        self._cells.front[:] = tree_from_mask(frontier_mask(self.graph, visited, detected))
        lat = self._lattice
        if lat.width:
            lat.cell[lat.rm_of[self.visit_count > 0]] |= VISITED
            lat.cell[lat.rm_of[self._detected]] |= CLOSED

    # -- state, in the paper's words -------------------------------------------------------
    @property
    def current(self) -> int:
        """c: the cell the agent is on."""
        return int(self._state[Slot.CURRENT])

    @property
    def target(self) -> int | None:
        """p, while the agent is on its way to sense it."""
        t = int(self._state[Slot.TARGET])
        return None if t == NO_TARGET else t

    @property
    def route(self) -> list[int]:
        """The rest of R: the cells still to walk, then p."""
        if self.target is None:
            return []
        st = self._state
        rest = self._search.route[st[Slot.ROUTE_POS] : st[Slot.ROUTE_LEN]].tolist()
        return [self.current, *rest, self.target]

    @property
    def frontier(self) -> np.ndarray:
        """A(V, G) - O, ascending (read off the bit tree, which holds it exactly)."""
        return tree_cells(self._cells.front, self.graph.n)

    @property
    def finished(self) -> bool:
        return bool(self._state[Slot.DONE])

    @property
    def moves(self) -> int:
        return int(self._state[Slot.MOVES])

    # -- driving ---------------------------------------------------------------------------
    def advance(self, max_events: int) -> int:
        """Advance up to ``max_events`` events; return how many were emitted."""
        if max_events <= 0 or self.finished:
            return 0
        self.log.reserve(max_events)
        t0 = time.perf_counter()
        loop = advance_near if self._near else advance
        got = loop(self._adj, self._cells, self._search, self._lattice, self._state,
                   max_events, self.log.buffers())
        self.seconds += time.perf_counter() - t0
        self.log.size += got
        return got


def plan(graph: CellGraph, blocked: np.ndarray, start: int = 0,
         strategy: str = "paper") -> OnlineEvasionPlanner:
    """Run the planner to the end and return it, finished."""
    planner = OnlineEvasionPlanner(graph, blocked, start, strategy)
    planner.run_to_end()
    return planner

"""Several agents on one curve, one map and one clock: Algorithm 1 of Wakode & Sinha,
"Online Obstacle evasion with Space-Filling Curves" (Sec. IV-A), run by K agents at once,
the multi-agent coverage their Sec. VI names as future work (after Spires & Goldsmith,
"Exhaustive geographic search with mobile robots along space-filling curves", 1998).

    The curve's index range 0..N-1 is cut into K segments, one per agent (``split``).
    V and O are shared: the agents tell each other what they visit and sense.
    Each clock step, every living agent that is not finished:
        if it has no target:  p = min(A(V, G) - O) in its own segment, among the cells
                              it can reach through V; none: it steals part of the segment
                              with the most unknown cells left (split at the midpoint of
                              that rest); none either: it waits, or it is finished
        at the cell before p: it senses p (no time passes); blocked: O |= {p}, choose again
        it moves one cell along R (through visited cells), or onto p, or waits

Lemma 1 holds for the union: an agent is finished only when the part of V it stands in has
no frontier left, which is then the whole free component it started in; so when the run
ends, every free cell reachable from a living agent's start is visited.  No two agents stand
on one cell at a step or swap cells in a step; blocks are settled as in TSWAP (see
``kernels.agents``), so the run never deadlocks.  A failed agent stops at its failure step
and is taken off the map; its segment is left for the living to take.

With K = 1 the run is exactly ``OnlineEvasionPlanner``'s: the same path and events.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..grid import CellGraph
from ..kernels.agents import (
    AGENT_COLUMNS, BLOCK, EVENT_COLUMNS, TEAM_SLOTS, AgentStatus, Changes, Col, Ev, Known,
    WHEEL, Lattice, Seg, Team, advance_team, mark_visited, walk_boxes, walk_place,
)
from ..kernels.arrays import Search
from ..kernels.clock import advance_clock
from ..kernels.astar import step_axes
from ..kernels.codes import EventKind
from ..kernels.counts import INTERPRETED, bit_tree
from ..kernels.lattice import astar_scratch, lattice_for, no_lattice
from .stepper import checked_truth

__all__ = ["AgentStatus", "MultiAgentPlanner", "TeamLog", "plan_agents"]

_compiled = False


def _warm_up() -> None:
    """Compile (or load from numba's cache) the team loop once, on four cells, so the
    planner's ``seconds`` measure planning only."""
    global _compiled
    if not _compiled:
        _compiled = True
        from ..grid import graph_for

        from types import SimpleNamespace

        tiny = graph_for("hilbert", 1)
        MultiAgentPlanner(tiny, np.zeros(4, bool), [0, 3], [(0, 1), (2, 3)]).run_to_end()
        # and the one-agent loop of a map with a clock: cell 3 blocked from a step never run
        late = SimpleNamespace(
            span_ptr=np.array([0, 0, 0, 0, 1]), span_from=np.array([1 << 40]),
            span_until=np.array([1 << 41]), walk_ptr=np.zeros(1, np.int32),
            walk_cells=np.zeros(0, np.int32), walk_start=np.zeros(0, np.int64),
            walk_loop=np.zeros(0, bool))
        MultiAgentPlanner(tiny, np.zeros(4, bool), [0], [(0, 3)], schedule=late).run_to_end()


class TeamLog:
    """The shared event log: columns ``time``, ``agent``, ``kind``, ``cell``, ``source``
    and ``target`` (kind is an ``EventKind``; a move's time is the step it ends)."""

    def __init__(self, capacity: int = 1024) -> None:
        self.size = 0
        self._table = np.empty((capacity, EVENT_COLUMNS), np.int32)

    def reserve(self, extra: int) -> None:
        need = self.size + extra
        if need > len(self._table):
            grown = np.empty((max(need, 2 * len(self._table)), EVENT_COLUMNS), np.int32)
            grown[: self.size] = self._table[: self.size]
            self._table = grown

    def buffers(self) -> np.ndarray:
        return self._table

    def __len__(self) -> int:
        return self.size

    def _column(self, col: Ev) -> np.ndarray:
        return self._table[: self.size, col]

    time = property(lambda self: self._column(Ev.TIME))
    agent = property(lambda self: self._column(Ev.AGENT))
    kind = property(lambda self: self._column(Ev.KIND).astype(np.int8))
    cell = property(lambda self: self._column(Ev.CELL))
    source = property(lambda self: self._column(Ev.SOURCE))
    target = property(lambda self: self._column(Ev.TARGET))


def _checked_segments(n: int, k: int, segments) -> np.ndarray:
    segs = np.asarray(segments, dtype=np.int64).reshape(-1, 2) if len(segments) else \
        np.zeros((0, 2), np.int64)
    if len(segs) != k:
        raise ValueError(f"segments: expected {k}, one per agent, got {len(segs)}")
    if segs[0, 0] != 0 or segs[-1, 1] != n - 1 or np.any(segs[1:, 0] != segs[:-1, 1] + 1) \
            or np.any(segs[:, 1] < segs[:, 0]):
        raise ValueError(f"segments: must cut 0..{n - 1} into {k} ranges in order, "
                         f"got {segs.tolist()}")
    return segs.astype(np.int32)


class MultiAgentPlanner:
    """K agents running Algorithm 1 on one graph and one clock, as a resumable stepper.

    ``blocked`` is the truth, read only when a cell is sensed; ``starts`` the agents'
    cells (waypoint indices, distinct, free); ``segments`` each agent's [first, last]
    index range at the start, cutting 0..N-1 in order; ``failures`` maps an agent to the
    step it fails at.

    ``schedule`` (``sfc_core.map.dynamic.Schedule``) makes the truth a function of time:
    cells blocked for spans of steps and movers walking (they yield to agents).  Then every
    cell is sensed before it is stepped onto: a blocked route cell is waited on for
    ``patience`` steps, then routed round; a detected cell goes back into the frontier after
    ``retry`` steps (default 4 x the grid's side), or when nothing else is left, at most
    ``retries`` times.  Without a schedule the run is exactly the static one."""

    strategy = "paper"
    # One agent on a map with a clock runs its own loop (``kernels.clock``, the same steps);
    # False: always the team loop (the oracle of tests/core/test_clock_loop.py, and the
    # benchmarks' "before").
    clock_loop = True

    def __init__(self, graph: CellGraph, blocked: np.ndarray, starts: Sequence[int],
                 segments: np.ndarray | Sequence[tuple[int, int]],
                 failures: Mapping[int, int] | None = None, *, schedule: Any = None,
                 patience: int = 3, retry: int | None = None, retries: int = 3) -> None:
        _warm_up()
        n = graph.n
        k = len(starts)
        if not 1 <= k <= n:
            raise ValueError(f"agents: {k} must be 1..{n}")
        self.starts = np.asarray(starts, dtype=np.int32)
        for s in self.starts:
            blocked = checked_truth(n, blocked, int(s))
        if len(set(self.starts.tolist())) != k:
            raise ValueError("starts: two agents on one start")
        self.initial_segments = _checked_segments(n, k, segments)
        self.graph, self.k = graph, k
        self._ptr, self._idx = graph.nbr_ptr, graph.nbr_idx
        bits, levels = bit_tree(n)
        self._known = Known(
            blocked=blocked.copy(), visits=np.zeros(n, np.int32),
            detected=np.zeros(n, np.bool_), frontier=bits, levels=levels, again=bit_tree(n)[0],
            unknown=np.bincount(np.arange(n) // BLOCK).astype(np.int32),
            part=np.arange(n, dtype=np.int32),
            part_size=np.ones(n, np.int32),
            open_pairs=np.zeros(n, np.int32), occupant=np.full(n, -1, np.int32),
            claimed=np.full(n, -1, np.int64), movers_on=np.zeros(n, np.int32))
        fail_at = np.full(k, -1, np.int64)
        for agent, t in (failures or {}).items():
            if not 0 <= agent < k:
                raise ValueError(f"fail: agent {agent} is outside 0..{k - 1}")
            if t < 0:
                raise ValueError(f"fail: step {t} for agent {agent} is negative")
            fail_at[agent] = t
        team = np.zeros((k, AGENT_COLUMNS), np.int64)
        team[:, Col.CELL] = self.starts
        team[:, Col.TARGET] = -1
        team[:, Col.SEGMENT] = np.arange(k)
        team[:, Col.FAIL_AT] = fail_at
        team[:, Col.FINISHED_AT] = -1
        team[:, Col.FAILED_AT] = -1
        self._team = team
        self._routes = np.empty((k, min(n, 256)), np.int32)
        self._stack = np.zeros(k + 1, np.int64)
        rows = 4 * k + 8  # enough: at most one row nobody holds between two held ones
        segs = np.full((rows, 4), -1, np.int64)
        segs[:k, Seg.FIRST] = self.initial_segments[:, 0]
        segs[:k, Seg.LAST] = self.initial_segments[:, 1]
        segs[:k, Seg.OWNER] = np.arange(k)
        self._segs = segs
        self._search = Search.empty(n)
        if k > 1 and graph.areas is not None:
            raise ValueError("agents: several agents run on one curve's lattice, not on a "
                             "mosaic")
        xy = graph.cells.astype(np.int32)
        scratch = n  # A*'s buckets: a team's routes, and any re-route round a blocked cell
        zs = xy[:, 2].copy() if graph.dim == 3 else np.zeros(n, np.int32)  # A* on voxels
        nothing = no_lattice()
        self._lattice = Lattice(xy[:, 0].copy(), xy[:, 1].copy(), zs, np.zeros(n, np.int32),
                                np.empty(scratch, np.int32), np.empty(scratch, np.int32),
                                step_axes(self._ptr, self._idx, xy[:, 0], xy[:, 1], zs),
                                nothing, nothing.sab, nothing.lab, nothing.lab)
        self._state = np.zeros(TEAM_SLOTS, np.int64)
        self._state[Team.RANGES] = k
        for i, s in enumerate(self.starts):
            self._known.visits[s] = 1
            self._known.occupant[s] = i
            kn = self._known
            mark_visited(int(s), self._ptr, self._idx, kn.visits, kn.detected, kn.frontier,
                         kn.levels, kn.again,
                         kn.unknown, kn.part, kn.part_size, kn.open_pairs)
        if not INTERPRETED and graph.lattice_codes is not None:
            # routes searched row-major on a full 2D lattice (``kernels.lattice``): the same
            grid = lattice_for(graph.lattice_codes, self._known.visits)  # routes, faster
            self._lattice = self._lattice._replace(grid=grid, **dict(zip(
                ("asd", "rm_now", "rm_later"), astar_scratch(grid), strict=True)))
        deg = np.diff(self._ptr)
        self._room = k * (3 * int(deg.max(initial=0)) + 5)  # (sensing around: 2 a cell)
        self._positions = np.empty((1024, k), np.int32)
        self._positions[0] = self.starts
        self._changes = self._changes_of(schedule, n, self._lattice)
        movers = len(self._changes.walk_start)
        dynamic = movers > 0 or int(self._changes.span_ptr[-1]) > 0
        if dynamic and (patience < 0 or retries < 0 or (retry is not None and retry < 1)):
            raise ValueError(f"patience, retry, retries: {patience}, {retry}, {retries} must be "
                             ">= 0, >= 1 and >= 0")
        if dynamic:  # bounded by what a run can use (the scenario checks it the same way)
            from ..map.dynamic import check_timing

            check_timing(patience, retry, retries, round(n ** 0.5))
        self._state[Team.DYNAMIC] = int(dynamic)
        self._state[Team.MOVERS] = movers  # on the timing wheel
        self._state[Team.PATIENCE] = patience
        self._state[Team.RETRY] = retry if retry is not None else 4 * max(1, round(n ** 0.5))
        self._state[Team.RETRIES] = retries
        # the movers' waits for agents, (step, mover) rows: with the walks, where each was
        self._mover_waits = np.zeros((max(64, 4 * movers), 2), np.int64)
        self._mover_table = np.zeros((0, movers), np.int32)
        ch = self._changes
        for j in np.flatnonzero((ch.walk_start == 0) & (np.diff(ch.walk_ptr) > 0)):
            first = int(ch.walk_cells[ch.walk_ptr[j]])
            if self._known.occupant[first] < 0:  # else it yields, and appears later
                ch.mover_cell[j] = first
                self._known.movers_on[first] += 1
            else:
                ch.mover_delay[j] = 1
                self._log_mover_wait(-1, int(j))
        self.log = TeamLog()
        self.seconds = 0.0

    @staticmethod
    def _changes_of(schedule: Any, n: int, lattice: Lattice) -> Changes:
        if schedule is None:
            ptr = np.zeros(n + 1, np.int32)
            none64, none32 = np.zeros(0, np.int64), np.zeros(0, np.int32)
            walk = (np.zeros(1, np.int32), none32, none64, np.zeros(0, np.bool_))
            spans = (ptr, none64, none64)
        else:
            spans = (np.asarray(schedule.span_ptr, np.int32),
                     np.asarray(schedule.span_from, np.int64),
                     np.asarray(schedule.span_until, np.int64))
            walk = (np.asarray(schedule.walk_ptr, np.int32),
                    np.asarray(schedule.walk_cells, np.int32),
                    np.asarray(schedule.walk_start, np.int64),
                    np.asarray(schedule.walk_loop, np.bool_))
            if len(spans[0]) != n + 1:
                raise ValueError(f"dynamic: the schedule is for {len(spans[0]) - 1} cells, "
                                 f"the grid has {n}")
        movers = len(walk[2])
        dyn = schedule is not None
        wheel = np.full(WHEEL, -1, np.int32)  # every mover is looked at first at step 1, in
        wheel[1] = 0 if movers else -1  # a chain 0 -> 1 -> ... -> M - 1
        return Changes(
            *spans, *walk,
            walk_box=walk_boxes(walk[0], walk[1], lattice.xs, lattice.ys, lattice.zs),
            mover_box=np.full((movers, 7), -1, np.int32),
            mover_cell=np.full(movers, -1, np.int32), mover_delay=np.zeros(movers, np.int64),
            wheel=wheel, wheel_next=np.append(np.arange(1, movers), -1)[:movers].astype(np.int32),
            detected_at=np.full(n, -1, np.int64),
            tries=np.zeros(n, np.int32), queue=np.zeros(n * 4 + 16 if dyn else 1, np.int64),
            rerouted=np.zeros(n if dyn else 1, np.int32),
            wanted=np.full(n if dyn else 1, -1, np.int64))

    # -- state, in the paper's words -------------------------------------------------------
    @property
    def time(self) -> int:
        return int(self._state[Team.TIME])

    @property
    def finished(self) -> bool:
        return bool(self._state[Team.DONE])

    @property
    def visit_count(self) -> np.ndarray:
        return self._known.visits

    @property
    def visited(self) -> np.ndarray:
        return self._known.visits > 0

    @property
    def detected(self) -> np.ndarray:
        return self._known.detected.copy()

    @property
    def blocked(self) -> np.ndarray:
        return self._known.blocked.copy()

    @property
    def current(self) -> np.ndarray:
        return self._team[:, Col.CELL].astype(np.int32)

    @property
    def targets(self) -> np.ndarray:
        return self._team[:, Col.TARGET].astype(np.int32)

    @property
    def routes(self) -> list[list[int]]:
        """Per agent, the rest of R: its cell, the cells still to walk, then p."""
        out: list[list[int]] = []
        for cell, target, pos, length, row in zip(
                self._team[:, Col.CELL], self._team[:, Col.TARGET],
                self._team[:, Col.ROUTE_POS], self._team[:, Col.ROUTE_LEN], self._routes):
            if target < 0:
                out.append([])
                continue
            rest = row[pos:length].tolist() if length >= 0 else []
            out.append([int(cell), *rest, int(target)])
        return out

    @property
    def segments(self) -> np.ndarray:
        """(K, 2): each agent's segment now, (-1, -1) when it holds none."""
        rows = self._team[:, Col.SEGMENT]
        out = np.full((self.k, 2), -1, np.int32)
        held = rows >= 0
        out[held] = self._segs[rows[held], Seg.FIRST: Seg.LAST + 1]
        return out

    @property
    def status(self) -> np.ndarray:
        return self._team[:, Col.STATUS].astype(np.int8)

    @property
    def finished_at(self) -> np.ndarray:
        return self._team[:, Col.FINISHED_AT].astype(np.int64)

    @property
    def failed_at(self) -> np.ndarray:
        return self._team[:, Col.FAILED_AT].astype(np.int64)

    @property
    def moves(self) -> np.ndarray:
        return self._team[:, Col.MOVES].astype(np.int64)

    @property
    def waits(self) -> np.ndarray:
        return self._team[:, Col.WAITS].astype(np.int64)

    def _log_mover_wait(self, t: int, j: int) -> None:
        row = int(self._state[Team.MOVER_WAITS])
        self._mover_waits[row] = (t, j)
        self._state[Team.MOVER_WAITS] = row + 1

    @property
    def mover_waits(self) -> np.ndarray:
        """(W, 2) int64 rows (t, j): mover j waited for an agent at step t -> t + 1 (t = -1:
        it could not appear at step 0), in time order."""
        return self._mover_waits[: int(self._state[Team.MOVER_WAITS])]

    def movers_between(self, t0: int, t1: int) -> np.ndarray:
        """(t1 - t0, M) int32: every mover's cell at steps t0..t1 - 1 (-1 before it
        appears): its walk, at (steps since its start + 1 - its waits before then) advances."""
        ch = self._changes
        m = len(ch.walk_start)
        t0, t1 = max(0, int(t0)), max(int(t0), int(t1))
        if m == 0 or t1 <= t0:
            return np.full((max(0, t1 - t0), m), -1, np.int32)
        waits = self.mover_waits
        delay = np.zeros((t1 - t0, m), np.int64)
        before = waits[:, 0] < t0
        delay[0] = np.bincount(waits[before, 1], minlength=m)
        inside = ~before & (waits[:, 0] + 1 < t1)  # a wait at t counts from step t + 1 on
        np.add.at(delay, (waits[inside, 0] + 1 - t0, waits[inside, 1]), 1)
        np.cumsum(delay, axis=0, out=delay)
        steps = np.arange(t0, t1, dtype=np.int64)[:, None]
        a = np.maximum(steps - ch.walk_start[None, :] + 1, 0) - delay
        count = np.diff(ch.walk_ptr).astype(np.int64)[None, :]
        safe = np.maximum(count, 1)
        place = np.where(ch.walk_loop[None, :], (a - 1) % safe, np.minimum(a - 1, safe - 1))
        cells = ch.walk_cells[np.clip(ch.walk_ptr[:-1][None, :] + place, 0,
                                      max(len(ch.walk_cells) - 1, 0))] if len(ch.walk_cells) \
            else np.zeros_like(place)
        return np.where((a > 0) & (count > 0), cells, -1).astype(np.int32)

    def movers_stuck(self) -> np.ndarray:
        """(M,) int32: for each mover that waits for good once the run is over, the cell it
        waits on, else -1.  The agents stand still from then on, and a mover yields: one
        whose walk leads onto an agent's last cell stops before it (a mover that waits for
        an agent that waits for it, a standoff), and that cell is never free again, whatever
        the schedule says.  Its walk is followed from its place at the end."""
        ch = self._changes
        m = len(ch.walk_start)
        out = np.full(m, -1, np.int32)
        if not m:
            return out
        standing = np.unique(self._team[self._team[:, Col.STATUS] != AgentStatus.FAILED,
                                        Col.CELL]).astype(ch.walk_cells.dtype)
        t = self.time
        for j in range(m):
            first, last = int(ch.walk_ptr[j]), int(ch.walk_ptr[j + 1])
            walk = ch.walk_cells[first:last]
            if not len(walk):
                continue
            a = t - int(ch.walk_start[j]) + 1 - int(ch.mover_delay[j])
            if a <= 0:  # not on yet: it appears at walk[0] unless an agent stands there
                if np.isin(walk[0], standing):
                    continue  # never appears
                a = 1
            loop = bool(ch.walk_loop[j])
            place = int(walk_place(a, len(walk), loop))
            # q where the step after walk[q] would be onto a standing agent: it stops at walk[q]
            # (the first such q from its place on; a looping walk wraps round; a walk that
            # ends stops at its end, counted as such).  A walk is millions of cells long.
            after = np.concatenate([walk[1:], walk[:1]]) if loop else walk[1:]
            hits = np.flatnonzero(np.isin(after, standing) & (after != walk[: len(after)]))
            k = int(np.searchsorted(hits, place))
            if k < len(hits):
                out[j] = walk[hits[k]]
            elif loop and len(hits):
                out[j] = walk[hits[0]]
        return out

    def movers_at(self, t: int) -> np.ndarray:
        """(M,) int32: every mover's cell at step t."""
        return self.movers_between(t, t + 1)[0]

    @property
    def mover_positions(self) -> np.ndarray:
        """(time + 1, M): every mover's cell at steps 0..time, -1 before it appears (built
        from the walks and the wait log as far as asked, and kept)."""
        have, want = len(self._mover_table), self.time + 1
        if have < want:
            # rows once written never change: a wait at t moves only steps after t
            self._mover_table = np.concatenate(
                [self._mover_table, self.movers_between(have, want)]) if have else \
                self.movers_between(0, want)
        return self._mover_table[:want]

    @property
    def dynamic(self) -> bool:
        return bool(self._state[Team.DYNAMIC])

    @property
    def reroutes(self) -> np.ndarray:
        return self._team[:, Col.REROUTES].astype(np.int64)

    @property
    def retried(self) -> int:
        """Detected cells put back into the frontier."""
        return int(self._state[Team.RETRIED])

    @property
    def detected_at(self) -> np.ndarray:
        """(n,): the step each cell was last detected at, -1 if never (a map that changes
        with time only; a static run's detections keep no time here)."""
        return self._changes.detected_at.copy()

    def detection_times(self, i: int) -> np.ndarray:
        """The step of each of agent i's detections, in sensing order."""
        mine = (self.log.agent == i) & (self.log.kind == EventKind.DETECT)
        return self.log.time[mine].astype(np.int64)

    @property
    def positions(self) -> np.ndarray:
        """(time + 1, K): every agent's cell at steps 0..time."""
        return self._positions[: self.time + 1]

    @property
    def exchanges(self) -> int:
        """Jobs handed over to settle a block (TSWAP's swaps and rotations)."""
        return int(self._state[Team.EXCHANGES])

    @property
    def steals(self) -> int:
        return int(self._state[Team.STEALS])

    # -- one agent's record ----------------------------------------------------------------
    def agent_events(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Agent i's own events (kind, cell, source, target), in order."""
        mine = self.log.agent == i
        return (self.log.kind[mine], self.log.cell[mine], self.log.source[mine],
                self.log.target[mine])

    def path(self, i: int) -> np.ndarray:
        kind, cell, _, _ = self.agent_events(i)
        return np.concatenate([[self.starts[i]], cell[kind <= EventKind.VISIT]]).astype(np.int32)

    def first_visits(self, i: int) -> np.ndarray:
        kind, cell, _, _ = self.agent_events(i)
        return np.concatenate([[self.starts[i]], cell[kind == EventKind.VISIT]]).astype(np.int32)

    def detections(self, i: int) -> np.ndarray:
        """(k, 2): each cell agent i detected, in sensing order, and where it sensed it."""
        kind, cell, source, _ = self.agent_events(i)
        det = kind == EventKind.DETECT
        return np.stack([cell[det], source[det]], axis=1)

    # -- driving ---------------------------------------------------------------------------
    def fail(self, agent: int) -> None:
        """Stop ``agent`` now: it fails at the next step and is taken off the map."""
        if not 0 <= agent < self.k:
            raise ValueError(f"fail: agent {agent} is outside 0..{self.k - 1}")
        if self._team[agent, Col.STATUS] == AgentStatus.ACTIVE:
            self._team[agent, Col.FAIL_AT] = self.time

    def set_blocked(self, blocked: np.ndarray) -> None:
        """Replace the truth between steps; what the agents sensed stays known."""
        blocked = np.asarray(blocked, dtype=bool)
        if blocked.shape != self._known.blocked.shape:
            raise ValueError(f"blocked: expected {self.graph.n} cells, got shape "
                             f"{blocked.shape}")
        self._known.blocked[:] = blocked

    def advance(self, max_steps: int) -> int:
        """Run up to ``max_steps`` clock steps; return how many were done."""
        import time as _time

        done = 0
        while done < max_steps and not self.finished:
            want = max_steps - done
            pending = int(self._state[Team.QUEUE_TAIL] - self._state[Team.QUEUE_HEAD])
            self.log.reserve(self._room * min(want, 4096) + self._room + pending)
            self.log.size = int(self._state[Team.EVENTS])
            need_rows = self.time + min(want, 4096) + 2
            if need_rows > len(self._positions):
                grown = np.empty((max(need_rows, 2 * len(self._positions)), self.k), np.int32)
                grown[: self.time + 1] = self._positions[: self.time + 1]
                self._positions = grown
            rows = int(self._state[Team.MOVER_WAITS])
            movers = len(self._changes.walk_start)
            if movers and rows + movers * min(want, 4096) > len(self._mover_waits):
                waits = np.zeros((2 * len(self._mover_waits) + movers * min(want, 4096), 2),
                                 np.int64)
                waits[:rows] = self._mover_waits[:rows]
                self._mover_waits = waits
            ch = self._changes
            if int(self._state[Team.QUEUE_TAIL]) + self._room * min(want, 4096) > len(ch.queue) \
                    and self._state[Team.DYNAMIC]:
                queue = np.zeros(2 * len(ch.queue) + self._room * min(want, 4096), np.int64)
                queue[: len(ch.queue)] = ch.queue
                self._changes = ch._replace(queue=queue)
            t0 = _time.perf_counter()
            loop = advance_clock if (
                self.clock_loop and self.k == 1 and self._state[Team.DYNAMIC]
                and self._team[0, Col.FAIL_AT] < 0) else advance_team  # (a failure: the team's)
            got = loop(self._ptr, self._idx, self._known, self._lattice, self._changes,
                       self._team, self._routes, self._stack, self._segs, self._search,
                       self._state, want, self.log.buffers(), self._positions,
                       self._mover_waits, self._room)
            self.seconds += _time.perf_counter() - t0
            self.log.size = int(self._state[Team.EVENTS])
            done += got
            need = int(self._state[Team.NEED_ROUTE])
            if need:
                self._state[Team.NEED_ROUTE] = 0
                old = self._routes
                wider = np.empty((self.k, max(need, 2 * old.shape[1])), np.int32)
                wider[:, : old.shape[1]] = old
                self._routes = wider
        return done

    def step(self) -> bool:
        """One clock step (with what no time passes for: sensing, finishing); False once
        the run has finished."""
        if self.finished:
            return False
        self.advance(1)
        return True

    def run_to_end(self, max_steps: int | None = None) -> None:
        """Run to the end (or ``max_steps`` more steps)."""
        budget = max_steps if max_steps is not None else 1 << 62
        while not self.finished and budget > 0:
            budget -= self.advance(min(budget, 1 << 16))


def plan_agents(graph: CellGraph, blocked: np.ndarray, starts: Sequence[int],
                segments: np.ndarray | Sequence[tuple[int, int]],
                failures: Mapping[int, int] | None = None) -> MultiAgentPlanner:
    """Run K agents to the end and return the planner, finished."""
    planner = MultiAgentPlanner(graph, blocked, starts, segments, failures)
    planner.run_to_end()
    return planner

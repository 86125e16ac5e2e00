"""The viewer's timeline of a run of several agents (issue 11): one ``MultiAgentPlanner``
(``sfc_core.planner.agents``) stepped on the shared clock, one step = one clock tick of
every agent.  The cursor t counts clock steps, not events.

Nothing of the planner's choices is re-done here.  ``Recorder`` steps the planner one clock
step at a time and keeps, per step, what the planner holds only for "now" (each agent's cell,
target, segment, moves and waits, and the event count), so the state at any step is read off
the planner's own records; a branch after scrubbing back replays the deterministic planner
with the recorded ground-truth edits and agent stops (``truncate``).

A single-agent run never comes here unless it is compared with a run of several agents (the
two then share the clock): it is ``timeline.Run`` as it always was.
"""

from __future__ import annotations

import bisect
import copy
from dataclasses import dataclass

import numpy as np

from sfc_core.layout import Layout
from sfc_core.map.dynamic import INFINITY
from sfc_core.metrics import measure_path, sealed_area
from sfc_core.planner import EventKind, frontier_mask, narrate
from sfc_core.planner.split import SPLITS, split_curve

from .truth import TruthEdit, TruthTimeline

MAX_AGENTS = 16  # the viewer's Agents control (the scenario format allows up to 64)
SPLIT_CHOICES = SPLITS  # the split control's choices, in its order
DEFAULT_SPLIT = SPLITS[0]


def split_for(graph, blocked: np.ndarray, k: int, split: str, start: int,
              starts: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(segments (K, 2), starts (K,)) of ``sfc_core.planner.split.split_curve``; ``starts``:
    the first agents' given starts (the scenario's), the rest placed by the split."""
    plan = split_curve(graph, blocked, k, split, start=start, starts=starts or None)
    return np.asarray(plan.segments, np.int32), np.asarray(plan.starts, np.int32)


LOG_LINES = 200

_MOVE, _VISIT, _DETECT, _FINISH = (int(k) for k in (EventKind.MOVE, EventKind.VISIT,
                                                   EventKind.DETECT, EventKind.FINISH))
_WAIT, _REROUTE, _RETRY = (int(k) for k in (EventKind.WAIT, EventKind.REROUTE, EventKind.RETRY))


@dataclass
class AgentsState:
    """V (visit counts), O and A(V, G) - O after the first t clock steps (``walk_to``)."""

    t: int
    events: int
    visits: np.ndarray
    detected: np.ndarray
    front: list[int]


class Recorder:
    """A ``MultiAgentPlanner`` stepped one clock step at a time, with the per-step records
    the viewer reads: ``pos[s]``, ``targets[s]``, ``moves[s]``, ``waits[s]`` (each (K,)),
    ``ev_end[s]`` (the log's length after step s) and the segments' change points."""

    def __init__(self, planner) -> None:
        self.planner = planner
        k = int(planner.k)
        cap = 256
        self.pos = np.zeros((cap, k), np.int32)
        self.targets = np.full((cap, k), -1, np.int32)
        self.moves = np.zeros((cap, k), np.int64)
        self.waits = np.zeros((cap, k), np.int64)
        self.ev_end = np.zeros(cap, np.int64)
        self.seg_times: list[int] = []
        self.seg_values: list[np.ndarray] = []
        self._record()

    @property
    def log(self):
        return self.planner.log

    @property
    def finished(self) -> bool:
        return bool(self.planner.finished)

    @property
    def time(self) -> int:
        return int(self.planner.time)

    def _record(self) -> None:
        p, s = self.planner, int(self.planner.time)
        if s >= len(self.ev_end):
            cap = 2 * len(self.ev_end)
            for name in ("pos", "targets", "moves", "waits", "ev_end"):
                old = getattr(self, name)
                new = np.empty((cap, *old.shape[1:]), old.dtype)
                new[: len(old)] = old
                setattr(self, name, new)
        self.pos[s] = p.current
        self.targets[s] = p.targets
        self.moves[s] = p.moves
        self.waits[s] = p.waits
        self.ev_end[s] = len(p.log)
        seg = np.array(p.segments, np.int32)
        if not self.seg_values or not np.array_equal(seg, self.seg_values[-1]):
            if self.seg_times and self.seg_times[-1] == s:  # changed again at the same step
                self.seg_values[-1] = seg
            else:
                self.seg_times.append(s)
                self.seg_values.append(seg)

    def advance(self, n: int) -> int:
        """Up to n clock steps; returns how many were taken."""
        done = 0
        while done < n and self.planner.step():
            self._record()
            done += 1
        return done

    def fail(self, agent: int) -> None:
        """``planner.fail(agent)`` now, recorded at the current step."""
        self.planner.fail(agent)
        self._record()

    def set_blocked(self, blocked: np.ndarray) -> None:
        self.planner.set_blocked(blocked)

    def segments_at(self, t: int) -> np.ndarray:
        j = bisect.bisect_right(self.seg_times, t) - 1
        return self.seg_values[max(j, 0)]


class AgentsRun(TruthTimeline):
    """A run of K agents on the shared clock; the same reading interface as
    ``timeline.Run`` (``total``, ``walk_to``, ``mask_at``, ``record_edit``, ``truncate``,
    ``detached_planner`` / ``prepare_adopt`` / ``adopt``, ...), with t in clock steps."""

    strategy = "paper"  # the only rule several agents follow
    crossing = "unified"
    handovers: list = []
    sweep_from = None

    def __init__(self, layout: Layout, blocked: np.ndarray, start: int, k: int,
                 split: str = DEFAULT_SPLIT, starts: list[int] | None = None, *,
                 schedule=None, patience: int = 3, retry: int | None = None,
                 retries: int = 3) -> None:
        self.layout = layout
        # Obstacles that change with time (issue 12): the planner simulates them (movers
        # yield to agents), so what the view draws at t is read off the planner's records.
        self.schedule = schedule
        self.patience, self.retry, self.retries = int(patience), retry, int(retries)
        self.start = int(start)
        self.k = int(k)
        self.split = split
        TruthTimeline.__init__(self, blocked)
        init = self.init_mask
        self.stops: list[tuple[int, int]] = []  # (step, agent): the viewer's Stop agent
        self.given_starts = list(starts or [])
        self.segments0, self.starts = split_for(layout.graph, init, self.k, split, self.start,
                                                self.given_starts)
        self.rec = Recorder(self._new_planner())
        self._state: AgentsState | None = None
        self._starts_visits = np.bincount(self.starts, minlength=layout.n).astype(np.int32)
        self._places: tuple = (None, 0, None)  # (recorder, step, the movers' walk places)

    def _new_planner(self):
        from sfc_core.planner.agents import MultiAgentPlanner

        if self.schedule is None:
            return MultiAgentPlanner(self.layout.graph, self.init_mask, self.starts.tolist(),
                                     self.segments0)
        return MultiAgentPlanner(self.layout.graph, self.init_mask, self.starts.tolist(),
                                 self.segments0, schedule=self.schedule,
                                 patience=self.patience, retry=self.retry,
                                 retries=self.retries)

    # -- obstacles that change with time (issue 12) ---------------------------------------
    @property
    def dynamic(self) -> bool:
        return self.schedule is not None

    def spans_at(self, t: int) -> np.ndarray:
        """(n,) bool: the cells the schedule's spans block at step t (movers not included)."""
        if self.schedule is None:
            return np.zeros(self.layout.n, bool)
        return self.schedule.spans_at(int(t))

    def movers_at(self, t: int) -> np.ndarray:
        """(M,) int32: each mover's cell at step t as the planner recorded it (its walk with
        the waits it made for agents), -1 before it appears."""
        if self.schedule is None or not self.schedule.movers:
            return np.zeros(0, np.int32)
        return self.planner.movers_at(min(int(t), self.planner.time))

    def mover_trail(self, t: int, steps: int) -> np.ndarray:
        """(M, steps) int32: each mover's cells at t+1..t+steps: recorded where the run has
        got to, then its scheduled walk ahead (waits for agents cannot be known yet)."""
        sch = self.schedule
        m = 0 if sch is None else sch.movers
        out = np.full((m, steps), -1, np.int32)
        if not m:
            return out
        pos = self.planner.mover_positions
        last = len(pos) - 1
        known = min(steps, max(0, last - int(t)))
        if known:
            out[:, :known] = pos[t + 1: t + 1 + known].T
        if known < steps:
            # Where the recording ends, go on along each walk from the mover's place in
            # it then (so a walk that passes a cell twice goes the right way).
            base = pos[last]
            place = self._mover_places()
            for j in range(m):
                walk = sch.walk(j)
                if base[j] < 0:
                    k = np.arange(known, steps)
                    ahead = t + 1 + k - int(sch.walk_start[j])
                    out[j, known:] = np.where(ahead >= 0, walk[np.clip(ahead, 0, len(walk) - 1)],
                                              -1)
                    continue
                i = int(place[j])
                for s_ in range(known, steps):
                    i = (i + 1) % len(walk) if sch.walk_loop[j] else min(i + 1, len(walk) - 1)
                    out[j, s_] = walk[i]
        return out

    def _mover_places(self) -> np.ndarray:
        """(M,) each mover's place in its walk at the last recorded step, read off its
        recorded cells: a step that lands on its walk's next cell advanced it, any other
        was a wait for an agent (kept up to date step by step, per recorder)."""
        sch = self.schedule
        assert sch is not None
        pos = self.planner.mover_positions
        last = len(pos) - 1
        rec, k, place = self._places
        if rec is not self.rec or k > last:
            k, place = 0, np.zeros(sch.movers, np.int64)
        ptr = sch.walk_ptr.astype(np.int64)
        length = np.diff(ptr)
        for s_ in range(k, last):
            cur, nxt = pos[s_], pos[s_ + 1]
            p1 = place + 1
            p1 = np.where(sch.walk_loop, p1 % length, np.minimum(p1, length - 1))
            ahead = sch.walk_cells[ptr[:-1] + p1]
            moved = (cur >= 0) & ((ahead == cur) | (nxt == ahead))
            place = np.where(moved, p1, place)
            place = np.where((cur < 0) & (nxt >= 0), 0, place)  # it appears on walk[0]
        self._places = (self.rec, last, place)
        return place

    def adopt_split(self, other: AgentsRun) -> None:
        """Cut the curve as ``other`` did (at step 0, before anything ran): a map edited
        from step 0 on (a static cell that vanishes later) keeps its agents' segments."""
        assert self.total == 0 and other.k == self.k
        self.settle_readers()
        self.segments0, self.starts = other.segments0.copy(), other.starts.copy()
        self._starts_visits = np.bincount(self.starts, minlength=self.layout.n).astype(np.int32)
        self.rec = Recorder(self._new_planner())
        self._state = None

    def reschedule(self, schedule, t: int) -> None:
        """The schedule changes from step t on (an "obstacle from now" edit): the run up to
        t is replayed on the new schedule (the same, as nothing changed before t) and the
        steps after t are dropped."""
        old = self.schedule
        self.schedule = schedule
        try:
            self.truncate(t)
        except RuntimeError:
            self.schedule = old
            raise

    @property
    def stopped(self) -> list[tuple[int, int]]:
        """The viewer's Stop agent actions so far, as (step, agent)."""
        return list(self.stops)

    # -- the live planner -----------------------------------------------------------------
    @property
    def planner(self):
        return self.rec.planner

    @property
    def total(self) -> int:
        return self.rec.time

    @property
    def finished(self) -> bool:
        return self.rec.finished

    def advance(self, n: int) -> int:
        return self.rec.advance(n)

    def stop_agent(self, agent: int) -> None:
        """Stop ``agent`` now (at the run's last step: the caller truncates first)."""
        self.settle_readers()  # the last step's record is written again
        self.stops.append((self.total, int(agent)))
        self.rec.fail(int(agent))
        self._state = None

    def detached_planner(self) -> Recorder:
        """A private copy of the recorder and its planner (sharing the read-only graph), for
        run to end off the lock; ``prepare_adopt`` and ``adopt`` then take it back."""
        graph = self.layout.graph
        memo: dict = {id(graph): graph, **{id(v): v for v in vars(graph).values()}}
        return copy.deepcopy(self.rec, memo)

    def prepare_adopt(self, rec: Recorder, a: int) -> tuple:
        if rec.time < a:
            raise RuntimeError("adopt: that planner is not a continuation of this run")
        return rec, a

    def adopt(self, prepared: tuple) -> None:
        rec, a = prepared
        self.settle_readers()
        if a != self.total:
            raise RuntimeError("adopt: the run changed since prepare_adopt")
        self.rec = rec
        self._state = None

    # -- ground truth along the timeline (TruthTimeline) ---------------------------------
    def _reach_of(self, stamp: int, mask: np.ndarray) -> tuple[int, float]:
        # Lemma 1 for the union: the free cells reachable from any start.
        if stamp not in self._reach:
            graph = self.layout.graph
            reached = np.zeros(graph.n, bool)
            for s in np.unique(self.starts).tolist():
                if not reached[s]:
                    reached |= graph.reachable_mask(s, mask)
            count = int(reached.sum())
            self._reach[stamp] = (count, sealed_area(graph, mask, self.start, count, reached))
        return self._reach[stamp]

    def record_edit(self, t: int, new_mask: np.ndarray) -> None:
        """Ground truth changes after clock step t (t == total); edits at one pause merge."""
        assert t == self.total
        self.rec.set_blocked(self.new_head(t, new_mask))

    def truncate(self, t: int) -> None:
        """Drop the steps after t: replay the deterministic planner with the recorded edits
        and stops up to t, and check it gives the same positions."""
        self.settle_readers()
        old = self.rec
        rec = Recorder(self._new_planner())
        edits = [e for e in self.edits if e.t <= t]
        stops = [s for s in self.stops if s[0] <= t]
        m = self.init_mask.copy()
        marks: list[tuple[int, int, TruthEdit | None, int]] = sorted(
            [(e.t, 0, e, -1) for e in edits] + [(s, 1, None, a) for s, a in stops],
            key=lambda x: (x[0], x[1]))
        for when, _, edit, agent in marks:
            rec.advance(when - rec.time)
            if edit is not None:
                m[edit.idx] = edit.vals
                rec.set_blocked(m.copy())
            else:
                rec.fail(agent)
        rec.advance(t - rec.time)
        if rec.time != t or not np.array_equal(rec.pos[: t + 1], old.pos[: t + 1]):
            raise RuntimeError(f"replaying the agents to step {t} did not reproduce the run")
        rec.planner.seconds = old.planner.seconds
        self.rec = rec
        self.head = self.mask_at(t)
        self.edits, self.stops = edits, stops
        self._state = None

    # -- state at t -----------------------------------------------------------------------
    def events_at(self, t: int) -> int:
        """How many of the shared log's events happened in the first t clock steps."""
        return int(self.rec.ev_end[t])

    def walk_to(self, t: int) -> AgentsState:
        """V, O and A(V, G) - O after t steps, from the planner's log (cached per step)."""
        e = self.events_at(t)
        st = self._state
        if st is not None and st.t == t and st.events == e:
            return st
        lg = self.rec.log
        kind, cell = lg.kind[:e], lg.cell[:e]
        n = self.layout.n
        visits = self._starts_visits + np.bincount(cell[kind <= _VISIT],
                                                   minlength=n).astype(np.int32)
        # O: a cell is in it when its latest DETECT is not followed by a RETRY (a detected
        # cell put back into the frontier leaves O, as in the planner's ``undetect``).
        detected = np.zeros(n, bool)
        sel = np.flatnonzero((kind == _DETECT) | (kind == _RETRY))
        if len(sel):
            last = len(sel) - 1 - np.unique(cell[sel][::-1], return_index=True)[1]
            latest = sel[last]
            detected[cell[latest]] = kind[latest] == _DETECT
        front = np.flatnonzero(frontier_mask(self.layout.graph, visits > 0, detected)).tolist()
        self._state = AgentsState(t, e, visits, detected, front)
        return self._state

    def current_at(self, t: int) -> np.ndarray:
        return self.rec.pos[t]

    def agent_path(self, i: int, t: int) -> np.ndarray:
        """Agent i's cells up to step t, start first, waits left out."""
        col = self.rec.pos[: t + 1, i]
        keep = np.ones(len(col), bool)
        keep[1:] = col[1:] != col[:-1]
        out = col[keep]
        out.setflags(write=False)
        return out

    def agent_route(self, i: int, t: int, p: int) -> tuple[int, ...]:
        """Agent i's route R at step t toward its target p: [c, ..., p], the cells it walks
        while p stays its target (waits left out), read off the recorded steps and, past the
        last, the live planner's rest of R (``planner.routes``)."""
        rec, total = self.rec, self.total
        j, step = t, 64
        end = None  # the first step after t that stands on p or has another target
        while j <= total and end is None:  # in growing windows: R is short next to the run
            hi = min(total + 1, j + step)
            pos, tg = rec.pos[j:hi, i], rec.targets[j:hi, i]
            done = np.flatnonzero((pos == p) | (tg != p))
            if done.size:
                end = j + int(done[0])
            j, step = hi, step * 8
        if end is None:
            cells = rec.pos[t: total + 1, i].tolist()
            cells += self.planner.routes[i][1:]  # its rest of R, p last
        else:
            cells = rec.pos[t: end + 1, i].tolist()
            if cells[-1] != p:
                cells.append(p)
        out = [cells[0]]
        for c in cells[1:]:
            if c != out[-1]:
                out.append(c)
        return tuple(out)

    def path_at(self, t: int) -> np.ndarray:
        """Agent 0's path (the run document's top-level path is agent 0's)."""
        return self.agent_path(0, t)

    def target_route(self, t: int, current: int) -> tuple[int | None, list[int]]:
        return None, []  # each agent's target is in agent_views; there is no one route

    def moves_at(self, t: int) -> int:
        return int(self.rec.moves[t].sum())

    def unique_at(self, t: int) -> int:
        return int((self.walk_to(t).visits > 0).sum())

    def length_turns_at(self, t: int) -> tuple[float, int]:
        """Every agent's path length and turns up to t, summed."""
        centres = self.layout.graph.centres
        length, turns = 0.0, 0
        for i in range(self.k):
            step_length, step_turns = measure_path(centres, self.agent_path(i, t))
            length += step_length  # one pass per agent (compiled on a long path)
            turns += step_turns
        return length, turns

    def status_at(self, t: int) -> list[tuple[str, int | None, int | None]]:
        """Each agent's (status, finished at, failed at) as they stood at step t."""
        p = self.planner
        # planner.fail takes effect at the next step; a stop at the last step shows at once
        stopped = {a: s for s, a in self.stops}
        out = []
        for i in range(self.k):
            fin, fail = int(p.finished_at[i]), int(p.failed_at[i])
            if fail < 0 and i in stopped:
                fail = stopped[i]
            fin_t = fin if 0 <= fin <= t else None
            fail_t = fail if 0 <= fail <= t else None
            status = "failed" if fail_t is not None else "finished" if fin_t is not None \
                else "active"
            out.append((status, fin_t, fail_t))
        return out

    def visited_by_at(self, t: int) -> np.ndarray:
        """Each agent's first visits up to step t (its start counted)."""
        e = self.events_at(t)
        lg = self.rec.log
        new = lg.kind[:e] == _VISIT
        return 1 + np.bincount(lg.agent[:e][new], minlength=self.k)[: self.k]

    def overlap_at(self, t: int) -> int:
        """Cells visited by more than one agent up to step t."""
        e = self.events_at(t)
        lg = self.rec.log
        moved = lg.kind[:e] <= _VISIT
        cells = np.concatenate([self.starts, lg.cell[:e][moved]]).astype(np.int64)
        who = np.concatenate([np.arange(self.k), lg.agent[:e][moved]]).astype(np.int64)
        pairs = np.unique(cells * self.k + who)
        return int((np.bincount(pairs // self.k) > 1).sum())

    def log_lines(self, t: int, n: int = LOG_LINES) -> tuple[int, list[str]]:
        """The last n events up to step t, in the paper's words with step and agent; on a
        map that changes with time, ``dynamic_lines``'s words."""
        e = self.events_at(t)
        lo = max(0, e - n)
        if self.dynamic:
            return lo, self.dynamic_lines(lo, e)
        lg = self.rec.log
        cols = (lg.time[lo:e], lg.agent[lo:e], lg.kind[lo:e], lg.cell[lo:e],
                lg.source[lo:e], lg.target[lo:e])
        lines = [f"step {s} · agent {a}: {narrate(kd, c, src, tg)}"
                 for s, a, kd, c, src, tg in zip(*(c.tolist() for c in cols))]
        return lo, lines

    def blocker(self, cell: int, s: int, agent: int) -> str:
        """What blocked ``cell`` when ``agent`` sensed it at step s, in words: a mover, an
        obstacle in place for a while (a span), another agent, or a static obstacle."""
        if self.schedule is not None and self.schedule.movers and \
                0 <= s <= self.planner.time and cell in self.planner.movers_at(s):
            return "a mover"
        if self.schedule is not None:
            sch = self.schedule
            lo, hi = int(sch.span_ptr[cell]), int(sch.span_ptr[cell + 1])
            for a, b in zip(sch.span_from[lo:hi].tolist(), sch.span_until[lo:hi].tolist()):
                if a <= s < b:
                    return ("an obstacle from step " + str(a) if b == INFINITY
                            else f"an obstacle until step {b}")
        if self.k > 1 and s <= self.total:
            others = [i for i in range(self.k) if i != agent and int(self.rec.pos[s, i]) == cell]
            if others:
                return f"agent {others[0]}"
        return "a static obstacle"

    def dynamic_lines(self, lo: int, e: int) -> list[str]:
        """Events lo..e-1 of a map that changes with time, in words that say what happened:
        ``at 41: 23 is blocked (a mover); waiting 1/3`` (the agent is named when there are
        several).  A wait is counted among the agent's waits on that cell in a row; a retry
        names its turn among the ``retries``."""
        lg = self.rec.log
        patience, retries = self.patience, self.retries
        cols = [c.tolist() for c in (lg.time[lo:e], lg.agent[lo:e], lg.kind[lo:e],
                                     lg.cell[lo:e], lg.source[lo:e], lg.target[lo:e])]
        kinds = lg.kind[:lo]
        tried = np.bincount(lg.cell[:lo][kinds == _RETRY], minlength=self.layout.n)
        back = max(8, 4 * (patience + 1) * self.k)  # a run of waits is this many events at most
        out = []
        for j, (s, a, kd, c, src, tg) in enumerate(zip(*cols)):
            head = f"at {s}: " if self.k == 1 else f"at {s} · agent {a}: "
            if kd == _WAIT:
                i = lo + j
                w0 = max(0, i - back)
                mine = np.flatnonzero((lg.agent[w0:i] == a) & (lg.kind[w0:i] == _WAIT)
                                      & (lg.cell[w0:i] == c))
                times = lg.time[w0:i][mine][::-1].tolist()
                count = 1
                for tm in times:
                    if tm == s - count:
                        count += 1
                    else:
                        break
                text = f"{c} is blocked ({self.blocker(c, s, a)}); waiting {count}/{patience}"
            elif kd == _REROUTE and c >= 0:
                text = (f"{c} is still blocked ({self.blocker(c, s, a)}); a new route from "
                        f"{src} to {tg} round it")
            elif kd == _DETECT:
                text = f"from {src}: {c} is blocked ({self.blocker(c, s, a)}); detected"
            elif kd == _RETRY:
                tried[c] += 1
                text = (f"{c} goes back into the frontier, to be sensed again "
                        f"(retry {int(tried[c])}/{retries})")
                head = f"at {s}: "
            else:
                text = narrate(kd, c, src, tg)
            out.append(head + text)
        return out

    def coverage_series(self, t: int, points: int) -> list[tuple[int, float]]:
        """(total moves, coverage %) samples over the first t steps."""
        ts = np.unique(np.linspace(0, t, min(t + 1, points)).round().astype(np.int64))
        lg = self.rec.log
        new = np.cumsum(lg.kind == _VISIT) if len(lg) else np.zeros(0, np.int64)
        ends = self.rec.ev_end[ts]
        first = np.where(ends > 0, new[np.maximum(ends - 1, 0)] if len(new) else 0, 0)
        unique = len(np.unique(self.starts)) + first
        moves = self.rec.moves[ts].sum(axis=1)
        out = []
        for s, mv, u in zip(ts.tolist(), moves.tolist(), unique.tolist()):
            reach = max(1, self.reachable(self.stamp_at(s), self.mask_at(s)))
            out.append((int(mv), 100.0 * u / reach))
        return out

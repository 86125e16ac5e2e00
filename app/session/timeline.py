"""The viewer's timeline: one run's planner, its event log read as a timeline, and the
state at any step t replayed from the log's first t events (V, O, c, p, R, A(V,G) - O and
the paper's log lines).  Nothing of Algorithm 1's choices is re-done here: every state is
read off the planner's own events, and a branch after scrubbing back replays the
deterministic planner with the recorded ground-truth edits.
"""

from __future__ import annotations

import bisect
import copy
import functools
import logging

import numpy as np

from sfc_core.layout import Layout
from sfc_core.metrics import block_length_turns, count_turns, path_length, sealed_area
from sfc_core.planner import EventKind, OnlineEvasionPlanner, frontier_mask, narrate

from .truth import TruthTimeline

log = logging.getLogger(__name__)

DEFAULT_STRATEGY = "paper"
LOG_LINES = 200  # event lines in a snapshot
FRONTIER_SHOWN = 6  # frontier members written out in a log line before the ellipsis
_METRIC_BLOCK = 4096  # path points per cached (length, turns) prefix block
_CHUNK = 1 << 16  # planner events per advance() call

_MOVE, _VISIT, _DETECT, _FINISH = (int(k) for k in (EventKind.MOVE, EventKind.VISIT,
                                                   EventKind.DETECT, EventKind.FINISH))


# --------------------------------------------------------------------------- the timeline


def _fmt_set(front: list[int]) -> str:
    if len(front) > FRONTIER_SHOWN:
        return "{" + ", ".join(map(str, front[:FRONTIER_SHOWN])) + ", …}"
    return "{" + ", ".join(map(str, front)) + "}"


def _line(kind: int, cell: int, src: int, tgt: int, front: list[int],
          nxt: int | None = None) -> str:
    """One event as ``sfc_core.planner.narrate`` says it, and after a visit or a detection
    the frontier and the next target.  ``nxt`` is the target the planner chose next, when
    the log already holds it; without it the min rule's choice is the smallest frontier
    member, and other rules' is not known yet."""
    head = narrate(kind, cell, src, tgt)
    if kind == _MOVE or kind == _FINISH:
        return head
    if not front:
        return f"{head}; frontier {{}}; nothing left to visit"
    if nxt is None:
        # Algorithm 1 takes p = min(A(V, G) - O) next: the smallest frontier member.
        return f"{head}; frontier {_fmt_set(front)}; next target {front[0]}"
    return f"{head}; frontier {_fmt_set(front)}; next target {nxt}"


class _Walker:
    """V (visit counts), O and A(V, G) - O after the first ``t`` events of a log."""

    def __init__(self, layout: Layout, min_rule: bool = True) -> None:
        self.layout = layout
        # Whether p = min(A(V, G) - O) over this log's G (the paper's rule, unified): then a
        # line names the next target before the planner has chosen it.
        self.min_rule = min_rule
        self.ptr = layout.graph.nbr_ptr
        self.idx = layout.graph.nbr_idx
        self.t = -1  # not seeded
        self.visits = np.zeros(0, np.int32)
        self.detected = np.zeros(0, bool)
        self.infront = np.zeros(0, bool)
        self.front: list[int] = []

    def seed(self, t: int, visits: np.ndarray, detected: np.ndarray) -> None:
        front = frontier_mask(self.layout.graph, visits > 0, detected)
        self.t, self.visits, self.detected, self.infront = t, visits, detected, front
        self.front = np.flatnonzero(front).tolist()

    def _add(self, w: int) -> None:
        self.infront[w] = True
        bisect.insort(self.front, w)

    def _drop(self, w: int) -> None:
        if self.infront[w]:
            self.infront[w] = False
            del self.front[bisect.bisect_left(self.front, w)]

    def forward(self, ev, t_to: int, lines: dict, lo: int) -> None:
        """Apply events [self.t, t_to); write the lines of those >= lo."""
        a = self.t
        kinds, cells, srcs, tgts = (x[a:t_to].tolist() for x in ev)
        nxts = self._next_targets(ev, a, t_to)
        ptr, idx, visits = self.ptr, self.idx, self.visits
        detected, infront = self.detected, self.infront
        for j, kind in enumerate(kinds):
            c = cells[j]
            if kind == _MOVE:
                visits[c] += 1
            elif kind == _VISIT:
                visits[c] += 1
                self._drop(c)
                for w in idx[ptr[c] : ptr[c + 1]].tolist():
                    if visits[w] == 0 and not detected[w] and not infront[w]:
                        self._add(w)
            elif kind == _DETECT:
                detected[c] = True
                self._drop(c)
            i = a + j
            if i >= lo and i not in lines:
                lines[i] = _line(kind, c, srcs[j], tgts[j], self.front[: FRONTIER_SHOWN + 1],
                                 nxts[j])
        self.t = t_to

    def _next_targets(self, ev, a: int, b: int) -> list:
        """The target of the event after each of [a, b), where the rule is not the min rule
        and the log already holds that event (else None)."""
        if self.min_rule:
            return [None] * (b - a)
        tg = ev[3]
        out = tg[a + 1 : b + 1].tolist()
        return out + [None] * (b - a - len(out))

    def backward(self, ev, t_to: int, lines: dict, lo: int) -> None:
        """Undo events [t_to, self.t), newest first; write the lines of those >= lo first."""
        b = self.t
        kinds, cells, srcs, tgts = (x[t_to:b].tolist() for x in ev)
        nxts = self._next_targets(ev, t_to, b)
        ptr, idx, visits, detected = self.ptr, self.idx, self.visits, self.detected
        for j in range(len(kinds) - 1, -1, -1):
            kind, c, i = kinds[j], cells[j], t_to + j
            if i >= lo and i not in lines:
                lines[i] = _line(kind, c, srcs[j], tgts[j], self.front[: FRONTIER_SHOWN + 1],
                                 nxts[j])
            if kind == _MOVE:
                visits[c] -= 1
            elif kind == _VISIT:
                visits[c] -= 1
                for w in idx[ptr[c] : ptr[c + 1]].tolist():
                    if self.infront[w]:  # still next to V without c?
                        nb_w = idx[ptr[w] : ptr[w + 1]]
                        if not (visits[nb_w] > 0).any():
                            self._drop(w)
                self._add(c)  # c was the target, so in A(V, G) - O before
            elif kind == _DETECT:
                detected[c] = False
                self._add(c)
        self.t = t_to


class Run(TruthTimeline):
    """One run: the live planner, its event log as a timeline, and the edits along it."""

    def __init__(self, layout: Layout, blocked: np.ndarray, start: int,
                 strategy: str = DEFAULT_STRATEGY, crossing: str = "unified") -> None:
        self.layout = layout
        self.start = int(start)
        self.strategy = strategy
        # A mosaic's crossing between regions: "unified" (Algorithm 1 on the whole mosaic
        # graph) or "handover" (sfc_core.planner.handover's region-by-region stepper).
        self.crossing = crossing if layout.is_mosaic else "unified"
        TruthTimeline.__init__(self, blocked)
        self.planner = self._new_planner()
        self.path_buf: np.ndarray  # the path so far in its first path_len entries
        self._new_path_buffer(1024, None)
        self.moves_cum = np.zeros(1024, np.int64)  # moves after event i
        self.visits_cum = np.zeros(1024, np.int64)  # first visits after event i
        self._blocks: list[tuple[float, int]] = [(0.0, 0)]
        self.lines: dict[int, str] = {}
        self.walker = _Walker(layout, strategy == "paper" and self.crossing == "unified")
        _warm_up_metrics()

    def _new_planner(self):
        """A fresh planner at t = 0 on the initial map (deterministic: ``truncate`` replays
        one to rebuild the run at t)."""
        if self.crossing == "handover":
            from sfc_core.planner import HandoverPlanner

            assert self.layout.mosaic is not None  # the handover crosses a mosaic only
            return HandoverPlanner(self.layout.mosaic, self.init_mask, self.start, self.strategy)
        return OnlineEvasionPlanner(self.layout.graph, self.init_mask, self.start, self.strategy)

    @property
    def handovers(self) -> list:
        """The handover crossing's A -> B -> C records so far ([] for the unified one)."""
        return list(getattr(self.planner, "handovers", ()))

    @property
    def sweep_from(self) -> int | None:
        """The handover crossing's event count at which its closing sweep-up began."""
        return getattr(self.planner, "sweep_from", None)

    # -- growing buffers ------------------------------------------------------------------
    def _new_path_buffer(self, cap: int, keep: int | None) -> None:
        buf = np.empty(max(cap, 16), np.int32)
        if keep is None:
            buf[0] = self.start
            self.path_len = 1
        else:
            buf[:keep] = self.path_buf[:keep]
            self.path_len = keep
        self.path_buf = buf

    def _ingest(self, a: int, b: int) -> None:
        """Book-keep events [a, b) just added to the planner's log."""
        lg = self.planner.log
        kind, cell = lg.kind[a:b], lg.cell[a:b]
        moved = kind <= _VISIT
        new_cells = cell[moved]
        need = self.path_len + len(new_cells)
        if need > len(self.path_buf):  # reallocate: old snapshots keep the old buffer
            self._new_path_buffer(max(need, 2 * len(self.path_buf)), self.path_len)
        self.path_buf[self.path_len : need] = new_cells
        self.path_len = need
        if b > len(self.moves_cum):
            cap = max(b, 2 * len(self.moves_cum))
            for name in ("moves_cum", "visits_cum"):
                old = getattr(self, name)
                new = np.zeros(cap, np.int64)
                new[:a] = old[:a]
                setattr(self, name, new)
        m0 = self.moves_cum[a - 1] if a else 0
        v0 = self.visits_cum[a - 1] if a else 0
        self.moves_cum[a:b] = m0 + np.cumsum(moved)
        self.visits_cum[a:b] = v0 + np.cumsum(kind == _VISIT)

    @property
    def total(self) -> int:
        return len(self.planner.log)

    @property
    def finished(self) -> bool:
        return self.planner.finished

    def detached_planner(self):
        """A private copy of the live planner at its last event, sharing only the read-only
        graphs and mosaic.  Run to end plans the rest on it off the controller's lock (the
        headless planner's way: no per-chunk bookkeeping), while the timeline goes on
        showing the live one; ``prepare_adopt`` and ``adopt`` then load its log."""
        return copy.deepcopy(self.planner, _shared_memo(self.planner))

    def prepare_adopt(self, planner, a: int) -> tuple:
        """The bookkeeping of a planner from ``detached_planner`` at event ``a`` (advanced
        since) for all its events: new buffers, built without touching this run, so the
        caller may do it off the lock; ``adopt`` then swaps them in.  Only valid while this
        run is as it was at the copy: off the lock, the caller must check that, and drop
        the result (or any error) if not."""
        b = len(planner.log)
        if b < a or planner.start != self.start:
            raise RuntimeError("adopt: that planner is not a continuation of this run")
        kind, cell = planner.log.kind[a:b], planner.log.cell[a:b]
        moved = kind <= _VISIT
        new_cells = cell[moved]
        keep = 1 + self.moves_at(a)
        path = np.empty(max(keep + len(new_cells), 16), np.int32)
        path[:keep] = self.path_buf[:keep]
        path[keep:keep + len(new_cells)] = new_cells
        cums = []
        for old, new in ((self.moves_cum, moved), (self.visits_cum, kind == _VISIT)):
            cum = np.empty(max(b, 1024), np.int64)
            cum[:a] = old[:a]
            np.cumsum(new, dtype=np.int64, out=cum[a:b])
            if a:
                cum[a:b] += old[a - 1]
            cums.append(cum)
        return planner, a, path, keep + len(new_cells), cums[0], cums[1]

    def adopt(self, prepared: tuple) -> None:
        """Make the planner of ``prepare_adopt`` the live one, with its bookkeeping."""
        planner, a, path, path_len, moves_cum, visits_cum = prepared
        self.settle_readers()  # the past is kept, but the buffers are swapped: be sure
        if a != self.total:
            raise RuntimeError("adopt: the run changed since prepare_adopt")
        self.planner = planner
        # Old snapshots keep views of the old buffers, as after a reallocation.
        self.path_buf, self.path_len = path, path_len
        self.moves_cum, self.visits_cum = moves_cum, visits_cum
        if a and len(planner.log) > a and not self.walker.min_rule:
            self.lines.pop(a - 1, None)  # its next target is known now: write it again

    def advance(self, n: int) -> int:
        """Run the live planner up to n more events; return how many came."""
        got_total = 0
        while n > 0 and not self.planner.finished:
            a = self.total
            got = self.planner.advance(min(n, _CHUNK))
            if got == 0:
                break
            self._ingest(a, a + got)
            if a and not self.walker.min_rule:
                self.lines.pop(a - 1, None)  # its next target is known now: write it again
            n -= got
            got_total += got
        return got_total

    # -- counts at t ----------------------------------------------------------------------
    def moves_at(self, t: int) -> int:
        return int(self.moves_cum[t - 1]) if t else 0

    def unique_at(self, t: int) -> int:
        return 1 + (int(self.visits_cum[t - 1]) if t else 0)

    def path_at(self, t: int) -> np.ndarray:
        view = self.path_buf[: 1 + self.moves_at(t)]
        view.setflags(write=False)
        return view

    # -- ground truth along the timeline (TruthTimeline) ---------------------------------
    def _reach_of(self, stamp: int, mask: np.ndarray) -> tuple[int, float]:
        # One search per ground truth, not per frame: on a mosaic of a million cells it
        # takes tens of milliseconds.
        if stamp not in self._reach:
            if len(self._reach) > 64:
                self._reach.clear()
            graph = self.layout.graph
            reached = graph.reachable_mask(self.start, mask)
            count = int(reached.sum())
            self._reach[stamp] = (count, sealed_area(graph, mask, self.start, count, reached))
        return self._reach[stamp]

    def record_edit(self, t: int, new_mask: np.ndarray) -> None:
        """Ground truth changes after t events (t == total): online, via set_blocked.
        Edits made at one pause merge into one entry."""
        assert t == self.total
        self.planner.set_blocked(self.new_head(t, new_mask))

    def truncate(self, t: int) -> None:
        """Drop the events after t: rebuild the planner at t by replaying the deterministic
        planner with the recorded edits, so stepping continues from there."""
        self.settle_readers()
        old = self.planner.log
        p = self._new_planner()
        keep = [e for e in self.edits if e.t <= t]
        m = self.init_mask.copy()
        for e in keep:
            _advance_exact(p, e.t - len(p.log))
            m[e.idx] = e.vals
            p.set_blocked(m)
        _advance_exact(p, t - len(p.log))
        lg = p.log
        if len(lg) != t or not (
            np.array_equal(lg.kind, old.kind[:t]) and np.array_equal(lg.cell, old.cell[:t])
            and np.array_equal(lg.source, old.source[:t])
            and np.array_equal(lg.target, old.target[:t])
        ):
            raise RuntimeError(f"replaying the planner to t={t} did not reproduce its log")
        p.seconds = self.planner.seconds
        self.planner = p
        self.head = self.mask_at(t)
        self.edits = keep
        keep_path = 1 + self.moves_at(t)
        self._new_path_buffer(max(2 * keep_path, 1024), keep_path)
        b = (keep_path - 1) // _METRIC_BLOCK
        del self._blocks[b + 1 :]
        # The line of event t - 1 named the dropped event t's target unless the rule is min.
        last = t if self.walker.min_rule else t - 1
        self.lines = {i: s for i, s in self.lines.items() if i < last}
        if self.walker.t > t:
            self.walker.t = -1

    # -- state at t -----------------------------------------------------------------------
    def _arrays_at(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        n = self.layout.n
        visits = np.bincount(self.path_at(t), minlength=n).astype(np.int32)
        lg = self.planner.log
        detected = np.zeros(n, dtype=bool)
        kind = lg.kind[:t]
        detected[lg.cell[:t][kind == _DETECT]] = True
        return visits, detected

    def walk_to(self, t: int) -> _Walker:
        """Move the walker to t and make sure the lines of the last LOG_LINES events exist."""
        w = self.walker
        lg = self.planner.log
        ev = (lg.kind, lg.cell, lg.source, lg.target)
        lo = max(0, t - LOG_LINES)
        far = max(512, self.layout.n // 128)
        if len(self.lines) > 50_000:
            self.lines = {i: s for i, s in self.lines.items() if lo - 1000 <= i < t + 1000}
        if w.t < 0 or abs(t - w.t) > far:
            missing = next((i for i in range(lo, t) if i not in self.lines), None)
            at = t if missing is None else missing
            w.seed(at, *self._arrays_at(at))
        if t > w.t:
            w.forward(ev, t, self.lines, lo)
        elif t < w.t:
            w.backward(ev, t, self.lines, lo)
        missing = next((i for i in range(lo, t) if i not in self.lines), None)
        if missing is not None:
            w.backward(ev, missing, self.lines, lo)
            w.forward(ev, t, self.lines, lo)
        return w

    def target_route(self, t: int, current: int) -> tuple[int | None, list[int]]:
        """p and the rest of R after t events, as the planner's log records them."""
        lg = self.planner.log
        if t == 0 or int(lg.kind[t - 1]) != _MOVE:
            return None, []
        p = int(lg.target[t - 1])
        total = self.total
        j, step = t, 64
        while j < total:  # the route's remaining MOVE events, searched in growing windows
            window = lg.kind[j : j + step]
            off = np.flatnonzero(window != _MOVE)
            if off.size:
                j += int(off[0])
                break
            j += len(window)
            step *= 8
        rest = lg.cell[t:j].tolist()
        if j == total and self.planner.target == p:
            rest += self.planner.route[1:-1]
        return p, [current, *rest, p]

    def length_turns(self, P: int) -> tuple[float, int]:
        """Path length and turns of the first P path points, through sfc_core.metrics on
        cached prefix blocks, so a frame costs O(block) instead of O(path)."""
        centres = self.layout.graph.centres
        path = self.path_buf
        B = _METRIC_BLOCK
        j = (P - 1) // B
        if j - len(self._blocks) >= 8:
            self._bulk_blocks(j)
        while len(self._blocks) <= j:
            k = len(self._blocks)
            a = (k - 1) * B
            L0, T0 = self._blocks[k - 1]
            seg_t = path[a - 1 : k * B + 1] if k >= 2 else path[: k * B + 1]
            self._blocks.append(
                (L0 + path_length(centres, path[a : k * B + 1]), T0 + count_turns(centres, seg_t))
            )
        L0, T0 = self._blocks[j]
        seg_t = path[j * B - 1 : P] if j >= 1 else path[:P]
        return L0 + path_length(centres, path[j * B : P]), T0 + count_turns(centres, seg_t)

    def _bulk_blocks(self, j: int) -> None:
        """Blocks up to j in one compiled pass (``sfc_core.metrics.block_length_turns``):
        after a run to end loads a long log, numpy block by block would cost a second at
        iteration 10."""
        k0 = len(self._blocks)
        lengths, turns = block_length_turns(self.layout.graph.centres, self.path_buf, k0,
                                            j - k0 + 1, _METRIC_BLOCK)
        L0, T0 = self._blocks[-1]
        for dL, dT in zip(np.cumsum(lengths).tolist(), np.cumsum(turns).tolist()):
            self._blocks.append((L0 + dL, T0 + int(dT)))


@functools.cache
def _warm_up_metrics() -> None:
    """Compile (or load from numba's cache) ``block_length_turns`` with the first run, not
    inside the first run to end's final frame."""
    block_length_turns(np.zeros((2, 2)), np.zeros(2, np.int32), 1, 0, 1)


def _shared_memo(planner) -> dict:
    """A deepcopy memo that maps the planner's graphs and mosaic (and everything they hold)
    to themselves: they are read-only, and copying a million-cell graph per run to end would
    cost more than the copy of the planner's own state."""
    memo: dict = {}
    # A handover planner holds the planner of the region in progress as one of its fields.
    inner = [v for v in vars(planner).values() if isinstance(v, OnlineEvasionPlanner)]
    for p in (planner, *inner):
        for name in ("graph", "mosaic"):
            obj = getattr(p, name, None)
            if obj is None:
                continue
            memo[id(obj)] = obj
            for v in vars(obj).values():
                memo[id(v)] = v
    return memo


def _advance_exact(p: OnlineEvasionPlanner, k: int) -> None:
    while k > 0:
        got = p.advance(min(k, _CHUNK))
        if got == 0:
            return
        k -= got


class RunView:
    """The planner's run as it stood at t, in the shape ``compute_metrics`` reads."""

    def __init__(self, graph, blocked, start, visited, detected, moves, seconds):
        self.graph = graph
        self.blocked = blocked
        self.start = start
        self.visited = visited
        self.detected = detected
        self.moves = moves
        self.seconds = seconds
        # length and turns come from Run.length_turns (prefix blocks); a one-point path
        # keeps compute_metrics from walking the whole path every frame.
        self.path = np.array([start], np.int32)

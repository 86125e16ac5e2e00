"""What the view draws: the typed ``Snapshot`` of the session at the cursor t, and the one
place that builds it.

A snapshot is immutable (its arrays read-only), so the view and the panel can keep one
across frames and compare versions.  Its records are typed: ``SnapshotMetrics`` (read also
as a mapping, ``m["coverage"]``, for the panel's table), ``RegionView`` and
``HandoverMark`` (named tuples: the view unpacks them positionally).

Its metrics and coverage series are computed when first read (``Later``), not when it is
built: a playing run gets a snapshot every step (the scene draws each), but the panel reads
those two at its text rate (2 Hz), and building them every step was a third of a class
server's interpreter time (issue 28).  They read the run's recorded past, which stepping
only appends to; whatever rewrites it (an edit mid-run, a stopped agent) first settles the
snapshots still waiting (``TruthTimeline.settle_readers``), so the content is what it was
when built.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.layout import Layout
from sfc_core.metrics import compute_metrics

from .agents import AgentsRun
from .mapstate import carry_note
from .mode import Mode
from .timeline import DEFAULT_STRATEGY, LOG_LINES, Run, RunView

if TYPE_CHECKING:
    from .controller import Controller

log = logging.getLogger("app.session")

SERIES_POINTS = 400  # coverage-over-time samples
MOVER_TRAIL = 6  # steps ahead of each mover drawn as its faint trail


class Later:
    """A snapshot field's value, computed on first read under ``lock`` (the controller's:
    the run it reads is advanced under it), then kept."""

    __slots__ = ("_fn", "_lock", "_value", "__weakref__")

    def __init__(self, fn: Callable[[], Any], lock: Any) -> None:
        self._fn: Callable[[], Any] | None = fn
        self._lock = lock
        self._value: Any = None

    def resolve(self) -> Any:
        if self._fn is not None:
            with self._lock:
                fn = self._fn
                if fn is not None:
                    self._value = fn()
                    self._fn = None
        return self._value


class _Lazily:
    """A dataclass field that may hold a ``Later``: read, it is the computed value."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, cls: Any = None) -> Any:
        if obj is None:
            return self
        v = obj.__dict__[self.name]
        if isinstance(v, Later):
            v = v.resolve()
            obj.__dict__[self.name] = v
        return v

    def __set__(self, obj: Any, value: Any) -> None:  # the dataclass's __init__ only
        obj.__dict__[self.name] = value


def _lazily(cls: type, *names: str) -> None:
    for name in names:
        setattr(cls, name, _Lazily(name))


@dataclass(frozen=True)
class SnapshotMetrics(Mapping):
    """``sfc_core.metrics.Metrics`` of a run at t, with its path length and turns, and the
    event count t.  A read-only mapping too (``dict(m)`` gives the run JSON's metrics)."""

    moves: int
    unique: int
    revisits: int
    reachable: int
    coverage: float
    blocked: int
    detected: int
    undetected: int
    length: float
    turns: int
    seconds: float
    sealed_area: float
    events: int

    def __getitem__(self, key: str):
        if key not in _METRIC_KEYS:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(_METRIC_KEYS)

    def __len__(self) -> int:
        return len(_METRIC_KEYS)

    def as_dict(self) -> dict:
        return dict(self)


_METRIC_KEYS = tuple(f.name for f in dataclasses.fields(SnapshotMetrics))


@dataclass(frozen=True, eq=False)
class AgentView:
    """One agent of a run of several (issue 11) as it stood at clock step t."""

    index: int
    start: int
    current: int
    target: int | None  # p, the cell it is heading for (None between targets)
    path: np.ndarray  # its cells up to t, start first (waits left out), read-only
    segment: tuple[int, int] | None  # the index range it owns at t (stealing changes it)
    status: str  # "active", "finished" or "failed"
    moves: int
    waits: int
    visited: int  # first visits it made up to t, its start included
    finished_at: int | None  # the step it finished at, when that is <= t
    failed_at: int | None  # the step it was stopped at, when that is <= t
    route: tuple[int, ...] = ()  # R still to walk at t, [c, ..., p] (() without a target)


def agent_views(run: AgentsRun, t: int) -> tuple[AgentView, ...]:
    """Every agent of a run of several at step t, read off the recorded planner."""
    rec = run.rec
    segs = rec.segments_at(t)
    visited = run.visited_by_at(t)
    out = []
    for i, (status, fin, fail) in enumerate(run.status_at(t)):
        a, b = (int(v) for v in segs[i])
        tg = int(rec.targets[t, i])
        target = None if tg < 0 or status != "active" else tg
        out.append(AgentView(
            index=i, start=int(run.starts[i]), current=int(rec.pos[t, i]),
            target=target, path=run.agent_path(i, t),
            segment=None if a < 0 else (a, b), status=status, moves=int(rec.moves[t, i]),
            waits=int(rec.waits[t, i]), visited=int(visited[i]), finished_at=fin,
            failed_at=fail, route=() if target is None else run.agent_route(i, t, target)))
    return tuple(out)


@dataclass(frozen=True)
class RegionView:
    """A mosaic region as the view draws it: its rectangle in the unit square, its
    iteration and curve."""

    x0: float
    y0: float
    x1: float
    y1: float
    iteration: int
    curve: str


@dataclass(frozen=True)
class HandoverMark:
    """One A -> B -> C handover (``sfc_core.planner.Handover``): the region entered, the
    three waypoints, and the event counts at which the agent stood on A (the crossing
    began), stood on B (about to sense C) and had moved onto C."""

    region: int
    a: int
    b: int
    c: int
    t_a: int
    t_b: int
    t_c: int


@dataclass(frozen=True, eq=False)
class CompareSnapshot:
    """Run B of compare mode at its own cursor t = min(clock, its total).  B's waypoints
    index B's lattice (``cells``, ``side``), which may differ from A's."""

    curve: str
    strategy: str
    iteration: int
    side: int
    cells: np.ndarray  # (n_B, 2) int32, B's curve's cell per waypoint
    start: int  # B's start waypoint (on A's start cell)
    path: np.ndarray  # B's waypoints occupied up to t (start first), read-only
    current: int
    finished: bool  # B's planner has finished
    metrics: SnapshotMetrics  # B at t
    t: int
    total: int
    follows_curve: bool = False  # B's curve was left "same as A"
    follows_strategy: bool = False  # B's strategy was left "same as A"
    # On a mosaic, B runs on A's mosaic (same cells) with its own crossing between regions.
    crossing: str = "unified"
    follows_crossing: bool = True  # B's crossing was left "same as A"
    cell_block: np.ndarray | None = None  # (n_B,) each waypoint's side in finest cells
    coverage_series: tuple = ()  # B's (moves, coverage %) samples up to t
    log: tuple = ()  # B's last <= 200 event lines up to t
    log_first: int = 0  # B's event index of log[0]
    agents: tuple[AgentView, ...] = ()  # B's agents when the runs share the clock
    k: int = 1  # B's agent count
    follows_agents: bool = True  # B's agent count was left "same as A"
    # B's own state at t, on B's waypoints, for its own grid beside A's (issue 22 §4):
    # ground truth in effect, O, visit counts, A(V, G) - O, and on a mosaic the
    # [y, x] -> waypoint map of A's mosaic (None on a lattice).
    blocked: np.ndarray | None = None
    detected: np.ndarray | None = None
    visit_count: np.ndarray | None = None
    frontier: np.ndarray | None = None
    order: np.ndarray | None = None
    # B's target p and the route R = [c, ..., p] still to walk at t, as A's (None / ()
    # between targets, and for B's several agents, which draw their own)
    target: int | None = None
    route: tuple[int, ...] = ()


_lazily(CompareSnapshot, "metrics", "coverage_series")


@dataclass(frozen=True, eq=False)
class Snapshot:
    """Everything the view draws, at the timeline cursor t (0..total).  Arrays are
    read-only and never change after the snapshot is made."""

    version: int  # increases on every change
    grid_version: int  # increases when curve/iteration (the cell layout) changes
    curve: str
    iteration: int
    side: int  # grid side in cells
    cells: np.ndarray  # (n, 2) int32, the curve's cell per waypoint
    start: int
    blocked: np.ndarray  # (n,) bool ground truth (in effect at t)
    detected: np.ndarray  # (n,) bool, O at time t
    visit_count: np.ndarray  # (n,) int32 at time t (0 = not visited)
    current: int  # c at time t
    target: int | None  # p at time t
    route: list[int]  # [c, ..., p] still to walk at time t ([] if none)
    frontier: np.ndarray  # A(V,G)-O at time t, ascending
    path: np.ndarray  # waypoints occupied up to t (start first)
    t: int  # cursor (number of events applied)
    total: int  # events computed so far
    mode: Mode
    metrics: SnapshotMetrics  # at time t
    log: list[str]  # last <= 200 event lines up to t, in the paper's words
    coverage_series: list[tuple[int, float]]  # (moves, coverage %) samples
    speed: float  # steps per second, 1..10000
    scenario_name: str
    description: str = ""
    log_first: int = 0  # event index of log[0]
    busy: bool = False  # run_to_end in progress
    warnings: tuple[str, ...] = ()  # from the last load (map padding, ...) or start-up
    finished: bool = False  # the live planner has finished (the run's last event is FINISH)
    strategy: str = DEFAULT_STRATEGY  # run A's next-waypoint rule
    compare: CompareSnapshot | None = None  # run B, when compare mode is on
    clock: int = 0  # the shared step cursor (== t unless compare is on and A ended first)
    clock_total: int = 0  # the cursor's range: max(A's total, B's total)
    # A mosaic (regions with their own iterations); None entries on a single lattice.
    # ``side`` is then the finest lattice and ``cells`` each waypoint's lower-left corner.
    cell_block: np.ndarray | None = None  # (n,) each waypoint's side in finest cells
    order: np.ndarray | None = None  # (side, side) [y, x] -> the waypoint covering it
    regions: tuple[RegionView, ...] | None = None
    cell_region: np.ndarray | None = None  # (n,) region of each waypoint
    crossing: str = "unified"  # the run's crossing between a mosaic's regions
    handovers: tuple[HandoverMark, ...] = ()  # with crossing "handover", those so far
    sweep_from: int | None = None  # the event count the handover's closing sweep-up began at
    # The map's provenance (app.session.mapstate): edited since it was loaded; on a lattice
    # other than the one it was drawn on, what carrying it over did; what Undo and Redo
    # would do.
    edited: bool = False
    drawn_lattice: tuple | None = None  # (curve, iteration) the map was drawn on
    lattice_note: str = ""
    undo_label: str | None = None
    redo_label: str | None = None
    restored_at: float | None = None  # the autosave's time, while its session is untouched
    autosave_error: str | None = None  # the last autosave write failed: why
    static_name: str = ""  # the static scenario the map was loaded from ("" for an upload)
    # Several agents (issue 11): the Agents control, the split, and each agent at t.  With
    # ``agents`` non-empty, t counts clock steps (every agent's tick), ``path``, ``current``
    # are agent 0's and V, O and the frontier are the shared ones.  Empty for the classic
    # single-agent run (and its event timeline).
    k: int = 1
    split: str = "balanced"
    agents: tuple[AgentView, ...] = ()
    overlap: int = 0  # cells visited by more than one agent up to t
    # Obstacles that change with time (issue 12), at the cursor's step: the cells the
    # schedule's spans block then (``blocked`` is the static truth), each mover's cell as
    # the planner recorded it (-1 before it appears) and its next MOVER_TRAIL cells.
    dynamic: bool = False
    spans: np.ndarray | None = None  # (n,) bool
    movers: np.ndarray | None = None  # (M,) int32
    mover_trail: np.ndarray | None = None  # (M, MOVER_TRAIL) int32
    # 3D curves (issue 13): 3, and then ``cells`` is (n, 3) (x, y, z) and ``side`` the
    # cube's side; ``voxel_grid`` (side, side, side) [z, y, x] -> waypoint.
    dim: int = 2
    voxel_grid: np.ndarray | None = None


_lazily(Snapshot, "metrics", "coverage_series")


def _dynamic_at(run: Run | AgentsRun, t: int) -> dict:
    """The snapshot's dynamic fields of a run at step t (none for a static one)."""
    if not isinstance(run, AgentsRun) or not run.dynamic:
        return {}
    out = {"dynamic": True, "spans": run.spans_at(t), "movers": run.movers_at(t).copy(),
           "mover_trail": run.mover_trail(t, MOVER_TRAIL)}
    for a in out.values():
        if isinstance(a, np.ndarray):
            a.setflags(write=False)
    return out


def handover_marks(run: Run) -> tuple[HandoverMark, ...]:
    return tuple(HandoverMark(h.region, h.a, h.b, h.c, h.t_a, h.t_b, h.t_c)
                 for h in run.handovers)


def region_views(layout: Layout) -> tuple[RegionView, ...] | None:
    if layout.mosaic is None:
        return None
    out = []
    for r in layout.mosaic.regions:
        x0, y0, x1, y1 = r.rect
        out.append(RegionView(x0, y0, x1, y1, r.iteration, r.curve))
    return tuple(out)


def run_metrics(run: Run | AgentsRun, t: int, visits: np.ndarray, detected: np.ndarray,
                blocked: np.ndarray, seconds: float | None = None) -> SnapshotMetrics:
    """The run's metrics after its first t events (ground truth ``blocked`` then); for a
    run of several agents, after t clock steps, over all of them.  ``seconds``: the
    planner's time as it was then (default: now)."""
    stamp = run.stamp_at(t)
    view = RunView(run.layout.graph, blocked, run.start, visits > 0, detected,
                   run.moves_at(t), run.planner.seconds if seconds is None else seconds)
    m = compute_metrics(view, reachable=run.reachable(stamp, blocked),
                        sealed=run.sealed_area(stamp, blocked))
    extra: dict = {}
    if isinstance(run, AgentsRun):
        length, turns = run.length_turns_at(t)
        # every move that found no new cell; each agent's start is its own first cell
        extra["revisits"] = m.moves - m.unique + len(np.unique(run.starts))
        extra["events"] = run.events_at(t)
    else:
        length, turns = run.length_turns(1 + run.moves_at(t))
    return SnapshotMetrics(**{**dataclasses.asdict(m), "length": length, "turns": turns,
                              "events": t, **extra})


def coverage_series(run: Run | AgentsRun, t: int) -> list[tuple[int, float]]:
    """(moves, coverage %) samples of a run over its first t events (clock steps for a run
    of several agents)."""
    if isinstance(run, AgentsRun):
        return run.coverage_series(t, SERIES_POINTS)
    ts = np.unique(np.linspace(0, t, min(t + 1, SERIES_POINTS)).round().astype(np.int64))
    prev = np.maximum(ts - 1, 0)
    moves = np.where(ts > 0, run.moves_cum[prev], 0)
    unique = 1 + np.where(ts > 0, run.visits_cum[prev], 0)
    edit_ts = np.array([e.t for e in run.edits], dtype=np.int64)
    ver = np.searchsorted(edit_ts, ts, side="right")
    reach = np.empty(len(ts), np.float64)
    for v in np.unique(ver).tolist():
        if v == 0:
            stamp, mask = run.init_stamp, run.init_mask
        else:
            e = run.edits[v - 1]
            stamp, mask = e.stamp, run.mask_at(e.t)
        reach[ver == v] = max(1, run.reachable(stamp, mask))
    cov = 100.0 * unique / reach
    return list(zip(moves.tolist(), cov.tolist()))


class SnapshotBuilder:
    """Builds the controller's snapshot, once per version, and the carry-over note (once
    per drawn map, lattice and overlays)."""

    def __init__(self, ctl: Controller) -> None:
        self.ctl = ctl
        self._snap: Snapshot | None = None
        self._note_key: tuple = (None, None, None)  # (drawn, layout, overlays) of _note
        self._note = ""

    def later(self, run: Run | AgentsRun, fn: Callable[[], Any]) -> Any:
        """``fn()`` when first read; settled first if ``run``'s past is rewritten.  (A
        ``Later``, typed as the value a snapshot's field gives when read.)"""
        lazy = Later(fn, self.ctl.lock)
        run.keep_reading(lazy)
        return lazy

    def _metrics_later(self, run: Run | AgentsRun, t: int, visits: np.ndarray,
                       detected: np.ndarray, blocked: np.ndarray) -> Any:
        seconds = run.planner.seconds  # the planner's clock runs on: read it now
        return self.later(run, lambda: run_metrics(run, t, visits, detected, blocked,
                                                   seconds))

    def build(self) -> Snapshot:
        """The snapshot at the current version (the caller holds the lock)."""
        ctl = self.ctl
        version = ctl.version
        if self._snap is not None and self._snap.version == version:
            return self._snap
        maps, run = ctl.maps, ctl.run
        voxels = ctl.voxels
        layout: Layout = voxels.layout if voxels.layout is not None else maps.layout
        t = min(ctl.cursor, run.total)  # A's own cursor (A may have finished before B)
        w = run.walk_to(t)
        visits = w.visits.copy()
        detected = w.detected.copy()
        frontier = np.array(w.front, dtype=np.int32)
        path = run.path_at(t)
        current = int(path[-1])
        target, route = run.target_route(t, current)
        blocked = run.mask_at(t)
        lo = max(0, t - LOG_LINES)
        if isinstance(run, AgentsRun):
            lo, lines = run.log_lines(t, LOG_LINES)
        else:
            lines = [run.lines[i] for i in range(lo, t)]
        for a in (visits, detected, frontier):
            a.setflags(write=False)
        mosaic = layout.mosaic if layout.is_mosaic else None
        history = maps.history
        if voxels.active:
            undo_label = voxels.undo[-1][2] if voxels.undo else None
            redo_label = voxels.redo[-1][2] if voxels.redo else None
            dim3: dict[str, Any] = {"dim": 3, "voxel_grid": voxels.grid}
        else:
            undo_label = history.undo[-1].label if history.undo else None
            redo_label = history.redo[-1].label if history.redo else None
            dim3 = {}
        saver = ctl.saving.saver
        snap = Snapshot(
            version=version,
            grid_version=ctl.grid_version,
            curve=layout.curve,
            iteration=layout.iteration,
            side=voxels.side if voxels.active else layout.side,
            cells=layout.cells,
            start=run.start,
            blocked=blocked,
            detected=detected,
            visit_count=visits,
            current=current,
            target=target,
            route=route,
            frontier=frontier,
            path=path,
            t=t,
            total=run.total,
            mode=ctl.mode,
            metrics=self._metrics_later(run, t, visits, detected, blocked),
            log=lines,
            coverage_series=self.later(run, lambda: coverage_series(run, t)),
            speed=ctl.speed,
            scenario_name=voxels.name if voxels.active else maps.name,
            description=voxels.description if voxels.active else maps.description,
            log_first=lo,
            busy=ctl.busy,
            warnings=voxels.warnings if voxels.active else maps.warnings,
            finished=run.finished,
            strategy=run.strategy,
            compare=self._compare(),
            clock=ctl.cursor,
            clock_total=ctl.clock_total(),
            static_name=(voxels.origin if voxels.active else maps.origin) or "",
            cell_block=None if mosaic is None else layout.block,
            order=None if mosaic is None else layout.order,
            regions=region_views(layout),
            cell_region=None if mosaic is None else mosaic.region,
            crossing=run.crossing,
            handovers=handover_marks(run),
            sweep_from=run.sweep_from,
            edited=voxels.edited if voxels.active else maps.edited,
            drawn_lattice=None if maps.drawn is None or voxels.active else maps.drawn.lattice,
            lattice_note="" if voxels.active else self._lattice_note(),
            undo_label=undo_label,
            redo_label=redo_label,
            restored_at=ctl.saving.restored_at,
            autosave_error=None if saver is None else saver.last_error,
            k=ctl.agents,
            split=ctl.split,
            agents=agent_views(run, t) if isinstance(run, AgentsRun) else (),
            overlap=run.overlap_at(t) if isinstance(run, AgentsRun) else 0,
            **_dynamic_at(run, t),
            **dim3,
        )
        self._snap = snap
        return snap

    def _lattice_note(self) -> str:
        maps = self.ctl.maps
        key = (maps.drawn, maps.layout, maps.overlays)
        if any(a is not b for a, b in zip(key, self._note_key)):
            state = maps.capture()
            drawn = maps.drawn
            carried = (None if drawn is None or not state.derived
                       else maps.carried(drawn, maps.layout.side))
            self._note_key, self._note = key, carry_note(state, carried)
        return self._note

    def _compare(self) -> CompareSnapshot | None:
        cmp = self.ctl.comparison
        rb = cmp.run_b
        if rb is None:
            return None
        t = min(self.ctl.cursor, rb.total)
        w = rb.walk_to(t)
        visits = w.visits.copy()
        detected = w.detected.copy()
        frontier = np.array(w.front, dtype=np.int32)
        blocked = rb.mask_at(t)
        for a in (visits, detected, frontier):
            a.setflags(write=False)
        path = rb.path_at(t)
        target, route = rb.target_route(t, int(path[-1]))
        lo = max(0, t - LOG_LINES)
        if isinstance(rb, AgentsRun):
            lo, lines = rb.log_lines(t, LOG_LINES)
        else:
            lines = [rb.lines[i] for i in range(lo, t)]
        assert cmp.spec is not None  # run B exists only with compare on
        curve_spec, strategy_spec, crossing_spec = cmp.spec
        return CompareSnapshot(
            curve=rb.layout.curve,
            strategy=rb.strategy,
            iteration=rb.layout.iteration,
            side=rb.layout.side,
            cells=rb.layout.cells,
            start=rb.start,
            path=path,
            current=int(path[-1]),
            finished=rb.finished,
            metrics=self._metrics_later(rb, t, visits, detected, blocked),
            t=t,
            total=rb.total,
            follows_curve=curve_spec is None,
            follows_strategy=strategy_spec is None,
            crossing=rb.crossing,
            follows_crossing=crossing_spec is None,
            cell_block=rb.layout.block,
            coverage_series=self.later(rb, lambda: tuple(coverage_series(rb, t))),
            log=tuple(lines),
            log_first=lo,
            agents=agent_views(rb, t) if isinstance(rb, AgentsRun) else (),
            k=rb.k if isinstance(rb, AgentsRun) else 1,
            follows_agents=cmp.agents is None,
            blocked=blocked,
            detected=detected,
            visit_count=visits,
            frontier=frontier,
            order=rb.layout.order if rb.layout.is_mosaic else None,
            target=target,
            route=tuple(route),
        )

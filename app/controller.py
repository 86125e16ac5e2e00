"""The viewer's state machine: one shared scenario and one run, behind one lock.

Everything the browser tabs do goes through ``Controller``; it never imports viser.  The
view asks for a ``Snapshot`` (everything it draws, at the timeline cursor t) and is told
after each change (``subscribe``).

The map is a ``sfc_core.layers.MapLayers``: the scenario's shapes rasterised at the
current iteration, and a hand layer of cells over them.  Clicks, rectangles, random clutter
and everything a file gives as indices, cells or a map go to the hand layer as *cells*, not
waypoint indices, so switching curves keeps the same map, and changing the iteration carries
it over by area.

The run (``app/timeline.py``).  One planner runs live (``OnlineEvasionPlanner``, or on a
mosaic with the handover crossing ``HandoverPlanner``); its event log is the timeline.  The
state at t (V, O, c, p, R, A(V,G) - O) is read off the log's first t events: visit counts
and O move incrementally with the cursor, the frontier is kept as a sorted list updated per
event (rebuilt vectorised from the CSR arrays on long jumps), c is the t-th path point, and
p and R are the target and the remaining MOVE events of the route in progress.  Nothing of
Algorithm 1's choices is re-done here.  Ground-truth edits while paused go to the live
planner through ``set_blocked`` (so only cells it has not sensed can change what it does;
cells it has visited cannot be blocked) and are recorded as (t, cells changed).  Stepping
after scrubbing back walks the recorded events again; an edit after scrubbing back to t
branches: the planner is rebuilt at t by replaying the deterministic planner with the
recorded edits, and the events (and edits) after t are dropped.

Modes: READY (t=0, nothing stepped), RUNNING (the viewer loop calls ``tick``), PAUSED,
FINISHED (the cursor is on the FINISH event).  Edits while RUNNING pause first; while
PAUSED they take effect online; otherwise they start a fresh run at READY.  EDITING is in
the enum for the view's sake but never produced: a planner at t=0 costs next to nothing.

Strategy.  The next-waypoint rule (``sfc_core.strategies``: "paper", the default,
"nearest", "ba-star") is controller state, not part of the scenario (its schema has no such
field, so scenario files and the autosave stay as they are); ``set_strategy`` starts a fresh
run at READY like a curve change does, and the run JSON records it.

Compare mode (``set_compare``).  A second run B on the same map with another curve and/or
strategy: the same blocked cells (B on another lattice, peano's 3^k, takes the iteration
whose side is nearest and the map carried by area, ``MapLayers.carried``) and the same start
cell (on another lattice: the lowest free waypoint of B on the start cell's area).  Both
runs share one cursor, the step clock t: each run shows min(t, its own total), so a step is
one event of each, and a run that finished early stays on its FINISH event while the other
goes on; the clock runs to the longer run's end.  Step, play, tick, run to end, reset and
scrub drive both.  While compare is on, every map edit (paused or not), a start, curve,
iteration or strategy change, a load, and any change of B's choice restart both runs at
t = 0 (no online edits: the two runs would no longer share one map history).  Turning
compare off keeps run A where it is.  On a mosaic, B keeps A's regions and their curves and
may take another strategy and/or crossing (unified against handover, side by side); a
choice that stops fitting (B's own curve on a mosaic, B's own crossing on a plain grid)
turns compare off.

Tight spaces and the sensing radius (Sec. IV).  ``refine`` runs ``sfc_core.refine.refine``
on the current map and moves to the iteration where the sealed area first reached its
minimum; ``suggest_iteration`` answers Eq. (1) (``sfc_core.sensing``) for a region side L and
a sensing radius s on the current curve, and ``use_suggested_iteration`` switches to it.

Mosaics (project issue 5, ``app.regions``).  A scenario with regions (``Scenario.mosaic``)
runs on the same timeline, each (maybe coarser) cell a block of the finest lattice, the map
keeping its shapes at each cell's own resolution; Regions split, merge and re-iterate, and
``set_crossing`` chooses "unified" (Algorithm 1 on the whole mosaic graph) or "handover"
(``sfc_core.planner.HandoverPlanner``, whose A/B/C handovers the snapshot carries with the
event counts they happened at).  ``refine`` on a mosaic raises only the regions that hold
sealed area.  Curve, iteration and compare are lattice-only (UserError).

Every public method takes ``self.lock`` (an RLock), so several tabs serialise.  Bad input
raises ``UserError`` whose message starts with the action or field; nothing else escapes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import threading
import time
import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from sfc_core.curves import CURVES, check_iteration, get_curve
from sfc_core.metrics import compute_metrics
from sfc_core.layers import MapLayers, block_mean
from sfc_core.mosaic import Region, mosaic_shapes
from sfc_core.obstacles import (MAX_MAP_BYTES, MAX_SCENARIO_BYTES, movingai_size, random_mask,
                                 read_file)
from sfc_core.planner import EventKind
from sfc_core.sensing import half_diagonal, min_iteration, paper_iteration
from sfc_core.refine import refine as refine_table
from sfc_core.scenario import (
    Scenario, ScenarioError, load_scenario, parse_scenario, scenario_from_movingai,
)
from sfc_core.strategies import STRATEGIES

from .autosave import (Autosaver, default_autosave_path, keep_backup, read_autosave,
                       session_path)
from .mapstate import (AUTOSAVE_FORMAT, AUTOSAVE_HISTORY_BYTES, DrawnMap, Entry, History,
                       MapState, carry_note, decode_state, encode_state, overlay_between)
from .inputs import UserError, coord, guarded, integer, number, positive_number, public
from .regions import (CROSSINGS, MAX_MOSAIC_SIDE, MosaicControls, check_mosaic_size,
                      region_iteration_cap)
from .timeline import (  # noqa: F401  (_layout is also the tests')
    DEFAULT_STRATEGY, LOG_LINES, _Layout, _layout, _nearest_iteration, _Run, _RunView,
    mosaic_layout,
)

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parent.parent
STATIC_DIR = REPO / "static_scenarios"
DEFAULT_STATIC = "example1"

SERIES_POINTS = 400  # coverage-over-time samples
SPEED_MIN, SPEED_MAX = 1.0, 10_000.0
MAX_TICK_DT = 0.5  # a stalled loop must not dump minutes of events in one tick
# Run to end plans in chunks of events sized to take about BULK_CHUNK_SECONDS each (the
# planner holds the GIL while it runs): short enough for Cancel and the server's threads
# to get in between, long enough that the chunking costs next to nothing.
BULK_CHUNK_SECONDS = 0.02
BULK_CHUNK_MIN = 4096
BULK_CHUNK_MAX = 1 << 18
MAX_UPLOAD = 64 << 20

_MOVE, _VISIT, _DETECT, _FINISH = (int(k) for k in EventKind)

# Example 1 of the paper, used when static_scenarios/example1.json is missing.
_BUILTIN_EXAMPLE1 = {
    "name": "Example 1: normal obstacles",
    "description": "The paper's Example 1 (Sec. V).",
    "curve": "hilbert",
    "iteration": 3,
    "start": 0,
    "obstacles": {"indices": [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]},
}




class Mode(str, Enum):
    EDITING = "editing"  # the scenario changed since the last run; no run yet (not produced:
    #                      an edit resets straight to READY, a planner at t=0 is cheap)
    READY = "ready"  # a planner exists at t=0, nothing stepped
    RUNNING = "running"  # playing: the viewer loop calls tick()
    PAUSED = "paused"
    FINISHED = "finished"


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
    metrics: dict  # Metrics.as_dict() of B at t (+ "events": t)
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
    metrics: dict  # Metrics.as_dict() at time t (+ "events": t)
    log: list[str]  # last <= 200 event lines up to t, in the paper's words
    coverage_series: list[tuple[int, float]]  # (moves, coverage %) samples
    speed: float  # steps per second, 1..10000
    scenario_name: str
    # additions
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
    regions: tuple | None = None  # ((x0, y0, x1, y1, iteration, curve), ...) unit square
    cell_region: np.ndarray | None = None  # (n,) region of each waypoint
    crossing: str = "unified"  # the run's crossing between a mosaic's regions
    # With crossing "handover", the run's handovers so far as (region entered, A, B, C,
    # t_a, t_b, t_c): the waypoints, and the event counts at which the agent stood on A
    # (the crossing began), stood on B (about to sense C) and had moved onto C.
    handovers: tuple = ()
    sweep_from: int | None = None  # the event count the handover's closing sweep-up began at
    # The map's provenance (app.mapstate): edited since it was loaded; on a lattice other
    # than the one it was drawn on, what carrying it over did; what Undo and Redo would do.
    edited: bool = False
    drawn_lattice: tuple | None = None  # (curve, iteration) the map was drawn on
    lattice_note: str = ""
    undo_label: str | None = None
    redo_label: str | None = None
    restored_at: float | None = None  # the autosave's time, while its session is untouched
    autosave_error: str | None = None  # the last autosave write failed: why
    static_name: str = ""  # the static scenario the map was loaded from ("" for an upload)


# --------------------------------------------------------------------------- refine


def refined_iteration(rows: list[dict]) -> int | list[int]:
    """The iteration of a refine table where the sealed area first reached its minimum (on
    a mosaic, every region's iteration)."""
    if not rows:
        raise UserError("refine: the table is empty")
    low = min(r["sealed_area"] for r in rows)
    best = next(r["iteration"] for r in rows if r["sealed_area"] <= low + 1e-12)
    return [int(k) for k in best] if isinstance(best, (list, tuple)) else int(best)



class Controller(MosaicControls):
    """One shared scenario and run; see the module docstring (and ``app.regions`` for
    mosaics)."""

    def __init__(
        self,
        scenario: Scenario | str | Path | None = None,
        *,
        autosave_path: Path | None = None,
        static_dir: Path = STATIC_DIR,
        autosave: bool = True,
    ) -> None:
        self.lock = threading.RLock()
        self._version = 0
        self._grid_version = 0
        self._subscribers: list[Callable[[Snapshot], None]] = []
        self._deliver_lock = threading.Lock()
        self._want_delivery = False
        self._delivered = -1
        self._snap: Snapshot | None = None
        self._snap_version = -1
        self.static_dir = Path(static_dir)
        self._mode = Mode.READY
        self._t = 0
        self._speed = 30.0
        self._acc = 0.0
        self._bulk: object | None = None  # token of the run_to_end in progress
        self._strategy = DEFAULT_STRATEGY
        # Compare mode's B: (curve, strategy, crossing), None entries "same as A".
        self._compare_spec: tuple[str | None, str | None, str | None] | None = None
        self._run_b: _Run | None = None  # compare mode's run B
        self._warnings: tuple[str, ...] = ()
        self.startup_warnings: list[str] = []
        self._crossing = "unified"  # the user's choice; a lattice's run is unified anyway
        # The map as drawn (app.mapstate): a lattice other than the drawn one shows a view
        # derived from it, with the user's edits there as overlays.
        self._drawn: DrawnMap | None = None
        self._overlays: dict = {}
        self._edited = False
        # The static scenario the map came from (None: an upload or a file), restored with
        # the map by Undo; with ``_edited`` it tells the Scenario dropdown what is shown.
        self._origin: str | None = None
        self._history = History()
        self._carried_cache: tuple = (None, 0, None)  # (drawn, side, carried layers)
        self.restored_at: float | None = None  # the autosave's time, when it was restored
        self._saved_at: float | None = None
        self._note_key: tuple = (None, None, None)  # (drawn, layout, overlays) of _note
        self._note = ""
        self._encoded: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

        if autosave and autosave_path is None:
            autosave_path = default_autosave_path()
        self.autosave_path = Path(autosave_path) if autosave and autosave_path else None

        sc: Scenario | None = None
        session: dict | None = None
        from_autosave = False
        origin = None
        if scenario is not None:
            if isinstance(scenario, Scenario):
                sc = scenario
            else:
                path = Path(scenario)
                content = read_file(path, "scenario", UserError,
                                    MAX_MAP_BYTES if path.suffix.lower() == ".map"
                                    else MAX_SCENARIO_BYTES)
                sc = self._parse_file(path.name, content, path.parent, "scenario", trusted=True)
        elif self.autosave_path is not None:
            data = read_autosave(self.autosave_path)
            if data is not None:
                try:
                    sc, session = self._read_autosave(data)
                    from_autosave = True
                except Exception as e:  # any damage at all: warn and start afresh
                    kept = keep_backup(self.autosave_path)
                    msg = (f"autosave: ignored the corrupt file {str(self.autosave_path)!r} "
                           f"({e}); {kept}")
                    log.warning(msg)
                    self.startup_warnings.append(msg)
        if sc is None:
            sc = self._default_scenario()
            origin = DEFAULT_STATIC
        try:
            self._install(sc, origin)
            if session is not None:
                self._restore_session(session)
        except UserError as e:
            if not from_autosave:
                raise
            # A map this version will not draw (say, written before a limit came in): the
            # viewer must start all the same; the file stays as it is until the next edit.
            msg = (f"autosave: ignored {str(self.autosave_path)!r}, which the viewer cannot "
                   f"show ({e}); {keep_backup(self.autosave_path)}")
            log.warning(msg)
            self.startup_warnings.append(msg)
            self._history = History()
            self._install(self._default_scenario(), DEFAULT_STATIC)
            from_autosave = False
        if from_autosave:
            self.restored_at = self._saved_at if self._saved_at is not None else time.time()
        self._warnings = tuple(self.startup_warnings) + self._warnings
        self._autosaver = (
            Autosaver(self.autosave_path, self._autosave_bytes) if self.autosave_path else None
        )
        if self._autosaver is not None:
            self._autosaver.on_change = self._autosave_changed

    # -- set-up helpers -------------------------------------------------------------------
    def _default_scenario(self) -> Scenario:
        path = self.static_dir / f"{DEFAULT_STATIC}.json"
        try:
            return load_scenario(path)
        except ScenarioError as e:
            log.warning("default scenario %s unusable (%s); using the built-in Example 1", path, e)
            return parse_scenario(msgspec.json.encode(_BUILTIN_EXAMPLE1))

    def _parse_file(self, filename: str, content: bytes, base_dir: Path, action: str,
                    trusted: bool, curve: str = "hilbert") -> Scenario:
        """Scenario from a .json or .map file's bytes; ScenarioError -> UserError."""
        name = Path(filename).name
        suffix = Path(name).suffix.lower()
        try:
            if suffix == ".map":
                try:
                    text = content.decode("utf-8-sig")
                except UnicodeDecodeError as e:
                    raise UserError(
                        f"{action}: {name} is not UTF-8 text (byte {e.start})") from None
                return scenario_from_movingai(text, Path(name).stem or "map", curve=curve)
            if suffix == ".json":
                # An uploaded scenario may name maps only inside static_scenarios/: checked
                # on the decoded scenario, by the loader itself.
                return parse_scenario(content, base_dir,
                                      confine=None if trusted else self.static_dir)
        except ScenarioError as e:
            raise UserError(f"{action} {name}: {e}") from None
        raise UserError(f"{action}: {name!r} is neither a scenario .json nor a MovingAI .map")

    def _state_from(self, sc: Scenario, origin: str | None = None) -> MapState:
        """The map state a scenario gives, drawn on its own lattice (all computed before
        anything is replaced)."""
        if sc.mosaic is not None:
            check_mosaic_size(sc.mosaic.regions, "scenario")
            try:
                layout = mosaic_layout(sc.mosaic)
            except ValueError as e:  # `sfc-viewer run` plans it; the viewer cannot draw it
                raise UserError(f"scenario: {e}; the viewer draws a mosaic on one lattice "
                                "(sfc-viewer run plans it all the same)") from None
            layers = self._mosaic_layers(layout, sc.blocked_mask(), mosaic_shapes(sc))
            return MapState(layout, layers, int(sc.start), sc.name, sc.description, None,
                            {}, False, origin)
        layout = _layout(sc.curve, sc.iteration)
        full = np.zeros(layout.side * layout.side, dtype=bool)
        full[layout.flat] = sc.blocked_mask()
        layers = MapLayers.from_blocked(sc.obstacles.shapes,
                                        full.reshape(layout.side, layout.side))
        start = int(sc.start)
        drawn = DrawnMap(layout.curve, layout.iteration, layers, start)
        return MapState(layout, layers, start, sc.name, sc.description, drawn, {}, False,
                        origin)

    def _install(self, sc: Scenario, origin: str | None = None) -> None:
        """Make ``sc`` the scenario, drawn where it says."""
        state = self._state_from(sc, origin)
        self._apply_state(state)
        self._warnings = tuple(sc.warnings)

    def _capture(self) -> MapState:
        return MapState(self._layout, self._layers, self._start, self._name,
                        self._description, self._drawn, self._overlays, self._edited,
                        self._origin)

    def _apply_state(self, state: MapState, run: _Run | None = None) -> None:
        """Make ``state`` the map, with a fresh run at t = 0 (or ``run``, already on it)."""
        layout = state.layout
        if run is None:
            mask = state.layers.render(layout, state.start)
            run = _Run(layout, mask, state.start, self._strategy, self._crossing)
        self._fit_compare(layout)
        changed_grid = not hasattr(self, "_layout") or layout is not self._layout
        self._layout, self._layers, self._start = layout, state.layers, state.start
        self._name, self._description = state.name, state.description
        self._drawn, self._overlays = state.drawn, state.overlays
        self._edited, self._origin = state.edited, state.origin
        self._warnings = ()
        if getattr(self, "_run", None) is not run:
            self._set_run(run)
        self._changed(grid=changed_grid)

    # -- the drawn map and its derived views (app.mapstate) --------------------------------
    def _carried(self, drawn: DrawnMap, side: int) -> MapLayers:
        d, sd, layers = self._carried_cache
        if d is drawn and sd == side:
            return layers
        layers = drawn.layers.carried(side)
        self._carried_cache = (drawn, side, layers)
        return layers

    def _view_on(self, drawn: DrawnMap, overlays: dict, layout: _Layout) -> tuple[MapLayers, int]:
        """The layers and start shown on ``layout``: the drawn map there, else the drawn map
        carried over by area, with the overlay of the user's edits on that lattice."""
        key = (layout.curve, layout.iteration)
        if key == drawn.lattice:
            return drawn.layers, drawn.start
        layers = self._carried(drawn, layout.side)
        ov = overlays.get(key)
        if ov is not None:
            layers = ov.apply(layers)
        mask = layers.render(layout)
        start = self._map_start(_layout(*drawn.lattice), layout, mask, drawn.start)
        if ov is not None and ov.start is not None and not mask[ov.start]:
            start = ov.start
        return layers, start

    def _derive(self, state: MapState) -> MapState:
        if state.drawn is None:
            return state
        layers, start = self._view_on(state.drawn, state.overlays, state.layout)
        return dataclasses.replace(state, layers=layers, start=start)

    def _note_view(self, *, redraw: bool = False) -> None:
        """The current lattice's layers and start (just edited) become the drawn map there,
        or, on a derived lattice, its overlay; ``redraw``: a new map drawn here (clear,
        random), so the overlays of other lattices go."""
        self._edited = True
        lay = self._layout
        if lay.is_mosaic:
            self._drawn, self._overlays = None, {}
            return
        key = (lay.curve, lay.iteration)
        d = self._drawn
        if redraw or d is None or d.lattice == key:
            self._drawn = DrawnMap(lay.curve, lay.iteration, self._layers, self._start)
            if redraw or d is None:
                self._overlays = {}
            return
        carried = self._carried(d, lay.side)
        ov = overlay_between(carried, self._layers)
        shown = ov.apply(carried).render(lay)
        derived_start = self._map_start(_layout(*d.lattice), lay, shown, d.start)
        if self._start != derived_start:
            ov = dataclasses.replace(ov, start=self._start)
        overlays = {k: v for k, v in self._overlays.items() if k != key}
        if not ov.empty:
            overlays[key] = ov
        self._overlays = overlays

    def _remember(self, before: MapState, label: str, run: _Run | None = None,
                  t: int | None = None) -> None:
        """An edit happened: ``before`` goes on the Undo stack (an online one with the run
        and the event count it happened at)."""
        ref = None if run is None else weakref.ref(run)  # the stack must not keep runs alive
        self._history.push(Entry(before, label, ref, t))
        self.restored_at = None  # an edit accepts the restored session: no more offer
        self._changed(scenario=True)

    def _restore(self, entry: Entry) -> None:
        """Make the entry's state the map.  An online edit of the current run is undone (or
        redone) online: the run branches at the event count it happened at, as an edit
        after scrubbing back does; anything else starts a fresh run at t = 0."""
        state = entry.state
        run = self._run
        if (entry.run is not None and entry.run() is run and entry.t is not None
                and self._run_b is None
                and state.layout is self._layout and entry.t <= run.total):
            mask = state.layers.render(state.layout, run.start)
            if state.start == run.start and not (mask & (run.walk_to(entry.t).visits > 0)).any():
                self._pause_if_running()
                if entry.t < run.total:
                    run.truncate(entry.t)
                run.record_edit(entry.t, mask)
                self._apply_state(state, run)
                self._t = entry.t
                self._settle()
                return
        self._apply_state(state)

    def _walk_history(self, action: str) -> str:
        """Undo or redo one step: the entry on top of the stack becomes the map, and the
        state it replaces goes on the other stack under the same label."""
        stack = self._history.undo if action == "undo" else self._history.redo
        if not stack:
            raise UserError(f"{action}: nothing to {action}")
        top = stack[-1]
        self._pause_if_running()
        now = Entry(self._capture(), top.label, top.run, top.t)
        entry = (self._history.pop_undo if action == "undo" else self._history.pop_redo)(now)
        self._restore(entry)
        self._changed(scenario=True)
        return entry.label

    @public("undo")
    def undo(self) -> str:
        """Undo the last map edit (a click, paint, clear, random clutter, load, curve,
        iteration, start or region change); returns what was undone."""
        return self._walk_history("undo")

    @public("redo")
    def redo(self) -> str:
        """Redo the last undone map edit; returns what was redone."""
        return self._walk_history("redo")

    @property
    def history_labels(self) -> tuple[list[str], list[str]]:
        """The Undo and Redo stacks' labels, oldest first."""
        with self.lock:
            return ([e.label for e in self._history.undo], [e.label for e in self._history.redo])

    @public("keep view")
    def keep_view(self) -> None:
        """Make the view shown on a derived lattice the drawn map (say so: the map drawn
        on the other lattice is replaced; Undo brings it back)."""
        if self._drawn is None or self._capture().lattice == self._drawn.lattice:
            raise UserError("keep view: the map shown is already the drawn map")
        before = self._capture()
        lay = self._layout
        self._drawn = DrawnMap(lay.curve, lay.iteration, self._layers, self._start)
        self._overlays = {}
        self._edited = True
        self._remember(before, f"keep the {lay.curve} {lay.side}×{lay.side} view as the map")

    @public("start from the example")
    def start_fresh(self) -> None:
        """Leave the restored session for the default scenario (undoable, like a load)."""
        before = self._capture()
        self._install(self._default_scenario(), DEFAULT_STATIC)
        self._remember(before, f"load {DEFAULT_STATIC}")  # which drops the restored offer

    def _set_run(self, run: _Run) -> None:
        """Run A becomes ``run`` at t = 0 (the layout, layers and start are already the
        current ones); with compare on, a fresh run B on the same map comes with it."""
        self._stop_bulk()
        self._run = run
        self._run_b = self._make_b() if self._compare_spec is not None else None
        self._t = 0
        self._acc = 0.0
        self._mode = Mode.READY

    def _new_run(self) -> None:
        self._set_run(_Run(self._layout, self._layers.render(self._layout, self._start),
                           self._start, self._strategy, self._crossing))

    # -- compare mode ---------------------------------------------------------------------
    def _compare_choice(self) -> tuple[str, str, int, str]:
        """B's (curve, strategy, iteration, crossing): "same as A" resolved, and on another
        lattice the iteration whose side is nearest A's."""
        curve_spec, strategy_spec, crossing_spec = self._compare_spec
        a = self._layout
        curve = curve_spec or a.curve
        strategy = strategy_spec or self._strategy
        crossing = crossing_spec or self._crossing
        if curve == a.curve:
            return curve, strategy, a.iteration, crossing
        return curve, strategy, _nearest_iteration(curve, a.side), crossing

    def _fit_compare(self, layout: _Layout) -> None:
        """Compare off when B's choice does not fit the new layout: a curve of its own on a
        mosaic (its regions keep theirs), a crossing of its own on a plain grid."""
        spec = self._compare_spec
        if spec is not None and (spec[0] if layout.is_mosaic else spec[2]) is not None:
            self._compare_spec = None

    def _make_b(self) -> _Run:
        """Run B at t = 0: A's map (carried by area onto another lattice), A's start cell;
        on a mosaic, A's mosaic with B's strategy and crossing."""
        curve, strategy, k, crossing = self._compare_choice()
        if self._layout.is_mosaic:
            return _Run(self._layout, self._layers.render(self._layout, self._start),
                        self._start, strategy, crossing)
        a, b = self._layout, _layout(curve, k)
        layers = self._layers if b.side == a.side else self._layers.carried(b.side)
        start = self._map_start(a, b, layers.render(b), self._start, keep_zero=False)
        return _Run(b, layers.render(b, start), start, strategy)

    def _runs(self) -> list[_Run]:
        return [self._run] if self._run_b is None else [self._run, self._run_b]

    def _clock_total(self) -> int:
        """The shared cursor's range: the longer run's events."""
        return max(r.total for r in self._runs())

    def _at_end(self) -> bool:
        """Every run has finished and the cursor is on the last FINISH."""
        return all(r.finished for r in self._runs()) and self._t >= self._clock_total()

    def _changed(self, *, grid: bool = False, scenario: bool = False) -> None:
        self._version += 1
        if grid:
            self._grid_version += 1
        if scenario and getattr(self, "_autosaver", None) is not None:
            self._autosaver.schedule()

    def _stop_bulk(self) -> None:
        self._bulk = None

    def _pause_if_running(self) -> None:
        if self._mode == Mode.RUNNING:
            self._stop_bulk()
            self._mode = Mode.PAUSED
            self._version += 1

    def _settle(self) -> None:
        if self._at_end():
            self._mode = Mode.FINISHED
        elif self._clock_total() == 0:
            self._mode = Mode.READY
        else:
            self._mode = Mode.PAUSED

    def _cell(self, x: Any, y: Any, action: str) -> tuple[int, int, int]:
        cx, cy = coord(x, f"{action}: x"), coord(y, f"{action}: y")
        side = self._layout.side
        if not (0 <= cx < side and 0 <= cy < side):
            raise UserError(
                f"{action}: cell ({cx}, {cy}) is outside the {side}x{side} grid"
                f" (x and y in 0..{side - 1})"
            )
        return cx, cy, int(self._layout.order[cy, cx])

    # -- notifications --------------------------------------------------------------------
    def subscribe(self, fn: Callable[[Snapshot], None]) -> None:
        if not callable(fn):
            raise UserError("subscribe: expected a callable")
        with self.lock:
            self._subscribers.append(fn)

    def unsubscribe(self, fn: Callable[[Snapshot], None]) -> None:
        with self.lock:
            if fn in self._subscribers:
                self._subscribers.remove(fn)

    def _notify(self) -> None:
        """Deliver the newest snapshot to the subscribers.  Never blocks on another
        delivery: if one is in progress (another thread, or a subscriber that edits), it
        picks the change up before it finishes."""
        if not self._subscribers:
            return
        self._want_delivery = True
        while True:
            if not self._deliver_lock.acquire(blocking=False):
                return
            try:
                while self._want_delivery:
                    self._want_delivery = False
                    try:
                        with self.lock:
                            snap = self._snapshot()
                            subs = list(self._subscribers)
                    except Exception:
                        log.exception("snapshot for the subscribers failed")
                        return
                    if snap.version <= self._delivered:
                        continue
                    self._delivered = snap.version
                    for fn in subs:
                        try:
                            fn(snap)
                        except Exception:
                            log.exception("snapshot subscriber failed")
            finally:
                self._deliver_lock.release()
            if not self._want_delivery:
                return

    # -- snapshot -------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        with self.lock:
            try:
                return self._snapshot()
            except Exception as e:
                log.exception("snapshot failed")
                raise UserError(f"snapshot: internal error ({type(e).__name__}: {e})") from e

    def _snapshot(self) -> Snapshot:
        if self._snap is not None and self._snap_version == self._version:
            return self._snap
        run, layout = self._run, self._layout
        t = min(self._t, run.total)  # A's own cursor (A may have finished before B)
        w = run.walk_to(t)
        visits = w.visits.copy()
        detected = w.detected.copy()
        frontier = np.array(w.front, dtype=np.int32)
        path = run.path_at(t)
        current = int(path[-1])
        target, route = run.target_route(t, current)
        blocked = run.mask_at(t)
        lo = max(0, t - LOG_LINES)
        for a in (visits, detected, frontier):
            a.setflags(write=False)
        snap = Snapshot(
            version=self._version,
            grid_version=self._grid_version,
            curve=layout.curve,
            iteration=layout.iteration,
            side=layout.side,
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
            mode=self._mode,
            metrics=self._metrics(t, visits, detected, blocked),
            log=[run.lines[i] for i in range(lo, t)],
            coverage_series=self._series(t),
            speed=self._speed,
            scenario_name=self._name,
            description=self._description,
            log_first=lo,
            busy=self._bulk is not None,
            warnings=self._warnings,
            finished=run.finished,
            strategy=run.strategy,
            compare=self._compare_snapshot(),
            clock=self._t,
            clock_total=self._clock_total(),
            static_name=self._origin or "",
            **self._mosaic_fields(layout),
            **self._handover_fields(run),
            edited=self._edited,
            drawn_lattice=None if self._drawn is None else self._drawn.lattice,
            lattice_note=self._lattice_note(),
            undo_label=self._history.undo[-1].label if self._history.undo else None,
            redo_label=self._history.redo[-1].label if self._history.redo else None,
            restored_at=self.restored_at,
            autosave_error=None if getattr(self, "_autosaver", None) is None
            else self._autosaver.last_error,
        )
        self._snap, self._snap_version = snap, self._version
        return snap

    def _lattice_note(self) -> str:
        key = (self._drawn, self._layout, self._overlays)
        if any(a is not b for a, b in zip(key, self._note_key)):
            state = self._capture()
            carried = None if not state.derived else self._carried(self._drawn, self._layout.side)
            self._note_key, self._note = key, carry_note(state, carried)
        return self._note

    def _compare_snapshot(self) -> CompareSnapshot | None:
        rb = self._run_b
        if rb is None:
            return None
        t = min(self._t, rb.total)
        w = rb.walk_to(t)
        path = rb.path_at(t)
        lo = max(0, t - LOG_LINES)
        curve_spec, strategy_spec, crossing_spec = self._compare_spec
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
            metrics=self._metrics(t, w.visits, w.detected, rb.mask_at(t), rb),
            t=t,
            total=rb.total,
            follows_curve=curve_spec is None,
            follows_strategy=strategy_spec is None,
            crossing=rb.crossing,
            follows_crossing=crossing_spec is None,
            cell_block=rb.layout.block,
            coverage_series=tuple(self._series(t, rb)),
            log=tuple(rb.lines[i] for i in range(lo, t)),
            log_first=lo,
        )

    def _metrics(self, t: int, visits, detected, blocked, run: _Run | None = None) -> dict:
        run = self._run if run is None else run
        stamp = run.stamp_at(t)
        view = _RunView(run.layout.graph, blocked, run.start, visits > 0, detected,
                        run.moves_at(t), run.planner.seconds)
        m = compute_metrics(view, reachable=run.reachable(stamp, blocked),
                            sealed=run.sealed_area(stamp, blocked))
        length, turns = run.length_turns(1 + run.moves_at(t))
        out = dataclasses.replace(m, length=length, turns=turns).as_dict()
        out["events"] = t
        return out

    def _series(self, t: int, run: _Run | None = None) -> list[tuple[int, float]]:
        """(moves, coverage %) samples of a run (A unless given) over its first t events."""
        run = self._run if run is None else run
        ts = np.unique(np.linspace(0, t, min(t + 1, SERIES_POINTS)).round().astype(np.int64))
        prev = np.maximum(ts - 1, 0)
        moves = np.where(ts > 0, run._moves_cum[prev], 0)
        unique = 1 + np.where(ts > 0, run._visits_cum[prev], 0)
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

    # -- editing --------------------------------------------------------------------------
    def _edit(self, action: str,
              make: Callable[[MapLayers, np.ndarray, np.ndarray], MapLayers],
              label: str | None = None, redraw: bool = False) -> None:
        """Apply an obstacle edit: online from t when paused (only unsensed cells matter),
        else a fresh run at t=0.  ``make(layers, shown, visited)`` returns the new layers,
        raising UserError before anything changes.  ``redraw``: the edit draws a new map
        (clear, random clutter) rather than changing the one shown; ``label`` names it on
        the Undo stack."""
        before = self._capture()
        self._pause_if_running()
        run, layout = self._run, self._layout
        # With compare on, an edit restarts both runs (module docstring).
        online = self._mode == Mode.PAUSED and self._run_b is None
        t = self._t if online else 0
        if online:
            shown = run.mask_at(t)
            visited = run.walk_to(t).visits > 0
            base = self._layers
            if shown is not run.head:  # scrubbed back before a later edit
                base = base.matching(shown, layout, run.start)
        else:
            shown = run.head
            visited = np.zeros(layout.n, dtype=bool)
            visited[run.start] = True
            base = self._layers
        new = make(base, shown, visited)
        if layout.is_mosaic:  # one value per (maybe coarse) cell, by area over its block
            new = new.on_blocks(layout, new.shape_grid.ravel()[layout.flat])
            fine = np.flatnonzero(visited[layout.order].ravel() & new.grid().ravel())
            new = new.with_cells(fine, False) if fine.size else new  # V stays free
        else:
            new = new.free_cells(layout, np.flatnonzero(visited))  # V stays free
        mask = new.render(layout, run.start)
        if np.array_equal(mask, shown):
            return
        if online and t > 0:
            if t < run.total:
                run.truncate(t)
            run.record_edit(t, mask)
            self._layers = new
            self._note_view(redraw=redraw)
            self._settle()
            self._remember(before, label or action, run, t)
        else:
            self._layers = new
            self._note_view(redraw=redraw)
            self._new_run()
            self._remember(before, label or action)

    @public("toggle")
    def toggle_cell(self, x: int, y: int) -> None:
        cx, cy, wp = self._cell(x, y, "toggle")

        def make(layers, shown, visited):
            if wp == self._run.start:
                raise UserError(f"toggle: cell ({cx}, {cy}) is the start; move the start first")
            if visited[wp]:
                raise UserError(
                    f"toggle: cell ({cx}, {cy}) was already visited by the agent; only cells it"
                    " has not sensed can change"
                )
            flat = self._layout.block_flat(wp)  # the cell at its region's resolution
            return layers.with_cells(flat, not bool(shown[wp]))

        self._edit("toggle", make, f"toggle ({cx}, {cy})")

    def _flat_cells(self, cells: Iterable, action: str) -> np.ndarray:
        try:
            seq = list(cells)
        except TypeError:
            raise UserError(f"{action}: cells must be a list of (x, y) pairs") from None
        side = self._layout.side
        out = np.empty(len(seq), np.int64)
        for i, c in enumerate(seq):
            try:
                x, y = c
            except (TypeError, ValueError):
                raise UserError(f"{action}: cells[{i}] must be an (x, y) pair, got {c!r}") from None
            cx, cy = coord(x, f"{action}: cells[{i}].x"), coord(y, f"{action}: cells[{i}].y")
            if not (0 <= cx < side and 0 <= cy < side):
                raise UserError(
                    f"{action}: cells[{i}] ({cx}, {cy}) is outside the {side}x{side} grid"
                )
            out[i] = cy * side + cx
        return out

    def _paint(self, action: str, flat: np.ndarray, blocked: bool) -> None:
        if flat.size == 0:
            return
        layout, start = self._layout, self._run.start
        if layout.is_mosaic:
            # A coarse cell takes the paint when it covers at least half of it, and then
            # all of it, so erasing what was just painted undoes it.
            touched = np.zeros(layout.side * layout.side)
            touched[flat] = 1.0
            covered = block_mean(touched.reshape(layout.side, layout.side), layout)
            cells = np.flatnonzero(covered >= 0.5 - 1e-9)
            flat = np.flatnonzero(np.isin(layout.order.ravel(), cells[cells != start]))
        else:
            flat = flat[flat != layout.flat[start]]

        def make(layers, shown, visited):
            return layers.with_cells(flat, blocked)

        self._edit(action, make, f"{'paint' if blocked else 'erase'} {flat.size} cells")

    @public("paint")
    def set_cells(self, cells: Iterable[tuple[int, int]], blocked: bool) -> None:
        """Block (or free) the given cells; the start and visited cells are left free."""
        flat = self._flat_cells(cells, "paint")
        self._paint("paint", flat, self._bool(blocked, "paint: blocked"))

    @public("paint")
    def paint_rect(self, x0, y0, x1, y1, blocked: bool) -> None:
        """Block (or free) the cells of the inclusive rectangle, clipped to the grid."""
        xs = sorted((coord(x0, "paint: x0"), coord(x1, "paint: x1")))
        ys = sorted((coord(y0, "paint: y0"), coord(y1, "paint: y1")))
        value = self._bool(blocked, "paint: blocked")
        side = self._layout.side
        if xs[1] < 0 or ys[1] < 0 or xs[0] >= side or ys[0] >= side:
            raise UserError(
                f"paint: rectangle ({xs[0]}, {ys[0]})-({xs[1]}, {ys[1]}) is outside the"
                f" {side}x{side} grid"
            )
        gx = np.arange(max(xs[0], 0), min(xs[1], side - 1) + 1)
        gy = np.arange(max(ys[0], 0), min(ys[1], side - 1) + 1)
        flat = (gy[:, None] * side + gx[None, :]).ravel()
        self._paint("paint", flat, value)

    @staticmethod
    def _bool(value: Any, what: str) -> bool:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, (int, np.integer)) and value in (0, 1):
            return bool(value)
        raise UserError(f"{what} must be true or false, got {value!r}")

    @public("clear")
    def clear_obstacles(self) -> None:
        def make(layers, shown, visited):
            side = self._layout.side
            return MapLayers((), np.zeros((side, side), bool), np.zeros((side, side), np.int8))

        self._edit("clear", make, "clear all obstacles", redraw=True)

    @public("random")
    def set_random(self, fraction: float, clustering: float, seed: int) -> None:
        """Replace every obstacle by seeded random clutter (sfc_core.obstacles.random_mask):
        round(fraction * n) cells, never the start; while paused, cells the agent has
        visited stay free."""
        f = number(fraction, "random: fraction")
        c = number(clustering, "random: clustering")
        s = integer(seed, "random: seed")
        if not 0.0 <= f <= 1.0:
            raise UserError(f"random: fraction {f:g} must be in [0, 1]")
        if not 0.0 <= c < 1.0:
            raise UserError(f"random: clustering {c:g} must be in [0, 1)")
        if not 0 <= s < 2**63:
            raise UserError(f"random: seed {s} must be in 0..2^63-1")
        layout = self._layout
        try:
            if layout.is_mosaic:
                mask = self._random_regions(f, c, s)
            else:
                mask = random_mask(layout.n, fraction=f, clustering=c, seed=s,
                                   start=self._run.start, cells=layout.cells)
        except ValueError as e:
            raise UserError(f"random: {e}") from None

        def make(layers, shown, visited):
            side = layout.side
            hand = mask[layout.order].astype(np.int8)  # a coarse cell's whole block
            return MapLayers((), np.zeros((side, side), bool), hand)

        self._edit("random", make, f"random obstacles {100 * f:g} %, seed {s}", redraw=True)

    # -- layout changes -------------------------------------------------------------------
    def _relayout(self, curve: str, k: int) -> None:
        old = self._layout
        if (old.curve, old.iteration) == (curve, k):
            return
        new_layout = _layout(curve, k)
        self._pause_if_running()
        before = self._capture()
        # On a lattice there is always a drawn map (a mosaic changes neither).  The drawn map is never rewritten: the new lattice shows a view derived from it.
        layers, start = self._view_on(self._drawn, self._overlays, new_layout)
        self._layout, self._layers, self._start = new_layout, layers, start
        self._edited = True
        self._new_run()
        self._changed(grid=True)
        label = (f"curve {curve}" if curve != old.curve else f"iteration {k}")
        self._remember(before, label)

    def _map_start(self, old: _Layout, new: _Layout, mask: np.ndarray, s: int | None = None,
                   keep_zero: bool = True) -> int:
        """Waypoint 0 stays waypoint 0 (the paper's agent starts where the curve does) when
        ``keep_zero``; any other start keeps its place: the lowest free waypoint on its
        area.  ``s`` defaults to run A's start."""
        s = self._run.start if s is None else int(s)
        if s == 0 and keep_zero:
            return 0
        x, y = (int(v) for v in old.cells[s])
        a, b = old.side, new.side
        x0, x1 = (x * b) // a, max((x * b) // a + 1, -((-(x + 1) * b) // a))
        y0, y1 = (y * b) // a, max((y * b) // a + 1, -((-(y + 1) * b) // a))
        cand = new.order[y0:y1, x0:x1].ravel()
        free = cand[~mask[cand]]
        return int(free.min() if free.size else cand.min())

    @public("iteration")
    def set_iteration(self, k: int) -> None:
        self._no_mosaic('iteration')
        it = integer(k, "iteration")
        try:
            check_iteration(self._layout.curve, it)
        except ValueError as e:
            raise UserError(str(e)) from None
        self._relayout(self._layout.curve, it)

    # -- tight spaces and the sensing radius (Sec. IV) --------------------------------------
    @guarded("refine")
    def refine(self, max_iteration: int) -> list[dict]:
        """``sfc_core.refine.refine`` on the current map (its scenario JSON, the current
        strategy), from the current iteration up to ``max_iteration``; then the viewer moves
        to the iteration where the sealed area first reached its minimum (``set_iteration``,
        so hand cells carry over by area).  On a mosaic it is ``refine_mosaic``, which raises
        only the regions that hold sealed area, and the viewer takes that row's region
        iterations.  Returns the table's rows as dicts (iteration, cells, sealed_area, moves,
        coverage, reachable; a mosaic's iteration is a list, one per region).  The table is
        computed without the lock, so other tabs stay served; if the map changed meanwhile,
        nothing is switched and a UserError asks to refine again."""
        k = integer(max_iteration, "refine: max_iteration")
        with self.lock:
            layout, layers, start, strategy = (self._layout, self._layers, self._start,
                                               self._strategy)
            crossing = self._crossing if layout.is_mosaic else "unified"
            if layout.is_mosaic:
                regions = list(layout.mosaic.regions)
                lo = min(r.iteration for r in regions)
                hi = max(get_curve(r.curve).max_iteration for r in regions)
                where = "from the lowest region iteration to the curves' highest"
            else:
                lo, hi = layout.iteration, get_curve(layout.curve).max_iteration
                where = f"from the current iteration to {layout.curve}'s highest"
            if not lo <= k <= hi:
                raise UserError(f"refine: max_iteration {k} is outside {lo}..{hi} ({where})")
            doc = self.scenario_json()
        try:
            rows = [r.as_dict() for r in refine_table(parse_scenario(doc), k, strategy,
                                                      crossing, MAX_MOSAIC_SIDE)]
        except ValueError as e:  # ScenarioError is one too
            raise UserError(f"refine: {e}") from None
        best = refined_iteration(rows)
        with self.lock:
            if (self._layout is not layout or self._layers is not layers
                    or self._start != start or self._strategy != strategy
                    or (layout.is_mosaic and self._crossing != crossing)):
                raise UserError("refine: the map changed while refining; press Refine again")
            if layout.is_mosaic:
                if best != [r.iteration for r in regions]:
                    before = self._version
                    self._set_regions([Region(r.rect, it, r.curve)
                                       for r, it in zip(regions, best)], "refine")
                    if self._version != before:
                        self._notify()  # as a public method does (set_iteration's path)
            else:
                self.set_iteration(best)
        return rows

    @guarded("sensing")
    def suggest_iteration(self, side: float, radius: float) -> dict:
        """Eq. (1) for a square region of side L and a sensing radius s, on the current
        curve: ``least`` = ``min_iteration`` (base 3 for peano), ``paper`` = the printed form
        ``paper_iteration(L, s)`` (None where its log is undefined), their cells'
        half-diagonals, and ``iteration``: ``least`` clamped to the curve's range
        (``clamped`` says whether it had to be).  On a mosaic, L is the whole square's side
        and ``regions`` gives each region's own answer for its side (L times its share):
        ``least``, ``iteration`` (clamped), ``current`` and ``suggested``, the higher of
        ``iteration`` and ``current`` (a region searched more finely than the sensor needs
        stays so).  UserError names the field."""
        L = positive_number(side, "region side L")
        s = positive_number(radius, "sensing radius s")
        if not L / s <= 1e250:  # beyond, base^k overflows a float
            raise UserError(f"sensing radius s: {s:g} is too small next to L = {L:g} "
                            "(L / s beyond 1e250)")
        with self.lock:
            name = self._layout.curve
            regions = list(self._layout.mosaic.regions) if self._layout.is_mosaic else []
        curve = get_curve(name)
        least = min_iteration(L, s, base=curve.base)
        paper = paper_iteration(L, s)
        it = min(max(least, curve.min_iteration), curve.max_iteration)
        per_region = []
        for i, r in enumerate(regions):
            c = get_curve(r.curve)
            k = min_iteration(L * r.size, s, base=c.base)
            # the curve's range, and the finest lattice the viewer draws
            k_it = min(max(k, c.min_iteration), region_iteration_cap(r))
            per_region.append({"region": i, "side": L * r.size, "least": k, "iteration": k_it,
                               "current": r.iteration, "suggested": max(k_it, r.iteration),
                               "capped": k_it < k})
        return {
            **({"regions": per_region} if regions else {}),
            "side": L, "radius": s, "curve": name, "base": curve.base,
            "least": least, "half_diagonal": half_diagonal(L, least, curve.base),
            "paper": paper,
            "paper_half_diagonal": None if paper is None else half_diagonal(L, paper, 2),
            "iteration": it, "clamped": it != least,
            "min_iteration": curve.min_iteration, "max_iteration": curve.max_iteration,
        }

    @guarded("sensing")
    def use_suggested_iteration(self, side: float, radius: float) -> dict:
        """Switch to ``suggest_iteration(side, radius)["iteration"]`` (on a mosaic, every
        region to its ``suggested`` iteration: raised where it is coarser than the sensor
        needs); returns the suggestion (its ``clamped`` says whether the least iteration
        was out of range)."""
        with self.lock:
            info = self.suggest_iteration(side, radius)
            if "regions" in info:
                self._raise_regions([r["suggested"] for r in info["regions"]])
            else:
                self.set_iteration(info["iteration"])
        return info

    @public("sensing")
    def _raise_regions(self, iterations: list[int]) -> None:
        regions = list(self._layout.mosaic.regions)
        if iterations != [r.iteration for r in regions]:
            self._set_regions([Region(r.rect, k, r.curve)
                               for r, k in zip(regions, iterations)], "sensing")

    @public("curve")
    def set_curve(self, name: str) -> None:
        """Switch curve on the same map.  The iteration is kept when the new curve has the
        same base, else the one whose grid side is nearest (peano is 3^k)."""
        self._no_mosaic('curve')
        if not isinstance(name, str) or name not in CURVES:
            raise UserError(f"curve: {name!r} is not one of {', '.join(CURVES)}")
        self._relayout(name, _nearest_iteration(name, self._layout.side))

    @public("strategy")
    def set_strategy(self, name: str) -> None:
        """Run A's next-waypoint rule (``sfc_core.strategies``); a fresh run at READY on
        the same map, as a curve change gives (B too, with compare on)."""
        if not isinstance(name, str) or name not in STRATEGIES:
            raise UserError(f"strategy: {name!r} is not one of {', '.join(STRATEGIES)}")
        if name == self._strategy:
            return
        self._pause_if_running()
        self._strategy = name
        self._new_run()
        self._changed()

    @property
    def strategy(self) -> str:
        with self.lock:
            return self._strategy

    @public("compare")
    def set_compare(self, curve: str | None = None, strategy: str | None = None,
                    crossing: str | None = None) -> None:
        """Compare mode: a run B with ``curve``, ``strategy`` and, on a mosaic, ``crossing``
        (None: the same as A's, followed when A's changes) on the same map, stepped together
        with A.  All None, or "off" for any, turns it off (run A stays where it is).
        Turning it on or changing B's choice restarts both runs at t = 0.  On a mosaic B
        keeps A's regions and their curves; on a plain grid there is no crossing."""
        def is_off(v) -> bool:
            return isinstance(v, str) and v.lower() == "off"

        if (any(is_off(v) for v in (curve, strategy, crossing))
                or (curve is None and strategy is None and crossing is None)):
            spec = None
        else:
            if curve is not None and (not isinstance(curve, str) or curve not in CURVES):
                raise UserError(f"compare: curve {curve!r} is not one of {', '.join(CURVES)}"
                                " (or None for A's)")
            if strategy is not None and (not isinstance(strategy, str)
                                         or strategy not in STRATEGIES):
                raise UserError(f"compare: strategy {strategy!r} is not one of "
                                f"{', '.join(STRATEGIES)} (or None for A's)")
            if crossing is not None and (not isinstance(crossing, str)
                                         or crossing not in CROSSINGS):
                raise UserError(f"compare: crossing {crossing!r} is not one of "
                                f"{', '.join(CROSSINGS)} (or None for A's)")
            if self._layout.is_mosaic and curve is not None:
                raise UserError("compare: curve: not for a mosaic, whose regions keep their "
                                "own curves; compare another strategy or crossing")
            if not self._layout.is_mosaic and crossing is not None:
                raise UserError("compare: crossing: the scenario is not a mosaic, so there "
                                "are no regions to cross (split it first)")
            spec = (curve, strategy, crossing)
        if spec == self._compare_spec:
            return
        self._pause_if_running()
        self._compare_spec = spec
        if spec is None:
            self._run_b = None
            self._t = min(self._t, self._run.total)
            self._settle()
        else:
            self._new_run()
        self._changed()

    @property
    def compare(self) -> tuple | None:
        """B's choice as given to ``set_compare`` (None entries: same as A), or None: on a
        plain grid (curve, strategy), on a mosaic (curve, strategy, crossing)."""
        with self.lock:
            spec = self._compare_spec
            if spec is None or self._layout.is_mosaic:
                return spec
            return spec[:2]

    @public("start")
    def set_start(self, x: int, y: int) -> None:
        cx, cy, wp = self._cell(x, y, "start")
        if self._run.head[wp]:
            raise UserError(f"start: cell ({cx}, {cy}) is blocked; free it first or pick another")
        if wp == self._start:
            return
        before = self._capture()
        self._start = wp
        self._note_view()
        self._new_run()
        self._remember(before, f"start ({cx}, {cy})")

    # -- scenarios and files ----------------------------------------------------------------
    def static_names(self) -> list[str]:
        with self.lock:
            try:
                return sorted(p.stem for p in self.static_dir.glob("*.json") if p.is_file())
            except OSError:
                return []

    @guarded("load")
    def load_static(self, name: str) -> str:
        """Load static_scenarios/<name>.json; returns its load warnings as one line ("" when
        none).  The file is read and rasterised without the lock (other tabs stay served)."""
        names = self.static_names()
        if not isinstance(name, str) or name not in names:
            raise UserError(f"load: no static scenario {name!r}; choose one of {', '.join(names)}")
        path = self.static_dir / f"{name}.json"
        try:
            sc = load_scenario(path)
        except ScenarioError as e:
            raise UserError(f"load {name}: {e}") from None
        state = self._state_from(sc, name)
        return self._install_loaded(state, sc, f"load {name}", f"{name}.json", b"")

    @guarded("upload")
    def load_upload(self, filename: str, content: bytes) -> str:
        """Load a scenario .json or a MovingAI .map; returns what the load did to the map
        (padding, cropping, a moved start: ``_import_note``), or "" when nothing.  The file
        is parsed and rasterised without the lock, so a big one never stalls other tabs."""
        if not isinstance(filename, str) or not filename:
            raise UserError("upload: the file has no name")
        if isinstance(content, (bytearray, memoryview)):
            content = bytes(content)
        if not isinstance(content, bytes):
            raise UserError(f"upload: expected the file's bytes, got {type(content).__name__}")
        if len(content) > MAX_UPLOAD:
            raise UserError(f"upload: {Path(filename).name} is larger than {MAX_UPLOAD >> 20} MB")
        if not content.strip():
            raise UserError(f"upload: {Path(filename).name} is empty")
        with self.lock:
            curve = self._layout.curve  # a .map goes on the curve in use
        sc = self._parse_file(filename, content, self.static_dir, "upload", trusted=False,
                              curve=curve)
        state = self._state_from(sc, None)
        name = Path(filename).name
        return self._install_loaded(state, sc, f"upload {name}", name, content)

    def _install_loaded(self, state: MapState, sc: Scenario, label: str, shown: str,
                        content: bytes) -> str:
        """The lock's part of a load: the state (computed without it) becomes the map."""
        note = self._import_note(shown, content, sc, state)  # without the lock: it parses
        before_version = self._version
        try:
            with self.lock:
                before = self._capture()
                self._apply_state(state)
                self._warnings = tuple(sc.warnings)
                self._remember(before, label)  # which drops the restored-session offer
                return note
        finally:
            if self._version != before_version:
                self._notify()

    @staticmethod
    def _import_note(name: str, content: bytes, sc: Scenario, state: MapState) -> str:
        """What a load did to the file's map, in one line for the notification: a
        MovingAI map's padding or cropping and a start moved off a blocked cell, e.g.
        "AR0607SR.map: 60×46 placed on 64×64, 4 columns and 18 rows padded as blocked;
        start moved from 0 (blocked) to 97 (5, 12)"; for a scenario file, its warnings."""
        if Path(name).suffix.lower() != ".map":
            return f"{name}: " + "; ".join(sc.warnings) if sc.warnings else ""
        h, w = movingai_size(content.decode("utf-8-sig"))  # the loader parsed the rows
        side = state.layout.side
        parts = []
        if (w, h) != (side, side):
            padded = [f"{side - w} column{'s' * (side - w != 1)}" if w < side else "",
                      f"{side - h} row{'s' * (side - h != 1)}" if h < side else ""]
            cropped = [f"{w - side} column{'s' * (w - side != 1)}" if w > side else "",
                       f"{h - side} row{'s' * (h - side != 1)}" if h > side else ""]
            where = f"{w}×{h} placed on {side}×{side}"
            for what, verb in ((padded, "padded as blocked"), (cropped, "cropped")):
                what = [x for x in what if x]
                if what:
                    where += f", {' and '.join(what)} {verb}"
            parts.append(where)
        if state.start != 0:
            x, y = (int(v) for v in state.layout.cells[state.start])
            parts.append(f"start moved from 0 (blocked) to {state.start} ({x}, {y})")
        return f"{name}: " + "; ".join(parts) if parts else ""

    def _scenario_dict(self, *, lists: bool = True) -> dict:
        """The current map as a scenario: shapes stay shapes (so a later iteration change
        re-rasterises them) unless a shape cell was erased by hand or covers the start,
        then every blocked cell.  With ``lists=False`` the cells stay an (k, 2) array, so
        the caller can turn them into lists after releasing the lock."""
        layers, layout = self._layers, self._layout
        if layout.is_mosaic:
            return self._mosaic_dict()
        at_start = layout.flat[self._start]
        erased = (layers.hand < 0) & layers.shape_grid
        erased.ravel()[at_start] |= bool(layers.grid().ravel()[at_start])
        obstacles: dict[str, Any] = {}
        if layers.shapes and not erased.any():
            obstacles["shapes"] = [msgspec.to_builtins(shape) for shape in layers.shapes]
            extra = (layers.hand > 0) & ~layers.shape_grid
        else:
            extra = layers.grid()
            extra.ravel()[at_start] = False
        ys, xs = np.nonzero(extra)
        if len(xs):
            cells = np.stack([xs, ys], axis=1)
            obstacles["cells"] = cells.tolist() if lists else cells
        return {
            "name": self._name,
            "description": self._description,
            "curve": layout.curve,
            "iteration": layout.iteration,
            "start": self._start,
            "obstacles": obstacles,
        }

    @staticmethod
    def _with_lists(d: dict) -> dict:
        if "obstacles" not in d:
            return d
        cells = d["obstacles"].get("cells")
        if isinstance(cells, np.ndarray):
            d["obstacles"]["cells"] = cells.tolist()
        return d

    def _encode(self, state: MapState) -> msgspec.Raw:
        raw = self._encoded.get(state)  # states never change: encode each once
        if raw is None:
            raw = msgspec.Raw(msgspec.json.encode(encode_state(state, self._mosaic_dict)))
            self._encoded[state] = raw
        return raw

    def _autosave_bytes(self) -> list[tuple[Path, bytes]]:
        """The autosave: the current map as a plain scenario, and beside it the session
        (``session_path``): the exact map state, with its drawn map and derived views, and
        the Undo and Redo stacks, the newest steps first within ``AUTOSAVE_HISTORY_BYTES``.
        The session names the scenario's digest, so a pair that did not get written
        together is never mixed up."""
        with self.lock:
            d = self._scenario_dict(lists=False)
            current = self._capture()
            undo, redo = list(self._history.undo), list(self._history.redo)
        budget = AUTOSAVE_HISTORY_BYTES

        def stack(entries: list[Entry]) -> list[dict]:
            nonlocal budget
            out = []
            for e in reversed(entries):  # the newest first: they are the likeliest undone
                raw = self._encode(e.state)
                budget -= len(raw)
                if budget < 0:
                    break
                out.append({"label": e.label, "state": raw})
            return out[::-1]

        scenario = msgspec.json.encode(self._with_lists(d))
        session = msgspec.json.encode({
            AUTOSAVE_FORMAT: 1, "saved_at": time.time(),
            "scenario_sha256": hashlib.sha256(scenario).hexdigest(),
            "current": self._encode(current), "undo": stack(undo), "redo": stack(redo)})
        return [(self.autosave_path, scenario), (session_path(self.autosave_path), session)]

    def _read_autosave(self, data: bytes) -> tuple[Scenario, dict | None]:
        """The autosave's scenario, and its session when the file beside it was written
        with it (None otherwise: an older version's autosave, or a torn pair)."""
        self._saved_at = None
        sc = parse_scenario(data, self.autosave_path.parent)
        try:
            self._saved_at = self.autosave_path.stat().st_mtime
        except OSError:
            pass
        raw = read_autosave(session_path(self.autosave_path))
        if raw is None:
            return sc, None
        where = str(session_path(self.autosave_path))
        try:
            obj = msgspec.json.decode(raw)
        except msgspec.DecodeError as e:
            self.startup_warnings.append(f"autosave: ignored the damaged Undo history "
                                         f"{where!r} ({e})")
            return sc, None
        if (not isinstance(obj, dict) or obj.get(AUTOSAVE_FORMAT) != 1
                or obj.get("scenario_sha256") != hashlib.sha256(data).hexdigest()):
            return sc, None  # not this autosave's: the map alone is restored
        at = obj.get("saved_at")
        if isinstance(at, (int, float)) and not isinstance(at, bool) and math.isfinite(at):
            self._saved_at = float(at)
        return sc, obj

    def _layout_of(self, curve: str, k: int) -> _Layout:
        if curve not in CURVES:
            raise ValueError(f"unknown curve {curve!r}")
        check_iteration(curve, k)
        return _layout(curve, k)

    def _decode(self, d: Any) -> MapState:
        if not isinstance(d, dict):
            raise ValueError("a state is not an object")

        def mosaic_state(doc: dict, meta: dict) -> MapState:
            st = self._state_from(parse_scenario(msgspec.json.encode(doc)))
            return dataclasses.replace(st, edited=meta["edited"], origin=meta["origin"])

        return decode_state(d, self._layout_of, self._derive, mosaic_state)

    def _restore_session(self, session: dict) -> None:
        """The autosaved session over the scenario just installed from the same file: the
        exact state, and the Undo and Redo stacks.  A damaged session leaves the map as the
        scenario gave it, with a warning."""
        try:
            current = self._decode(session["current"])
            stacks = []
            for key in ("undo", "redo"):
                items = session.get(key, [])
                if not isinstance(items, list):
                    raise ValueError(f"{key} is not a list")
                stacks.append([Entry(self._decode(e["state"]), str(e["label"])) for e in items])
        except Exception as e:
            msg = (f"autosave: kept the map but not the Undo history of "
                   f"{str(self.autosave_path)!r} ({type(e).__name__}: {e})")
            log.warning(msg)
            self.startup_warnings.append(msg)
            return
        if current.drawn is None and not current.layout.is_mosaic:
            return
        self._apply_state(current)
        self._history.undo = stacks[0][-self._history.depth:]
        self._history.redo = stacks[1][-self._history.depth:]

    def _autosave_changed(self) -> None:
        """The autosave started failing, or works again: the panel says so."""
        with self.lock:
            self._version += 1
        self._notify()

    def flush_autosave(self) -> None:
        """Write a pending autosave now (tests, shutdown)."""
        if self._autosaver is not None:
            self._autosaver.flush()

    def close(self) -> None:
        """Stop a run in progress and write the autosave."""
        with self.lock:
            self._stop_bulk()
        if self._autosaver is not None:
            self._autosaver.close()

    @guarded("download")
    def scenario_json(self) -> bytes:
        """The current map as scenario JSON (validated: it loads back to the same map)."""
        with self.lock:
            d = self._scenario_dict(lists=False)
        return parse_scenario(msgspec.json.encode(self._with_lists(d))).to_json()

    @guarded("download")
    def run_json(self) -> bytes:
        """The whole run computed so far: scenario, path, events, edits and metrics.
        The arrays are copied under the lock and encoded after it is released."""
        with self.lock:
            run = self._run
            total = run.total
            lg = run.planner.log
            compare = self._compare_json()
            kinds, cell, source, target = (
                a.copy() for a in (lg.kind, lg.cell, lg.source, lg.target))
            path = run.path_at(total)  # a prefix of an append-only buffer: stable
            w = run.walk_to(total)
            metrics = self._metrics(total, w.visits, w.detected, run.mask_at(total))
            head = {
                "scenario": self._scenario_dict(lists=False),
                "curve": run.layout.curve,
                "iteration": run.layout.iteration,
                "side": run.layout.side,
                "start": run.start,
                "strategy": run.strategy,
                **({"crossing": run.crossing} if run.layout.is_mosaic else {}),
                "cursor": min(self._t, total),
                "finished": run.finished,
            }
            cells = run.layout.cells
            handover = self._handover_json(run)
            init = run.init_mask
            edits = list(run.edits)
        det = kinds == _DETECT
        self._with_lists(head["scenario"])
        doc = {
            **head,
            "path": path.tolist(),
            "cells_of_path": cells[path].tolist(),
            "first_visits": np.concatenate([[head["start"]], cell[kinds == _VISIT]]).tolist(),
            "detected": cell[det].tolist(),
            "detected_from": source[det].tolist(),
            "events": {
                "kinds": [k.name.lower() for k in EventKind],
                "kind": kinds.tolist(),
                "cell": cell.tolist(),
                "source": source.tolist(),
                "target": target.tolist(),
            },
            "initial_blocked": np.flatnonzero(init).tolist(),
            "edits": [
                {"t": e.t, "blocked": e.idx[e.vals].tolist(), "freed": e.idx[~e.vals].tolist()}
                for e in edits
            ],
            "metrics": metrics,
        }
        doc.update(handover)
        if compare is not None:
            doc["compare"] = compare
        return msgspec.json.encode(doc)

    def _compare_json(self) -> dict | None:
        """Run B's part of the run JSON (everything computed so far), under the lock."""
        rb = self._run_b
        if rb is None:
            return None
        total = rb.total
        path = rb.path_at(total)
        w = rb.walk_to(total)
        lg = rb.planner.log
        det = lg.kind == _DETECT
        return {
            "curve": rb.layout.curve,
            "iteration": rb.layout.iteration,
            "side": rb.layout.side,
            "strategy": rb.strategy,
            **({"crossing": rb.crossing} if rb.layout.is_mosaic else {}),
            **self._handover_json(rb),
            "start": rb.start,
            "cursor": min(self._t, total),
            "finished": rb.finished,
            "path": path.tolist(),
            "cells_of_path": rb.layout.cells[path].tolist(),
            "detected": lg.cell[det].tolist(),
            "initial_blocked": np.flatnonzero(rb.init_mask).tolist(),
            "metrics": self._metrics(total, w.visits, w.detected, rb.mask_at(total), rb),
        }

    @guarded("download")
    def path_csv(self) -> bytes:
        """step,waypoint,x,y for every point of the path computed so far."""
        with self.lock:
            run = self._run
            path = run.path_at(run.total)
            cells = run.layout.cells
        table = np.column_stack([np.arange(len(path)), path, cells[path]])
        body = "\n".join(",".join(map(str, row)) for row in table.tolist())
        return ("step,waypoint,x,y\n" + body + "\n").encode()

    # -- the planner ------------------------------------------------------------------------
    def _forward(self, n: int) -> None:
        """Move the shared cursor n events on: through recorded events, then the live
        planners (each unfinished run is computed up to the new cursor; a finished one
        stays on its FINISH event)."""
        target = self._t + n
        runs = self._runs()
        for run in runs:
            if run.total < target and not run.finished:
                run.advance(target - run.total)
        self._t = min(target, max(run.total for run in runs))

    @public("step")
    def step(self, n: int = 1) -> None:
        k = integer(n, "step: n")
        if k < 1:
            raise UserError(f"step: n must be at least 1, got {k}")
        self._pause_if_running()
        before = (self._t, self._mode)
        self._forward(k)
        self._settle()
        if (self._t, self._mode) != before:
            self._version += 1

    @public("play")
    def play(self) -> None:
        if self._mode == Mode.RUNNING or self._at_end():
            return
        self._mode = Mode.RUNNING
        self._acc = 0.0
        self._version += 1

    @public("pause")
    def pause(self) -> None:
        self._pause_if_running()

    @public("reset")
    def reset(self) -> None:
        """A fresh run on the current map (online edits included), at t=0."""
        self._new_run()
        self._version += 1

    @public("tick")
    def tick(self, dt: float) -> None:
        d = number(dt, "tick: dt")
        if d < 0:
            raise UserError(f"tick: dt must be >= 0, got {d:g}")
        if self._mode != Mode.RUNNING or self._bulk is not None:
            return
        self._acc += self._speed * min(d, MAX_TICK_DT)
        n = int(self._acc)
        if n <= 0:
            return
        self._acc -= n
        self._forward(n)
        if self._at_end():
            self._mode = Mode.FINISHED
        self._version += 1

    @public("scrub")
    def scrub(self, t: int) -> None:
        k = integer(t, "scrub: t")
        total = self._clock_total()  # with compare on, each run shows min(t, its total)
        if not 0 <= k <= total:
            raise UserError(f"scrub: t={k} is outside 0..{total}")
        if k == self._t:
            return
        self._pause_if_running()
        self._t = k
        self._settle()
        self._version += 1

    @public("speed")
    def set_speed(self, steps_per_second: float) -> None:
        v = number(steps_per_second, "speed")
        if not SPEED_MIN <= v <= SPEED_MAX:
            raise UserError(
                f"speed: {v:g} is outside {SPEED_MIN:g}..{SPEED_MAX:g} steps per second")
        if v != self._speed:
            self._speed = v
            self._version += 1

    def run_to_end(self, progress: Callable[[float], None] | None = None,
                   cancel: threading.Event | None = None) -> str:
        """Plan the rest of the run(s) headless, then load the events into the timeline.

        The planner runs to its end on a private copy (``_Run.detached_planner``), in the
        caller's thread and off the lock, in chunks of about BULK_CHUNK_SECONDS, with no
        per-chunk bookkeeping or snapshots: the lock is held only to copy the planner and
        to swap its log in (``_Run.adopt``), so other tabs and GUI callbacks are served
        throughout.  With compare on, both runs go the same number of events per chunk.
        ``progress(f)`` gets the covered fraction of the reachable cells (about 10 times a
        second).  Returns what happened:

        - "finished": every run is at its end, the cursor on the last FINISH;
        - "cancelled": ``cancel`` was set; the runs keep the events planned so far and
          pause on the last of them (run to end again goes on from there);
        - "stopped": pause(), scrub(), an edit, a reset or a load came in meanwhile.  The
          events planned are kept only if the runs are the ones the plan started from,
          unedited; the cursor and mode stay as that call left them.
        """
        token = object()
        try:
            with self.lock:
                run, run_b = self._run, self._run_b
                runs = self._runs()
                self._t = self._clock_total()
                if all(r.finished for r in runs):
                    self._settle()
                    self._version += 1
                    work = None
                else:
                    self._bulk = token
                    self._mode = Mode.RUNNING
                    self._version += 1
                    # (run, its ground truth, its total, the copy to plan on) per run.
                    work = [(r, r.head, r.total, None if r.finished else r.detached_planner())
                            for r in runs]
                    reach = [max(1, r.reachable(r.stamp_at(r.total), r.head)) for r in runs]
                    unique = [r.unique_at(r.total) for r in runs]
            self._notify()
            if work is None:
                return "finished"
            outcome = self._plan_headless(work, reach, unique, token, progress, cancel)
            # The new events' bookkeeping, off the lock too; a run changed meanwhile (an
            # edit, a reset) is caught below and the plan dropped.
            def prepare() -> list:
                return [None if p is None else r.prepare_adopt(p, n) for r, _, n, p in work]

            try:
                loaded = prepare()
            except Exception:  # a run changed under us (see below), or a real error
                loaded = None
            with self.lock:
                ours = self._bulk is token
                same = (self._run is run and self._run_b is run_b
                        and all(r.total == n and r.head is head for r, head, n, _ in work))
                if same:
                    if loaded is None:
                        loaded = prepare()  # unchanged after all: an error here is real
                    for (r, *_), prepared in zip(work, loaded):
                        if prepared is not None:
                            r.adopt(prepared)
                if ours:
                    self._bulk = None
                    self._t = self._clock_total()
                    self._settle()
                self._version += 1
            self._notify()
            return outcome if ours else "stopped"
        except UserError:
            raise
        except Exception as e:
            log.exception("run_to_end failed")
            with self.lock:
                if self._bulk is token:
                    self._bulk = None
                    self._settle()
                    self._version += 1
            raise UserError(f"run to end: internal error ({type(e).__name__}: {e})") from e
        finally:
            with self.lock:
                if self._bulk is token:
                    self._bulk = None

    def _plan_headless(self, work: list, reach: list[int], unique: list[int], token: object,
                       progress: Callable[[float], None] | None,
                       cancel: threading.Event | None) -> str:
        """Advance the detached planners to their end (see run_to_end); never takes the
        lock.  Returns "finished", "cancelled" or "stopped"."""
        planners = [w[3] for w in work]
        unique = list(unique)
        goal = max(len(p.log) for p in planners if p is not None)
        chunk, last_note = BULK_CHUNK_MIN, 0.0
        while True:
            live = [i for i, p in enumerate(planners) if p is not None and not p.finished]
            if not live:
                outcome = "finished"
                break
            if cancel is not None and cancel.is_set():
                outcome = "cancelled"
                break
            if self._bulk is not token:  # an atomic read: pause, edit, reset, ...
                outcome = "stopped"
                break
            goal += chunk
            t0 = time.perf_counter()
            for i in live:
                p = planners[i]
                a = len(p.log)
                while len(p.log) < goal and not p.finished:
                    if p.advance(goal - len(p.log)) == 0:
                        break
                unique[i] += int(np.count_nonzero(p.log.kind[a:] == _VISIT))
            spent = time.perf_counter() - t0
            chunk = int(min(BULK_CHUNK_MAX, max(BULK_CHUNK_MIN,
                                                chunk * BULK_CHUNK_SECONDS / max(spent, 1e-4))))
            now = time.monotonic()
            if progress is not None and now - last_note >= 0.1:
                last_note = now
                frac = sum(1.0 if p is None or p.finished else min(1.0, u / rc)
                           for p, u, rc in zip(planners, unique, reach)) / len(planners)
                try:
                    progress(frac)
                except Exception:
                    log.exception("run_to_end: progress callback failed")
            time.sleep(0)  # let the server's threads in between chunks
        if outcome == "finished" and progress is not None:
            try:
                progress(1.0)
            except Exception:
                log.exception("run_to_end: progress callback failed")
        return outcome

    # -- read-only conveniences for the view -------------------------------------------------
    @property
    def mode(self) -> Mode:
        with self.lock:
            return self._mode

    @property
    def busy(self) -> bool:
        with self.lock:
            return self._bulk is not None

    def waypoint_at(self, x: int, y: int) -> int:
        """The waypoint index of cell (x, y); UserError outside the grid."""
        with self.lock:
            return self._cell(x, y, "cell")[2]

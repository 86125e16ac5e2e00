"""The viewer's session: one shared scenario and one run, behind one lock.

Everything the browser tabs do goes through ``Controller``; it never imports viser.  The
view asks for a ``Snapshot`` (everything it draws, at the timeline cursor t) and is told
after each change (``subscribe``).  The controller is a façade: it holds the lock, the mode
(``app.session.mode``, a declared transition table), the cursor and the playback (step,
play, tick, scrub), and hands everything else to components that own their state:

- ``maps`` (``MapEditor``): the map, its derived views and the Undo history;
- ``comparison`` (``Comparison``): compare mode's run B;
- ``mosaic`` (``Regions``): a mosaic's regions and its crossing;
- ``resolution`` (``Resolution``): curve, iteration, refine and Eq. (1);
- ``files`` (``Files``): static scenarios, uploads, scenario JSON;
- ``saving`` (``SessionSaving``): the autosave and start-up;
- ``snapshots`` (``SnapshotBuilder``): the one place that builds a ``Snapshot``;
- ``subscribers`` (``Subscribers``): who is told after each change.

The run (``app.timeline.Run``): one planner runs live (``OnlineEvasionPlanner``, or on a
mosaic with the handover crossing ``HandoverPlanner``); its event log is the timeline.  The
next-waypoint strategy is session state, not part of the scenario; a change starts a fresh
run at READY, as a curve change does.

Every public method takes ``self.lock`` (an RLock), so several tabs serialise.  Bad input
raises ``UserError`` whose message starts with the action or field; nothing else escapes.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from sfc_core.curves import CURVES
from sfc_core.scenario import Scenario
from sfc_core.strategies import STRATEGIES

from . import bulk, dynamic_edits, export
from .agents import DEFAULT_SPLIT, MAX_AGENTS, SPLIT_CHOICES, AgentsRun
from .autosave import SessionSaving, default_autosave_path
from .compare import Comparison
from .editing import MapEditor
from .files import STATIC_DIR, Files
from .inputs import UserError, guarded, integer, number, public
from .mode import Mode, check
from .notify import Subscribers
from .refusals import AGENTS_ON_MOSAIC, COMPARE_2D_ON_VOXELS
from .regions import Regions
from .resolution import Resolution
from .snapshot import Snapshot, SnapshotBuilder
from .timeline import DEFAULT_STRATEGY, Run
from .voxels import VoxelMap

log = logging.getLogger(__name__)

SPEED_MIN, SPEED_MAX = 1.0, 10_000.0
MAX_TICK_DT = 0.5  # a stalled loop must not dump minutes of events in one tick


class Controller:
    """One shared scenario and run; see the module docstring."""

    def __init__(
        self,
        scenario: Scenario | str | Path | None = None,
        *,
        autosave_path: Path | None = None,
        static_dir: Path = STATIC_DIR,
        autosave: bool = True,
    ) -> None:
        self.lock = threading.RLock()
        self.version = 0  # increases on every change
        self.grid_version = 0  # increases when the cell layout changes
        self._mode = Mode.READY
        self._t = 0
        self._speed = 30.0
        self._acc = 0.0
        self.bulk: object | None = None  # token of the run_to_end in progress
        self._strategy = DEFAULT_STRATEGY
        self._agents = 1  # the Agents control: 1 is the classic single-agent run
        self._split = DEFAULT_SPLIT
        self.run: Run = None  # type: ignore[assignment]  # run A, from the first map on
        self.startup_warnings: list[str] = []

        if autosave and autosave_path is None:
            autosave_path = default_autosave_path()
        path = Path(autosave_path) if autosave and autosave_path else None
        self.maps = MapEditor(self)
        self.voxels = VoxelMap(self)  # the map while a 3D curve is shown (issue 13)
        self.comparison = Comparison(self)
        self.mosaic = Regions(self)
        self.resolution = Resolution(self)
        self.files = Files(self, static_dir)
        self.saving = SessionSaving(self, path)
        self.snapshots = SnapshotBuilder(self)
        self.subscribers = Subscribers(self.lock, self.snapshots.build)
        self.saving.start(scenario)

    def not_3d(self, action: str) -> None:
        """UserError naming ``action`` when it works on 2D maps only and a 3D curve is
        shown."""
        if self.voxels.layout is not None:
            raise UserError(f"{action}: works on 2D curves; the curve "
                            f"{self.voxels.layout.curve} is 3D")

    # -- for the components (under the lock) ---------------------------------------------
    @property
    def cursor(self) -> int:
        """The shared step clock t."""
        return self._t

    def set_cursor(self, t: int) -> None:
        self._t = int(t)

    def set_mode(self, mode: Mode) -> None:
        self._mode = check(self._mode, mode)

    def changed(self, *, grid: bool = False, scenario: bool = False) -> None:
        """Something the snapshot shows changed; ``grid``: the cell layout too;
        ``scenario``: the map too, so it is autosaved."""
        self.version += 1
        if grid:
            self.grid_version += 1
        if scenario:
            self.saving.schedule()

    def set_run(self, run: Run) -> None:
        """Run A becomes ``run`` at t = 0 (the layout, layers and start are already the
        current ones); with compare on, a fresh run B on the same map comes with it."""
        self.bulk = None
        self.run = run
        self.comparison.run_b = self.comparison.make_b()
        self._t = 0
        self._acc = 0.0
        self.set_mode(Mode.READY)

    def new_run(self) -> None:
        if self.voxels.active:
            vox = self.voxels
            # a team on voxels (split and stealing as in 2D), or B's team on the same clock
            if self.team_clock():
                assert vox.layout is not None
                self.set_run(self.agents_run(vox.layout, vox.mask.copy(), vox.start,
                                             self._agents))
                return
            self.set_run(vox.fresh_run())
            return
        maps = self.maps
        mask = maps.layers.render(maps.layout, maps.start)
        self.set_run(self.fresh_run(maps.layout, mask, maps.start, maps.starts))

    def fresh_run(self, layout, mask, start: int, starts: tuple[int, ...] = (),
                  dynamic: tuple | None = None) -> Run:
        """Run A at t = 0 on this map: the agents the Agents control says (from the
        scenario's ``starts`` where it gives them), or the classic single-agent run.  A map
        with obstacles that change with time (``dynamic``: (entries, timing, drawn map), by
        default the current map's) runs on the team planner, with one agent or several."""
        dyn = self.dynamic_for(layout, mask, dynamic)
        if self.team_clock() or dyn is not None:
            return self.agents_run(layout, mask, start, self._agents, starts, dyn)
        return Run(layout, mask, start, self._strategy, self.mosaic.crossing)

    def dynamic_for(self, layout, mask, dynamic: tuple | None = None) -> dict | None:
        """The team planner's dynamic arguments (schedule, patience, retry, retries) for a
        run on ``layout`` with static ground truth ``mask``, or None when the map never
        changes there.  The entries are written for the drawn lattice, so another lattice
        (a derived view, a mosaic) runs them static.  UserError naming the entry when the
        map no longer fits one (a mover's cell since blocked, say)."""
        entries, timing, drawn = dynamic if dynamic is not None else (
            self.maps.dynamic, self.maps.timing, self.maps.drawn)
        if not entries or layout.is_mosaic or drawn is None \
                or drawn.lattice != (layout.curve, layout.iteration):
            return None
        from sfc_core.map.dynamic import compile_schedule

        try:
            schedule = compile_schedule(list(entries), layout.order, np.asarray(mask, bool),
                                        layout.side, layout.n)
        except ValueError as e:
            raise UserError(str(e)) from None
        patience, retry, retries = timing
        out: dict = {"schedule": schedule}
        for key, v in (("patience", patience), ("retry", retry), ("retries", retries)):
            if v is not None:
                out[key] = int(v)
        return out

    def clocked(self) -> bool:
        """Whether the runs step the shared clock of several agents (issue 11): A or B has
        more than one agent, or the map changes with time (issue 12: the team planner
        simulates it).  Otherwise run A is the classic single-agent run."""
        maps = self.maps
        lay = maps.layout
        dynamic = bool(maps.dynamic) and lay is not None and not lay.is_mosaic \
            and maps.drawn is not None and maps.drawn.lattice == (lay.curve, lay.iteration)
        return dynamic or self.team_clock()

    def team_clock(self) -> bool:
        return self._agents > 1 or (self.comparison.spec is not None
                                    and (self.comparison.agents or 1) > 1)

    def agents_run(self, layout, mask, start: int, k: int,
                   starts: tuple[int, ...] = (), dyn: dict | None = None) -> Run:
        """A run of k agents on the shared clock (``app.session.agents``), split as the
        Split control says, the first agents from ``starts`` (the scenario's: agents past
        k, and a start an edit has since blocked, with those after it, are the split's to
        place); UserError when the curve cannot be split so.  ``dyn``: ``dynamic_for``'s
        arguments (None: computed here for this layout)."""
        if dyn is None:
            dyn = self.dynamic_for(layout, mask)
        given: list[int] = []
        for s in starts[:k]:
            if mask[s] or s in given:
                break
            given.append(int(s))
        try:
            return AgentsRun(layout, mask, start, k, self._split,  # type: ignore[return-value]
                             given, **(dyn or {}))
        except ValueError as e:
            raise UserError(f"agents: cannot split the curve for {k} agents ({e})") from None

    def runs(self) -> list[Run]:
        rb = self.comparison.run_b
        return [self.run] if rb is None else [self.run, rb]

    def clock_total(self) -> int:
        """The shared cursor's range: the longer run's events."""
        return max(r.total for r in self.runs())

    def at_end(self) -> bool:
        """Every run has finished and the cursor is on the last FINISH."""
        return all(r.finished for r in self.runs()) and self._t >= self.clock_total()

    def pause_if_running(self) -> None:
        if self._mode == Mode.RUNNING:
            self.bulk = None
            self.set_mode(Mode.PAUSED)
            self.version += 1

    def settle(self) -> None:
        """The mode the cursor's place gives, after a move that is not playing."""
        if self.at_end():
            self.set_mode(Mode.FINISHED)
        elif self.clock_total() == 0:
            self.set_mode(Mode.READY)
        else:
            self.set_mode(Mode.PAUSED)

    # -- notifications --------------------------------------------------------------------
    def subscribe(self, fn: Callable[[Snapshot], None]) -> None:
        if not callable(fn):
            raise UserError("subscribe: expected a callable")
        self.subscribers.add(fn)

    def unsubscribe(self, fn: Callable[[Snapshot], None]) -> None:
        """A tab that went away (app.classroom) stops getting snapshots."""
        self.subscribers.remove(fn)

    def notify(self) -> None:
        """Deliver the newest snapshot to the subscribers (never blocks on another
        delivery)."""
        self.subscribers.deliver()

    def snapshot(self) -> Snapshot:
        with self.lock:
            try:
                return self.snapshots.build()
            except Exception as e:
                log.exception("snapshot failed")
                raise UserError(f"snapshot: internal error ({type(e).__name__}: {e})") from e

    # -- the map (``maps``) -----------------------------------------------------------------
    @public("undo")
    def undo(self) -> str:
        """Undo the last map edit (a click, paint, clear, random clutter, load, curve,
        iteration, start or region change); returns what was undone."""
        if self.voxels.active:
            return self.voxels.walk_history("undo")
        return self.maps.walk_history("undo")

    @public("redo")
    def redo(self) -> str:
        """Redo the last undone map edit; returns what was redone."""
        if self.voxels.active:
            return self.voxels.walk_history("redo")
        return self.maps.walk_history("redo")

    @property
    def history_labels(self) -> tuple[list[str], list[str]]:
        """The Undo and Redo stacks' labels, oldest first."""
        with self.lock:
            h = self.maps.history
            return ([e.label for e in h.undo], [e.label for e in h.redo])

    @public("keep view")
    def keep_view(self) -> None:
        """Make the view shown on a derived lattice the drawn map (undoable)."""
        self.not_3d("keep view")
        self.maps.keep_view()

    @public("toggle")
    def toggle_cell(self, x: int, y: int, z: int | None = None) -> None:
        """Toggle cell (x, y), or on a 3D curve voxel (x, y, z)."""
        if self.voxels.active:
            self.voxels.toggle(x, y, z)
        elif z is not None:
            raise UserError(f"toggle: z={z!r} given, but the curve {self.maps.layout.curve} "
                            "is 2D")
        else:
            self.maps.toggle_cell(x, y)

    @public("paint")
    def set_cells(self, cells: Iterable[tuple[int, int]], blocked: bool) -> None:
        """Block (or free) the given cells ((x, y, z) voxels on a 3D curve); the start and
        visited cells are left free."""
        if self.voxels.active:
            self.voxels.set_cells(cells, bool(blocked))
        else:
            self.maps.set_cells(cells, blocked)

    @public("paint")
    def paint_box(self, x0, y0, z0, x1, y1, z1, blocked: bool) -> None:
        """On a 3D curve, block (or free) the voxels of the inclusive box, clipped."""
        if not self.voxels.active:
            raise UserError("paint: boxes are painted on 3D curves; on a 2D curve paint a "
                            "rectangle")
        self.voxels.paint_box(x0, y0, z0, x1, y1, z1, bool(blocked))

    @public("paint")
    def paint_rect(self, x0, y0, x1, y1, blocked: bool) -> None:
        """Block (or free) the cells of the inclusive rectangle, clipped to the grid."""
        if self.voxels.active:
            raise UserError("paint: a 3D curve paints boxes (x, y, z ranges); see paint_box")
        self.maps.paint_rect(x0, y0, x1, y1, blocked)

    @public("clear")
    def clear_obstacles(self) -> None:
        if self.voxels.active:
            self.voxels.clear()
        else:
            self.maps.clear()

    @public("random")
    def set_random(self, fraction: float, clustering: float, seed: int) -> None:
        """Replace every obstacle by seeded random clutter (sfc_core.map.random_mask):
        round(fraction * n) cells, never the start; while paused, cells the agent has
        visited stay free."""
        if self.voxels.active:
            self.voxels.set_random(fraction, clustering, seed)
        else:
            self.maps.set_random(fraction, clustering, seed)

    @public("generate")
    def set_generated(self, kind: str, seed: int = 0, corridor: int = 1) -> None:
        """Replace every obstacle by a seeded ``kind`` of map (maze, rooms,
        recursive_division; sfc_core.map.generate) with corridors ``corridor`` cells wide,
        the start in one of its rooms."""
        self.not_3d("generate")
        self.maps.set_generated(kind, seed, corridor)

    @public("start")
    def set_start(self, x: int, y: int, z: int | None = None) -> None:
        if self.voxels.active:
            self.voxels.set_start(x, y, z)
        else:
            self.maps.set_start(x, y)

    def waypoint_at(self, x: int, y: int, z: int | None = None) -> int:
        """The waypoint index of cell (x, y) (voxel (x, y, z) on a 3D curve); UserError
        outside the grid."""
        with self.lock:
            if self.voxels.active:
                return self.voxels.voxel(x, y, z, "cell")[3]
            return self.maps.cell(x, y, "cell")[2]

    # -- obstacles that change with time (issue 12), while paused ----------------------------
    @public("obstacle from now")
    def obstacle_from_now(self, x: int, y: int) -> str:
        """Block cell (x, y) from the cursor's step on (a ``dynamic`` entry of the scenario,
        saved with it); the run keeps its steps up to the cursor.  Returns the notice."""
        self.not_3d("obstacle from now")
        return dynamic_edits.obstacle_from_now(self, x, y)

    @public("vanish from now")
    def vanish_from_now(self, x: int, y: int) -> str:
        """Free the obstacle on cell (x, y) from the cursor's step on (a static one stays
        an obstacle before it, as a ``dynamic`` entry).  Returns the notice."""
        self.not_3d("vanish from now")
        return dynamic_edits.vanish_from_now(self, x, y)

    @public("mover")
    def add_mover(self, cells: Iterable[tuple[int, int]], loop: bool = False) -> str:
        """A mover along ``cells`` (4-neighbours in turn) from the cursor's step on; with
        ``loop`` it walks them again and again (the last next to the first).  Returns the
        notice."""
        self.not_3d("mover")
        return dynamic_edits.add_mover(self, cells, loop)

    # -- resolution -------------------------------------------------------------------------
    @public("iteration")
    def set_iteration(self, k: int) -> None:
        self.resolution.set_iteration(k)

    @public("curve")
    def set_curve(self, name: str) -> None:
        """Switch curve on the same map.  The iteration is kept when the new curve has the
        same base, else the one whose grid side is nearest (peano is 3^k)."""
        self.resolution.set_curve(name)

    @guarded("refine")
    def refine(self, max_iteration: int) -> list[dict]:
        """``sfc_core.experiments.refine.refine`` on the current map (its scenario JSON, the current
        strategy), from the current iteration up to ``max_iteration``; then the viewer moves
        to the iteration where the sealed area first reached its minimum (``set_iteration``,
        so hand cells carry over by area).  On a mosaic it is ``refine_mosaic``, which raises
        only the regions that hold sealed area, and the viewer takes that row's region
        iterations.  Returns the table's rows as dicts (iteration, cells, sealed_area, moves,
        coverage, reachable; a mosaic's iteration is a list, one per region).  The table is
        computed without the lock, so other tabs stay served; if the map changed meanwhile,
        nothing is switched and a UserError asks to refine again."""
        with self.lock:
            self.not_3d("refine")
        return self.resolution.refine(max_iteration)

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
        return self.resolution.suggest(side, radius)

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
        self.mosaic.set_iterations(iterations, "sensing")

    # -- strategy and compare -----------------------------------------------------------------
    @public("strategy")
    def set_strategy(self, name: str) -> None:
        """Run A's next-waypoint rule (``sfc_core.strategies``); a fresh run at READY on
        the same map, as a curve change gives (B too, with compare on)."""
        if not isinstance(name, str) or name not in STRATEGIES:
            raise UserError(f"strategy: {name!r} is not one of {', '.join(STRATEGIES)}")
        if name == self._strategy:
            return
        if name != "paper" and self.clocked() and self._agents == 1:
            raise UserError("strategy: this map's obstacles change with time, and its run "
                            "follows the paper's rule only (the team planner's)")
        if name != "paper" and self._agents > 1:
            raise UserError(f"strategy: {self._agents} agents follow the paper's rule only "
                            "(set Agents to 1 first)")
        self.pause_if_running()
        self._strategy = name
        self.new_run()
        self.changed()

    @property
    def strategy(self) -> str:
        with self.lock:
            return self._strategy

    # -- several agents (issue 11) ------------------------------------------------------------
    def _check_several(self, k: int, what: str) -> None:
        if k > 1 and self._strategy != "paper":
            raise UserError(f"{what}: several agents follow the paper's rule only; the "
                            f"strategy is {self._strategy} (set it to paper first)")
        if k > 1 and not self.voxels.active and self.maps.layout.is_mosaic and \
                self.mosaic.crossing == "handover":
            raise UserError(f"{what}: several agents cross a mosaic unified only; the "
                            "crossing is handover (set it to unified first)")

    def _dropped_note(self, what: str, mode, t: int, total: int, now: str) -> str:
        """What a control change did to the run it replaced, for the notice ("" when that
        run had not begun): the map and its edits stay, the run starts afresh."""
        if total == 0:
            return ""
        how = {Mode.RUNNING: "playing", Mode.FINISHED: "finished"}.get(mode, "paused")
        return (f"{what}: the run {how} at step {t:,} of {total:,} was dropped; {now} start "
                "afresh at step 0 on the same map (its edits kept)")

    def check_several(self, k: int, what: str) -> None:
        """UserError naming ``what`` when k agents cannot run with the current choices."""
        self._check_several(k, what)

    @property
    def team_choice(self) -> tuple[int, str]:
        """(the Agents control, the Split control)."""
        return self._agents, self._split

    def set_team_choice(self, k: int, split: str) -> None:
        """Set both controls without a new run (a load installs its map, and run, next);
        the caller holds the lock and has checked k against ``check_several``."""
        self._agents, self._split = int(k), str(split)

    @public("agents")
    def set_agents(self, k: int) -> str:
        """How many agents share the curve, the map and the clock (1..16).  A change starts
        a fresh run at READY, as a strategy change does; 1 is the classic run.  Returns what
        became of the run it replaced, for the notice ("" when it had not begun)."""
        n = integer(k, "agents")
        if not 1 <= n <= MAX_AGENTS:
            raise UserError(f"agents: {n} is outside 1..{MAX_AGENTS}")
        if n == self._agents:
            return ""
        if n > 1 and self.maps.layout.is_mosaic:
            raise UserError(AGENTS_ON_MOSAIC)
        self._check_several(n, "agents")
        before = (self._mode, self._t, self.clock_total())
        self.pause_if_running()
        old = self._agents
        self._agents = n
        try:
            self.new_run()
        except UserError:
            self._agents = old
            raise
        self.changed()
        return self._dropped_note(f"agents {old} -> {n}", *before,
                                  f"{n} agents" if n > 1 else "one agent")

    @property
    def agents(self) -> int:
        with self.lock:
            return self._agents

    @public("split")
    def set_split(self, name: str) -> str:
        """How the curve is cut among the agents: "balanced" (equal known free cells, then
        MSTC*'s min-max rebalance) or "equal" (equal index ranges).  A fresh run when it
        changes what runs (several agents); returns what became of the old run, as
        ``set_agents`` does."""
        if not isinstance(name, str) or name not in SPLIT_CHOICES:
            raise UserError(f"split: {name!r} is not one of {', '.join(SPLIT_CHOICES)}")
        if name == self._split:
            return ""
        before = (self._mode, self._t, self.clock_total())
        self.pause_if_running()
        old = self._split
        self._split = name
        note = ""
        if self.clocked():
            try:
                self.new_run()
            except UserError:
                self._split = old
                raise
            note = self._dropped_note(f"split {old} -> {name}", *before,
                                      f"{self._agents} agents split {name}")
        self.changed()
        return note

    @property
    def split(self) -> str:
        with self.lock:
            return self._split

    @public("stop agent")
    def stop_agent(self, agent: int) -> None:
        """Stop one agent of run A where the cursor stands (``planner.fail``), while paused:
        its unvisited segment is left for the living agents.  Scrubbed back, the steps after
        the cursor are dropped first (as an edit there does)."""
        i = integer(agent, "stop agent: agent")
        run = self.run
        if not isinstance(run, AgentsRun):
            raise UserError("stop agent: run A has one agent; set Agents to 2 or more")
        if not 0 <= i < run.k:
            raise UserError(f"stop agent: agent {i} is not one of 0..{run.k - 1}")
        if self._mode == Mode.RUNNING or self.bulk is not None:
            raise UserError("stop agent: pause first (stopping works while paused)")
        t = min(self._t, run.total)
        status, fin, fail = run.status_at(t)[i]
        if status == "failed":
            raise UserError(f"stop agent: agent {i} was already stopped at step {fail}")
        if status == "finished":
            raise UserError(f"stop agent: agent {i} already finished at step {fin}")
        if not any(st == "active" for j, (st, _, _) in enumerate(run.status_at(t)) if j != i):
            # The promise (coverage stays complete) holds while one agent lives.
            raise UserError(f"stop agent: agent {i} is the last one moving; with none left "
                            "the rest of the map would stay uncovered (Reset for a fresh run)")
        if t < run.total:
            run.truncate(t)
        run.stop_agent(i)
        self._t = t
        self.settle()
        self.changed()

    @public("compare")
    def set_compare(self, curve: str | None = None, strategy: str | None = None,
                    crossing: str | None = None, agents: int | None = None) -> None:
        """Compare mode: a run B with ``curve``, ``strategy`` and, on a mosaic, ``crossing``
        (None: the same as A's, followed when A's changes) on the same map, stepped together
        with A.  All None, or "off" for any, turns it off (run A stays where it is).
        Turning it on or changing B's choice restarts both runs at t = 0.  On a mosaic B
        keeps A's regions and their curves; on a plain grid there is no crossing.  ``agents``
        is B's agent count (None: A's); when A or B has several, both step the shared clock."""
        # As Comparison.set reads it ("off" in any case), and never `in`/`==` on the values:
        # an array given for a name must reach its message, not numpy's truth error.
        choice = (curve, strategy, crossing, agents)
        off = (any(isinstance(v, str) and v.lower() == "off" for v in choice)
               or all(v is None for v in choice))
        if not off and isinstance(curve, str) and curve in CURVES:
            from .voxels import is_3d

            if self.voxels.layout is not None and not is_3d(curve):
                raise UserError("compare: " + COMPARE_2D_ON_VOXELS.format(
                    curve=curve, shown=self.voxels.layout.curve))
            if self.voxels.layout is None and is_3d(curve):
                raise UserError(f"compare: B's curve {curve} is 3D; compare two 2D curves")
        self.comparison.set(curve, strategy, crossing, agents)

    @property
    def compare(self) -> tuple | None:
        """B's choice as given to ``set_compare`` (None entries: same as A), or None: on a
        plain grid (curve, strategy), on a mosaic (curve, strategy, crossing)."""
        with self.lock:
            return self.comparison.shown_spec()

    # -- regions (``mosaic``) -------------------------------------------------------------------
    @public("crossing")
    def set_crossing(self, name: str) -> None:
        """A mosaic's crossing between regions, for the run on the timeline: "unified"
        (Algorithm 1 on the whole mosaic graph) or "handover" (``sfc_core.planner.handover``: region
        by region, A -> B -> C between them).  A change starts a fresh run at READY."""
        self.not_3d("crossing")
        self.mosaic.set_crossing(name)

    def regions(self) -> list[dict]:
        """The mosaic's regions (rect, iteration, curve, cells), [] on a single lattice (and
        while voxels are shown: a mosaic kept under them is not the map on screen)."""
        with self.lock:
            return [] if self.voxels.active else self.mosaic.regions()

    @public("split")
    def split_region(self, i: int = 0) -> None:
        """Split region i into four quadrants at its iteration (twice its resolution); on a
        single lattice (i = 0) the whole square becomes a 4-region mosaic."""
        self.not_3d("split")
        self.mosaic.split(i)

    @public("merge")
    def merge_region(self, i: int) -> None:
        """Merge region i with its three quadtree siblings into one region at the coarser
        of their iterations."""
        self.not_3d("merge")
        self.mosaic.merge(i)

    @public("region iteration")
    def set_region_iteration(self, i: int, k: int) -> None:
        self.not_3d("region iteration")
        self.mosaic.set_region_iteration(i, k)

    # -- files ------------------------------------------------------------------------------------
    @property
    def static_dir(self) -> Path:
        return self.files.static_dir

    @property
    def autosave_path(self) -> Path | None:
        return self.saving.path

    def static_names(self) -> list[str]:
        with self.lock:
            return self.files.static_names()

    @guarded("load")
    def load_static(self, name: str) -> str:
        """Load static_scenarios/<name>.json; returns its load warnings as one line ("" when
        none).  The file is read and rasterised without the lock (other tabs stay served)."""
        return self.files.load_static(name)

    @guarded("upload")
    def load_upload(self, filename: str, content: bytes, owner: object = None) -> str:
        """Load a scenario .json or a MovingAI .map; returns what the load did to the map
        (padding, cropping, a moved start: ``files.import_note``), or "" when nothing.  The
        file is parsed and rasterised without the lock, so a big one never stalls other
        tabs.  A ROS map's yaml and image pair up only with the other half from the same
        ``owner`` (the tab's client id)."""
        return self.files.load_upload(filename, content, owner)

    def forget_uploads(self, owner: object) -> None:
        """A tab went away: the half of a ROS map it left waiting goes too."""
        self.files.forget(owner)

    @public("start from the example")
    def start_fresh(self) -> None:
        """Leave the restored session for the default scenario (undoable, like a load)."""
        self.files.start_fresh()

    @guarded("download")
    def scenario_json(self) -> bytes:
        """The current map as scenario JSON (validated: it loads back to the same map)."""
        return self.files.scenario_json()

    @guarded("download")
    def run_json(self) -> bytes:
        """The whole run computed so far: scenario, path, events, edits and metrics.
        The arrays are copied under the lock and encoded after it is released."""
        return export.run_json(self)

    @guarded("download")
    def path_csv(self) -> bytes:
        """step,waypoint,x,y for every point of the path computed so far."""
        return export.path_csv(self)

    def flush_autosave(self) -> None:
        """Write a pending autosave now (tests, shutdown)."""
        self.saving.flush()

    def close(self) -> None:
        """Stop a run in progress and write the autosave."""
        with self.lock:
            self.bulk = None
        self.saving.close()

    # -- the planner and the timeline --------------------------------------------------------------
    def _forward(self, n: int) -> None:
        """Move the shared cursor n events on: through recorded events, then the live
        planners (each unfinished run is computed up to the new cursor; a finished one
        stays on its FINISH event)."""
        target = self._t + n
        runs = self.runs()
        for run in runs:
            if run.total < target and not run.finished:
                run.advance(target - run.total)
        self._t = min(target, max(run.total for run in runs))

    @public("step")
    def step(self, n: int = 1) -> None:
        k = integer(n, "step: n")
        if k < 1:
            raise UserError(f"step: n must be at least 1, got {k}")
        self.pause_if_running()
        before = (self._t, self._mode)
        self._forward(k)
        self.settle()
        if (self._t, self._mode) != before:
            self.version += 1

    @public("play")
    def play(self) -> None:
        if self._mode == Mode.RUNNING or self.at_end():
            return
        self.set_mode(Mode.RUNNING)
        self._acc = 0.0
        self.version += 1

    @public("pause")
    def pause(self) -> None:
        self.pause_if_running()

    @public("reset")
    def reset(self) -> None:
        """A fresh run on the current map (online edits included), at t=0."""
        self.new_run()
        self.version += 1

    @public("tick")
    def tick(self, dt: float) -> None:
        d = number(dt, "tick: dt")
        if d < 0:
            raise UserError(f"tick: dt must be >= 0, got {d:g}")
        if self._mode != Mode.RUNNING or self.bulk is not None:
            return
        self._acc += self._speed * min(d, MAX_TICK_DT)
        n = int(self._acc)
        if n <= 0:
            return
        self._acc -= n
        self._forward(n)
        if self.at_end():
            self.set_mode(Mode.FINISHED)
        self.version += 1

    @public("scrub")
    def scrub(self, t: int) -> None:
        k = integer(t, "scrub: t")
        total = self.clock_total()  # with compare on, each run shows min(t, its total)
        if not 0 <= k <= total:
            raise UserError(f"scrub: t={k} is outside 0..{total}")
        if k == self._t:
            return
        self.pause_if_running()
        self._t = k
        self.settle()
        self.version += 1

    @public("speed")
    def set_speed(self, steps_per_second: float) -> None:
        v = number(steps_per_second, "speed")
        if not SPEED_MIN <= v <= SPEED_MAX:
            raise UserError(
                f"speed: {v:g} is outside {SPEED_MIN:g}..{SPEED_MAX:g} steps per second")
        if v != self._speed:
            self._speed = v
            self.version += 1

    def run_to_end(self, progress: Callable[[float], None] | None = None,
                   cancel: threading.Event | None = None) -> str:
        """Plan the rest of the run(s) headless (``app.session.bulk``), then load the
        events into the timeline; other tabs are served throughout.  With compare on, both
        runs go the same number of events per chunk.  ``progress(f)`` gets the covered
        fraction of the reachable cells (about 10 times a second).  Returns what happened:

        - "finished": every run is at its end, the cursor on the last FINISH;
        - "cancelled": ``cancel`` was set; the runs keep the events planned so far and
          pause on the last of them (run to end again goes on from there);
        - "stopped": pause(), scrub(), an edit, a reset or a load came in meanwhile.  The
          events planned are kept only if the runs are the ones the plan started from,
          unedited; the cursor and mode stay as that call left them.
        """
        return bulk.run_to_end(self, progress, cancel)

    # -- read-only conveniences for the view ------------------------------------------------------
    @property
    def mode(self) -> Mode:
        with self.lock:
            return self._mode

    @property
    def busy(self) -> bool:
        with self.lock:
            return self.bulk is not None

    @property
    def speed(self) -> float:
        with self.lock:
            return self._speed


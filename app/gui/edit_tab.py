"""The Edit tab: the curve, strategy and iteration, the start cell, clicks and drags on the
grid, and the Regions, Random obstacles, Refine and Sensing radius (Eq. 1) folders."""

from __future__ import annotations

import html
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from sfc_core.curves import CURVES
from sfc_core.strategies import DESCRIPTIONS, STRATEGIES

from ..session import Mode, UserError, refined_iteration
from ..session.snapshot import RegionView
from ..session.regions import CROSSINGS, MAX_MOSAIC_SIDE
from ..session.voxels import MAX_VIEW_ITERATION
from .paint_preview import PaintPreview
from .common import TabContext, mode_of

if TYPE_CHECKING:
    from viser import (
        GuiButtonHandle,
        GuiCheckboxHandle,
        GuiDropdownHandle,
        GuiMarkdownHandle,
        GuiNumberHandle,
        GuiSliderHandle,
    )

# viser 1.1 defines GuiInputHandle.value's setter apart from its getter, so mypy reads the
# property as read-only: each ``handle.value = ...`` here carries ``# type: ignore[misc]``.
CLICK_TOGGLE = "Toggle obstacle"
CLICK_START = "Set start"
# Issue 12, while paused: each click adds an entry to the scenario's dynamic list.
CLICK_OBSTACLE_NOW = "Obstacle from now"
CLICK_VANISH_NOW = "Vanish from now"
CLICK_MOVER = "Mover: click its cells"
CLICK_MODES = (CLICK_TOGGLE, CLICK_START, CLICK_OBSTACLE_NOW, CLICK_VANISH_NOW, CLICK_MOVER)
REFINE_STEPS = 3  # the Refine folder's max iteration defaults to current + this (clamped)
SENSING_SIDE, SENSING_RADIUS = 10.0, 1.0  # Eq. (1)'s inputs at start-up (gives iteration 3)


class EditTab:
    """The Edit tab's controls (built inside the tab's context) and what they do."""

    curve: GuiDropdownHandle[str]
    strategy: GuiDropdownHandle[str]
    iteration: GuiSliderHandle[int]
    lattice_md: GuiMarkdownHandle
    btn_keep: GuiButtonHandle
    click_mode: GuiDropdownHandle[str]
    start_x: GuiNumberHandle[int]
    start_y: GuiNumberHandle[int]
    btn_start: GuiButtonHandle
    btn_clear: GuiButtonHandle
    region: GuiDropdownHandle[str]
    region_iteration: GuiSliderHandle[int]
    btn_split: GuiButtonHandle
    btn_merge: GuiButtonHandle
    crossing: GuiDropdownHandle[str]
    regions_md: GuiMarkdownHandle
    rand_fraction: GuiSliderHandle[float]
    rand_cluster: GuiSliderHandle[float]
    rand_seed: GuiNumberHandle[int]
    btn_random: GuiButtonHandle
    btn_next_seed: GuiButtonHandle
    gen_kind: GuiDropdownHandle[str]
    gen_seed: GuiNumberHandle[int]
    gen_corridor: GuiNumberHandle[int]
    btn_generate: GuiButtonHandle
    refine_max: GuiNumberHandle[int]
    btn_refine: GuiButtonHandle
    refine_md: GuiMarkdownHandle
    sense_side: GuiNumberHandle[float]
    sense_radius: GuiNumberHandle[float]
    sense_md: GuiMarkdownHandle
    btn_suggest: GuiButtonHandle
    sense_disc: GuiCheckboxHandle

    def __init__(self, ctx: TabContext, snap) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self.view = ctx.view
        self._refine_key: tuple | None = None  # the lattice Refine's default is for
        self._refine_map: tuple | None = None  # map_key of the Refine table shown
        self._start_key: tuple | None = None  # the start the Start x / y boxes were last set to
        self._walled: tuple | None = None  # map_key of random clutter that walled the start in
        self._sensing_curve: str | None = None  # curve the Eq. (1) text was written for
        self._disc_unit: float | None = None  # last valid s / L
        self._regions_key: tuple | None = None
        self._refining = threading.Lock()  # one Refine at a time, whichever tab
        gui = ctx.gui
        curve = CURVES[snap.curve]
        self.curve = gui.add_dropdown("Curve", tuple(CURVES), initial_value=snap.curve)
        self.strategy = gui.add_dropdown(
            "Strategy", tuple(STRATEGIES), initial_value=snap.strategy,
            hint="; ".join(f"{k}: {v}" for k, v in DESCRIPTIONS.items()))
        self.iteration = gui.add_slider("Iteration", curve.min_iteration,
                                        curve.max_iteration, 1, snap.iteration)
        # On a lattice other than the one the map was drawn on: what the carry-over did.
        self.lattice_md = gui.add_markdown("", visible=False)
        self.btn_keep = gui.add_button(
            "Keep this view as the map", visible=False,
            hint="Make the view shown here the drawn map (Undo brings the old one back)")
        self.click_mode = gui.add_dropdown(
            "Click sets", CLICK_MODES, initial_value=CLICK_TOGGLE,
            hint="While paused, 'from now' clicks block or free a cell from the paused step "
            "on, and 'Mover' clicks draw a mover's walk (then Done); each is saved with the "
            "scenario")
        gui.add_markdown("Click a cell to toggle it. **Shift+drag** paints a block, "
                         "**Ctrl+drag** erases one.")
        # A mover's cells, clicked in turn (viser's scene has no drag events).
        self.mover_cells: list[tuple[int, int]] = []
        self._mover_lock = threading.Lock()
        self.mover_md = gui.add_markdown("", visible=False)
        self.mover_loop = gui.add_checkbox("Mover loops", False, visible=False,
                                           hint="Walk the cells again and again (the last "
                                           "must be next to the first)")
        self.btn_mover_done = gui.add_button("Done: add the mover", visible=False)
        self.btn_mover_clear = gui.add_button("Forget the mover's cells", visible=False)
        self.start_x = gui.add_number("Start x", 0, min=0, step=1)
        self.start_y = gui.add_number("Start y", 0, min=0, step=1)
        self.btn_start = gui.add_button("Set start cell")
        self.btn_clear = gui.add_button("Clear all obstacles")
        with gui.add_folder("Regions"):
            # A mosaic: regions with their own iterations (the paper's non-uniform
            # coverage).  "Split into four" on a single lattice makes a 4-region mosaic.
            self.region = gui.add_dropdown("Region", ("0",), initial_value="0",
                                           visible=False)
            self.region_iteration = gui.add_slider("Region iteration", 1, 8, 1, 1,
                                                   visible=False)
            self.btn_split = gui.add_button(
                "Split into four", hint="The region as four quadrants at its iteration "
                "(twice its resolution); the map is carried over by area")
            self.btn_merge = gui.add_button(
                "Merge with its siblings", visible=False,
                hint="Four quadtree siblings back into one region, at the coarser of "
                "their iterations")
            self.crossing = gui.add_dropdown(
                "Crossing", CROSSINGS, initial_value="unified", visible=False,
                hint="unified: Algorithm 1 on the whole mosaic graph; "
                "handover: region by region, A -> B -> C between them (the paper's remark)")
            self.regions_md = gui.add_markdown("")
        with gui.add_folder("Random obstacles"):
            self.rand_fraction = gui.add_slider("Fraction", 0.0, 0.6, 0.01, 0.2)
            self.rand_cluster = gui.add_slider("Clustering", 0.0, 0.95, 0.05, 0.0)
            self.rand_seed = gui.add_number("Seed", 0, min=0, step=1)
            self.btn_random = gui.add_button("Apply random obstacles")
            # Shown after clutter walled the start in (random): one click to the next.
            self.btn_next_seed = gui.add_button("Try the next seed", visible=False)
        with gui.add_folder("Maze / rooms"):
            self.gen_kind = gui.add_dropdown("Kind", ("maze", "rooms", "recursive_division"),
                                             initial_value="maze")
            self.gen_seed = gui.add_number("Maze seed", 0, min=0, step=1)
            self.gen_corridor = gui.add_number("Corridor", 1, min=1, max=64, step=1,
                                               hint="Corridor width, in cells")
            self.btn_generate = gui.add_button(
                "Generate", hint="Replace every obstacle by the seeded maze or rooms; every "
                "free cell can be reached from the start")
        with gui.add_folder("Refine (tight spaces)"):
            self.refine_max = gui.add_number(
                "Max iteration", min(snap.iteration + REFINE_STEPS, curve.max_iteration),
                min=snap.iteration, max=curve.max_iteration, step=1,
                hint="Highest iteration Refine tries")
            self.btn_refine = gui.add_button(
                "Refine", hint="Raise the iteration step by step until the sealed area "
                "stops falling, then show the iteration where it first reached its minimum")
            self.refine_md = gui.add_markdown("")
        with gui.add_folder("Sensing radius (Eq. 1)"):
            self.sense_side = gui.add_number("Region side L", SENSING_SIDE, step=0.01,
                                             hint="Side of the square region, in any unit")
            self.sense_radius = gui.add_number("Sensing radius s", SENSING_RADIUS,
                                               step=0.001, hint="In the same unit as L")
            for h in (self.sense_side, self.sense_radius):
                h.precision = 6  # what a user types is kept (the step sets only 2 or 3)
            self.sense_md = gui.add_markdown("")
            self.btn_suggest = gui.add_button("Use suggested iteration")
            self.sense_disc = gui.add_checkbox(
                "Show sensing disc", False,
                hint="A circle of radius s around the agent (the grid is the region)")
        self._wire()

    def _wire(self) -> None:
        c = self.controller
        on, guard = self.ctx.on, self.ctx.guard
        on(self.curve, "Curve",
           lambda e: self.relayout(e.client, c.set_curve, self.curve.value))
        on(self.btn_keep, "Keep view", lambda e: self.keep_view(e.client), button=True)
        on(self.strategy, "Strategy", lambda e: c.set_strategy(self.strategy.value))
        on(self.iteration, "Iteration",
           lambda e: self.relayout(e.client, c.set_iteration, int(self.iteration.value)))
        on(self.btn_refine, "Refine", lambda e: self.refine(), button=True)
        on(self.region, "Region", lambda e: self.sync_region_controls())
        on(self.region_iteration, "Region iteration",
           lambda e: c.set_region_iteration(self.region_index(),
                                            int(self.region_iteration.value)))
        on(self.crossing, "Crossing", lambda e: c.set_crossing(self.crossing.value))
        on(self.btn_split, "Split", lambda e: c.split_region(self.region_index()),
           button=True)
        on(self.btn_merge, "Merge", lambda e: c.merge_region(self.region_index()),
           button=True)
        on(self.sense_side, "Sensing radius", lambda e: self.apply_sensing())
        on(self.sense_radius, "Sensing radius", lambda e: self.apply_sensing())
        on(self.sense_disc, "Sensing radius", lambda e: self.apply_sensing())
        on(self.btn_suggest, "Use suggested iteration", lambda e: self.use_suggested(e.client),
           button=True)
        on(self.btn_start, "Start",
           lambda e: self.edit_action(e.client, lambda: c.set_start(
               int(self.start_x.value), int(self.start_y.value))), button=True)
        on(self.click_mode, "Click sets", lambda e: self.show_mover_controls())
        on(self.btn_mover_done, "Mover", lambda e: self.mover_done(e.client), button=True)
        on(self.btn_mover_clear, "Mover", lambda e: self.mover_forget(), button=True)
        on(self.btn_clear, "Clear all",
           lambda e: self.edit_action(e.client, c.clear_obstacles), button=True)
        on(self.btn_random, "Random obstacles", lambda e: self.random(e.client), button=True)
        on(self.btn_generate, "Generate", lambda e: self.edit_action(
            e.client, lambda: c.set_generated(self.gen_kind.value, int(self.gen_seed.value),
                                              int(self.gen_corridor.value))), button=True)
        on(self.btn_next_seed, "Random obstacles",
           lambda e: self.random(e.client, next_seed=True), button=True)
        scene = self.ctx.server.scene

        @scene.on_click()
        def _(event) -> None:
            guard("Click", lambda: self.click(event), event.client)

        @scene.on_rect_select(modifier="shift")
        def _(event) -> None:
            guard("Paint", lambda: self.rect(event, True), event.client)

        # While the box is dragged over the grid, the cells it will paint are outlined.
        self.paint_preview = PaintPreview(self.view)
        self.paint_preview.attach(self.view.cells)

        @scene.on_rect_select(modifier="cmd/ctrl")
        def _(event) -> None:
            guard("Erase", lambda: self.rect(event, False), event.client)

    # ---------------------------------------------------------------- regions
    @staticmethod
    def region_label(i: int, r: RegionView) -> str:
        return f"{i}: ({r.x0:g}, {r.y0:g}) side {r.x1 - r.x0:g}, iteration {r.iteration}"

    def region_index(self) -> int:
        """The chosen region (0 on a single lattice)."""
        if not self.region.visible:
            return 0
        try:
            return int(str(self.region.value).split(":", 1)[0])
        except ValueError:
            return 0

    def sync_region_controls(self) -> None:
        regions = self.controller.snapshot().regions
        if not regions:
            return
        i = min(self.region_index(), len(regions) - 1)
        self.region_iteration.value = int(regions[i].iteration)  # type: ignore[misc]

    def _sync_regions(self, snap) -> None:
        regions = snap.regions
        crossing = snap.crossing
        handovers = snap.handovers
        crossed = sum(1 for h in handovers if snap.t >= h.t_c)
        sweep = snap.sweep_from
        sweeping = sweep is not None and snap.t > sweep
        key = (regions, crossing, crossed, len(handovers), sweeping)
        if key == self._regions_key:
            return
        self._regions_key = key
        mosaic = bool(regions)
        self.crossing.value = crossing  # type: ignore[misc]
        for h in (self.region, self.region_iteration, self.btn_merge, self.crossing):
            h.visible = mosaic
        self.curve.disabled = self.iteration.disabled = mosaic
        if not mosaic:
            self.regions_md.content = ("*A single lattice: Split into four makes a "
                                       "4-region mosaic.*")
            return
        keep = min(self.region_index(), len(regions) - 1)
        labels = tuple(self.region_label(i, r) for i, r in enumerate(regions))
        self.region.options = labels
        self.region.value = labels[keep]  # type: ignore[misc]
        curve = CURVES.get(regions[keep].curve)
        if curve is not None:
            self.region_iteration.min = curve.min_iteration
            self.region_iteration.max = curve.max_iteration
        self.region_iteration.value = int(regions[keep].iteration)  # type: ignore[misc]
        text = (f"{len(regions)} regions, {len(snap.cells):,} cells; "
                f"finest lattice {snap.side}×{snap.side}")
        if crossing == "handover":
            text += (f"  \n**handover** crossing: {crossed} of {len(handovers)} handovers "
                     "so far (A ends a region, B on its border, C the next region's first "
                     "cell)")
            if sweeping:
                text += (f"; since step {sweep:,} the closing sweep-up (Algorithm 1 over the "
                         "whole mosaic) picks up what the region order could not reach")
        self.regions_md.content = text

    # ---------------------------------------------------------------- sync from a snapshot
    def sync(self, snap) -> None:
        """The lattice controls, Refine's default, Eq. (1), the regions, the start boxes,
        the offers and tables that a new map makes stale, and the carry-over note."""
        curve = CURVES.get(snap.curve)
        if curve is not None:
            self.iteration.min = curve.min_iteration
            self.iteration.max = curve.max_iteration if getattr(snap, "dim", 2) == 2 \
                else min(curve.max_iteration, MAX_VIEW_ITERATION)
        self.iteration.value = int(snap.iteration)  # type: ignore[misc]
        regions = snap.regions
        # On a mosaic, Refine may raise any region from the lowest one's iteration.
        low = min(int(r.iteration) for r in regions) if regions else int(snap.iteration)
        refine_key = (snap.curve, int(snap.iteration), low)
        if curve is not None and refine_key != self._refine_key:
            self._refine_key = refine_key  # the default follows the current iteration
            self.refine_max.max = curve.max_iteration
            self.refine_max.min = low
            self.refine_max.value = min(  # type: ignore[misc]
                max(low + REFINE_STEPS, int(snap.iteration)), curve.max_iteration)
        if snap.curve != self._sensing_curve:  # another base, another range
            try:
                self.apply_sensing()
            except UserError:
                self._sensing_curve = snap.curve
        self.curve.value = snap.curve  # type: ignore[misc]
        self.strategy.value = snap.strategy  # type: ignore[misc]
        self._sync_regions(snap)
        self.start_x.max = snap.side - 1
        self.start_y.max = snap.side - 1
        start_key = (snap.grid_version, int(snap.start), int(snap.side))
        if start_key != self._start_key:  # the start moved (upload, click, load, relayout)
            self._start_key = start_key
            sx, sy = (int(v) for v in snap.cells[snap.start][:2])
            self.start_x.value = sx  # type: ignore[misc]
            self.start_y.value = sy  # type: ignore[misc]
        key = self.map_key(snap) if self._walled is not None or self._refine_map is not None \
            else None  # packs every cell: only when an offer or a table depends on it
        if self._walled is not None and key != self._walled:
            self._walled = None  # the walled-in clutter is gone: no more offer
            self.btn_next_seed.visible = False
        if self._refine_map is not None and key != self._refine_map:
            self._refine_map = None  # another scenario or map: the table no longer applies
            self.refine_md.content = ""
        note = snap.lattice_note
        self.lattice_md.content = f"*{note}.*" if note else ""
        self.lattice_md.visible = bool(note)
        self.btn_keep.visible = bool(note)

    # ---------------------------------------------------------------- actions
    def relayout(self, client, change: Callable, value) -> None:
        """A curve or iteration change, and a word on what it did to the map."""
        before = self.controller.snapshot().version
        change(value)
        snap = self.controller.snapshot()
        if snap.version == before:
            return
        if snap.lattice_note:
            self.ctx.notify(client, "Map carried over", snap.lattice_note, color="blue",
                            error=False)
        elif snap.drawn_lattice is not None:
            self.ctx.notify(client, "Map restored", "Back on the lattice the map was drawn "
                            "on: the drawn map, exactly.", color="green", error=False)

    def keep_view(self, client) -> None:
        before = self.controller.snapshot().drawn_lattice
        self.controller.keep_view()
        assert before is not None  # without a drawn map keep_view raised a UserError
        snap = self.controller.snapshot()
        self.ctx.notify(client, "Map replaced",
                        f"The {snap.curve} {snap.side}×{snap.side} view is now the drawn map "
                        f"(it was drawn on {before[0]} iteration {before[1]}); Undo brings "
                        "that one back.", color="blue", error=False)

    def refine(self) -> list[dict]:
        """The Refine button: the controller's refine, its table in the panel."""
        if not self._refining.acquire(blocking=False):
            raise UserError("refine: already refining")
        previous = self.refine_md.content
        self.btn_refine.disabled = True
        self.refine_md.content = "*Refining…*"
        try:
            rows = self.controller.refine(self.refine_max.value)
        except BaseException:
            self.refine_md.content = previous
            raise
        finally:
            self.btn_refine.disabled = False
            self._refining.release()
        snap = self.controller.snapshot()
        self.refine_md.content = self.refine_text(rows, snap.curve, snap.strategy)
        self._refine_map = self.map_key(snap)
        return rows

    @staticmethod
    def map_key(snap) -> tuple:
        """What a Refine table is about: the scenario, its lattice, start and blocked cells
        (another scenario, or a changed map, and the table no longer applies)."""
        blocked = np.packbits(np.asarray(snap.blocked, bool)).tobytes()
        return (snap.scenario_name, snap.curve, int(snap.iteration), int(snap.start),
                snap.regions, snap.strategy, blocked)

    @staticmethod
    def refine_text(rows: list[dict], curve: str, strategy: str) -> str:
        """The refine table as markdown (the row switched to in bold) and its verdict.  On
        a mosaic a row's iteration is every region's, written 4/2/1/3 in region order."""
        best = refined_iteration(rows)
        mosaic = isinstance(best, list)

        def it(k) -> str:
            return "/".join(map(str, k)) if isinstance(k, (list, tuple)) else str(k)

        what = "mosaic, regions' iterations" if mosaic else f"{curve}, iterations"
        head = (f"{what} {it(rows[0]['iteration'])} .. {it(rows[-1]['iteration'])}, "
                f"{strategy}\n\n"
                "| iteration | sealed area | moves | coverage |\n|---:|---:|---:|---:|\n")

        def row(r: dict) -> str:
            k = f"**{it(r['iteration'])}**" if r["iteration"] == best else it(r["iteration"])
            return (f"| {k} | {100 * r['sealed_area']:.4g} % | {r['moves']:,} | "
                    f"{r['coverage']:.1f} % |")

        last = rows[-1]
        verdict = ("no sealed area left" if last["sealed_area"] == 0 else
                   "the sealed area stopped falling: a finer grid does not open what is left"
                   if len(rows) > 1 and last["sealed_area"] >= rows[-2]["sealed_area"] - 1e-12
                   else "reached the max iteration")
        where = (f"with the regions at **{it(best)}**" if mosaic
                 else f"at **iteration {best}**")
        return (head + "\n".join(row(r) for r in rows) +
                f"\n\nThe sealed area first reached its minimum {where}: now shown.  "
                f"Stopped: {verdict}.  (Sealed area: the share of the region in free cells "
                "no route from the start reaches.)")

    def apply_sensing(self) -> dict:
        """Eq. (1) for the panel's L and s: the suggestion text and the sensing disc."""
        try:
            info = self.controller.suggest_iteration(self.sense_side.value,
                                                     self.sense_radius.value)
        except UserError as exc:
            self.sense_md.content = f"*{html.escape(str(exc))}*"
            self.view.set_sensing_disc(self._disc_unit if self.sense_disc.value else None)
            raise
        self._sensing_curve = info["curve"]
        self.sense_md.content = self.sensing_text(info)
        self._disc_unit = info["radius"] / info["side"]
        self.view.set_sensing_disc(self._disc_unit if self.sense_disc.value else None)
        return info

    @staticmethod
    def sensing_text(info: dict) -> str:
        """The suggested least iteration, the paper's printed form, a note if they differ."""
        k, base, s = info["least"], info["base"], info["radius"]
        text = (f"Suggested least iteration: **{k}** (cells {base}^{k} a side; half-diagonal "
                f"{info['half_diagonal']:.4g} ≤ s = {s:g})")
        paper = info["paper"]
        printed = "undefined (L / (s√2) ≤ 1)" if paper is None else f"**{paper}**"
        text += f"  \nThe paper's Eq. (1) as printed (L for A): {printed}"
        if base != 2:
            if paper != k:
                text += (f"  \n*They differ: the printed form is for 2^k grids; "
                         f"{info['curve']}'s {base}^k grid needs {k}.*")
        elif paper is None:
            if k != 0:
                text += f"  \n*They differ: the printed form is undefined here; {k} is needed.*"
        elif paper != k:
            hd = info["paper_half_diagonal"]
            text += (f"  \n*They differ: at {paper} a cell's half-diagonal is {hd:.4g} "
                     f"{'>' if hd > s else '≤'} s" +
                     (", too coarse to see it whole.*" if hd > s else ".*"))
        regions = info.get("regions")
        if regions:  # a mosaic: each region for its own side
            least = "/".join(str(r["least"]) for r in regions)
            now = "/".join(str(r["current"]) for r in regions)
            then = "/".join(str(r["suggested"]) for r in regions)
            text += (f"  \nOn this mosaic each region's side is L times its share: least "
                     f"iterations {least} (now {now}).  Use suggested iteration "
                     + (f"raises them to **{then}**." if then != now else
                        "changes nothing: every region is fine enough."))
            if any(r["capped"] for r in regions):
                text += ("  \n*Some regions stop short: the viewer draws a mosaic on at "
                         f"most a {MAX_MOSAIC_SIDE}×{MAX_MOSAIC_SIDE} lattice (or the curve "
                         "ends).*")
        elif info["clamped"]:
            text += (f"  \n*{info['curve']} runs {info['min_iteration']}.."
                     f"{info['max_iteration']}: Use suggested iteration takes "
                     f"{info['iteration']}.*")
        return text

    def use_suggested(self, client) -> None:
        self.apply_sensing()
        info = self.controller.use_suggested_iteration(self.sense_side.value,
                                                       self.sense_radius.value)
        if info["clamped"] and "regions" not in info:
            self.ctx.notify(client, "Use suggested iteration",
                            f"the least iteration {info['least']} is outside "
                            f"{info['curve']}'s {info['min_iteration']}.."
                            f"{info['max_iteration']}; using {info['iteration']}",
                            color="yellow", error=False)

    def edit_action(self, client, edit: Callable[[], None]) -> None:
        """A map or start edit; when it restarted a run that had got somewhere (it had
        finished, or compare is on), the tab is told so: the agent is back at t = 0."""
        before = self.controller.snapshot()
        edit()
        after = self.controller.snapshot()
        if after.version == before.version or before.clock == 0 or after.clock != 0:
            return
        if mode_of(before) == Mode.FINISHED.value:
            why = f"the run had finished at step {before.clock:,}"
        elif before.compare is not None:
            why = f"compare is on (run A was at step {before.clock:,})"
        else:
            why = f"the run was at step {before.clock:,}"
        self.ctx.notify(client, "Edit", f"{why}, so the edited map starts a new run at t = 0",
                        color="blue", error=False)

    def random(self, client, next_seed: bool = False) -> None:
        """Apply random obstacles; if they wall the start in (fewer than half the free
        cells reachable from it), say so and offer the next seed (btn_next_seed)."""
        c = self.controller
        if next_seed:
            self.rand_seed.value = int(self.rand_seed.value) + 1  # type: ignore[misc]
        fraction, clustering = float(self.rand_fraction.value), float(self.rand_cluster.value)
        seed = int(self.rand_seed.value)
        self.edit_action(client, lambda: c.set_random(fraction, clustering, seed))
        snap = c.snapshot()
        free = int(np.count_nonzero(~np.asarray(snap.blocked, bool)))
        reach = int(snap.metrics.get("reachable") or 0)
        if reach >= 0.5 * free:
            self._walled = None
            self.btn_next_seed.visible = False
            return
        self._walled = self.map_key(snap)
        self.btn_next_seed.label = f"Try the next seed ({seed + 1})"
        self.btn_next_seed.visible = True
        self.ctx.notify(
            client, "Random obstacles",
            f"seed {seed} at {fraction:.0%} walls the start in: {reach:,} of {free:,} free "
            f"cells can be reached from it (sealed area "
            f"{100 * snap.metrics.get('sealed_area', 0):.3g} % of the region)"
            f", so the run ends almost at once.  Try the next seed ({seed + 1}).",
            color="yellow", error=False)

    # ---------------------------------------------------------------- obstacles from now
    def show_mover_controls(self) -> None:
        on = self.click_mode.value == CLICK_MOVER
        for h in (self.mover_md, self.mover_loop, self.btn_mover_done, self.btn_mover_clear):
            h.visible = on
        self._mover_text()

    def _mover_text(self) -> None:
        cells = self.mover_cells
        self.mover_md.content = (
            "Click the mover's cells in turn (4-neighbours), then **Done**." if not cells
            else f"Mover: {len(cells)} cell{'s' * (len(cells) != 1)}, "
            + " → ".join(f"({x}, {y})" for x, y in cells[-8:])
            + (" …" if len(cells) > 8 else ""))

    def mover_forget(self) -> None:
        with self._mover_lock:
            self.mover_cells = []
        self._mover_text()

    def mover_done(self, client) -> None:
        with self._mover_lock:
            cells = list(self.mover_cells)
        note = self.controller.add_mover(cells, bool(self.mover_loop.value))
        self.mover_forget()
        self.ctx.notify(client, "Mover", note, color="blue", error=False)

    def dynamic_click(self, event, mode: str) -> None:
        """A click in one of issue 12's modes: UserError naming the action on a bad one."""
        action = {CLICK_OBSTACLE_NOW: "obstacle from now", CLICK_VANISH_NOW: "vanish from now",
                  CLICK_MOVER: "mover"}[mode]
        cell = self.view.cell_from_ray(event.ray_origin, event.ray_direction)
        if cell is None:
            raise UserError(f"{action}: that point is not on the grid plane")
        x, y = (int(v) for v in cell)
        c = self.controller
        if mode == CLICK_MOVER:
            side = self.view.side
            if not (0 <= x < side and 0 <= y < side):
                raise UserError(f"mover: cell ({x}, {y}) is outside the {side}x{side} grid")
            with self._mover_lock:
                self.mover_cells.append((x, y))
            self._mover_text()
            return
        fn = c.obstacle_from_now if mode == CLICK_OBSTACLE_NOW else c.vanish_from_now
        note = fn(x, y)
        self.ctx.notify(event.client, mode, note, color="blue", error=False)

    def voxel_click(self, event) -> None:
        """A click on a 3D map: the voxel the ray picks (``SceneView.voxel_from_ray``)."""
        v = self.view.voxel_from_ray(event.ray_origin, event.ray_direction)
        if v is None:
            raise UserError("click: that ray meets no voxel of the grid")
        x, y, z = (int(a) for a in v)
        side = self.view.side
        if not all(0 <= a < side for a in v):
            raise UserError(f"click: voxel ({x}, {y}, {z}) is outside the {side}x{side}x{side} "
                            "grid")
        c = self.controller
        if self.click_mode.value == CLICK_START:
            self.edit_action(event.client, lambda: c.set_start(x, y, z))
        elif self.click_mode.value == CLICK_TOGGLE:
            self.edit_action(event.client, lambda: c.toggle_cell(x, y, z))
        else:
            raise UserError(f"click: '{self.click_mode.value}' works on 2D curves")

    def click(self, event) -> None:
        if self.view.voxel_mode:
            self.voxel_click(event)
            return
        if self.click_mode.value in (CLICK_OBSTACLE_NOW, CLICK_VANISH_NOW, CLICK_MOVER):
            self.dynamic_click(event, self.click_mode.value)
            return
        cell = self.view.cell_from_ray(event.ray_origin, event.ray_direction)
        side = self.view.side
        if cell is None:
            raise UserError("click: that point is not on the grid plane")
        x, y = cell
        if not (0 <= x < side and 0 <= y < side):
            raise UserError(f"click: ({x}, {y}) is outside the {side}x{side} grid")
        if self.click_mode.value == CLICK_START:
            self.edit_action(event.client, lambda: self.controller.set_start(x, y))
        else:
            self.edit_action(event.client, lambda: self.controller.toggle_cell(x, y))

    def voxel_rect(self, event, blocked: bool) -> None:
        """Shift/Ctrl+drag on a 3D map: a box within the slice shown."""
        z = self.view.slice_z
        if z is None:
            raise UserError("paint: pick a layer first (View > 3D voxels > One layer); a box "
                            "is painted within the layer shown")
        cells = self.view.voxels_in_screen_rect(event.client.camera, event.screen_min,
                                                event.screen_max)
        if len(cells) == 0:
            raise UserError("rectangle: it covers no voxel of the layer")
        x0, y0 = cells.min(axis=0)
        x1, y1 = cells.max(axis=0)
        c = self.controller
        self.edit_action(event.client, lambda: c.paint_box(int(x0), int(y0), z, int(x1),
                                                           int(y1), z, blocked))

    def rect(self, event, blocked: bool) -> None:
        if self.view.voxel_mode:
            self.voxel_rect(event, blocked)
            return
        cells = self.view.cells_in_screen_rect(event.client.camera, event.screen_min,
                                               event.screen_max)
        if len(cells) == 0:
            raise UserError("rectangle: it covers no cell of the grid")
        x0, y0 = cells.min(axis=0)
        x1, y1 = cells.max(axis=0)
        c = self.controller
        if len(cells) == (x1 - x0 + 1) * (y1 - y0 + 1):
            self.edit_action(event.client, lambda: c.paint_rect(int(x0), int(y0), int(x1),
                                                                int(y1), blocked))
        else:
            self.edit_action(event.client, lambda: c.set_cells(
                [(int(x), int(y)) for x, y in cells], blocked))

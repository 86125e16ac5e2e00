"""The GUI panel: every control of the viewer, wired to the shared Controller.

All controls live in ``server.gui``, so every tab sees and drives one scenario and one run.
Every callback goes through ``Panel._guard``: a ``UserError`` becomes a notification to the
client that caused it, any other exception is logged and notified, and the server keeps
serving.  Programmatic updates of a control (``sync``) also fire viser's ``on_update`` with
``client=None``; those are ignored, so only real user input reaches the controller.
"""

from __future__ import annotations

import html
import logging
import math
import threading
import time
from typing import Callable

import numpy as np

from sfc_core.curves import CURVES
from sfc_core.strategies import DESCRIPTIONS, STRATEGIES

from .callbacks import GuardedCallbacks
from .controller import Mode, UserError, refined_iteration
from .regions import CROSSINGS, MAX_MOSAIC_SIDE
from .experiments_panel import build_experiments_tab
from .view import SceneView, encode_rgba_png, legend_html

log = logging.getLogger("sfc_viewer")

CLICK_TOGGLE = "Toggle obstacle"
CLICK_START = "Set start"
LOG_LINES = 15
LOG_LINES_PLAYING = 6  # fewer while playing: they scroll past too fast to read anyway
TEXT_HZ = 2.0  # timeline, metrics and log refresh rate while playing
LOG_STYLE = (
    "<style>.sfc-log{padding:2px 8px}.sfc-log b{font-size:13px}"
    ".sfc-log span{font-size:11px;color:#777}.sfc-log p{font-size:12px;margin:0}"
    ".sfc-lines{font-family:monospace;font-size:11px;line-height:1.35;white-space:pre-wrap;"
    "word-break:break-word;background:#f6f6f4;border-radius:4px;padding:4px 6px;"
    "margin-top:2px}</style>")
SAME_AS_A = "same as A"  # compare mode: B's curve follows A's
COMPARE_DEFAULT_STRATEGY = "ba-star"  # B's strategy before the user picks one
REFINE_STEPS = 3  # the Refine folder's max iteration defaults to current + this (clamped)
SENSING_SIDE, SENSING_RADIUS = 10.0, 1.0  # Eq. (1)'s inputs at start-up (gives iteration 3)


def _mode(snap) -> str:
    return getattr(snap.mode, "value", snap.mode)


def speed_to_slider(speed: float) -> float:
    return round(math.log10(max(1.0, min(10000.0, float(speed)))), 2)


def slider_to_speed(x: float) -> float:
    v = 10.0 ** float(x)
    return float(max(1, min(10000, round(v, 2 if v < 10 else 0))))


class Panel(GuardedCallbacks):
    user_errors = (UserError,)

    def _after_callback(self) -> None:
        self.request_redraw()

    def __init__(self, server, controller, view: SceneView, *,
                 request_redraw: Callable[[], None] = lambda: None) -> None:
        self.server = server
        self.controller = controller
        self.view = view
        self.request_redraw = request_redraw
        self.gui = server.gui
        self._text_time = 0.0
        self.clock = time.perf_counter  # "now" for the text throttle (a benchmark's clock)
        self._synced_version = None
        self._run_thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self._user_cancel: threading.Event | None = None
        self._progress = 0.0
        self._last_notice = None
        self._uplot_key = None
        self._refine_key = None  # (curve, iteration) the max-iteration default was set for
        self._refining = threading.Lock()  # one Refine at a time, whichever tab
        self._sensing_curve = None  # curve the Eq. (1) text was written for
        self._disc_unit: float | None = None  # last valid s / L
        GuardedCallbacks.__init__(self)
        self._build()

    # ---------------------------------------------------------------- layout
    def _build(self) -> None:
        gui = self.gui
        c = self.controller
        snap = c.snapshot()
        gui.configure_theme(show_share_button=False, control_width="large")
        gui.main_panel.dock_right()  # keep the grid clear of the panel
        # The event log's style rides once with the title (always shown), so the log's
        # frequent updates carry only its lines.
        self.title = gui.add_html(
            LOG_STYLE + '<div style="font-weight:700;font-size:14px;padding:0 4px">'
            "Online obstacle evasion on a space-filling curve</div>")
        self.status = gui.add_markdown("")
        tabs = gui.add_tab_group()

        # -- Run tab
        with tabs.add_tab("Run"):
            self.btn_step = gui.add_button("Step", hint="One move or one detection")
            self.btn_play = gui.add_button("Play", hint="Animate at the chosen speed")
            self.btn_reset = gui.add_button("Reset", hint="Back to t = 0 (the scenario stays)")
            self.btn_run = gui.add_button("Run to end", hint="Compute the rest of the run")
            self.btn_cancel = gui.add_button("Cancel run", color="red", visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.speed = gui.add_slider("Speed (log10)", 0.0, 4.0, 0.05,
                                        speed_to_slider(snap.speed),
                                        marks=((0, "1"), (1, "10"), (2, "100"), (3, "1k"),
                                               (4, "10k")),
                                        hint="Steps per second, 1 to 10,000 (log scale)")
            self.speed_num = gui.add_number("Steps / s", float(snap.speed), min=1, max=10000,
                                            step=1)
            self.timeline = gui.add_slider("Timeline", 0, max(1, snap.clock_total), 1,
                                           snap.clock,
                                           hint="Scrub through the steps taken so far")
            with gui.add_folder("Compare"):
                self.compare_on = gui.add_checkbox(
                    "Compare with run B", snap.compare is not None,
                    hint="A second run on the same map, drawn in purple, stepped together")
                self.compare_curve = gui.add_dropdown(
                    "B curve", (SAME_AS_A, *CURVES), initial_value=SAME_AS_A,
                    hint="Another lattice (peano) uses the iteration with the nearest side")
                self.compare_strategy = gui.add_dropdown(
                    "B strategy", tuple(STRATEGIES), initial_value=COMPARE_DEFAULT_STRATEGY,
                    hint="; ".join(f"{k}: {v}" for k, v in DESCRIPTIONS.items()))
                self.compare_crossing = gui.add_dropdown(
                    "B crossing", (SAME_AS_A, *CROSSINGS), initial_value=SAME_AS_A,
                    visible=False,
                    hint="A mosaic's run B on the same regions: unified or handover")
            self.metrics_md = gui.add_markdown("")
            self.uplot = gui.add_uplot(
                (np.array([0.0, 1.0]), np.array([0.0, 0.0])),
                series=({"label": "moves"},
                        {"label": "coverage %", "stroke": "#e63946", "width": 2}),
                title="Coverage over time", aspect=1.6,
                scales={"x": {"time": False}, "y": {"range": [0, 100]}}, visible=False)
            self.log_md = gui.add_html("")

        # -- Edit tab
        with tabs.add_tab("Edit"):
            curve = CURVES[snap.curve]
            self.curve = gui.add_dropdown("Curve", tuple(CURVES), initial_value=snap.curve)
            self.strategy = gui.add_dropdown(
                "Strategy", tuple(STRATEGIES), initial_value=snap.strategy,
                hint="; ".join(f"{k}: {v}" for k, v in DESCRIPTIONS.items()))
            self.iteration = gui.add_slider("Iteration", curve.min_iteration,
                                            curve.max_iteration, 1, snap.iteration)
            self.click_mode = gui.add_dropdown("Click sets", (CLICK_TOGGLE, CLICK_START),
                                               initial_value=CLICK_TOGGLE)
            gui.add_markdown("Click a cell to toggle it. **Shift+drag** paints a block, "
                             "**Ctrl+drag** erases one.")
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
            self._regions_key = None
            with gui.add_folder("Random obstacles"):
                self.rand_fraction = gui.add_slider("Fraction", 0.0, 0.6, 0.01, 0.2)
                self.rand_cluster = gui.add_slider("Clustering", 0.0, 0.95, 0.05, 0.0)
                self.rand_seed = gui.add_number("Seed", 0, min=0, step=1)
                self.btn_random = gui.add_button("Apply random obstacles")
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

        # -- Files tab
        with tabs.add_tab("Files"):
            names = tuple(c.static_names()) or ("(none)",)
            self.static = gui.add_dropdown("Scenario", names, initial_value=names[0])
            self.btn_load = gui.add_button("Load scenario")
            self.upload = gui.add_upload_button(
                "Upload scenario (.json / .map)",
                mime_type=".json,.map,application/json,text/plain")
            self.btn_dl_scenario = gui.add_button("Download scenario JSON")
            self.btn_dl_run = gui.add_button("Download run JSON")
            self.btn_dl_csv = gui.add_button("Download path CSV")
            self.btn_dl_png = gui.add_button("Save picture (PNG)")

        # -- View tab
        with tabs.add_tab("View"):
            self.truth = gui.add_checkbox("Show ground truth", self.view.show_truth,
                                          hint="Off: only what the agent knows")
            self.show_curve = gui.add_checkbox("Show curve", self.view.show_curve)
            self.mode3d = gui.add_checkbox("3D view", self.view.mode_3d)
            self.btn_camera = gui.add_button("Reset camera")
            self.notice_md = gui.add_markdown("")

        self.experiments = build_experiments_tab(self.server, tabs.add_tab("Experiments"),
                                                 get_map_info=self.controller.snapshot)
        self.tabs = tabs

        with gui.add_folder("Legend"):
            gui.add_html(legend_html())

        self._wire()

    def _wire(self) -> None:
        c = self.controller
        on = self._on
        on(self.btn_step, "Step", lambda e: c.step(1), button=True)
        on(self.btn_play, "Play", lambda e: self._play_pause(), button=True)
        on(self.btn_reset, "Reset", lambda e: self._reset(), button=True)
        on(self.btn_run, "Run to end", lambda e: self._run_to_end(e.client), button=True)
        on(self.btn_cancel, "Run to end", lambda e: self._cancel_clicked(), button=True)
        on(self.speed, "Speed", lambda e: self._set_speed(slider_to_speed(self.speed.value)))
        on(self.speed_num, "Speed", lambda e: self._set_speed(self.speed_num.value))
        on(self.timeline, "Timeline", lambda e: c.scrub(int(self.timeline.value)))
        on(self.curve, "Curve", lambda e: c.set_curve(self.curve.value))
        on(self.strategy, "Strategy", lambda e: c.set_strategy(self.strategy.value))
        on(self.compare_on, "Compare", lambda e: self._apply_compare())
        on(self.compare_curve, "Compare",
           lambda e: self._apply_compare() if self.compare_on.value else None)
        on(self.compare_strategy, "Compare",
           lambda e: self._apply_compare() if self.compare_on.value else None)
        on(self.compare_crossing, "Compare",
           lambda e: self._apply_compare() if self.compare_on.value else None)
        on(self.iteration, "Iteration", lambda e: c.set_iteration(int(self.iteration.value)))
        on(self.btn_refine, "Refine", lambda e: self._refine(), button=True)
        on(self.region, "Region", lambda e: self._sync_region_controls())
        on(self.region_iteration, "Region iteration",
           lambda e: c.set_region_iteration(self.region_index(),
                                            int(self.region_iteration.value)))
        on(self.crossing, "Crossing", lambda e: c.set_crossing(self.crossing.value))
        on(self.btn_split, "Split", lambda e: c.split_region(self.region_index()),
           button=True)
        on(self.btn_merge, "Merge", lambda e: c.merge_region(self.region_index()),
           button=True)
        on(self.sense_side, "Sensing radius", lambda e: self._apply_sensing())
        on(self.sense_radius, "Sensing radius", lambda e: self._apply_sensing())
        on(self.sense_disc, "Sensing radius", lambda e: self._apply_sensing())
        on(self.btn_suggest, "Use suggested iteration", lambda e: self._use_suggested(e.client),
           button=True)
        on(self.btn_start, "Start", lambda e: c.set_start(int(self.start_x.value),
                                                          int(self.start_y.value)), button=True)
        on(self.btn_clear, "Clear all", lambda e: c.clear_obstacles(), button=True)
        on(self.btn_random, "Random obstacles",
           lambda e: c.set_random(float(self.rand_fraction.value),
                                  float(self.rand_cluster.value), int(self.rand_seed.value)),
           button=True)
        on(self.static, "Scenario", lambda e: self._load_static())
        on(self.btn_load, "Scenario", lambda e: self._load_static(), button=True)
        on(self.btn_dl_scenario, "Download",
           lambda e: self._download(e.client, "scenario.json", c.scenario_json()), button=True)
        on(self.btn_dl_run, "Download",
           lambda e: self._download(e.client, "run.json", c.run_json()), button=True)
        on(self.btn_dl_csv, "Download",
           lambda e: self._download(e.client, "path.csv", c.path_csv()), button=True)
        on(self.btn_dl_png, "Picture", lambda e: self._picture(e.client), button=True)
        on(self.truth, "Ground truth", lambda e: self.view.set_show_truth(self.truth.value))
        on(self.show_curve, "Curve", lambda e: self.view.set_show_curve(self.show_curve.value))
        on(self.mode3d, "3D view", lambda e: self._set_3d(e.client))
        on(self.btn_camera, "Camera", lambda e: self.view.apply_camera(e.client.camera),
           button=True)

        @self.upload.on_upload
        def _(event) -> None:
            if event.client is None:
                return
            f = self.upload.value
            self._guard("Upload", lambda: self._upload(event.client, f.name, f.content),
                        event.client)

        @self.server.scene.on_click()
        def _(event) -> None:
            self._guard("Click", lambda: self._click(event), event.client)

        @self.server.scene.on_rect_select(modifier="shift")
        def _(event) -> None:
            self._guard("Paint", lambda: self._rect(event, True), event.client)

        @self.server.scene.on_rect_select(modifier="cmd/ctrl")
        def _(event) -> None:
            self._guard("Erase", lambda: self._rect(event, False), event.client)

    # ---------------------------------------------------------------- regions
    @staticmethod
    def region_label(i: int, r) -> str:
        x0, y0, x1, _, k, _curve = r
        return f"{i}: ({x0:g}, {y0:g}) side {x1 - x0:g}, iteration {k}"

    def region_index(self) -> int:
        """The chosen region (0 on a single lattice)."""
        if not self.region.visible:
            return 0
        try:
            return int(str(self.region.value).split(":", 1)[0])
        except ValueError:
            return 0

    def _sync_region_controls(self) -> None:
        regions = self.controller.snapshot().regions
        if not regions:
            return
        i = min(self.region_index(), len(regions) - 1)
        self.region_iteration.value = int(regions[i][4])

    def _sync_regions(self, snap) -> None:
        regions = snap.regions
        crossing = getattr(snap, "crossing", "unified")
        handovers = getattr(snap, "handovers", ())
        crossed = sum(1 for h in handovers if snap.t >= h[6])
        sweep = getattr(snap, "sweep_from", None)
        sweeping = sweep is not None and snap.t > sweep
        key = (regions, crossing, crossed, len(handovers), sweeping)
        if key == self._regions_key:
            return
        self._regions_key = key
        mosaic = bool(regions)
        self.crossing.value = crossing
        for h in (self.region, self.region_iteration, self.btn_merge, self.crossing,
                  self.compare_crossing):
            h.visible = mosaic
        self.compare_curve.visible = not mosaic
        self.curve.disabled = self.iteration.disabled = mosaic
        if not mosaic:
            self.regions_md.content = ("*A single lattice: Split into four makes a "
                                       "4-region mosaic.*")
            return
        keep = min(self.region_index(), len(regions) - 1)
        labels = tuple(self.region_label(i, r) for i, r in enumerate(regions))
        self.region.options = labels
        self.region.value = labels[keep]
        curve = CURVES.get(regions[keep][5])
        if curve is not None:
            self.region_iteration.min = curve.min_iteration
            self.region_iteration.max = curve.max_iteration
        self.region_iteration.value = int(regions[keep][4])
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

    # ---------------------------------------------------------------- actions
    def _play_pause(self) -> None:
        if _mode(self.controller.snapshot()) == Mode.RUNNING.value:
            self.controller.pause()
        else:
            self.controller.play()

    def _apply_compare(self) -> None:
        """Compare on with B's chosen curve and strategy, or off."""
        if not self.compare_on.value:
            self.controller.set_compare(None, None)
            return
        curve = self.compare_curve.value
        self._cancel.set()  # restarting both runs stops a run to end
        if self.controller.regions():  # a mosaic: B keeps its regions' curves
            crossing = self.compare_crossing.value
            self.controller.set_compare(None, self.compare_strategy.value,
                                        None if crossing == SAME_AS_A else crossing)
            return
        self.controller.set_compare(None if curve == SAME_AS_A else curve,
                                    self.compare_strategy.value)

    def _refine(self) -> list[dict]:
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
        return rows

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
            return (f"| {k} | {r['sealed_area']:.6g} | {r['moves']:,} | "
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
                f"Stopped: {verdict}.")

    def _apply_sensing(self) -> dict:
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

    def _use_suggested(self, client) -> None:
        self._apply_sensing()
        info = self.controller.use_suggested_iteration(self.sense_side.value,
                                                       self.sense_radius.value)
        if info["clamped"] and "regions" not in info:
            self._notify(client, "Use suggested iteration",
                         f"the least iteration {info['least']} is outside {info['curve']}'s "
                         f"{info['min_iteration']}..{info['max_iteration']}; using "
                         f"{info['iteration']}", color="yellow", error=False)

    def _reset(self) -> None:
        self._cancel.set()
        self.controller.reset()

    def _set_speed(self, value) -> None:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise UserError(f"speed: {value!r} is not a number") from None
        if not math.isfinite(v) or not 1 <= v <= 10000:
            raise UserError(f"speed: {v:g} is outside 1..10000 steps per second")
        self.controller.set_speed(v)

    def _load_static(self) -> None:
        name = self.static.value
        if name == "(none)":
            raise UserError("scenario: there are no static scenarios")
        self._cancel.set()
        self.controller.load_static(name)

    def _upload(self, client, name: str, content: bytes) -> None:
        self._cancel.set()
        self.controller.load_upload(name, content)
        self._notify(client, "Upload", f"loaded {name}", color="green", error=False)

    def _download(self, client, filename: str, content: bytes) -> None:
        client.send_file_download(filename, content, save_immediately=True)

    def _picture(self, client) -> None:
        cam = client.camera
        h = int(min(max(cam.image_height or 720, 64), 2160))
        w = int(min(max(cam.image_width or 1280, 64), 3840))
        rgba = client.get_render(h, w, transport_format="png", timeout=30.0)
        client.send_file_download("sfc-viewer.png", encode_rgba_png(rgba), save_immediately=True)

    def _set_3d(self, client) -> None:
        self.view.set_3d(self.mode3d.value)
        self.view.apply_camera(None)  # new tabs
        if client is not None:
            self.view.apply_camera(client.camera)

    def _click(self, event) -> None:
        cell = self.view.cell_from_ray(event.ray_origin, event.ray_direction)
        side = self.view.side
        if cell is None:
            raise UserError("click: that point is not on the grid plane")
        x, y = cell
        if not (0 <= x < side and 0 <= y < side):
            raise UserError(f"click: ({x}, {y}) is outside the {side}x{side} grid")
        if self.click_mode.value == CLICK_START:
            self.controller.set_start(x, y)
        else:
            self.controller.toggle_cell(x, y)

    def _rect(self, event, blocked: bool) -> None:
        cells = self.view.cells_in_screen_rect(event.client.camera, event.screen_min,
                                               event.screen_max)
        if len(cells) == 0:
            raise UserError("rectangle: it covers no cell of the grid")
        x0, y0 = cells.min(axis=0)
        x1, y1 = cells.max(axis=0)
        if len(cells) == (x1 - x0 + 1) * (y1 - y0 + 1):
            self.controller.paint_rect(int(x0), int(y0), int(x1), int(y1), blocked)
        else:
            self.controller.set_cells([(int(x), int(y)) for x, y in cells], blocked)

    def _run_to_end(self, client) -> None:
        if self._run_thread is not None and self._run_thread.is_alive():
            raise UserError("run to end: already running")
        self._cancel = cancel = threading.Event()
        self._progress = 0.0
        self.progress.value = 0.0
        self.progress.visible = True
        self.btn_cancel.visible = True

        def progress(fraction: float) -> None:
            self._progress = float(fraction)
            if cancel.is_set():
                return
            self.progress.value = float(np.clip(100.0 * fraction, 0.0, 100.0))
            self.request_redraw()

        def work() -> None:
            try:
                outcome = self.controller.run_to_end(progress=progress, cancel=cancel)
                if outcome == "cancelled" and self._user_cancel is cancel:
                    snap = self.controller.snapshot()
                    self._notify(client, "Run to end",
                                 f"cancelled: paused at step {snap.clock:,} (press Run to end "
                                 "to go on from there)", color="yellow", error=False)
            except UserError as exc:
                self._notify(client, "Run to end", str(exc))
            except Exception as exc:
                log.exception("run to end failed")
                self._notify(client, "Run to end", f"internal error: {exc}")
            finally:
                self.progress.visible = False
                self.btn_cancel.visible = False
                self.request_redraw()

        self._run_thread = threading.Thread(target=work, name="run-to-end", daemon=True)
        self._run_thread.start()

    @property
    def running_to_end(self) -> bool:
        return self._run_thread is not None and self._run_thread.is_alive()

    def _cancel_clicked(self) -> None:
        # Reset, loads and compare changes set the same event to stop a run to end; only
        # the user's Cancel is worth a notice.
        self._user_cancel = self._cancel
        self._cancel.set()

    def cancel_run(self, wait: float = 5.0) -> None:
        self._cancel.set()
        if self._run_thread is not None:
            self._run_thread.join(wait)

    # ---------------------------------------------------------------- sync from a snapshot
    def sync(self, snap, *, force: bool = False) -> None:
        """Bring every control in line with the snapshot.  While playing, only the Play /
        Pause button follows every frame; the rest (timeline, metrics, log) at TEXT_HZ."""
        mode = _mode(snap)
        running = mode == Mode.RUNNING.value
        finished = mode == Mode.FINISHED.value
        self.btn_play.label = "Pause" if running else "Play"
        self.btn_step.disabled = finished
        self.btn_play.disabled = finished
        self.btn_run.disabled = finished or self.running_to_end
        now = self.clock()
        if not force and running and now - self._text_time < 1.0 / TEXT_HZ:
            return
        self._text_time = now
        self.timeline.max = max(1, int(snap.clock_total))
        self.timeline.value = int(snap.clock)
        curve = CURVES.get(snap.curve)
        if curve is not None:
            self.iteration.min = curve.min_iteration
            self.iteration.max = curve.max_iteration
        self.iteration.value = int(snap.iteration)
        regions = getattr(snap, "regions", None)
        # On a mosaic, Refine may raise any region from the lowest one's iteration.
        low = min(int(r[4]) for r in regions) if regions else int(snap.iteration)
        refine_key = (snap.curve, int(snap.iteration), low)
        if curve is not None and refine_key != self._refine_key:
            self._refine_key = refine_key  # the default follows the current iteration
            self.refine_max.max = curve.max_iteration
            self.refine_max.min = low
            self.refine_max.value = min(max(low + REFINE_STEPS, int(snap.iteration)),
                                        curve.max_iteration)
        if snap.curve != self._sensing_curve:  # another base, another range
            try:
                self._apply_sensing()
            except UserError:
                self._sensing_curve = snap.curve
        self.curve.value = snap.curve
        self.strategy.value = snap.strategy
        cmp = snap.compare
        self.compare_on.value = cmp is not None
        if cmp is not None:
            self.compare_curve.value = SAME_AS_A if cmp.follows_curve else cmp.curve
            self.compare_strategy.value = cmp.strategy
            self.compare_crossing.value = (SAME_AS_A if cmp.follows_crossing
                                           else cmp.crossing)
        self._sync_regions(snap)
        self.speed.value = speed_to_slider(snap.speed)
        self.speed_num.value = float(snap.speed)
        self.start_x.max = snap.side - 1
        self.start_y.max = snap.side - 1
        notice = self.view.notice
        if notice != self._last_notice:
            self._last_notice = notice
            self.notice_md.content = f"*{notice}*" if notice else ""
        self.status.content = self._status_text(snap)
        self.metrics_md.content = self._metrics_text(snap)
        self.log_md.content = self._log_text(snap, LOG_LINES_PLAYING if running else LOG_LINES)
        self._sync_uplot(snap, finished)

    def _status_text(self, snap) -> str:
        mode = _mode(snap)
        sx, sy = (int(v) for v in snap.cells[snap.start])
        regions = getattr(snap, "regions", None)
        grid = (f"mosaic of {len(regions)} regions, iterations "
                f"{', '.join(str(r[4]) for r in regions)} (finest {snap.side}×{snap.side})"
                if regions else
                f"{snap.curve} iteration {snap.iteration} ({snap.side}×{snap.side})")
        text = (f"**{snap.scenario_name or 'untitled'}** · {grid} · {snap.strategy} · start "
                f"{snap.start} ({sx}, {sy})  \n"
                f"**{mode}** · step {snap.clock:,} / {snap.clock_total:,} · "
                f"{snap.speed:g} steps/s")
        cmp = snap.compare
        if cmp is not None:
            state = "finished" if cmp.finished and cmp.t == cmp.total else f"step {cmp.t:,}"
            grid_b = (f"the same regions, {cmp.crossing} crossing" if regions else
                      f"{cmp.curve} iteration {cmp.iteration} ({cmp.side}×{cmp.side})")
            text += f"  \n**compare** · B: {grid_b} · {cmp.strategy} · {state}"
        notice = self.view.notice
        return text + (f"  \n*{notice}*" if notice else "")

    @staticmethod
    def _metrics_text(snap) -> str:
        """The metrics table: one value column, or A's and B's side by side."""

        def column(m: dict) -> list[str]:
            def g(key, fmt="{:,}"):
                v = m.get(key)
                return "–" if v is None else fmt.format(v)

            return [g("moves"), g("unique"), g("revisits"),
                    f"{g('coverage', '{:.1f}')} % of {g('reachable')}", g("detected"),
                    g("undetected"), g("length", "{:.4f}"), g("sealed_area", "{:.6g}")]

        names = ["moves", "distinct cells", "revisits", "coverage of reachable",
                 "obstacles detected", "obstacles undetected", "path length", "sealed area"]
        cols = [column(snap.metrics or {})]
        cmp = getattr(snap, "compare", None)
        if cmp is None:
            head = "| metric | value |\n|---|---:|\n"
        else:
            cols.append(column(cmp.metrics or {}))
            if getattr(snap, "regions", None):  # a mosaic: the runs differ by crossing
                a_name = f"{snap.crossing} crossing, {snap.strategy}"
                b_name = f"{cmp.crossing} crossing, {cmp.strategy}"
            else:
                a_name, b_name = (f"{snap.curve}, {snap.strategy}",
                                  f"{cmp.curve}, {cmp.strategy}")
            head = (f"**A**: {a_name} · **B**: {b_name}\n\n"
                    "| metric | A | B |\n|---|---:|---:|\n")
        body = "\n".join("| " + " | ".join([k, *vals]) + " |"
                         for k, *vals in zip(names, *cols))
        return head + body

    @staticmethod
    def _log_text(snap, n: int = LOG_LINES) -> str:
        lines = list(snap.log)[-n:][::-1]  # newest first
        head = '<div class="sfc-log"><b>Event log</b> <span>(newest first)</span>'
        if not lines:
            return head + '<p><i>nothing yet: press Step or Play</i></p></div>'
        body = "".join(f"<div>{html.escape(line)}</div>" for line in lines)
        return f'{head}<div class="sfc-lines">{body}</div></div>'

    def _sync_uplot(self, snap, finished: bool) -> None:
        series = list(snap.coverage_series or [])
        key = (finished, len(series), series[-1] if series else None)
        if key == self._uplot_key:
            return
        self._uplot_key = key
        if not finished or len(series) < 2:
            self.uplot.visible = False
            return
        xs = np.array([s[0] for s in series], np.float64)
        ys = np.array([s[1] for s in series], np.float64)
        if len(xs) > 2000:  # plenty for a plot in the panel
            keep = np.unique(np.linspace(0, len(xs) - 1, 2000).astype(int))
            xs, ys = xs[keep], ys[keep]
        self.uplot.data = (xs, ys)
        self.uplot.visible = True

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
from .scene.palette import legend_html
from .scene.png import encode_rgba_png
from .scene.view import SceneView

log = logging.getLogger("sfc_viewer")

CURRENT_MAP = "(the map shown)"  # the Scenario dropdown when the map is no static one as is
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
# Notifications: viser stacks them over the canvas' top left, on the grid's top-left cells;
# here they sit at the bottom right, over the panel's foot (the Legend) instead.  And
# viser's own "File uploaded successfully." (its upload button's notification, id
# "upload-<uuid>", once done it has a close button) is hidden: the panel's own notice says
# how the upload went, the red error when it failed (Panel._upload).
NOTICE_STYLE = (
    "<style>.mantine-Notifications-root{position:fixed!important;top:auto!important;"
    "left:auto!important;right:12px!important;bottom:12px!important;transform:none!important;"
    "width:min(20em,calc(100vw - 24px))!important}"
    ".mantine-Notification-root[id^='upload-']:has(.mantine-Notification-closeButton)"
    "{display:none!important}</style>")
PLOT_HEIGHT = 230  # px, the coverage plot
PLOT_SERIES_A = ({"label": "moves"},
                 {"label": "coverage %", "stroke": "#e63946", "width": 2})
PLOT_SERIES_AB = ({"label": "moves"},
                  {"label": "A coverage %", "stroke": "#e63946", "width": 2},
                  {"label": "B coverage %", "stroke": "#7b2cbf", "width": 2, "dash": [6, 4]})
SAME_AS_A = "same as A"  # compare mode: B's curve (strategy, crossing) follows A's
DEFAULT_TITLE = "Example 1"  # the default scenario, as the restored-session offer names it
# B's strategy before the user picks one: A's own, so that B differs from A only in what
# the user changed (the README's 405 against 421 is the crossing alone).
COMPARE_DEFAULT_STRATEGY = SAME_AS_A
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
        self._refine_map = None  # the map the Refine table was computed for (map_key)
        self._start_key = None  # the start the Start x / y boxes were last set to
        self._walled = None  # map_key of random clutter that walled the start in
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
            LOG_STYLE + NOTICE_STYLE + '<div style="font-weight:700;font-size:14px;padding:0 4px">'
            "Online obstacle evasion on a space-filling curve</div>")
        self.status = gui.add_markdown("")
        # What the map is and where it came from: a restored session, Undo and Redo of
        # every map edit, and the scenario's own description.
        self.restored_md = gui.add_markdown("", visible=False)
        self.problem_md = gui.add_markdown("", visible=False)  # the autosave is failing
        self._problem = None
        self.btn_fresh = gui.add_button(f"Start from {DEFAULT_TITLE} instead", visible=False,
                                        hint="Leave the restored session (Undo brings it back)")
        self.btn_undo = gui.add_button("Undo", disabled=True, hint="Undo the last map edit")
        self.btn_redo = gui.add_button("Redo", disabled=True, hint="Redo the last undone edit")
        with gui.add_folder("About this scenario", expand_by_default=False):
            self.about_md = gui.add_markdown("")
        self._about = None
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
                    "B strategy", (SAME_AS_A, *STRATEGIES),
                    initial_value=COMPARE_DEFAULT_STRATEGY,
                    hint="; ".join(f"{k}: {v}" for k, v in DESCRIPTIONS.items()))
                self.compare_crossing = gui.add_dropdown(
                    "B crossing", (SAME_AS_A, *CROSSINGS), initial_value=SAME_AS_A,
                    visible=False,
                    hint="A mosaic's run B on the same regions: unified or handover")
            self.metrics_md = gui.add_markdown("")
            # A fixed height, so the plot does not squash flat while the panel measures its
            # width, and room at the top for the y axis' "100".
            self.uplot = gui.add_uplot(
                (np.array([0.0, 1.0]), np.array([0.0, 0.0])), series=PLOT_SERIES_A,
                title="Coverage over time", height=PLOT_HEIGHT, padding=(14, 24, 0, 0),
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
            # On a lattice other than the one the map was drawn on: what the carry-over did.
            self.lattice_md = gui.add_markdown("", visible=False)
            self.btn_keep = gui.add_button(
                "Keep this view as the map", visible=False,
                hint="Make the view shown here the drawn map (Undo brings the old one back)")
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
                # Shown after clutter walled the start in (_random): one click to the next.
                self.btn_next_seed = gui.add_button("Try the next seed", visible=False)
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
            self._static_names = names
            # It shows the scenario loaded while the map is that scenario as is, and
            # CURRENT_MAP once it is edited or uploaded, so choosing any scenario loads it.
            self.static = gui.add_dropdown("Scenario", (CURRENT_MAP, *names),
                                           initial_value=CURRENT_MAP)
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
        on(self.curve, "Curve",
           lambda e: self._relayout(e.client, c.set_curve, self.curve.value))
        on(self.btn_undo, "Undo", lambda e: self._history(e.client, c.undo, "Undo"), button=True)
        on(self.btn_redo, "Redo", lambda e: self._history(e.client, c.redo, "Redo"), button=True)
        on(self.btn_keep, "Keep view", lambda e: self._keep_view(e.client), button=True)
        on(self.btn_fresh, "Start afresh", lambda e: c.start_fresh(), button=True)
        on(self.strategy, "Strategy", lambda e: c.set_strategy(self.strategy.value))
        on(self.compare_on, "Compare", lambda e: self._apply_compare())
        on(self.compare_curve, "Compare",
           lambda e: self._apply_compare() if self.compare_on.value else None)
        on(self.compare_strategy, "Compare",
           lambda e: self._apply_compare() if self.compare_on.value else None)
        on(self.compare_crossing, "Compare",
           lambda e: self._apply_compare() if self.compare_on.value else None)
        on(self.iteration, "Iteration",
           lambda e: self._relayout(e.client, c.set_iteration, int(self.iteration.value)))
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
        on(self.btn_start, "Start",
           lambda e: self._edit_action(e.client, lambda: c.set_start(
               int(self.start_x.value), int(self.start_y.value))), button=True)
        on(self.btn_clear, "Clear all",
           lambda e: self._edit_action(e.client, c.clear_obstacles), button=True)
        on(self.btn_random, "Random obstacles", lambda e: self._random(e.client), button=True)
        on(self.btn_next_seed, "Random obstacles",
           lambda e: self._random(e.client, next_seed=True), button=True)
        on(self.static, "Scenario", lambda e: self._load_static(e.client, chosen=True))
        on(self.btn_load, "Scenario", lambda e: self._load_static(e.client), button=True)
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
    def greet(self, client) -> None:
        """A new tab on a restored session is told so (the panel keeps the offer to leave
        it until the first edit)."""
        snap = self.controller.snapshot()
        for w in getattr(self.controller, "startup_warnings", []):
            if w.startswith("autosave"):  # the user's last session, ignored or partial
                self._notify(client, "Autosave", w, color="yellow", error=False)
        if snap.autosave_error:
            self._notify(client, "Autosave failed", snap.autosave_error, color="red",
                         error=False)
        at = snap.restored_at
        if at is not None:
            self._notify(client, "Restored your last session",
                         f"Autosaved {time.strftime('%H:%M', time.localtime(at))}, with its "
                         f"Undo history. \"Start from {DEFAULT_TITLE} instead\" leaves it.",
                         color="blue", error=False)

    def _relayout(self, client, change: Callable, value) -> None:
        """A curve or iteration change, and a word on what it did to the map."""
        before = self.controller.snapshot().version
        change(value)
        snap = self.controller.snapshot()
        if snap.version == before:
            return
        if snap.lattice_note:
            self._notify(client, "Map carried over", snap.lattice_note, color="blue",
                         error=False)
        elif snap.drawn_lattice is not None:
            self._notify(client, "Map restored", "Back on the lattice the map was drawn on: "
                         "the drawn map, exactly.", color="green", error=False)

    def _history(self, client, action: Callable[[], str], title: str) -> None:
        label = action()
        snap = self.controller.snapshot()
        body = f"{title}: {label}."
        if snap.lattice_note:
            body += " " + snap.lattice_note[0].upper() + snap.lattice_note[1:] + "."
        self._notify(client, title, body, color="blue", error=False)

    def _keep_view(self, client) -> None:
        before = self.controller.snapshot().drawn_lattice
        self.controller.keep_view()
        snap = self.controller.snapshot()
        self._notify(client, "Map replaced",
                     f"The {snap.curve} {snap.side}×{snap.side} view is now the drawn map "
                     f"(it was drawn on {before[0]} iteration {before[1]}); Undo brings that "
                     "one back.", color="blue", error=False)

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
        strategy = self.compare_strategy.value
        strategy = None if strategy == SAME_AS_A else strategy
        self._cancel.set()  # restarting both runs stops a run to end
        if self.controller.regions():  # a mosaic: B keeps its regions' curves
            crossing = self.compare_crossing.value
            if strategy is None and crossing == SAME_AS_A:
                strategy = self.controller.strategy  # B = A exactly: still a run B
            self.controller.set_compare(None, strategy,
                                        None if crossing == SAME_AS_A else crossing)
            return
        if strategy is None and curve == SAME_AS_A:
            strategy = self.controller.strategy  # B = A exactly: still a run B
        self.controller.set_compare(None if curve == SAME_AS_A else curve, strategy)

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
        self._refine_map = self.map_key(snap)
        return rows

    @staticmethod
    def map_key(snap) -> tuple:
        """What a Refine table is about: the scenario, its lattice, start and blocked cells
        (another scenario, or a changed map, and the table no longer applies)."""
        blocked = np.packbits(np.asarray(snap.blocked, bool)).tobytes()
        return (snap.scenario_name, snap.curve, int(snap.iteration), int(snap.start),
                getattr(snap, "regions", None), getattr(snap, "strategy", None), blocked)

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

    def _edit_action(self, client, edit: Callable[[], None]) -> None:
        """A map or start edit; when it restarted a run that had got somewhere (it had
        finished, or compare is on), the tab is told so: the agent is back at t = 0."""
        before = self.controller.snapshot()
        edit()
        after = self.controller.snapshot()
        if after.version == before.version or before.clock == 0 or after.clock != 0:
            return
        if _mode(before) == Mode.FINISHED.value:
            why = f"the run had finished at step {before.clock:,}"
        elif before.compare is not None:
            why = f"compare is on (run A was at step {before.clock:,})"
        else:
            why = f"the run was at step {before.clock:,}"
        self._notify(client, "Edit", f"{why}, so the edited map starts a new run at t = 0",
                     color="blue", error=False)

    def _random(self, client, next_seed: bool = False) -> None:
        """Apply random obstacles; if they wall the start in (fewer than half the free
        cells reachable from it), say so and offer the next seed (btn_next_seed)."""
        c = self.controller
        if next_seed:
            self.rand_seed.value = int(self.rand_seed.value) + 1
        fraction, clustering = float(self.rand_fraction.value), float(self.rand_cluster.value)
        seed = int(self.rand_seed.value)
        self._edit_action(client, lambda: c.set_random(fraction, clustering, seed))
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
        self._notify(
            client, "Random obstacles",
            f"seed {seed} at {fraction:.0%} walls the start in: {reach:,} of {free:,} free "
            f"cells can be reached from it (sealed area {snap.metrics.get('sealed_area', 0):.2f})"
            f", so the run ends almost at once.  Try the next seed ({seed + 1}).",
            color="yellow", error=False)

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

    def _load_static(self, client=None, chosen: bool = False) -> None:
        """Load the dropdown's scenario: on choosing one (``chosen``), or on Load."""
        name = self.static.value
        if name == "(none)":
            raise UserError("scenario: there are no static scenarios")
        if name == CURRENT_MAP:
            if chosen:
                return  # the map shown is already this
            raise UserError("scenario: choose one of the scenarios to load")
        self._cancel.set()
        note = self.controller.load_static(name)
        if note:
            self._notify(client, "Load", note, color="yellow", error=False)

    def _upload(self, client, name: str, content: bytes) -> None:
        self._cancel.set()
        note = self.controller.load_upload(name, content)
        # viser's own "File uploaded successfully." is hidden (UPLOAD_STYLE): this is the
        # one word on how the upload went, the red error being the other.
        if note:
            self._notify(client, "Upload", note, color="yellow", error=False)
        else:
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
            self._edit_action(event.client, lambda: self.controller.set_start(x, y))
        else:
            self._edit_action(event.client, lambda: self.controller.toggle_cell(x, y))

    def _rect(self, event, blocked: bool) -> None:
        cells = self.view.cells_in_screen_rect(event.client.camera, event.screen_min,
                                               event.screen_max)
        if len(cells) == 0:
            raise UserError("rectangle: it covers no cell of the grid")
        x0, y0 = cells.min(axis=0)
        x1, y1 = cells.max(axis=0)
        c = self.controller
        if len(cells) == (x1 - x0 + 1) * (y1 - y0 + 1):
            self._edit_action(event.client, lambda: c.paint_rect(int(x0), int(y0), int(x1),
                                                                 int(y1), blocked))
        else:
            self._edit_action(event.client, lambda: c.set_cells(
                [(int(x), int(y)) for x, y in cells], blocked))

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
            self.compare_strategy.value = SAME_AS_A if cmp.follows_strategy else cmp.strategy
            self.compare_crossing.value = (SAME_AS_A if cmp.follows_crossing
                                           else cmp.crossing)
        self._sync_regions(snap)
        self.speed.value = speed_to_slider(snap.speed)
        self.speed_num.value = float(snap.speed)
        self.start_x.max = snap.side - 1
        self.start_y.max = snap.side - 1
        start_key = (snap.grid_version, int(snap.start), int(snap.side))
        if start_key != self._start_key:  # the start moved (upload, click, load, relayout)
            self._start_key = start_key
            sx, sy = (int(v) for v in snap.cells[snap.start])
            self.start_x.value = sx
            self.start_y.value = sy
        self._sync_static(snap)
        key = self.map_key(snap) if self._walled is not None or self._refine_map is not None \
            else None  # packs every cell: only when an offer or a table depends on it
        if self._walled is not None and key != self._walled:
            self._walled = None  # the walled-in clutter is gone: no more offer
            self.btn_next_seed.visible = False
        if self._refine_map is not None and key != self._refine_map:
            self._refine_map = None  # another scenario or map: the table no longer applies
            self.refine_md.content = ""
        notice = self.view.notice
        if notice != self._last_notice:
            self._last_notice = notice
            self.notice_md.content = f"*{notice}*" if notice else ""
        self._sync_map(snap)
        self.status.content = self._status_text(snap)
        self.metrics_md.content = self._metrics_text(snap)
        self.log_md.content = self._log_text(snap, LOG_LINES_PLAYING if running else LOG_LINES)
        self._sync_uplot(snap, finished)

    def _sync_map(self, snap) -> None:
        """Undo and Redo, the derived-view note, the restored-session offer, the about."""
        undo, redo = getattr(snap, "undo_label", None), getattr(snap, "redo_label", None)
        self.btn_undo.disabled = undo is None
        self.btn_undo.label = f"Undo {undo}" if undo else "Undo"
        self.btn_redo.disabled = redo is None
        self.btn_redo.label = f"Redo {redo}" if redo else "Redo"
        note = getattr(snap, "lattice_note", "")
        self.lattice_md.content = f"*{note}.*" if note else ""
        self.lattice_md.visible = bool(note)
        self.btn_keep.visible = bool(note)
        at = getattr(snap, "restored_at", None)
        self.restored_md.visible = self.btn_fresh.visible = at is not None
        if at is not None:
            self.restored_md.content = (f"*Restored your last session (autosaved "
                                        f"{time.strftime('%H:%M', time.localtime(at))}).*")
        problem = getattr(snap, "autosave_error", None)
        if problem != self._problem:
            self._problem = problem
            self.problem_md.content = f"**⚠ {html.escape(problem)}**" if problem else ""
            self.problem_md.visible = bool(problem)
            for client in list(self.server.get_clients().values()):
                if problem:
                    self._notify(client, "Autosave failed", problem, color="red", error=False)
                else:
                    self._notify(client, "Autosave", "your edits are being saved again",
                                 color="green", error=False)
        about = (snap.scenario_name, snap.description)
        if about != self._about:
            self._about = about
            self.about_md.content = (f"**{snap.scenario_name or 'untitled'}**  \n"
                                     f"{snap.description or '(no description)'}")

    def _sync_static(self, snap) -> None:
        """The Scenario dropdown: the static scenario the map was loaded from, while it is
        unedited (``snap.edited``, which Undo restores with the map); CURRENT_MAP after an
        edit or an upload."""
        name = getattr(snap, "static_name", "")
        pristine = bool(name) and name in self._static_names and not snap.edited
        options = self._static_names if pristine else (CURRENT_MAP, *self._static_names)
        if tuple(self.static.options) != options:
            self.static.options = options
        self.static.value = name if pristine else CURRENT_MAP

    def _status_text(self, snap) -> str:
        mode = _mode(snap)
        sx, sy = (int(v) for v in snap.cells[snap.start])
        regions = getattr(snap, "regions", None)
        grid = (f"mosaic of {len(regions)} regions, iterations "
                f"{', '.join(str(r[4]) for r in regions)} (finest {snap.side}×{snap.side})"
                if regions else
                f"{snap.curve} iteration {snap.iteration} ({snap.side}×{snap.side})")
        edited = " (edited)" if getattr(snap, "edited", False) else ""
        text = (f"**{snap.scenario_name or 'untitled'}{edited}** · {grid} · {snap.strategy}"
                f" · start "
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
        """The event log, newest first; with compare on, run A's and then run B's."""
        cmp = getattr(snap, "compare", None)

        def block(title: str, log) -> str:
            lines = list(log)[-n:][::-1]  # newest first
            head = f'<div class="sfc-log"><b>{title}</b> <span>(newest first)</span>'
            if not lines:
                return head + '<p><i>nothing yet: press Step or Play</i></p></div>'
            body = "".join(f"<div>{html.escape(line)}</div>" for line in lines)
            return f'{head}<div class="sfc-lines">{body}</div></div>'

        if cmp is None:
            return block("Event log", snap.log)
        return block("Event log, run A", snap.log) + block("Event log, run B", cmp.log)

    def _sync_uplot(self, snap, finished: bool) -> None:
        """Coverage over moves at the end of the run; with compare on, A's and B's (dashed)
        on one moves axis, each run's coverage staying at its final value once it ended."""
        series = list(snap.coverage_series or [])
        cmp = getattr(snap, "compare", None)
        b = list(cmp.coverage_series) if cmp is not None else None
        key = (finished, len(series), series[-1] if series else None,
               None if b is None else (len(b), b[-1] if b else None))
        if key == self._uplot_key:
            return
        self._uplot_key = key
        if not finished or len(series) < 2 or (b is not None and len(b) < 2):
            self.uplot.visible = False
            return
        xs = np.array([s[0] for s in series], np.float64)
        ys = np.array([s[1] for s in series], np.float64)
        cols = [ys]
        if b is not None:  # one x axis for both: the union of their sampled move counts
            xb = np.array([s[0] for s in b], np.float64)
            yb = np.array([s[1] for s in b], np.float64)
            x = np.union1d(xs, xb)
            cols = [np.interp(x, xs, ys), np.interp(x, xb, yb)]
            xs = x
        if len(xs) > 2000:  # plenty for a plot in the panel
            keep = np.unique(np.linspace(0, len(xs) - 1, 2000).astype(int))
            xs, cols = xs[keep], [c[keep] for c in cols]
        want = PLOT_SERIES_A if b is None else PLOT_SERIES_AB
        if tuple(self.uplot.series) != want:
            self.uplot.series = want
        self.uplot.data = (xs, *cols)
        self.uplot.visible = True

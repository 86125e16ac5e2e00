"""The Run tab: Step, Play, Reset, Run to end (in a background thread, with Cancel), the
speed, the timeline, compare with a run B, the metrics table, the coverage plot and the
event log."""

from __future__ import annotations

import html
import logging
import math
import threading
from typing import TYPE_CHECKING

import numpy as np

from sfc_core.curves import CURVES, get_curve
from sfc_core.strategies import DESCRIPTIONS, STRATEGIES

from ..scene.compare_grid import COMPARE_LAYOUTS
from ..scene.palette import AGENT_COLOURS, COMPARE_RGB, PATH_RGB, hex_rgb
from .words import count
from ..session import Mode, UserError
from ..session.agents import MAX_AGENTS, SPLIT_CHOICES
from ..session.regions import CROSSINGS
from .common import TabContext, mode_of
from .keys import KeyToolbar
from .lesson_panel import LessonPanel
from .trajectory_controls import TrajectoryControls, certificate_text

if TYPE_CHECKING:
    from viser.uplot import Series

    from viser import (
        GuiButtonHandle,
        GuiCheckboxHandle,
        GuiDropdownHandle,
        GuiHtmlHandle,
        GuiMarkdownHandle,
        GuiNumberHandle,
        GuiSliderHandle,
        GuiUplotHandle,
    )
    from viser._gui_handles import GuiProgressBarHandle  # viser does not export its type

# viser 1.1 defines GuiInputHandle.value's setter apart from its getter, so mypy reads the
# property as read-only: each ``handle.value = ...`` here carries ``# type: ignore[misc]``.
log = logging.getLogger("sfc_viewer")

LOG_LINES = 15
LOG_LINES_PLAYING = 6  # fewer while playing: they scroll past too fast to read anyway
PLOT_HEIGHT = 230  # px, the coverage plot
PLOT_SERIES_A: tuple[Series, ...] = ({"label": "moves"},
                                     {"label": "coverage %", "stroke": hex_rgb(PATH_RGB),
                                      "width": 2})
PLOT_SERIES_AB: tuple[Series, ...] = (
    {"label": "moves"},
    {"label": "A coverage %", "stroke": hex_rgb(PATH_RGB), "width": 2},
    {"label": "B coverage %", "stroke": hex_rgb(COMPARE_RGB), "width": 2, "dash": (6, 4)})
SAME_AS_A = "same as A"  # compare mode: B's curve (strategy, crossing) follows A's
# B's strategy before the user picks one: A's own, so that B differs from A only in what
# the user changed (the docs' 405 against 421, Mosaics, is the crossing alone).
COMPARE_DEFAULT_STRATEGY = SAME_AS_A


SPEED_LABEL = "Speed, steps/s"


def compare_curves(dim: int) -> tuple[str, ...]:
    """B's curve choices on a map of dimension ``dim``: "same as A" and the curves of that
    dimension (B runs on the same map: voxels on a 3D curve, cells on a 2D one)."""
    return (SAME_AS_A, *(c for c in CURVES if (get_curve(c).dim == 3) == (dim == 3)))


def log_numbering(snap) -> tuple[str, str]:
    """Whose numbering run A's and run B's log lines name cells in: each run's curve (a
    mosaic's B runs on A's mosaic, so both use its numbering)."""
    cmp = snap.compare
    if snap.regions:
        return "mosaic numbering", "mosaic numbering"
    return f"{snap.curve} numbering", f"{cmp.curve if cmp is not None else snap.curve} numbering"


class RunTab:
    """The Run tab's controls (built inside the tab's context) and what they do."""

    btn_step: GuiButtonHandle
    btn_play: GuiButtonHandle
    btn_reset: GuiButtonHandle
    btn_run: GuiButtonHandle
    btn_cancel: GuiButtonHandle
    progress: GuiProgressBarHandle
    speed: GuiNumberHandle[float]
    speed_num: GuiNumberHandle[float]
    timeline: GuiSliderHandle[int]
    compare_on: GuiCheckboxHandle
    compare_curve: GuiDropdownHandle[str]
    compare_strategy: GuiDropdownHandle[str]
    compare_crossing: GuiDropdownHandle[str]
    compare_agents: GuiDropdownHandle[str]
    compare_layout: GuiDropdownHandle[str]
    agents_num: GuiNumberHandle[int]
    split: GuiDropdownHandle[str]
    stop_which: GuiDropdownHandle[str]
    btn_stop_agent: GuiButtonHandle
    metrics_md: GuiMarkdownHandle
    trajectory: TrajectoryControls
    trajectory_md: GuiMarkdownHandle
    agents_html: GuiHtmlHandle
    uplot: GuiUplotHandle
    log_md: GuiHtmlHandle

    def __init__(self, ctx: TabContext, snap, lesson: LessonPanel) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self._run_thread: threading.Thread | None = None
        self._running = False  # a run to end is in progress (its thread sets it back)
        self.cancel_event = threading.Event()  # the run to end in progress stops when set
        self._user_cancel: threading.Event | None = None
        self._uplot_key: tuple | None = None
        self._mosaic: bool | None = None  # the compare controls were last shown for this
        self._dim = 2  # B's curves offered are of this dimension (3: voxels)
        gui = ctx.gui
        self.btn_step = gui.add_button("Step", hint="One move or one detection")
        self.btn_play = gui.add_button("Play", hint="Animate at the chosen speed")
        self.btn_reset = gui.add_button("Reset", hint="Back to t = 0 (the scenario stays)")
        self.btn_run = gui.add_button("Run to end", hint="Compute the rest of the run")
        self.btn_cancel = gui.add_button("Cancel run", color="red", visible=False)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.keys = KeyToolbar(ctx, self.run_to_end, self.play_pause, self.reset)
        # One speed control, in steps per second (issue 22): the box, and presets that say
        # their rate (keys 1-9).
        self.speed = gui.add_number(SPEED_LABEL, float(snap.speed), min=1, max=10000, step=1,
                                    hint="Steps per second while playing, 1 to 10,000")
        self.speed_num = self.speed  # the former name of the box
        self.keys.add_presets(gui)
        self.timeline = gui.add_slider("Timeline", 0, max(1, snap.clock_total), 1,
                                       snap.clock,
                                       hint="Scrub through the steps taken so far")
        self.keys.add_help(gui)
        self.lesson = lesson
        with gui.add_folder("Lesson"):
            lesson.add_start(gui)
        with gui.add_folder("Agents"):
            self.agents_num = gui.add_number(
                "Agents", int(snap.k), min=1, max=MAX_AGENTS, step=1,
                hint="Robots sharing the curve, the map and one clock (1 is the classic run)")
            self.split = gui.add_dropdown(
                "Split", SPLIT_CHOICES, initial_value=snap.split,
                hint="balanced: equal known free cells, then MSTC*'s min-max rebalance; "
                     "equal: equal index ranges")
            self.stop_which = gui.add_dropdown(
                "Stop which agent", self._agent_options(max(2, snap.k)),
                visible=snap.k > 1, hint="The agent Stop agent stops (while paused)")
            self.btn_stop_agent = gui.add_button(
                "Stop agent", color="red", visible=snap.k > 1,
                hint="While paused: the agent fails here; the living take its segment")
        with gui.add_folder("Compare"):
            self.compare_on = gui.add_checkbox(
                "Compare with run B", snap.compare is not None,
                hint="A second run on the same map, drawn in purple, stepped together")
            self.compare_curve = gui.add_dropdown(
                "B curve", compare_curves(2), initial_value=SAME_AS_A,
                hint="Another lattice (peano) uses the iteration with the nearest side")
            self.compare_strategy = gui.add_dropdown(
                "B strategy", (SAME_AS_A, *STRATEGIES),
                initial_value=COMPARE_DEFAULT_STRATEGY,
                hint="; ".join(f"{k}: {v}" for k, v in DESCRIPTIONS.items()))
            self.compare_crossing = gui.add_dropdown(
                "B crossing", (SAME_AS_A, *CROSSINGS), initial_value=SAME_AS_A,
                visible=False,
                hint="A mosaic's run B on the same regions: unified or handover")
            self.compare_agents = gui.add_dropdown(
                "B agents", (SAME_AS_A, *(str(k) for k in range(1, MAX_AGENTS + 1))),
                initial_value=SAME_AS_A,
                hint="B's agent count: K against K' on the shared clock")
            self.compare_layout = gui.add_dropdown(
                "Compare layout", COMPARE_LAYOUTS, initial_value=ctx.view.compare_layout,
                hint="side by side: B on its own grid right of A's, each with its own "
                "cells, path, agent and numbers; overlay: B's path and agent over A's grid")
        with gui.add_folder("Trajectory"):  # issue 14: what a robot can drive
            self.trajectory = TrajectoryControls(ctx)
        self.metrics_md = gui.add_markdown("")
        self.trajectory_md = gui.add_markdown("")  # the trajectory's certificate
        self.agents_html = gui.add_html("")  # per-agent rows, with several agents
        # A fixed height, so the plot does not squash flat while the panel measures its
        # width, and room at the top for the y axis' "100".
        self.uplot = gui.add_uplot(
            (np.array([0.0, 1.0]), np.array([0.0, 0.0])), series=PLOT_SERIES_A,
            title="Coverage over time", height=PLOT_HEIGHT, padding=(14, 24, 0, 0),
            scales={"x": {"time": False}, "y": {"range": [0, 100]}}, visible=False)
        self.log_md = gui.add_html("")
        self._wire()

    def _wire(self) -> None:
        c = self.controller
        on = self.ctx.on
        on(self.btn_step, "Step", lambda e: c.step(1), button=True)
        on(self.btn_play, "Play", lambda e: self.play_pause(), button=True)
        on(self.btn_reset, "Reset", lambda e: self.reset(), button=True)
        on(self.btn_run, "Run to end", lambda e: self.run_to_end(e.client), button=True)
        on(self.btn_cancel, "Run to end", lambda e: self.cancel_clicked(), button=True)
        on(self.speed, "Speed", lambda e: self.set_speed(self.speed.value))
        on(self.timeline, "Timeline", lambda e: c.scrub(int(self.timeline.value)))
        on(self.compare_on, "Compare", lambda e: self.apply_compare())
        on(self.compare_curve, "Compare",
           lambda e: self.apply_compare() if self.compare_on.value else None)
        on(self.compare_strategy, "Compare",
           lambda e: self.apply_compare() if self.compare_on.value else None)
        on(self.compare_crossing, "Compare",
           lambda e: self.apply_compare() if self.compare_on.value else None)
        on(self.compare_agents, "Compare",
           lambda e: self.apply_compare() if self.compare_on.value else None)
        on(self.compare_layout, "Compare layout", lambda e: self.set_compare_layout())
        on(self.agents_num, "Agents",
           lambda e: self.set_agents(self.agents_num.value, e.client))
        on(self.split, "Split", lambda e: self.set_split(self.split.value, e.client))
        on(self.btn_stop_agent, "Stop agent", lambda e: self.stop_agent(self.stop_which.value),
           button=True)

    # ---------------------------------------------------------------- actions
    def run_to_end(self, client) -> None:
        if self.running_to_end:
            raise UserError("run to end: already running")
        self._running = True
        self.cancel_event = cancel = threading.Event()
        self.progress.value = 0.0  # type: ignore[misc]
        self.progress.visible = True
        self.btn_cancel.visible = True

        def progress(fraction: float) -> None:
            if cancel.is_set():
                return
            self.progress.value = float(np.clip(100.0 * fraction, 0.0, 100.0))  # type: ignore[misc]
            self.ctx.request_redraw()

        def work() -> None:
            try:
                outcome = self.controller.run_to_end(progress=progress, cancel=cancel)
                if outcome == "cancelled" and self._user_cancel is cancel:
                    snap = self.controller.snapshot()
                    self.ctx.notify(client, "Run to end",
                                    f"cancelled: paused at step {snap.clock:,} (press Run to "
                                    "end to go on from there)", color="yellow", error=False)
            except UserError as exc:
                self.ctx.notify(client, "Run to end", str(exc))
            except Exception as exc:
                log.exception("run to end failed")
                self.ctx.notify(client, "Run to end", f"internal error: {exc}")
            finally:
                # Done before the redraw it asks for: that frame's buttons must see the run
                # over (a thread still alive then left Run to end disabled after a Cancel).
                self._running = False
                self.progress.visible = False
                self.btn_cancel.visible = False
                self.ctx.request_redraw()

        self._run_thread = threading.Thread(target=work, name="run-to-end", daemon=True)
        try:
            self._run_thread.start()
        except BaseException:
            self._running = False
            raise

    @property
    def running_to_end(self) -> bool:
        return self._running

    def cancel_clicked(self) -> None:
        # Reset, loads and compare changes set the same event to stop a run to end; only
        # the user's Cancel is worth a notice.
        self._user_cancel = self.cancel_event
        self.cancel_event.set()

    def stop(self) -> None:
        """Stop a run to end in progress (no notice: the caller restarts the run)."""
        self.cancel_event.set()

    def cancel_run(self, wait: float = 5.0) -> None:
        self.cancel_event.set()
        if self._run_thread is not None:
            self._run_thread.join(wait)

    def play_pause(self) -> None:
        if mode_of(self.controller.snapshot()) == Mode.RUNNING.value:
            self.controller.pause()
        else:
            self.controller.play()

    def reset(self) -> None:
        self.cancel_event.set()
        self.controller.reset()

    def set_speed(self, value) -> None:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise UserError(f"speed: {value!r} is not a number") from None
        if not math.isfinite(v) or not 1 <= v <= 10000:
            raise UserError(f"speed: {v:g} is outside 1..10000 steps per second")
        self.controller.set_speed(v)

    @staticmethod
    def _agent_options(k: int) -> tuple[str, ...]:
        return tuple(f"agent {i}" for i in range(k))

    def set_agents(self, value, client=None) -> None:
        try:
            k = float(value)
        except (TypeError, ValueError):
            raise UserError(f"agents: {value!r} is not a whole number") from None
        if not math.isfinite(k) or k != int(k):
            raise UserError(f"agents: {value!r} is not a whole number")
        self.cancel_event.set()  # a fresh run stops a run to end
        self._said("Agents", self.controller.set_agents(int(k)), client)

    def set_split(self, name: str, client=None) -> None:
        self.cancel_event.set()
        self._said("Split", self.controller.set_split(name), client)

    def _said(self, title: str, note: str, client) -> None:
        """A control change that dropped the run says so (the map stays as it was)."""
        if note:
            self.ctx.notify(client, title, note, color="yellow", error=False)

    def stop_agent(self, choice: str) -> None:
        """Stop the agent the dropdown names ("agent i")."""
        word, _, num = str(choice).partition(" ")
        if word != "agent" or not num.isdigit():
            raise UserError(f"stop agent: {choice!r} names no agent")
        self.controller.stop_agent(int(num))

    def set_compare_layout(self) -> None:
        """B side by side on its own grid, or over A's (a view setting: the runs go on)."""
        self.ctx.view.set_compare_layout(self.compare_layout.value)
        self.ctx.request_redraw()

    def apply_compare(self) -> None:
        """Compare on with B's chosen curve and strategy, or off."""
        if not self.compare_on.value:
            self.controller.set_compare(None, None)
            return
        curve = self.compare_curve.value
        picked = self.compare_strategy.value
        strategy = None if picked == SAME_AS_A else picked
        kb = None if self.compare_agents.value == SAME_AS_A else int(self.compare_agents.value)
        extra = {} if kb is None else {"agents": kb}  # K = K' calls it as before
        self.cancel_event.set()  # restarting both runs stops a run to end
        if self.controller.regions():  # a mosaic: B keeps its regions' curves
            crossing = self.compare_crossing.value
            if strategy is None and crossing == SAME_AS_A and kb is None:
                strategy = self.controller.strategy  # B = A exactly: still a run B
            self.controller.set_compare(None, strategy,
                                        None if crossing == SAME_AS_A else crossing, **extra)
            return
        if strategy is None and curve == SAME_AS_A and kb is None:
            strategy = self.controller.strategy  # B = A exactly: still a run B
        self.controller.set_compare(None if curve == SAME_AS_A else curve, strategy, **extra)

    # ---------------------------------------------------------------- sync from a snapshot
    def sync_buttons(self, snap) -> None:
        """What follows every frame while playing: the Play / Pause button and which
        buttons a finished run disables."""
        mode = mode_of(snap)
        running = mode == Mode.RUNNING.value
        finished = mode == Mode.FINISHED.value
        self.btn_play.label = "Pause" if running else "Play"
        self.btn_step.disabled = finished
        self.btn_play.disabled = finished
        self.btn_run.disabled = finished or self.running_to_end

    def sync(self, snap) -> None:
        """The timeline, compare, speed, metrics, log and plot (at the panel's text rate)."""
        mode = mode_of(snap)
        running = mode == Mode.RUNNING.value
        finished = mode == Mode.FINISHED.value
        self.lesson.sync(snap)
        self.timeline.max = max(1, int(snap.clock_total))
        self.timeline.value = int(snap.clock)  # type: ignore[misc]
        dim = getattr(snap, "dim", 2)
        if dim != self._dim:  # B's curve is one of the map's dimension (voxels: a 3D one)
            self._dim = dim
            options = compare_curves(dim)
            if tuple(self.compare_curve.options) != options:
                keep = self.compare_curve.value
                self.compare_curve.options = options
                self.compare_curve.value = (  # type: ignore[misc]
                    keep if keep in options else SAME_AS_A)
        cmp = snap.compare
        self.compare_on.value = cmp is not None  # type: ignore[misc]
        if cmp is not None:
            self.compare_curve.value = (  # type: ignore[misc]
                SAME_AS_A if cmp.follows_curve else cmp.curve)
            self.compare_strategy.value = (  # type: ignore[misc]
                SAME_AS_A if cmp.follows_strategy else cmp.strategy)
            self.compare_crossing.value = (SAME_AS_A if cmp.follows_crossing  # type: ignore[misc]
                                           else cmp.crossing)
            self.compare_agents.value = (  # type: ignore[misc]
                SAME_AS_A if cmp.follows_agents else str(cmp.k))
        self._sync_agents(snap)
        mosaic = bool(snap.regions)
        if mosaic != self._mosaic:  # a mosaic's B follows A's regions: a crossing, no curve
            self._mosaic = mosaic
            self.compare_crossing.visible = mosaic
            self.compare_curve.visible = not mosaic
        self.speed.value = float(snap.speed)  # type: ignore[misc]
        self.metrics_md.content = self.metrics_text(snap)
        self.trajectory.sync()
        self.trajectory_md.content = certificate_text(self.trajectory.overlay.result
                                                      if self.trajectory.overlay.enabled
                                                      else None, int(snap.t))
        self.agents_html.content = self.agents_text(snap)
        self.log_md.content = self.log_text(snap, LOG_LINES_PLAYING if running else LOG_LINES)
        self._sync_uplot(snap, finished)

    @staticmethod
    def metrics_text(snap) -> str:
        """The metrics table: one value column, or A's and B's side by side."""

        def column(m: dict) -> list[str]:
            def g(key, fmt="{:,}"):
                v = m.get(key)
                return "–" if v is None else fmt.format(v)

            return [g("moves"), g("unique"), g("revisits"),
                    f"{g('coverage', '{:.1f}')} % of {g('reachable')}", g("detected"),
                    g("undetected"), length(m), sealed(m)]

        def length(m: dict) -> str:  # in region sides L (the region is the unit square)
            v = m.get("length")
            return "–" if v is None else f"{v:,.3f} L"

        def sealed(m: dict) -> str:  # a share of the unit square
            v = m.get("sealed_area")
            return "–" if v is None else f"{100 * v:.3g} % of the region"

        names = ["moves", "distinct cells", "revisits", "coverage of reachable",
                 "obstacles detected", "obstacles undetected", "path length",
                 "sealed area¹"]
        cols = [column(snap.metrics or {})]
        cmp = snap.compare
        if cmp is None:
            head = "| metric | value |\n|---|---:|\n"
        else:
            cols.append(column(cmp.metrics or {}))
            if snap.regions:  # a mosaic: the runs differ by crossing
                a_name = f"{snap.crossing} crossing, {snap.strategy}"
                b_name = f"{cmp.crossing} crossing, {cmp.strategy}"
            else:
                a_name, b_name = (f"{snap.curve}, {snap.strategy}",
                                  f"{cmp.curve}, {cmp.strategy}")
            head = (f"**A**: {a_name} · **B**: {b_name}\n\n"
                    "| metric | A | B |\n|---|---:|---:|\n")
        body = "\n".join("| " + " | ".join([k, *vals]) + " |"
                         for k, *vals in zip(names, *cols))
        return head + body + (
            "\n\nPath length in L, the side of the region (an L × L square).  "
            "¹ Sealed: free cells no route from the start reaches (walled off, or a gap "
            "narrower than a cell); raise the iteration to open a gap.")

    def _sync_agents(self, snap) -> None:
        if int(self.agents_num.value) != snap.k:
            self.agents_num.value = int(snap.k)  # type: ignore[misc]
        if self.split.value != snap.split:
            self.split.value = snap.split  # type: ignore[misc]
        several = snap.k > 1
        self.stop_which.visible = self.btn_stop_agent.visible = several
        if several:
            options = self._agent_options(snap.k)
            if tuple(self.stop_which.options) != options:
                keep = self.stop_which.value
                self.stop_which.options = options
                self.stop_which.value = keep if keep in options else options[0]  # type: ignore[misc]
        mode = mode_of(snap)
        self.btn_stop_agent.disabled = mode in (Mode.RUNNING.value, Mode.FINISHED.value)

    @staticmethod
    def agents_text(snap) -> str:
        """Per-agent rows (moves, waits, cells visited first by it, finished or stopped at),
        each with its colour; A's, then B's with compare on.  Empty for the classic run."""

        def table(title: str, agents, colours) -> str:
            rows = []
            for a in agents:
                colour = colours[a.index % len(colours)]
                end = ("stopped at " + str(a.failed_at) if a.failed_at is not None else
                       "finished at " + str(a.finished_at) if a.finished_at is not None else
                       "–")
                seg = "–" if a.segment is None else f"{a.segment[0]}–{a.segment[1]}"
                rows.append(
                    f'<tr data-agent="{a.index}" data-status="{a.status}">'
                    f'<td><span style="display:inline-block;width:10px;height:10px;'
                    f'border-radius:5px;background:{colour}"></span> {a.index}</td>'
                    f"<td>{a.moves:,}</td><td>{a.waits:,}</td><td>{a.visited:,}</td>"
                    f"<td>{seg}</td><td>{html.escape(end)}</td></tr>")
            return (f'<div class="sfc-agents"><b>{title}</b><table style="font-size:12px;'
                    'width:100%;text-align:right"><tr><th>agent</th><th>moves</th>'
                    '<th>waits</th><th>visited</th><th>segment</th><th>end</th></tr>'
                    + "".join(rows) + "</table></div>")

        if not snap.agents:
            return ""
        colours = [hex_rgb(c) for c in AGENT_COLOURS]
        waits = sum(a.waits for a in snap.agents)
        head = (f"{count(len(snap.agents), 'agent')} ({snap.split} split) · step {snap.t:,} · "
                f"waits {waits:,} · overlap {snap.overlap:,} cells")
        out = table(html.escape(head), snap.agents, colours)
        cmp = snap.compare
        if cmp is not None and cmp.agents:
            out += table(f"Run B: {count(len(cmp.agents), 'agent')}", cmp.agents,
                         [hex_rgb(COMPARE_RGB)])
        return out

    @staticmethod
    def log_text(snap, n: int = LOG_LINES) -> str:
        """The event log, newest first; with compare on, run A's and then run B's, each
        line saying whose numbering its cells are in ("B (moore numbering): at cell 63:
        ..."): B on another curve numbers the cells its own way (issue 22 §4)."""
        cmp = snap.compare

        def block(title: str, log, prefix: str = "") -> str:
            lines = list(log)[-n:][::-1]  # newest first
            head = f'<div class="sfc-log"><b>{title}</b> <span>(newest first)</span>'
            if not lines:
                return head + '<p><i>nothing yet: press Step or Play</i></p></div>'
            body = "".join(f"<div>{html.escape(prefix + line)}</div>" for line in lines)
            return f'{head}<div class="sfc-lines">{body}</div></div>'

        if cmp is None:
            return block("Event log", snap.log)
        a, b = log_numbering(snap)
        return (block(f"Event log, run A ({a})", snap.log, f"A ({a}): ")
                + block(f"Event log, run B ({b})", cmp.log, f"B ({b}): "))

    def _sync_uplot(self, snap, finished: bool) -> None:
        """Coverage over moves at the end of the run; with compare on, A's and B's (dashed)
        on one moves axis, each run's coverage staying at its final value once it ended."""
        series = list(snap.coverage_series or [])
        cmp = snap.compare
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

"""The Experiments tab: a small paired sweep in the background, its progress, a plot of the
mean metric against the blocked fraction (one line per curve / strategy) and the rows as CSV.

    tabs = server.gui.add_tab_group()
    experiments = build_experiments_tab(server, tabs.add_tab("Experiments"),
                                        get_map_info=controller.snapshot)

Every callback is guarded as in ``gui.panel.Panel``: a refused value (a ValueError, whose message
names the field) becomes a notification to the client that caused it, anything else is logged
and notified, and nothing escapes.  The sweep thread reports through
``ExperimentRunner.on_change``; the progress bar follows every map, the plot at most
``PLOT_HZ`` times a second and once more at the end.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.curves import CURVES
from sfc_core.experiments.sweep import SweepSpec
from sfc_core.strategies import STRATEGIES

from ..callbacks import GuardedCallbacks
from ..session.experiments import (
    MAX_RUNS,
    PLOT_METRICS,
    ExperimentError,
    ExperimentRunner,
    ExperimentStatus,
    blocked_range,
    total_runs,
)

if TYPE_CHECKING:
    from viser.uplot import Series

PLOT_HZ = 2.0
ITERATIONS = (1, 7)  # the slider's range: small maps, this runs in the viewer's process
# 3D curves sweep here up to 262,144 voxels a map (order 6: 0.04-0.26 s a run with
# `sfc-viewer sweep` at a load of 28, issue 26); order 7 is 2.1M voxels, seconds a run, which
# belongs to `sfc-viewer sweep`.
MAX_3D_ITERATION = 6
PALETTE = ("#1d3557", "#e63946", "#2a9d8f", "#f4a261", "#6a4c93", "#8ab17d", "#e76f51",
           "#457b9d", "#b5838d", "#264653", "#ffb703", "#219ebc")
METRIC_LABELS = {"revisits": "revisits", "moves": "moves", "length": "path length",
                 "turns": "turns", "coverage": "coverage %"}
DEFAULT_CURVES = ("hilbert", "boustrophedon")
DEFAULT_STRATEGIES = ("paper",)


def _get(info: Any, key: str):
    if isinstance(info, dict):
        return info.get(key)
    return getattr(info, key, None)



def curve_label(name: str, dim: int) -> str:
    """A curve's checkbox label: a 3D curve's name without its "3d" (its folder says 3D)."""
    return name[:-2] if dim == 3 and name.endswith("3d") else name

class ExperimentsPanel(GuardedCallbacks):
    user_errors = (ValueError,)

    def __init__(self, server, tab, get_map_info: Callable[[], Any] | None = None, *,
                 runner: ExperimentRunner | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.server = server
        self.gui = server.gui
        self.tab = tab
        self.get_map_info = get_map_info
        self.clock = clock
        self._lock = threading.RLock()  # GUI handles of this tab (callbacks + sweep thread)
        self._plot_time = -math.inf
        self._plot_labels: tuple[str, ...] | None = None
        self._run_client = None  # who pressed Run: told when it ends
        self._announce = False
        GuardedCallbacks.__init__(self)
        self.runner = runner or ExperimentRunner()
        self._build()
        self.runner.on_change = self._on_change
        self._show_status(self.runner.status())

    # ---------------------------------------------------------------- layout
    def _build(self) -> None:
        gui = self.gui
        # Enter the tab unless the caller is already building inside it (viser keeps a
        # container's "entered" state only in this private field).
        active = getattr(self.tab, "_container_id_restore", None) is not None
        with contextlib.nullcontext() if active else self.tab:
            gui.add_markdown(
                "A small paired sweep: every curve and strategy runs on the same seeded "
                f"maps. At most {MAX_RUNS} runs; larger sweeps: `sfc-viewer sweep`.")
            # The 3D curves in a folder of their own, named without the "3d" that made
            # "boustrophedon3d" too long for a label (it wrapped as "boustrophedon3 / d").
            self.curve_boxes = {}
            for title, dim in (("Curves", 2), ("3D curves (voxels)", 3)):
                with gui.add_folder(title, expand_by_default=dim == 2):
                    for name, c in CURVES.items():
                        if c.dim == dim:
                            self.curve_boxes[name] = gui.add_checkbox(
                                curve_label(name, dim), name in DEFAULT_CURVES,
                                hint=f"{name}: {c.description}")
            with gui.add_folder("Strategies"):
                self.strategy_boxes = {name: gui.add_checkbox(name, name in DEFAULT_STRATEGIES)
                                       for name in STRATEGIES}
            with gui.add_folder("Maps"):
                self.iteration = gui.add_slider("Iteration", ITERATIONS[0], ITERATIONS[1], 1, 4,
                                                hint="2^k x 2^k cells (peano: the nearest 3^k)")
                self.blocked_start = gui.add_number("Blocked from", 0.0, min=0.0, max=0.99,
                                                    step=0.01)
                self.blocked_stop = gui.add_number("Blocked to", 0.4, min=0.0, max=0.99,
                                                   step=0.01)
                self.blocked_step = gui.add_number("Blocked step", 0.1, min=0.0, max=0.99,
                                                   step=0.01)
                self.clustering = gui.add_slider("Clustering", 0.0, 0.95, 0.05, 0.0)
                self.runs = gui.add_number("Runs per setting", 5, min=1, max=MAX_RUNS, step=1)
                self.seed = gui.add_number("Seed", 0, min=0, step=1)
                self.btn_use_map = gui.add_button(
                    "Use the viewer's curve and iteration", visible=self.get_map_info is not None)
            self.estimate_md = gui.add_markdown("")
            self.btn_run = gui.add_button("Run experiment")
            self.btn_cancel = gui.add_button("Cancel experiment", color="red", visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status_md = gui.add_markdown("")
            self.metric = gui.add_dropdown("Plot metric", PLOT_METRICS,
                                           initial_value=PLOT_METRICS[0])
            self.uplot = self._new_uplot(("(no data)",), visible=False)
            self.btn_download = gui.add_button("Download CSV", disabled=True)
        self._wire()
        self._update_estimate()

    def _new_uplot(self, labels: tuple[str, ...], *, visible: bool, order=None):
        metric = self.metric.value
        series: list[Series] = [{"label": "blocked fraction"}]
        for i, label in enumerate(labels):
            series.append({"label": label, "stroke": PALETTE[i % len(PALETTE)], "width": 2,
                           "points": {"show": True, "size": 6}})
        data = tuple(np.zeros(1, np.float64) for _ in range(len(labels) + 1))
        return self.gui.add_uplot(
            data, series=tuple(series), title=f"Mean {METRIC_LABELS[metric]}", aspect=1.4,
            scales={"x": {"time": False}},
            axes=({"label": "blocked fraction"}, {"label": METRIC_LABELS[metric]}),
            order=order, visible=visible)

    def _wire(self) -> None:
        on = self.on
        on(self.btn_run, "Run experiment", lambda e: self.run(e.client), button=True)
        on(self.btn_cancel, "Cancel experiment", lambda e: self.cancel(e.client), button=True)
        on(self.btn_download, "Download CSV", lambda e: self.download(e.client), button=True)
        on(self.btn_use_map, "Use the viewer's map", lambda e: self.use_map(e.client),
           button=True)
        on(self.metric, "Plot metric", lambda e: self.refresh_plot(force=True))
        for h in (*self.curve_boxes.values(), *self.strategy_boxes.values(), self.iteration,
                  self.blocked_start, self.blocked_stop, self.blocked_step, self.runs):
            on(h, "Experiment", lambda e: self._update_estimate())

    # ---------------------------------------------------------------- reading the inputs
    @staticmethod
    def _int(handle, field: str, lo: int, hi: int | None = None) -> int:
        v = handle.value
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ExperimentError(f"{field}: {v!r} is not a number") from None
        if not math.isfinite(f) or f != int(f):
            raise ExperimentError(f"{field}: {v!r} is not a whole number")
        n = int(f)
        if n < lo or (hi is not None and n > hi):
            span = f"{lo}..{hi}" if hi is not None else f">= {lo}"
            raise ExperimentError(f"{field}: {n} is outside {span}")
        return n

    def spec(self) -> SweepSpec:
        """The sweep the inputs describe; ExperimentError naming the field if one is bad."""
        curves = tuple(n for n, h in self.curve_boxes.items() if h.value)
        if not curves:
            raise ExperimentError("curves: tick at least one curve")
        strategies = tuple(n for n, h in self.strategy_boxes.items() if h.value)
        if not strategies:
            raise ExperimentError("strategies: tick at least one strategy")
        k = self._int(self.iteration, "iteration", *ITERATIONS)
        three = [c for c in curves if CURVES[c].dim == 3]
        if three and k > MAX_3D_ITERATION:
            n = CURVES[three[0]].side(k) ** 3
            raise ExperimentError(
                f"iteration: {k} gives {three[0]} {n:,} voxels a map; this tab sweeps 3D "
                f"curves up to iteration {MAX_3D_ITERATION} "
                f"({CURVES[three[0]].side(MAX_3D_ITERATION) ** 3:,} voxels) to stay "
                "responsive; use sfc-viewer sweep for bigger ones")
        blocked = blocked_range(self.blocked_start.value, self.blocked_stop.value,
                                self.blocked_step.value)
        for f in blocked:
            if not 0.0 <= f < 1.0:
                raise ExperimentError(f"blocked: {f:g} must be in [0, 1)")
        try:
            clustering = float(self.clustering.value)
        except (TypeError, ValueError):
            raise ExperimentError(f"clustering: {self.clustering.value!r} is not a number"
                                  ) from None
        runs = self._int(self.runs, "runs per setting", 1, MAX_RUNS)
        seed = self._int(self.seed, "seed", 0)
        spec = SweepSpec(curves=curves, strategies=strategies, iterations=(k,),
                         blocked=blocked, clusterings=(clustering,), runs=runs, seed=seed)
        try:
            spec.validate()
        except ValueError as exc:
            raise ExperimentError(str(exc)) from None
        return spec

    def _update_estimate(self) -> None:
        try:
            spec = self.spec()
        except ValueError as exc:
            text = f"*{exc}*"
        else:
            n = total_runs(spec)
            text = (f"**{n:,} runs** ({len(spec.blocked)} densities × {spec.runs} maps × "
                    f"{len(spec.curves) * len(spec.strategies)} curve/strategy pairs)")
            if n > self.runner.max_runs:
                text += f": more than the {self.runner.max_runs} allowed"
        with self._lock:
            self.estimate_md.content = text

    # ---------------------------------------------------------------- actions
    def run(self, client=None) -> int:
        """Start the sweep the inputs describe; returns its number of runs."""
        self._update_estimate()
        spec = self.spec()
        with self._lock:
            before = (self._run_client, self._announce)
            self._run_client, self._announce = client, True
            self._plot_time = -math.inf
        try:
            return self.runner.start(spec)  # calls _on_change, which clears the plot
        except BaseException:
            with self._lock:
                self._run_client, self._announce = before
            raise

    def cancel(self, client=None) -> None:
        if not self.runner.cancel():
            raise ExperimentError("cancel: no experiment is running")
        self.notify(client, "Experiment", "cancelling after the current map", color="yellow",
                    error=False)

    def download(self, client) -> None:
        rows = self.runner.status().done
        if rows == 0:
            raise ExperimentError("download: there are no rows yet; press Run experiment")
        if client is None:
            raise ExperimentError("download: no client to send the file to")
        client.send_file_download("sweep.csv", self.runner.csv_bytes(), save_immediately=True)

    def use_map(self, client=None) -> None:
        if self.get_map_info is None:
            raise ExperimentError("map: the viewer's map is not available here")
        info = self.get_map_info()
        curve = _get(info, "curve")
        k = _get(info, "iteration")
        if curve not in self.curve_boxes:
            raise ExperimentError(f"curve: {curve!r} is not one of {', '.join(CURVES)}")
        if k is None or not ITERATIONS[0] <= int(k) <= ITERATIONS[1]:
            raise ExperimentError(f"iteration: the viewer's iteration {k} is outside "
                                  f"{ITERATIONS[0]}..{ITERATIONS[1]} of this tab")
        with self._lock:
            self.curve_boxes[curve].value = True
            self.iteration.value = int(k)
        self._update_estimate()

    def close(self, wait: float = 5.0) -> None:
        """Cancel any experiment and wait for its thread (for App.stop)."""
        self.runner.cancel()
        self.runner.join(wait)

    # ---------------------------------------------------------------- from the sweep thread
    def _on_change(self, status: ExperimentStatus) -> None:
        self._show_status(status)
        self.refresh_plot(force=not status.running)
        if status.finished:
            with self._lock:
                announce, client = self._announce, self._run_client
                self._announce = False
            if announce:
                self._announce_end(client, status)

    def _announce_end(self, client, status: ExperimentStatus) -> None:
        if status.error:
            self.notify(client, "Experiment", f"failed after {status.done} runs: "
                        f"{status.error}")
        elif status.cancelled:
            self.notify(client, "Experiment", f"cancelled: {status.done} of {status.total} "
                        "runs kept", color="yellow", error=False)
        else:
            extra = f", {status.errors} with errors" if status.errors else ""
            self.notify(client, "Experiment", f"{status.done} runs in "
                        f"{status.elapsed:.1f} s{extra}", color="green", error=False)

    def _show_status(self, status: ExperimentStatus) -> None:
        with self._lock:
            self.btn_run.disabled = status.running
            self.btn_cancel.visible = status.running
            self.progress.visible = status.running
            self.progress.value = float(np.clip(100.0 * status.fraction, 0.0, 100.0))
            self.btn_download.disabled = status.done == 0
            self.status_md.content = _status_text(status)

    def refresh_plot(self, force: bool = False) -> None:
        """Redraw the plot from the rows so far (at most PLOT_HZ unless ``force``)."""
        with self._lock:
            now = self.clock()
            if not force and now - self._plot_time < 1.0 / PLOT_HZ:
                return
            self._plot_time = now
            metric = self.metric.value
            xs, by_label = self.runner.series(metric)
            labels = tuple(by_label)
            if not labels or len(xs) == 0:
                self.uplot.visible = False
                return
            if labels != self._plot_labels:
                self._reset_plot(labels)
            ys = np.array([by_label[label] for label in labels], dtype=np.float64)
            # uPlot draws gaps for null, not NaN: plot the densities every line has (a
            # density lacks a line only where all of its runs failed).
            full = ~np.isnan(ys).any(axis=0)
            if not full.any():
                self.uplot.visible = False
                return
            xs_kept, ys = xs[full], ys[:, full]
            with self.server.atomic():
                self.uplot.title = f"Mean {METRIC_LABELS.get(metric, metric)}"
                self.uplot.axes = ({"label": "blocked fraction"},
                                   {"label": METRIC_LABELS.get(metric, metric)})
                self.uplot.data = (xs_kept, *ys)
                self.uplot.visible = True

    def _reset_plot(self, labels: tuple[str, ...]) -> None:
        """A fresh plot with one series per label, in the old plot's place (a uPlot's series
        and data must agree, so a new set of lines means a new plot)."""
        with self._lock:
            order = self.uplot.order
            with self.server.atomic():
                self.uplot.remove()
                # viser's private "entered" state of the tab, as in _build.
                active = getattr(self.tab, "_container_id_restore", None) is not None
                with contextlib.nullcontext() if active else self.tab:
                    self.uplot = self._new_uplot(labels, visible=False, order=order)
            self._plot_labels = labels


def _status_text(status: ExperimentStatus) -> str:
    if not status.running and not status.finished:
        return "*No experiment yet.*"
    head = f"{status.done:,} / {status.total:,} runs · {status.elapsed:.1f} s"
    if status.errors:
        head += f" · {status.errors} with errors"
    if status.running:
        return f"**running** · {head}"
    if status.error:
        return f"**failed** · {head}  \n`{status.error}`"
    if status.cancelled:
        return f"**cancelled** · {head}"
    return f"**done** · {head}"


def build_experiments_tab(server, tab, get_map_info: Callable[[], Any] | None = None, *,
                          runner: ExperimentRunner | None = None) -> ExperimentsPanel:
    """Fill ``tab`` (from ``tab_group.add_tab("Experiments")``) with the Experiments panel.
    ``get_map_info()`` may return anything with ``curve`` and ``iteration`` (e.g. the
    controller's ``snapshot``); it enables the "Use the viewer's curve and iteration"
    button."""
    return ExperimentsPanel(server, tab, get_map_info, runner=runner)

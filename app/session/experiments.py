"""A small paired sweep run in the background for the viewer's Experiments tab.

``ExperimentRunner`` runs ``sfc_core.experiments.sweep.run_sweep`` in process
(``workers=1``) on a daemon thread, keeps the rows as they arrive, and answers ``status()``,
``rows()``, ``csv_bytes()`` and ``series(metric)`` from any thread.  ``cancel()`` stops
between maps and keeps the rows already done.  A crash inside the thread becomes
``status().error``; nothing escapes it.
No viser here: the panel (``experiments_panel``) draws what this module reports.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sfc_core.experiments.sweep import COLUMNS, METRICS, SweepSpec, run_sweep, tasks
from sfc_core.experiments.sweep import parse_names as sweep_parse_names

log = logging.getLogger("sfc_viewer")

MAX_RUNS = 600  # runs (rows) per experiment: this runs in the viewer's own process
PLOT_METRICS = ("revisits", "moves", "length", "turns", "coverage")


class ExperimentError(ValueError):
    """A refused experiment; the message starts with the field it is about."""


class _Cancelled(Exception):
    """Raised from ``on_rows`` to stop ``run_sweep`` between two maps."""


@dataclass(frozen=True)
class ExperimentStatus:
    running: bool
    done: int  # runs (rows) finished so far
    total: int  # runs of the whole sweep
    error: str  # "" unless the sweep crashed
    elapsed: float  # seconds since start (frozen once finished)
    cancelled: bool = False
    errors: int = 0  # rows whose own ``error`` column is set (a failed run, not a crash)
    finished: bool = False  # started at least once and not running any more

    @property
    def fraction(self) -> float:
        return self.done / self.total if self.total else 0.0


def total_runs(spec: SweepSpec) -> int:
    return len(tasks(spec)) * len(spec.curves) * len(spec.combos())


def blocked_range(start: float, stop: float, step: float) -> tuple[float, ...]:
    """``start, start + step, ..., stop`` (stop included when on the grid of steps), as the
    CLI's ``start:stop:step``.  A step of 0 with start == stop gives one value."""
    vals = []
    for name, v in (("blocked start", start), ("blocked stop", stop), ("blocked step", step)):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ExperimentError(f"{name}: {v!r} is not a number") from None
        if not math.isfinite(f):
            raise ExperimentError(f"{name}: {v!r} is not a finite number")
        vals.append(f)
    start, stop, step = vals
    if stop < start:
        raise ExperimentError(f"blocked stop: {stop:g} is below the start {start:g}")
    if step < 0:
        raise ExperimentError(f"blocked step: {step:g} must be positive")
    if step == 0:
        if stop != start:
            raise ExperimentError("blocked step: must be positive when stop > start")
        return (round(start, 10),)
    n = int(math.floor((stop - start) / step + 1e-9))
    if n + 1 > MAX_RUNS:
        raise ExperimentError(f"blocked step: {step:g} gives {n + 1} densities; "
                              f"at most {MAX_RUNS} runs in all")
    return tuple(round(start + i * step, 10) for i in range(n + 1))


def parse_names(text: str, field: str, known) -> tuple[str, ...]:
    """``sfc_core.experiments.sweep.parse_names``, refused as an ExperimentError."""
    return sweep_parse_names(text, field, known, ExperimentError)


def series_label(row: dict, multi_iteration: bool, multi_clustering: bool) -> str:
    label = f"{row['curve']} / {row['strategy']}"
    if multi_iteration:
        label += f" k={row['iteration']}"
    if multi_clustering:
        label += f" c={row['clustering']:g}"
    return label


class ExperimentRunner:
    """One background sweep at a time.  Thread-safe; ``on_change(status)`` is called from the
    sweep thread after every map and once at the end (and from ``start`` at the start)."""

    def __init__(self, *, max_runs: int = MAX_RUNS,
                 on_change: Callable[[ExperimentStatus], None] | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.max_runs = max_runs
        self.on_change = on_change
        self.clock = clock
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self._spec: SweepSpec | None = None
        self._rows: list[dict] = []
        self._total = 0
        self._error = ""
        self._running = False
        self._cancelled = False
        self._t0 = 0.0
        self._t1: float | None = None
        self._generation = 0  # which start() the thread belongs to

    # ---------------------------------------------------------------- control
    def start(self, spec: SweepSpec) -> int:
        """Validate and start ``spec`` in the background; returns the number of runs.
        ``ExperimentError`` (a ValueError naming the field) if it is refused."""
        if not isinstance(spec, SweepSpec):
            raise ExperimentError(f"sweep: expected a SweepSpec, not {type(spec).__name__}")
        try:
            spec.validate()
        except ExperimentError:
            raise
        except ValueError as exc:
            raise ExperimentError(str(exc)) from None
        total = total_runs(spec)
        if total > self.max_runs:
            per = len(spec.curves) * len(spec.strategies)
            raise ExperimentError(
                f"runs: {total} runs ({len(spec.blocked)} densities x {len(spec.iterations)} "
                f"iterations x {len(spec.clusterings)} clusterings x {spec.runs} runs x {per} "
                f"curve/strategy pairs) is more than the {self.max_runs} the viewer runs; "
                "use fewer, or the command line: sfc-viewer sweep")
        with self._lock:
            if self._running:
                raise ExperimentError("run: an experiment is already running; cancel it first")
            self._generation += 1
            gen = self._generation
            self._cancel = cancel = threading.Event()
            self._spec = spec
            self._rows = []
            self._total = total
            self._error = ""
            self._running = True
            self._cancelled = False
            self._t0 = self.clock()
            self._t1 = None
            thread = threading.Thread(target=self._work, args=(spec, cancel, gen),
                                      name="sfc-experiment", daemon=True)
            self._thread = thread
        self._notify()
        thread.start()
        return total

    def cancel(self) -> bool:
        """Ask the sweep to stop after the map it is on; True if one was running."""
        with self._lock:
            running = self._running
            self._cancel.set()
        return running

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the sweep thread; True if none is running any more."""
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)
        return not self.status().running

    # ---------------------------------------------------------------- the thread
    def _work(self, spec: SweepSpec, cancel: threading.Event, gen: int) -> None:
        def on_rows(chunk: list[dict]) -> None:
            with self._lock:
                if gen == self._generation:
                    self._rows.extend(dict(r) for r in chunk)
            self._notify()
            if cancel.is_set():
                raise _Cancelled

        error = ""
        cancelled = False
        try:
            if cancel.is_set():
                raise _Cancelled
            run_sweep(spec, workers=1, on_rows=on_rows)
        except _Cancelled:
            cancelled = True
        except BaseException as exc:
            log.exception("experiment failed")
            error = f"{type(exc).__name__}: {exc}"
        finally:
            with self._lock:
                if gen == self._generation:
                    self._running = False
                    self._cancelled = cancelled
                    self._error = error
                    self._t1 = self.clock()
            self._notify()

    def _notify(self) -> None:
        cb = self.on_change
        if cb is None:
            return
        try:
            cb(self.status())
        except Exception:  # a broken listener never stops the sweep
            log.exception("experiment on_change failed")

    # ---------------------------------------------------------------- reading
    def status(self) -> ExperimentStatus:
        with self._lock:
            end = self._t1 if self._t1 is not None else self.clock()
            started = self._spec is not None
            return ExperimentStatus(
                running=self._running, done=len(self._rows), total=self._total,
                error=self._error, elapsed=max(0.0, end - self._t0) if started else 0.0,
                cancelled=self._cancelled,
                errors=sum(1 for r in self._rows if r.get("error")),
                finished=started and not self._running)

    @property
    def spec(self) -> SweepSpec | None:
        with self._lock:
            return self._spec

    def rows(self) -> list[dict]:
        """Copies of the rows so far, in sweep order (with the ``seconds`` column)."""
        with self._lock:
            return [dict(r) for r in self._rows]

    def csv_bytes(self) -> bytes:
        """The rows so far as the CLI writes them (``sfc_core.experiments.sweep.COLUMNS``)."""
        rows = self.rows()
        buf = io.StringIO(newline="")
        writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore",
                                lineterminator="\r\n")
        writer.writeheader()
        writer.writerows(rows)
        return buf.getvalue().encode("utf-8")

    def series(self, metric: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(xs, {label: means})``: the sorted blocked fractions seen so far, and per
        curve / strategy (plus iteration and clustering when the sweep has several) the mean
        of ``metric`` over the runs without error at each fraction; NaN where there is none.
        Labels are in sweep order."""
        if metric not in METRICS:
            raise ExperimentError(f"metric: {metric!r} is not one of {', '.join(METRICS)}")
        with self._lock:
            rows = list(self._rows)
            spec = self._spec
        multi_k = spec is not None and len(spec.iterations) > 1
        multi_c = spec is not None and len(spec.clusterings) > 1
        xs = sorted({float(r["blocked_fraction"]) for r in rows})
        col = {x: i for i, x in enumerate(xs)}
        values: dict[str, list[list[float]]] = {}
        for r in rows:
            label = series_label(r, multi_k, multi_c)
            cells = values.setdefault(label, [[] for _ in xs])
            if r.get("error") or r.get(metric) is None:
                continue
            cells[col[float(r["blocked_fraction"])]].append(float(r[metric]))
        out = {label: np.array([statistics.fmean(v) if v else np.nan for v in cells],
                               dtype=np.float64)
               for label, cells in values.items()}
        return np.array(xs, dtype=np.float64), out

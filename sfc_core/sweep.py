"""Paired sweeps over obstacle density, curves and strategies.

The paper claims the SFC strategy copes with sparse obstacles better than a lawnmower path, and
that it "can be optimised to reduce the total number of visits" (Sec. IV-B, VI).  A sweep
checks such claims on seeded random maps: every curve and every strategy runs on the *same*
map (the same blocked cells; the start cell of every curve in the sweep is kept free), so the
comparisons are paired.  One task is one map; it yields one row per curve and strategy.

Curves on another lattice (peano: 3^k) cannot share the 2^k maps; they run at the iteration
whose side is nearest, on maps of their own drawn from the same seed.
"""

from __future__ import annotations

import math
import os
import statistics
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from .curves import check_iteration, curve_cells, get_curve
from .grid import index_grid
from .metrics import Metrics, compute_metrics
from .obstacles import random_mask
from .planner import plan
from .runner import graph_for
from .strategies import strategy_code

METRICS = [f for f in Metrics.__dataclass_fields__]
COLUMNS = ["curve", "strategy", "iteration", "side", "cells", "blocked_fraction", "clustering",
           "run", "map_seed", "start", *METRICS, "error"]


@dataclass(frozen=True)
class SweepSpec:
    curves: tuple[str, ...]
    strategies: tuple[str, ...]
    iterations: tuple[int, ...]
    blocked: tuple[float, ...]  # fractions of the cells
    clusterings: tuple[float, ...] = (0.0,)
    runs: int = 10
    seed: int = 0

    def validate(self) -> None:
        """ValueError naming the option at fault."""
        for c in self.curves:
            get_curve(c)  # "curve: ..."
        for s in self.strategies:
            strategy_code(s)
        for k in self.iterations:
            for c in self.curves:
                check_iteration(c, _iteration_for(c, k))
        for f in self.blocked:
            if not 0.0 <= f < 1.0:
                raise ValueError(f"blocked: {f:g} must be in [0, 1)")
        for c in self.clusterings:
            if not 0.0 <= c < 1.0:
                raise ValueError(f"clustering: {c:g} must be in [0, 1)")
        if self.runs < 1:
            raise ValueError(f"runs: {self.runs} must be at least 1")
        if self.seed < 0:
            raise ValueError(f"seed: {self.seed} must be >= 0")
        if not (self.curves and self.strategies and self.iterations and self.blocked
                and self.clusterings):
            raise ValueError("sweep: every option needs at least one value")


@dataclass(frozen=True)
class MapTask:
    """One seeded map: the unit of work.  Yields a row per curve and strategy."""

    index: int
    iteration: int
    blocked_fraction: float
    clustering: float
    run: int
    map_seed: int
    curves: tuple[str, ...]
    strategies: tuple[str, ...]


def _iteration_for(curve: str, iteration: int) -> int:
    """The curve's iteration whose grid side is nearest 2**iteration."""
    c = get_curve(curve)
    if c.base == 2:
        return iteration
    k = round(math.log(2**iteration, c.base))
    return max(c.min_iteration, min(c.max_iteration, k))


def tasks(spec: SweepSpec) -> list[MapTask]:
    out = []
    for k in spec.iterations:
        for fi, frac in enumerate(spec.blocked):
            for ci, clus in enumerate(spec.clusterings):
                for run in range(spec.runs):
                    seq = np.random.SeedSequence([spec.seed, k, fi, ci, run])
                    out.append(MapTask(len(out), k, frac, clus, run,
                                       int(seq.generate_state(1)[0]), spec.curves,
                                       spec.strategies))
    return out


def _shared_masks(task: MapTask) -> dict[str, np.ndarray]:
    """One blocked-cell map per lattice, as a waypoint mask for each curve."""
    by_side: dict[int, list[str]] = {}
    for c in task.curves:
        by_side.setdefault(get_curve(c).side(_iteration_for(c, task.iteration)), []).append(c)
    masks = {}
    for side, curves in by_side.items():
        grids = {c: index_grid(curve_cells(c, _iteration_for(c, task.iteration))) for c in curves}
        first = curves[0]
        cells = curve_cells(first, _iteration_for(first, task.iteration))
        starts_xy = {tuple(map(int, np.argwhere(g == 0)[0][::-1])) for g in grids.values()}
        keep = [int(grids[first][y, x]) for x, y in starts_xy]
        drawn = random_mask(len(cells), fraction=task.blocked_fraction,
                            clustering=task.clustering, seed=task.map_seed, start=keep,
                            cells=cells)
        yx = np.zeros((side, side), dtype=bool)
        yx[cells[:, 1], cells[:, 0]] = drawn
        for c, grid in grids.items():
            mask = np.zeros(side * side, dtype=bool)
            mask[grid.ravel()] = yx.ravel()
            masks[c] = mask
    return masks


def _run_one(curve: str, strategy: str, iteration: int, blocked: np.ndarray) -> Metrics:
    planner = plan(graph_for(curve, iteration), blocked, 0, strategy)
    return compute_metrics(planner, reachable=planner.graph.reachable_count(0, blocked))


def run_task(task: MapTask) -> list[dict]:
    """Every row of one map.  A failure is caught per row and reported in ``error``, so one
    bad map never stops a sweep."""
    rows = []
    map_error = ""
    try:
        masks = _shared_masks(task)
    except Exception as exc:  # noqa: BLE001 - reported in the rows
        masks, map_error = {}, f"map: {type(exc).__name__}: {exc}"
    for curve in task.curves:
        k = _iteration_for(curve, task.iteration)
        side = get_curve(curve).side(k)
        for strategy in task.strategies:
            row = {"curve": curve, "strategy": strategy, "iteration": k, "side": side,
                   "cells": side * side, "blocked_fraction": task.blocked_fraction,
                   "clustering": task.clustering, "run": task.run,
                   "map_seed": task.map_seed, "start": 0, "error": ""}
            try:
                if curve not in masks:
                    raise RuntimeError(map_error)
                row.update(_run_one(curve, strategy, k, masks[curve]).as_dict())
            except Exception as exc:  # noqa: BLE001 - reported in the row
                row["error"] = f"{type(exc).__name__}: {exc}"
            rows.append(row)
    return rows


def crash_rows(task: MapTask, reason: str) -> list[dict]:
    return [{"curve": c, "strategy": s, "iteration": _iteration_for(c, task.iteration),
             "blocked_fraction": task.blocked_fraction, "clustering": task.clustering,
             "run": task.run, "map_seed": task.map_seed, "error": reason}
            for c in task.curves for s in task.strategies]


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops between maps and keeps the rows."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(todo: Sequence[MapTask], workers: int | None = None) -> Iterator[list[dict]]:
    """Rows per task, in task order, from a process pool (``workers`` = 1: in process).

    If a worker process dies, the map it was on is retried alone; if it dies again, that
    map's rows say so and the sweep goes on with a fresh pool."""
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        yield from map(run_task, todo)
        return
    pending = list(todo)
    while pending:
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
        try:
            futures = [pool.submit(run_task, t) for t in pending]
            for i, fut in enumerate(futures):
                try:
                    rows = fut.result()
                except BrokenProcessPool:
                    yield _retry_alone(pending[i])
                    pending = pending[i + 1:]
                    break
                yield rows
            else:
                pending = []
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


def _retry_alone(task: MapTask) -> list[dict]:
    with ProcessPoolExecutor(max_workers=1, initializer=_ignore_sigint) as pool:
        try:
            return pool.submit(run_task, task).result()
        except BrokenProcessPool:
            return crash_rows(task, "worker crashed on this map (twice)")


def run_dask(todo: Sequence[MapTask], scheduler: str) -> Iterator[list[dict]]:
    """Rows per task, in task order, from a Dask cluster (the optional ``[dask]`` extra)."""
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("scheduler: dask is not installed; pip install 'sfc-viewer[dask]'")
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"scheduler: cannot reach {scheduler}: {exc}") from None
    try:
        futures = client.map(run_task, list(todo), pure=False)
        for task, fut in zip(todo, futures):
            try:
                yield fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker, reported in the rows
                yield crash_rows(task, f"dask: {type(exc).__name__}: {exc}")
    finally:
        client.close()


# --------------------------------------------------------------------------- summaries

_T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t975(df: int) -> float:
    """Student's t quantile for a two-sided 95 % interval (normal beyond 30 df)."""
    return _T975[df - 1] if df <= 30 else statistics.NormalDist().inv_cdf(0.975)


GROUP = ("curve", "strategy", "iteration", "blocked_fraction", "clustering")


def summarise(rows: Iterable[dict], metrics: Sequence[str] = METRICS) -> list[dict]:
    """Mean, standard deviation and 95 % interval of every metric per group; error rows are
    counted, not averaged."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[g] for g in GROUP), []).append(r)
    out = []
    for key, members in groups.items():
        ok = [r for r in members if not r.get("error")]
        entry = dict(zip(GROUP, key)) | {"runs": len(ok), "errors": len(members) - len(ok)}
        for m in metrics:
            vals = [float(r[m]) for r in ok]
            if not vals:
                continue
            mean = statistics.fmean(vals)
            sd = statistics.stdev(vals) if len(vals) > 1 else 0.0
            half = t975(len(vals) - 1) * sd / math.sqrt(len(vals)) if len(vals) > 1 else 0.0
            entry[m] = {"mean": mean, "sd": sd, "ci95": [mean - half, mean + half]}
        out.append(entry)
    return out


def run_sweep(spec: SweepSpec, *, workers: int | None = None, scheduler: str | None = None,
              on_rows: Callable[[list[dict]], None] | None = None) -> list[dict]:
    """Run a whole sweep and return its rows (also handed to ``on_rows`` per map)."""
    spec.validate()
    todo = tasks(spec)
    source = run_dask(todo, scheduler) if scheduler else run_local(todo, workers)
    rows: list[dict] = []
    for chunk in source:
        rows.extend(chunk)
        if on_rows:
            on_rows(chunk)
    return rows

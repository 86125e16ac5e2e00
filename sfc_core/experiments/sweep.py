"""Paired sweeps over obstacle density, curves and strategies.

The paper claims the SFC strategy copes with sparse obstacles better than a lawnmower path, and
that it "can be optimised to reduce the total number of visits" (Sec. IV-B, VI).  A sweep
checks such claims on seeded random maps: every curve and every strategy runs on the *same*
map (the same blocked cells; the start cell of every curve in the sweep is kept free), so the
comparisons are paired.  One task is one map; it yields one row per curve and strategy.

Curves on another lattice (peano: 3^k) cannot share the 2^k maps; they run at the iteration
whose side is nearest, on maps of their own drawn from the same seed.  So do 3D curves
(hilbert3d, ...): they share one voxel map per iteration among themselves, paired the same
way, drawn from the same seed as the 2D map of that iteration but not the same cells.
"""

from __future__ import annotations

import contextlib
import math
import os
import statistics
from collections import deque
from collections.abc import Callable, Generator, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..curves import check_iteration, curve_cells, get_curve
from ..grid import graph_for, index_grid
from ..layout import nearest_iteration
from ..map import random_mask
from ..metrics import Metrics, TeamMetrics, compute_metrics, compute_team_metrics
from ..strategies import strategy_code

METRICS = [f for f in Metrics.__dataclass_fields__]
TEAM_METRICS = [f for f in TeamMetrics.__dataclass_fields__ if f not in METRICS and f != "agents"]
SPLITS = ("balanced", "equal")  # sfc_core.planner.split.SPLITS
MAX_AGENTS = 64

# Limits, checked before anything is allocated (docs/security.md).  A task costs
# about 0.2 ms to seed and a row about 1 KB held for the summary.
MAX_VALUES = 1000  # values of one option (--blocked 0:0.5:1e-12 would be 5e11)
MAX_MAPS = 100_000  # maps (tasks) in one sweep; also the largest --runs
MAX_ROWS = 500_000  # rows: maps x curves x strategies
MAX_ITERATION = 10  # of the 2^k lattice; other lattices run at the nearest side
MAX_WORKERS = max(64, os.cpu_count() or 1)  # local processes; never more than there are maps
COLUMNS = ["curve", "strategy", "agents", "split", "iteration", "side", "cells",
           "blocked_fraction", "clustering", "run", "map_seed", "start", *METRICS,
           *TEAM_METRICS, "error"]


def parse_names(text: str, field: str, known: Iterable[str],
                error: type[ValueError] = ValueError) -> tuple[str, ...]:
    """``"hilbert, boustrophedon"`` -> the names in order, each checked against ``known``,
    a repeat dropped (it would only run the same rows twice), at least one; else ``error``
    naming ``field`` (the CLI's ``--curve``, the viewer's ``curves``)."""
    known = list(known)
    names: list[str] = []
    for v in str(text).split(","):
        v = v.strip()
        if not v:
            continue
        if v not in known:
            raise error(f"{field}: {v!r} is not one of {', '.join(known)}")
        if v not in names:
            names.append(v)
    if not names:
        raise error(f"{field}: choose at least one")
    return tuple(names)


@dataclass(frozen=True)
class SweepSpec:
    curves: tuple[str, ...]
    strategies: tuple[str, ...]
    iterations: tuple[int, ...]
    blocked: tuple[float, ...]  # fractions of the cells
    clusterings: tuple[float, ...] = (0.0,)
    runs: int = 10
    seed: int = 0
    agents: tuple[int, ...] = (1,)  # K, an axis (issue 11); several run the paper's rule only
    splits: tuple[str, ...] = ("balanced",)  # how K > 1 agents cut the curve
    map_kind: str = "random"  # or a generator's kind (map.generate): the map under the clutter

    def combos(self) -> list[tuple[str, int, str]]:
        """(strategy, agents, split) of every row of one map and curve: one agent runs each
        strategy (its split is ""); several agents run the paper's rule, once per split."""
        out = []
        for strategy in self.strategies:
            for k in self.agents:
                if k == 1:
                    out.append((strategy, 1, ""))
                elif strategy == "paper":
                    out += [(strategy, k, sp) for sp in self.splits]
        return out

    def validate(self) -> None:
        """ValueError naming the option at fault; the sizes first, before any work."""
        if self.runs > MAX_MAPS:
            raise ValueError(f"runs: {self.runs:,} is over the limit of {MAX_MAPS:,} maps "
                             "in one sweep")
        for name in ("curves", "strategies", "iterations", "blocked", "clusterings", "agents",
                     "splits"):
            if len(getattr(self, name)) > MAX_VALUES:
                option = {"curves": "curve", "strategies": "strategy", "iterations":
                          "iteration", "clusterings": "clustering",
                          "splits": "split"}.get(name, name)
                raise ValueError(f"{option}: {len(getattr(self, name)):,} values, over the "
                                 f"limit of {MAX_VALUES:,}")
        maps = len(self.iterations) * len(self.blocked) * len(self.clusterings) * self.runs
        if maps > MAX_MAPS:
            raise ValueError(f"sweep: {maps:,} maps (iterations x blocked x clustering x "
                             f"runs) is over the limit of {MAX_MAPS:,}; split it, e.g. by "
                             "--seed")
        for k in self.agents:
            if not 1 <= k <= MAX_AGENTS:
                raise ValueError(f"agents: {k} is outside 1..{MAX_AGENTS}")
        for sp in self.splits:
            if sp not in SPLITS:
                raise ValueError(f"split: {sp!r} is not one of {', '.join(SPLITS)}")
        if any(k > 1 for k in self.agents) and "paper" not in self.strategies:
            raise ValueError("agents: several agents run the paper's rule only; add "
                             "--strategy paper or use --agents 1")
        rows = maps * len(self.curves) * len(self.combos())
        if rows > MAX_ROWS:
            raise ValueError(f"sweep: {rows:,} runs (maps x curves x strategies x agents x "
                             f"splits) is over the limit of {MAX_ROWS:,}; split it, e.g. by "
                             "--seed")
        for c in self.curves:
            get_curve(c)  # "curve: ..."
        for s in self.strategies:
            strategy_code(s)
        for k in self.iterations:
            if not 1 <= k <= MAX_ITERATION:  # the 2^k lattice every curve is matched to
                raise ValueError(f"iteration: {k} is outside 1..{MAX_ITERATION}")
            for c in self.curves:
                if get_curve(c).dim == 3:  # the same 2^k side, or none: no nearest in 3D
                    check_iteration(c, k)
                check_iteration(c, _iteration_for(c, k))
        for f in self.blocked:
            if not 0.0 <= f < 1.0:
                raise ValueError(f"blocked: {f:g} must be in [0, 1)")
        for cl in self.clusterings:
            if not 0.0 <= cl < 1.0:
                raise ValueError(f"clustering: {cl:g} must be in [0, 1)")
        if self.runs < 1:
            raise ValueError(f"runs: {self.runs} must be at least 1")
        if self.seed < 0:
            raise ValueError(f"seed: {self.seed} must be >= 0")
        if self.map_kind != "random":
            from ..map.generate import KINDS

            if self.map_kind not in KINDS:
                raise ValueError(f"map_kind: {self.map_kind!r} is not one of random, "
                                 f"{', '.join(KINDS)}")
            three = [c for c in self.curves if get_curve(c).dim == 3]
            if three:
                raise ValueError(f"map_kind: a {self.map_kind} is a 2D map; {three[0]!r} is 3D")
            if min(self.iterations, default=2) < 2:
                raise ValueError(f"map_kind: a {self.map_kind} needs iteration 2 or more")
        if not (self.curves and self.strategies and self.iterations and self.blocked
                and self.clusterings and self.agents and self.splits):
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
    combos: tuple[tuple[str, int, str], ...] = ()  # (strategy, agents, split); () : K = 1
    map_kind: str = "random"  # SweepSpec.map_kind: a generated map seeded by map_seed


def _iteration_for(curve: str, iteration: int) -> int:
    """The curve's iteration whose grid side is nearest 2**iteration (``validate`` keeps
    ``iteration`` within 1..MAX_ITERATION first, so the side is a small int)."""
    return nearest_iteration(curve, 2**iteration)


def tasks(spec: SweepSpec) -> list[MapTask]:
    out: list[MapTask] = []
    for k in spec.iterations:
        for fi, frac in enumerate(spec.blocked):
            for ci, clus in enumerate(spec.clusterings):
                for run in range(spec.runs):
                    seq = np.random.SeedSequence([spec.seed, k, fi, ci, run])
                    out.append(MapTask(len(out), k, frac, clus, run,
                                       int(seq.generate_state(1)[0]), spec.curves,
                                       spec.strategies, tuple(spec.combos()),
                                       spec.map_kind))
    return out


def _shared_masks(task: MapTask) -> dict[str, np.ndarray]:
    """One blocked-cell map per lattice (its dimension and side), as a waypoint mask for each
    curve."""
    by_lattice: dict[tuple[int, int], list[str]] = {}
    for c in task.curves:
        curve = get_curve(c)
        key = (curve.dim, curve.side(_iteration_for(c, task.iteration)))
        by_lattice.setdefault(key, []).append(c)
    masks = {}
    for curves in by_lattice.values():
        # grid[y, x] (or [z, y, x]) = waypoint: index by the cells' columns reversed
        grids = {c: index_grid(curve_cells(c, _iteration_for(c, task.iteration))) for c in curves}
        first = curves[0]
        cells = curve_cells(first, _iteration_for(first, task.iteration))
        starts = {tuple(map(int, np.argwhere(g == 0)[0])) for g in grids.values()}
        keep = [int(grids[first][at]) for at in starts]
        drawn = random_mask(len(cells), fraction=task.blocked_fraction,
                            clustering=task.clustering, seed=task.map_seed, start=keep,
                            cells=cells)
        dense = np.zeros(grids[first].shape, dtype=bool)
        dense[tuple(cells[:, j] for j in range(cells.shape[1] - 1, -1, -1))] = drawn
        if task.map_kind != "random":  # clutter on a seeded maze; the starts stay free
            from ..map.generate import generate_grid

            dense |= generate_grid(task.map_kind, len(dense), task.map_seed % (1 << 62))
            for at in starts:
                dense[at] = False
        for c, grid in grids.items():
            mask = np.zeros(grid.size, dtype=bool)
            mask[grid.ravel()] = dense.ravel()
            masks[c] = mask
    return masks


def _run_one(curve: str, strategy: str, iteration: int, blocked: np.ndarray) -> Metrics:
    """One run as ``sfc-viewer run`` makes it (``sfc_core.run``): the graph from the disk
    cache, the log reserved, the ground truth from the BFS, the metrics in one pass."""
    from ..run import plan_reserved

    planner = plan_reserved(graph_for(curve, iteration), blocked, 0, strategy)
    return compute_metrics(planner, reachable=planner.graph.reachable_count(0, blocked))


def _one_agent(metrics: Metrics) -> dict:
    """A single agent's row in the team's columns: it is its own makespan and speed-up."""
    return {"makespan": metrics.moves, "total_moves": metrics.moves, "overlap": 0, "waits": 0,
            "speedup": 1.0}


def _run_team(curve: str, iteration: int, blocked: np.ndarray, k: int, split: str,
              single_moves: int) -> TeamMetrics:
    """K agents from the split's default starts (agent 0 at waypoint 0, the sweep's start)."""
    from ..planner.agents import plan_agents
    from ..planner.split import split_curve

    graph = graph_for(curve, iteration)
    cut = split_curve(graph, blocked, k, split, start=0)
    return compute_team_metrics(plan_agents(graph, blocked, cut.starts.tolist(), cut.segments),
                                single_moves)


def _task_combos(task: MapTask) -> tuple[tuple[str, int, str], ...]:
    return task.combos or tuple((s, 1, "") for s in task.strategies)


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
        single: int | None = None  # the paper's one-agent moves: the speed-up's numerator
        for strategy, agents, split in _task_combos(task):
            row = {"curve": curve, "strategy": strategy, "agents": agents, "split": split,
                   "iteration": k, "side": side,
                   "cells": side ** get_curve(curve).dim, "blocked_fraction": task.blocked_fraction,
                   "clustering": task.clustering, "run": task.run,
                   "map_seed": task.map_seed, "start": 0, "error": ""}
            try:
                if curve not in masks:
                    raise RuntimeError(map_error)
                if agents == 1:
                    m = _run_one(curve, strategy, k, masks[curve])
                    single = m.moves if strategy == "paper" else single
                    row.update(m.as_dict(), **_one_agent(m))
                else:
                    if single is None:
                        single = _run_one(curve, "paper", k, masks[curve]).moves
                    row.update(_run_team(curve, k, masks[curve], agents, split,
                                         single).as_dict())
            except Exception as exc:  # noqa: BLE001 - reported in the row
                row["error"] = f"{type(exc).__name__}: {exc}"
            rows.append(row)
    return rows


def crash_rows(task: MapTask, reason: str) -> list[dict]:
    return [{"curve": c, "strategy": s, "agents": a, "split": sp,
             "iteration": _iteration_for(c, task.iteration),
             "blocked_fraction": task.blocked_fraction, "clustering": task.clustering,
             "run": task.run, "map_seed": task.map_seed, "error": reason}
            for c in task.curves for s, a, sp in _task_combos(task)]


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops between maps and keeps the rows."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(todo: Sequence[Any], workers: int | None = None, *,
              work: Callable[[Any], Any] | None = None,
              crashed: Callable[[Any, str], Any] | None = None) -> Generator[Any, None, None]:
    """Rows per task, in task order, from a process pool (``workers`` = 1: in process; never
    more processes than tasks).  ``work`` makes a task's result (a map's rows by default;
    ``sfc-viewer check`` passes its own, a picklable module-level function) and
    ``crashed(task, reason)`` stands in for it when its worker dies twice.

    Only a few tasks per worker are queued ahead, and when the caller stops early (Ctrl-C,
    a full disk) the workers are terminated: nothing keeps running after the sweep ends.
    If a worker process dies, the map it was on is retried alone; if it dies again, that
    map's rows say so and the sweep goes on with a fresh pool."""
    fn = work or run_task  # looked up now: tests replace the module's run_task
    lost = crashed or crash_rows
    workers = min(workers or os.cpu_count() or 1, max(len(todo), 1))
    if workers == 1:
        yield from map(fn, todo)
        return
    ahead = 4 * workers
    done = 0
    while done < len(todo):
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
        finished = False
        try:
            window: deque = deque()
            queued = done
            while done < len(todo):
                while queued < len(todo) and len(window) < ahead:
                    window.append(pool.submit(fn, todo[queued]))
                    queued += 1
                try:
                    rows = window.popleft().result()
                except BrokenProcessPool:
                    break
                done += 1
                yield rows
            else:
                finished = True
        finally:
            _stop(pool, terminate=not finished)
        if not finished:  # the pool broke on todo[done]
            yield _retry_alone(todo[done], fn, lost)
            done += 1


def _stop(pool: ProcessPoolExecutor, *, terminate: bool) -> None:
    """Shut the pool down; with ``terminate``, kill its workers rather than let them finish
    the maps they hold (seconds to minutes of CPU nobody will read)."""
    procs = list((getattr(pool, "_processes", None) or {}).values()) if terminate else []
    for p in procs:
        if p.is_alive():
            p.terminate()
    # Waiting is quick once they are killed, and it must be done: the pool's manager thread
    # reaps the workers too, and a join racing it can return with the worker unreaped.
    pool.shutdown(wait=True, cancel_futures=True)
    for p in procs:
        p.join(timeout=5)


def _retry_alone(task: Any, work: Callable[[Any], Any],
                 crashed: Callable[[Any, str], Any]) -> Any:
    with ProcessPoolExecutor(max_workers=1, initializer=_ignore_sigint) as pool:
        try:
            return pool.submit(work, task).result()
        except BrokenProcessPool:
            return crashed(task, "worker crashed on this map (twice)")


def check_scheduler(address: str) -> None:
    """``scheme://host:port`` (tcp, tls, ws, wss, ucx), or ValueError naming the option."""
    from urllib.parse import urlsplit

    try:
        parts = urlsplit(address)
        port = parts.port
    except ValueError:
        port = None
        parts = None
    if (parts is None or parts.scheme not in ("tcp", "tls", "ws", "wss", "ucx")
            or not parts.hostname or port is None or parts.path not in ("", "/")):
        raise ValueError(f"scheduler: {address!r} is not a Dask scheduler address; "
                         "expected tcp://HOST:PORT")


def run_dask(todo: Sequence[Any], scheduler: str, *, work: Callable[[Any], Any] | None = None,
             crashed: Callable[[Any, str], Any] | None = None) -> Generator[Any, None, None]:
    """Rows per task, in task order, from a Dask cluster (the optional ``[dask]`` extra);
    ``work`` and ``crashed`` as for ``run_local``."""
    fn = work or run_task
    lost = crashed or crash_rows
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(
            "scheduler: dask is not installed; pip install 'sfc-viewer[dask]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"scheduler: cannot reach {scheduler}: {exc}") from None
    try:
        futures = client.map(fn, list(todo), pure=False)
        for task, fut in zip(todo, futures):
            try:
                yield fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker, reported in the rows
                yield lost(task, f"dask: {type(exc).__name__}: {exc}")
    finally:
        client.close()


# --------------------------------------------------------------------------- summaries

_T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t975(df: int) -> float:
    """Student's t quantile for a two-sided 95 % interval (normal beyond 30 df)."""
    return _T975[df - 1] if df <= 30 else statistics.NormalDist().inv_cdf(0.975)


GROUP = ("curve", "strategy", "agents", "split", "iteration", "blocked_fraction", "clustering")


def summarise(rows: Iterable[dict], metrics: Sequence[str] = (*METRICS, *TEAM_METRICS)
              ) -> list[dict]:
    """Mean, standard deviation and 95 % interval of every metric per group; error rows are
    counted, not averaged."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(g, 1 if g == "agents" else "") for g in GROUP),
                          []).append(r)
    out = []
    for key, members in groups.items():
        ok = [r for r in members if not r.get("error")]
        entry = dict(zip(GROUP, key)) | {"runs": len(ok), "errors": len(members) - len(ok)}
        for m in metrics:
            vals = [float(r[m]) for r in ok if r.get(m, "") != ""]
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
    if scheduler:
        check_scheduler(scheduler)
    todo = tasks(spec)
    source = run_dask(todo, scheduler) if scheduler else run_local(todo, workers)
    rows: list[dict] = []
    with contextlib.closing(source):  # stops the workers at once if on_rows raises
        for chunk in source:
            rows.extend(chunk)
            if on_rows:
                on_rows(chunk)
    return rows

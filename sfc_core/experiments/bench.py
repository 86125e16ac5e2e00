"""Benchmarks for ``sfc-viewer bench``: curve generation and full planner runs.

Speed is measured here, never asserted in tests.  Each figure is the best of ``repeat`` runs,
after one warm-up run that pays numba's compile (or cache load)."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from functools import partial
from typing import TypeVar, cast

import numpy as np

from ..curves import check_iteration, get_curve
from ..grid import lattice_graph
from ..planner import plan


T = TypeVar("T")


def _best(fn: Callable[[], T], repeat: int) -> tuple[float, T]:
    best, out = float("inf"), cast(T, None)  # repeat >= 1: out is fn()'s
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def significant(seconds: float, digits: int = 4) -> float:
    """A timing kept to ``digits`` significant figures: rounding to decimals keeps two of 48 us."""
    return float(f"{seconds:.{digits}g}")


def machine() -> str:
    model = platform.processor() or "cpu"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if "model name" in line)
    except (OSError, StopIteration):
        pass
    return (f"{model}, {os.cpu_count()} cores, {platform.machine()}, "
            f"python {platform.python_version()}")


def run_bench(iterations: list[int], fractions: list[float], repeat: int = 3,
              curve: str = "hilbert") -> dict:
    c = get_curve(curve)
    for k in iterations:  # before any allocation: peano's 3^k grows faster than 2^k
        check_iteration(curve, k)
    warm = c.build(c.min_iteration + 1)
    plan(lattice_graph(warm), np.zeros(len(warm), bool))  # warm-up: numba compile / cache
    rows = []
    for k in iterations:
        curve_s, cells = _best(partial(c.build, k), repeat)
        graph_s, graph = _best(partial(lattice_graph, cells), 1)
        for frac in fractions:
            blocked = np.random.default_rng(1).random(graph.n) < frac
            blocked[0] = False
            seconds, run = _best(partial(plan, graph, blocked), repeat)
            rows.append({
                "curve": curve,
                "iteration": k,
                "cells": graph.n,
                "blocked_fraction": frac,
                "curve_seconds": round(curve_s, 5),
                "graph_seconds": round(graph_s, 5),
                "plan_seconds": round(seconds, 5),
                "ns_per_waypoint": round(seconds / graph.n * 1e9, 1),
                "moves": run.moves,
                "events": len(run.log),
            })
    return {
        "machine": machine(),
        "rows": rows,
        "mosaic": _mosaic_bench(max(iterations), repeat),
    }


def _mosaic_bench(k: int, repeat: int) -> dict:
    """A mosaic of one iteration-k quadrant and three iteration-3 ones against that quadrant
    alone, 30 % random obstacles, the same cells blocked in the quadrant."""
    from ..mosaic import Region, build_mosaic

    m = build_mosaic([Region((0, 0, .5, .5), k), Region((0, .5, .5, 1), 3),
                      Region((.5, .5, 1, 1), 3), Region((.5, 0, 1, .5), 3)])
    blocked = np.random.default_rng(1).random(m.graph.n) < 0.3
    blocked[0] = False
    quadrant = lattice_graph(get_curve("hilbert").build(k))
    from ..planner import plan_handover

    # Interleaved, so a slow spell of the machine weighs on both alike; the best of each.
    mosaic_s = alone_s = float("inf")
    for _ in range(repeat):
        mosaic_s = min(mosaic_s, _best(lambda: plan(m.graph, blocked), 1)[0])
        alone_s = min(alone_s, _best(lambda: plan(quadrant, blocked[: quadrant.n]), 1)[0])
    handover_s, run = _best(lambda: plan_handover(m, blocked), repeat)
    return {"quadrant_iteration": k, "cells": m.graph.n, "mosaic_seconds": round(mosaic_s, 5),
            "quadrant_alone_seconds": round(alone_s, 5), "ratio": round(mosaic_s / alone_s, 3),
            "handover_seconds": round(handover_s, 5), "handover_moves": run.moves,
            "handovers": len(run.handovers)}

"""Benchmarks for ``sfc-viewer bench``: curve generation and full planner runs.

Speed is measured here, never asserted in tests.  Each figure is the best of ``repeat`` runs,
after one warm-up run that pays numba's compile (or cache load)."""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from .curves import get_curve
from .grid import lattice_graph
from .planner import plan


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _machine() -> str:
    model = platform.processor() or "cpu"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if "model name" in line)
    except (OSError, StopIteration):
        pass
    return f"{model}, {os.cpu_count()} cores, {platform.machine()}, python {platform.python_version()}"


def run_bench(iterations: list[int], fractions: list[float], repeat: int = 3,
              curve: str = "hilbert") -> dict:
    c = get_curve(curve)
    plan(lattice_graph(c.build(2)), np.zeros(16, bool))  # warm-up: numba compile / cache
    rows = []
    for k in iterations:
        curve_s, cells = _best(lambda: c.build(k), repeat)
        graph_s, graph = _best(lambda: lattice_graph(cells), 1)
        for frac in fractions:
            blocked = np.random.default_rng(1).random(graph.n) < frac
            blocked[0] = False
            seconds, run = _best(lambda: plan(graph, blocked), repeat)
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
        "machine": _machine(),
        "rows": rows,
    }

"""``sfc-viewer bench --floor``: the planner against the machine's floor on the same grid.

The floor is one compiled breadth-first search from the start that reaches every free cell
once, over the planner's own CSR of neighbours (in curve order).  It does less than the
planner, which must also keep the frontier A(V, G) - O, find routes through V and log each
event (Wakode & Sinha, Algorithm 1), so it is a floor and not a target.  Both are timed in
the same process, interleaved round by round so that a slow spell of the shared machine
weighs on both alike, and each figure is the best of its rounds, in wall seconds and in the
thread's CPU seconds (``time.thread_time``), which a loaded machine disturbs less.  The
planner's wall figure is its own seconds inside the compiled loop (``planner.seconds``, what
``run --json`` reports), with the event log reserved for the whole run first, as ``sfc-viewer
run`` does."""

from __future__ import annotations

import math
import os
import time

import numba as nb
import numpy as np

from ..curves import check_iteration, get_curve
from ..grid import graph_for
from ..planner import OnlineEvasionPlanner
from ..run import EVENTS_PER_CELL, plan_reserved
from .bench import machine


@nb.njit(cache=True)
def floor_bfs(ptr, idx, blocked, start, seen, queue):
    """Every free cell connected to ``start`` through free cells, each reached once; returns
    how many.  ``seen`` (uint8, zeroed) and ``queue`` are the caller's, so the timed part
    allocates nothing."""
    seen[start] = 1
    queue[0] = start
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            if not blocked[w] and seen[w] == 0:
                seen[w] = 1
                queue[tail] = w
                tail += 1
    return tail


def _floor_seconds(graph, blocked: np.ndarray, start: int) -> tuple[float, float, int]:
    """(wall, this thread's CPU) seconds of one floor BFS, and the cells it reached."""
    seen = np.zeros(graph.n, np.uint8)
    queue = np.empty(graph.n, np.int32)
    c0, t0 = time.thread_time(), time.perf_counter()
    got = floor_bfs(graph.nbr_ptr, graph.nbr_idx, blocked, start, seen, queue)
    return time.perf_counter() - t0, time.thread_time() - c0, int(got)


def _plan_seconds(graph, blocked: np.ndarray, start: int, strategy: str):
    """(the planner's own wall seconds, this thread's CPU seconds of its run, the planner),
    the event log reserved for the whole run first, as ``plan_reserved`` does."""
    planner = OnlineEvasionPlanner(graph, blocked, start, strategy)
    planner.log.reserve(EVENTS_PER_CELL * graph.n)
    c0 = time.thread_time()
    planner.run_to_end()
    return planner.seconds, time.thread_time() - c0, planner


def random_blocked(n: int, fraction: float, start: int = 0, seed: int = 1) -> np.ndarray:
    """The bench's map: each cell blocked with probability ``fraction`` (seeded), the start
    kept free (as ``sfc-viewer bench``'s rows)."""
    blocked = np.random.default_rng(seed).random(n) < fraction
    blocked[start] = False
    return blocked


def floor_row(curve: str, iteration: int, fraction: float, strategy: str = "paper",
              repeat: int = 3) -> dict:
    """One row: the planner and the floor on one map, best of ``repeat`` interleaved rounds."""
    check_iteration(curve, iteration)
    graph = graph_for(curve, iteration)
    blocked = random_blocked(graph.n, fraction)
    _floor_seconds(graph, blocked, 0)  # warm-up: numba's compile or cache load
    small = graph_for(curve, get_curve(curve).min_iteration + 1)
    plan_reserved(small, random_blocked(small.n, fraction), 0, strategy)
    best_plan = best_floor = cpu_plan = cpu_floor = float("inf")
    moves = events = reached = 0
    for _ in range(repeat):
        f_s, f_cpu, reached = _floor_seconds(graph, blocked, 0)
        best_floor, cpu_floor = min(best_floor, f_s), min(cpu_floor, f_cpu)
        p_s, p_cpu, run = _plan_seconds(graph, blocked, 0, strategy)
        best_plan, cpu_plan = min(best_plan, p_s), min(cpu_plan, p_cpu)
        moves, events = run.moves, len(run.log)
    return {
        "curve": curve, "iteration": iteration, "cells": graph.n, "strategy": strategy,
        "blocked_fraction": fraction, "reached": reached, "moves": moves, "events": events,
        "planner_seconds": round(best_plan, 9), "floor_seconds": round(best_floor, 9),
        "ratio": round(best_plan / best_floor, 3),
        # CPU time of this thread: what a loaded machine disturbs least (other jobs take the
        # core away between the two clocks' reads, not inside this thread's own seconds)
        "planner_cpu_seconds": round(cpu_plan, 9), "floor_cpu_seconds": round(cpu_floor, 9),
        "cpu_ratio": round(cpu_plan / max(cpu_floor, 1e-9), 3),
        "planner_ns_per_move": round(best_plan / max(moves, 1) * 1e9, 1),
        "floor_ns_per_cell": round(best_floor / max(reached, 1) * 1e9, 1),
    }


BARS = {0.0: 3.0, 0.3: 6.0}  # issue 27's bars at iteration 10: planner / floor
BAR_SIDE = 2**10  # the size those bars are set at: a million cells


def curve_iteration(curve: str, k: int) -> int:
    """The iteration of ``curve`` whose side is nearest 2^k (in log scale), so that every
    curve is compared at about the same number of cells: Peano (side 3^i) answers 2^10 with
    i = 6 (729 x 729), the base-2 curves with k itself."""
    c = get_curve(curve)
    return k if c.base == 2 else max(1, round(k * math.log(2) / math.log(c.base)))


def run_floor(curves: list[str], strategies: list[str], iterations: list[int],
              fractions: list[float], repeat: int = 3) -> dict:
    """Every curve x strategy x size x fraction.  ``iterations`` are those of a side-2 curve;
    each curve runs at its nearest size (``curve_iteration``), and a row's ``bar`` is set
    only at the bars' size (2^10, or the curve's nearest) for the fractions that have one."""
    for c in curves:
        for k in iterations:
            check_iteration(c, curve_iteration(c, k))
    rows = []
    for c in curves:
        for s in strategies:
            for k in iterations:
                for f in fractions:
                    row = floor_row(c, curve_iteration(c, k), f, s, repeat)
                    row["side"] = get_curve(c).side(row["iteration"])
                    at_bar = curve_iteration(c, int(math.log2(BAR_SIDE))) == row["iteration"]
                    row["bar"] = BARS.get(f) if at_bar else None
                    row["within_bar"] = (None if row["bar"] is None
                                         else bool(row["cpu_ratio"] <= row["bar"]))
                    rows.append(row)
    return {"machine": machine(), "load_average": [round(v, 2) for v in os.getloadavg()],
            "repeat": repeat, "rows": rows}

"""Trajectories (issue 14): smoothing and certifying an iteration-8 run, and the README's
table of each method on Example 1 and a sparse scenario.

    .venv/bin/python benchmarks/bench_trajectory.py [--repeat 3] [--json out.json]

Everything runs through the library (``sfc_core.trajectory.smooth`` on the run's waypoint
centres, ``certify`` on its samples, ``smooth_run`` for the table); nothing here smooths.

  - time at ``--iteration`` (8, Hilbert, 10 % random obstacles, seed 0: about 76k waypoints):
    ``smooth`` alone and ``smooth`` + ``certify``, best of ``--repeat``, numba's compile paid
    first on a small run; arc (bar <= 1 s), dubins R = 1 (bar <= 10 s), dubins with reverse
    (Reeds-Shepp) and spline R = 0.25 for context;
  - the table: length, max curvature, min clearance (to the truth), coverage loss and
    fallbacks for arc (r = 0.5), dubins (R = 1), dubins --reverse and spline (R = 0.25), robot
    radius 0.25, on static_scenarios/example1.json and sparse_100.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sfc_core.experiments.bench import machine  # noqa: E402
from sfc_core.run import run_blocked, run_scenario  # noqa: E402
from sfc_core.scenario import load_scenario  # noqa: E402
from sfc_core.trajectory import certify, smooth, smooth_run  # noqa: E402

METHODS: list[tuple[str, str, dict[str, Any], float | None]] = [
    ("arc", "arc", {"turning_radius": 0.5}, 1.0),
    ("dubins", "dubins", {"turning_radius": 1.0}, 10.0),
    ("dubins --reverse", "dubins", {"turning_radius": 1.0, "reverse": True}, None),
    ("spline", "spline", {"turning_radius": 0.25}, None),
]
SCENARIOS = ("example1.json", "sparse_100.json")


def big_run(iteration: int):
    rng = np.random.default_rng(0)
    n = 4 ** iteration
    blocked = rng.random(n) < 0.1
    blocked[0] = False
    return run_blocked("hilbert", iteration, blocked, 0)


def time_method(run, method: str, kw: dict[str, Any], repeat: int) -> dict[str, Any]:
    cells = run.graph.cells.astype(np.int64)
    path = run.planner.path
    centres = cells[path] + 0.5
    truth = cells[run.planner.blocked]
    detected = cells[run.planner.detected]
    free = cells[np.unique(path)]
    side = (int(cells[:, 0].max()) + 1, int(cells[:, 1].max()) + 1)
    best_smooth = best_total = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        traj = smooth(centres, method=method, **kw)
        t1 = time.perf_counter()
        certify(traj, detected_xy=detected, truth_xy=truth, free_xy=free, robot_radius=0.25,
                turning_radius=kw["turning_radius"], side=side)
        t2 = time.perf_counter()
        best_smooth, best_total = min(best_smooth, t1 - t0), min(best_total, t2 - t0)
    return {"smooth_s": best_smooth, "smooth_certify_s": best_total,
            "samples": len(traj.samples), "waypoints": len(path)}


def table() -> list[dict[str, Any]]:
    rows = []
    for name in SCENARIOS:
        run = run_scenario(load_scenario(REPO / "static_scenarios" / name))
        for label, method, kw, _ in METHODS:
            (traj, c), = smooth_run(run, method=method, robot_radius=0.25, **kw)
            rows.append({"scenario": name, "method": label, "length": c.length,
                         "grid_length": c.grid_length, "max_curvature": c.max_curvature,
                         "curvature_limit": c.curvature_limit,
                         "min_clearance_truth": c.min_clearance_truth,
                         "coverage_loss": c.coverage_loss, "fallbacks": c.fallbacks,
                         "violations": len(c.violations)})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iteration", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    small = big_run(3)
    for _, method, kw, _ in METHODS:  # numba's compile and rsplan's import, paid here
        time_method(small, method, kw, 1)
    run = big_run(args.iteration)
    print(f"{machine()}")
    print(f"hilbert iteration {args.iteration}, {len(run.planner.path)} waypoints, "
          f"best of {args.repeat}")
    timings = {}
    for label, method, kw, bar in METHODS:
        t = time_method(run, method, kw, args.repeat)
        timings[label] = t
        verdict = "" if bar is None else (f"  bar <= {bar:g} s: "
                                          f"{'ok' if t['smooth_s'] <= bar else 'MISSED'}")
        print(f"  {label:17} smooth {t['smooth_s']:7.3f} s, + certify "
              f"{t['smooth_certify_s']:7.3f} s, {t['samples']:>9} samples{verdict}")
    rows = table()
    print("\n| scenario | method | length (grid) | max curvature (limit) | min clearance | "
          "coverage loss | fallbacks | violations |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['method']} | {r['length']:.1f} ({r['grid_length']:.0f})"
              f" | {r['max_curvature']:.3f} ({r['curvature_limit']:.3f}) | "
              f"{r['min_clearance_truth']:.3f} | {r['coverage_loss']} | {r['fallbacks']} | "
              f"{r['violations']} |")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "timings": timings,
                                         "table": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Obstacles that move, on voxels (issue 26): what 20 random movers cost a drone.

    .venv/bin/python benchmarks/bench_dynamic_voxels.py [--seeds 1,2,3] [--repeat 5]

Through the library only (``sfc_core.run.run_scenario``).  hilbert3d iteration 5 (32,768
voxels), one agent from voxel 0, 10 % static obstacles (the scenario's seeded ``random``
clutter), and ``{"random_movers": 20, "seed": s}``: seeded walkers over the static free
voxels (6 neighbours) from step 0, for 4 N steps.  The bar: planning with the movers costs
<= 3x the same map without them (the static run).  Times are ``planner.seconds`` (the
kernel's; the schedule's compile and the metrics left out), best of ``--repeat``, numba's
compile paid first on a small map; beside them the load average, since the machine is
shared.  The clocked runs are timed in both loops, in turn: one agent's own loop
(``kernels.clock``, what runs) and the team loop it replaced (``clock_loop = False``, kept
as its test oracle): the same runs, so the columns compare the loops back to back.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sfc_core.experiments.bench import machine  # noqa: E402
from sfc_core.planner.agents import MultiAgentPlanner  # noqa: E402
from sfc_core.run import run_scenario  # noqa: E402
from sfc_core.scenario import parse_scenario  # noqa: E402


def scenario(iteration: int, movers: int, seed: int, late: bool = False):
    """hilbert3d at ``iteration``, 10 % static clutter and ``movers`` walkers from ``seed``;
    ``late``: plus one voxel blocked from a step no run reaches, so the map has a clock (the
    planner senses and retries as on a changing map) but never changes in the run."""
    spec: dict = {"name": f"voxels, 10 %, {movers} movers, seed {seed}", "curve": "hilbert3d",
            "iteration": iteration, "start": 0,
            "obstacles": {"random": {"fraction": 0.1, "seed": seed}}}
    if movers:
        spec["dynamic"] = [{"random_movers": movers, "seed": seed}]
    if late:
        spec["dynamic"] = [{"indices": [(1 << (3 * iteration)) - 1], "appear": 1 << 60}]
    return parse_scenario(json.dumps(spec))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iteration", type=int, default=5)
    ap.add_argument("--movers", type=int, default=20)
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    run_scenario(scenario(2, 2, 1))  # compile both loops first
    run_scenario(scenario(2, 0, 1))
    print(f"{machine()}; load average {os.getloadavg()[0]:.1f}")
    print("| seed | static s | a clock, no movers s | with movers s | ratio (bar <= 3) | "
          "team loop: a clock s | with movers s | ratio | "
          "movers / clock | static moves | moves with movers | waits | reroutes | retried | "
          "coverage of eventually free % |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for seed in (int(s) for s in args.seeds.split(",")):
        cases = {"static": scenario(args.iteration, 0, seed),
                 "clock": scenario(args.iteration, 0, seed, late=True),
                 "movers": scenario(args.iteration, args.movers, seed)}
        best = {key: float("inf") for key in [*cases, "team clock", "team movers"]}
        runs = {}
        for _ in range(args.repeat):
            for key, sc in cases.items():
                runs[key] = run_scenario(sc)
                best[key] = min(best[key], runs[key].planner.seconds)
                if key != "static":  # the same run in the team loop, right after
                    MultiAgentPlanner.clock_loop = False
                    seconds = run_scenario(sc).planner.seconds
                    MultiAgentPlanner.clock_loop = True
                    best["team " + key] = min(best["team " + key], seconds)
        s_moves = runs["static"].metrics.moves
        m: Any = runs["movers"].metrics  # a TeamResult's: waits, reroutes, retried
        print(f"| {seed} | {best['static']:.4f} | {best['clock']:.4f} | {best['movers']:.4f} | "
              f"{best['movers'] / best['static']:.2f} | {best['team clock']:.4f} | "
              f"{best['team movers']:.4f} | {best['team movers'] / best['static']:.2f} | "
              f"{best['movers'] / best['clock']:.2f} | "
              f"{s_moves:,} | {m.moves:,} | "
              f"{m.waits:,} | {m.reroutes:,} | {m.retried:,} | "
              f"{m.coverage_of_eventually_free:.2f} |", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

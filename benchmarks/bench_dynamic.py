"""Obstacles that move (issue 12): planning time with random movers, and what movers cost.

    .venv/bin/python benchmarks/bench_dynamic.py [--json out.json]
    .venv/bin/python benchmarks/bench_dynamic.py --iteration 3 --seeds 2 --plan-iteration 4

Everything runs through the library (``sfc_core.run.run_scenario``, which runs a scenario
with ``dynamic`` entries on ``MultiAgentPlanner`` with the scenario's schedule); nothing here
plans.  Static obstacles are the scenario format's ``random`` clutter (round(f * N) cells,
uniform, the start kept free); movers are its ``{"random_movers": n, "seed": s}`` entry:
seeded random walkers over the static free cells from step 0, walking 4 N steps, then
standing still.

  - planning time at ``--plan-iteration`` (8): ``planner.seconds`` (the kernel's time; the
    schedule's compile, the split and the metrics left out) of one agent on the map with
    10 % obstacles plus 50 movers against the same map without them, today's static run
    (bar <= 3x); for context the team planner on the static map (the loop the movers run
    in), and on the map made a changing one by a cell blocked from a step no run reaches (no
    mover: what sensing every route cell and retrying detections cost on their own).
    numba's compile is paid on a tiny map first; the runs are timed in turn in this one
    process, best of ``--repeat`` each;
  - the table at ``--iteration`` (6): coverage of the eventually free cells (free from the
    schedule's last change on and reachable through such cells; ``DynamicMetrics``), waits,
    reroutes, revisits, retried and the makespan against the number of movers (0, 10, 50,
    200), mean +- sd over ``--seeds`` seeds (each seed draws the obstacles and the walkers).
    With 0 movers the run is the static one: its coverage is of the static free cells (the
    same set) and it neither waits nor re-routes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sfc_core.experiments.bench import machine, significant  # noqa: E402
from sfc_core.metrics import DynamicMetrics  # noqa: E402
from sfc_core.planner.agents import MultiAgentPlanner  # noqa: E402
from sfc_core.run import run_agents, run_scenario  # noqa: E402
from sfc_core.scenario import Scenario, parse_scenario  # noqa: E402

FIGURES = ("coverage_of_eventually_free", "waits", "reroutes", "revisits", "retried",
           "makespan", "never_free_when_sensed", "standoffs")


def scenario(iteration: int, fraction: float, movers: int, seed: int,
             late: bool = False) -> Scenario:
    """Hilbert at ``iteration``, start 0, ``fraction`` of the cells blocked uniformly and
    ``movers`` random walkers, both drawn from ``seed``; ``late``: plus one cell that is
    blocked from a step no run reaches, so the map changes with time but never in the run."""
    spec: dict[str, Any] = {"name": f"bench dynamic: {fraction:.0%}, {movers} movers, seed "
                                    f"{seed}", "curve": "hilbert", "iteration": iteration,
                            "start": 0}
    if fraction > 0:
        spec["obstacles"] = {"random": {"fraction": fraction, "seed": seed}}
    if movers:
        spec["dynamic"] = [{"random_movers": movers, "seed": seed}]
    if late:
        spec["dynamic"] = spec.get("dynamic", []) + [{"indices": [1], "appear": 1 << 60}]
    return parse_scenario(json.dumps(spec))


def figures(scn: Scenario) -> dict[str, float]:
    """One run's row of the table (a static run: coverage of the static free cells, no
    waits, re-routes or retries; its makespan is its moves)."""
    run = run_scenario(scn)
    m = run.metrics
    if isinstance(m, DynamicMetrics):
        return {f: float(getattr(m, f)) for f in FIGURES}
    return {"coverage_of_eventually_free": m.coverage, "waits": 0.0, "reroutes": 0.0,
            "revisits": float(m.revisits), "retried": 0.0, "makespan": float(m.moves),
            "never_free_when_sensed": 0.0, "standoffs": 0.0}


def table(iteration: int, fraction: float, movers: list[int], seeds: int) -> list[dict]:
    """One row per mover count: each figure's mean and sd (ddof 0) over the seeds."""
    rows = []
    for count in movers:
        runs = [figures(scenario(iteration, fraction, count, s)) for s in range(1, seeds + 1)]
        row: dict[str, Any] = {"movers": count, "seeds": seeds}
        for f in FIGURES:
            values = np.array([r[f] for r in runs])
            row[f] = float(values.mean())
            row[f + "_sd"] = float(values.std())
        row["coverage_of_eventually_free_min"] = min(r["coverage_of_eventually_free"]
                                                     for r in runs)
        rows.append(row)
    return rows


def _warm_up() -> None:
    """Pay numba's compile (or cache load) on a tiny map: the static planner, the team
    planner and the team planner with movers."""
    run_scenario(scenario(3, 0.2, 0, 1))
    run_agents(scenario(3, 0.2, 0, 1), 1)
    run_scenario(scenario(3, 0.2, 3, 1))


def _in_team_loop(scn: Scenario) -> Any:
    """The run in the team loop one agent on a changing map ran in before ``kernels.clock``
    (kept as that loop's oracle): the same run, the loops compared back to back."""
    MultiAgentPlanner.clock_loop = False
    try:
        return run_scenario(scn)
    finally:
        MultiAgentPlanner.clock_loop = True


def planning(iteration: int, fraction: float, movers: int, seed: int, repeat: int) -> dict:
    """``planner.seconds`` with ``movers`` random movers against the same map without them,
    best of ``repeat``, the runs timed in turn so a busy spell weighs on all of them."""
    _warm_up()
    still = scenario(iteration, fraction, 0, seed)
    late = scenario(iteration, fraction, 0, seed, late=True)
    moving = scenario(iteration, fraction, movers, seed)
    moving.schedule()  # the walks compiled once, outside every timing
    best = {"static": float("inf"), "team": float("inf"), "late": float("inf"),
            "movers": float("inf"), "movers_team_loop": float("inf")}
    last: dict[str, Any] = {}
    for _ in range(repeat):
        for key, run in (("static", lambda: run_scenario(still)),
                         ("team", lambda: run_agents(still, 1)),
                         ("late", lambda: run_scenario(late)),
                         ("movers", lambda: run_scenario(moving)),
                         ("movers_team_loop", lambda: _in_team_loop(moving))):
            last[key] = run()
            best[key] = min(best[key], last[key].planner.seconds)
    m = last["movers"].metrics
    return {"iteration": iteration, "cells": still.blocked_mask().size, "fraction": fraction,
            "movers": movers, "seed": seed, "repeat": repeat,
            "static_seconds": significant(best["static"]),
            "team_seconds": significant(best["team"]),
            "movers_seconds": significant(best["movers"]),
            "movers_team_loop_seconds": significant(best["movers_team_loop"]),
            "changing_no_movers_seconds": significant(best["late"]),
            "changing_no_movers_moves": int(last["late"].metrics.moves),
            "changing_no_movers_retried": int(last["late"].metrics.retried),
            "ratio": round(best["movers"] / best["static"], 3),
            "ratio_to_team": round(best["movers"] / best["team"], 3), "bar": 3.0,
            "met": best["movers"] <= 3.0 * best["static"],
            "static_moves": int(last["static"].metrics.moves),
            "movers_moves": int(m.moves), "movers_makespan": int(m.makespan),
            "waits": int(m.waits), "reroutes": int(m.reroutes), "retried": int(m.retried),
            "coverage_of_eventually_free": round(m.coverage_of_eventually_free, 3)}


def markdown(result: dict) -> str:
    s = result["settings"]
    lines = [f"Machine: {result['machine']}", "",
             f"Hilbert iteration {s['iteration']}, {s['fraction']:.0%} uniform static "
             f"obstacles, one agent from cell 0, random movers; mean +- sd over {s['seeds']} "
             "seeds.", "",
             "| movers | coverage of eventually free (%) | min | waits | reroutes | revisits "
             "| retried | never free when sensed | standoffs | makespan |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in result["table"]:
        def ms(key: str, fmt: str, r: dict = r) -> str:
            return f"{r[key]:{fmt}} +- {r[key + '_sd']:{fmt}}"

        lines.append(f"| {r['movers']} | {ms('coverage_of_eventually_free', '.2f')} | "
                     f"{r['coverage_of_eventually_free_min']:.2f} | {ms('waits', ',.1f')} | "
                     f"{ms('reroutes', ',.1f')} | {ms('revisits', ',.1f')} | "
                     f"{ms('retried', ',.1f')} | {ms('never_free_when_sensed', '.1f')} | "
                     f"{ms('standoffs', '.1f')} | "
                     f"{ms('makespan', ',.1f')} |")
    p = result.get("planning")
    if p:
        lines += ["", "| iteration | obstacles | movers | static run s | team loop, no movers,"
                  " s | changing map, no movers, s (moves, retried) | with movers s "
                  "| ratio (bar <= 3) | ratio to the team loop | met "
                  "| static moves | moves with movers | makespan | waits | reroutes | retried |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"
                  "---:|",
                  f"| {p['iteration']} | {p['fraction']:.0%} | {p['movers']} | "
                  f"{p['static_seconds']:.3g} | {p['team_seconds']:.3g} | "
                  f"{p['changing_no_movers_seconds']:.3g} ({p['changing_no_movers_moves']:,}, "
                  f"{p['changing_no_movers_retried']:,}) | "
                  f"{p['movers_seconds']:.3g} | {p['ratio']:.2f} | {p['ratio_to_team']:.2f} | "
                  f"{'yes' if p['met'] else 'NO'} | {p['static_moves']:,} | "
                  f"{p['movers_moves']:,} | {p['movers_makespan']:,} | {p['waits']:,} | "
                  f"{p['reroutes']:,} | {p['retried']:,} |", "",
                  f"With movers in the team loop (one agent's loop before kernels.clock): "
                  f"{p['movers_team_loop_seconds']:.3g} s, "
                  f"{p['movers_team_loop_seconds'] / p['static_seconds']:.2f}x the static run."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iteration", type=int, default=6, help="the table's iteration")
    ap.add_argument("--fraction", type=float, default=0.1, help="static obstacles, both parts")
    ap.add_argument("--movers", default="0,10,50,200", help="mover counts of the table")
    ap.add_argument("--seeds", type=int, default=20, help="seeds per mover count")
    ap.add_argument("--plan-iteration", type=int, default=8)
    ap.add_argument("--plan-movers", type=int, default=50)
    ap.add_argument("--plan-seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=5, help="planning time: best of N")
    ap.add_argument("--no-planning", action="store_true", help="the table only")
    ap.add_argument("--json", type=Path, metavar="PATH", help="also write the figures here")
    args = ap.parse_args(argv)

    movers = [int(v) for v in args.movers.split(",") if v.strip()]
    settings = {"iteration": args.iteration, "fraction": args.fraction, "movers": movers,
                "seeds": args.seeds}
    result: dict[str, Any] = {"machine": machine(), "settings": settings,
                              "table": table(args.iteration, args.fraction, movers, args.seeds)}
    if not args.no_planning:
        result["planning"] = planning(args.plan_iteration, args.fraction, args.plan_movers,
                                      args.plan_seed, args.repeat)
    print(markdown(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

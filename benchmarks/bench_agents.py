"""Several agents (issue 11): speed-up against K, and planning time at iteration 10.

    .venv/bin/python benchmarks/bench_agents.py [--json out.json]
    .venv/bin/python benchmarks/bench_agents.py --iteration 3 --seeds 2 --no-planning

Everything runs through the library (``sfc_core.run.run_scenario`` / ``run_agents``, which
cut the curve with ``split_curve`` and run ``MultiAgentPlanner``); nothing here plans.
Obstacles are the scenario format's ``random`` clutter with its default ``clustering`` 0:
exactly round(f * N) cells drawn uniformly without replacement, the start kept free.

  - the table: K = 1, 2, 4, 8 at 0 %, 10 % and 30 % obstacles (iteration 6), each figure the
    mean over the seeded maps (one map when there are no obstacles), balanced and equal
    split side by side: makespan, total moves, overlap (cells visited by more than one
    agent), waits and speed-up (one agent's moves on the same map from agent 0's start,
    divided by the makespan; the mean of the per-map ratios);
  - the bars read off that table: K = 4 at 10 % (>= 3.2) and K = 8 on the empty map (>= 6);
  - planning time at iteration 10: ``planner.seconds`` (the time inside the kernels, the
    split and the metrics left out) of K = 8 against one agent on the same map, 30 %
    obstacles (bar <= 3x), with 0 % and 10 % for context, and the team's loop run with one
    agent (the single agent's run, so its time is the loop's own overhead).  numba's compile
    is paid on a tiny map first; the runs are timed in turn, best of ``--repeat`` each.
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
from sfc_core.run import RunResult, TeamResult, run_agents, run_scenario  # noqa: E402
from sfc_core.scenario import Scenario, parse_scenario  # noqa: E402

SPLITS = ("balanced", "equal")
FIGURES = ("makespan", "total_moves", "overlap", "waits", "speedup")


def scenario(iteration: int, fraction: float, seed: int) -> Scenario:
    """Hilbert at ``iteration``, start 0, ``fraction`` of the cells blocked uniformly."""
    spec: dict[str, Any] = {"name": f"bench agents: {fraction:.0%}, seed {seed}",
                            "curve": "hilbert", "iteration": iteration, "start": 0}
    if fraction > 0:
        spec["obstacles"] = {"random": {"fraction": fraction, "seed": seed}}
    return parse_scenario(json.dumps(spec))


def team(scn: Scenario, k: int, split: str) -> TeamResult:
    """K agents to the end; K = 1 too runs the team planner (its run is the single agent's,
    so its speed-up is 1 by construction, a check on the numerator)."""
    return run_agents(scn, k, split)


def table(iteration: int, fractions: list[float], ks: list[int], seeds: int) -> list[dict]:
    """One row per (obstacles, K, split): the mean of each figure over the maps."""
    rows = []
    for frac in fractions:
        maps = [scenario(iteration, frac, s) for s in (range(1, seeds + 1) if frac else [0])]
        for k in ks:
            for split in SPLITS:
                runs = [team(scn, k, split) for scn in maps]
                ms = [r.metrics for r in runs]
                row: dict[str, Any] = {"fraction": frac, "agents": k, "split": split,
                                       "maps": len(maps)}
                for f in FIGURES:
                    row[f] = float(np.mean([getattr(m, f) for m in ms]))
                row["speedup_min"] = float(min(m.speedup for m in ms))
                row["coverage_min"] = float(min(m.coverage for m in ms))
                # The speed-up's numerator is one agent from agent 0's start; where that
                # start is walled into a pocket, it makes next to no moves while the team
                # covers the rest of the map, and the ratio says nothing about the team.
                open_ = [m.speedup for r, m in zip(runs, ms)
                         if 2 * _reach_of_agent_0(r) >= m.reachable]
                row["walled_in_maps"] = len(ms) - len(open_)
                row["speedup_open_maps"] = float(np.mean(open_)) if open_ else None
                rows.append(row)
    return rows


def _reach_of_agent_0(run: TeamResult) -> int:
    """Free cells connected to agent 0's start: what the single agent of the numerator
    covers (the team's ``reachable`` counts the cells connected to any start)."""
    return run.graph.reachable_count(int(run.planner.starts[0]), run.planner.blocked)


def bars(rows: list[dict]) -> list[dict]:
    """The issue's two speed-up bars, read off the table."""
    want = [(4, 0.1, 3.2), (8, 0.0, 6.0)]
    out = []
    for k, frac, bar in want:
        for r in rows:
            if r["agents"] == k and r["fraction"] == frac:
                out.append({"agents": k, "fraction": frac, "split": r["split"],
                            "maps": r["maps"], "speedup": r["speedup"], "bar": bar,
                            "met": r["speedup"] >= bar})
    return out


def _warm_up() -> None:
    """Pay numba's compile (or cache load) on a tiny map, for both planners and splits."""
    tiny = scenario(3, 0.2, 1)
    run_scenario(tiny, agents=1)
    for split in SPLITS:
        run_agents(tiny, 8, split)


def planning(iteration: int, fractions: list[float], k: int, seed: int,
             repeat: int) -> list[dict]:
    """K agents' ``planner.seconds`` against one agent's on the same map, best of ``repeat``,
    the two timed in turn so a busy spell of the machine weighs on both."""
    _warm_up()
    rows = []
    for frac in fractions:
        scn = scenario(iteration, frac, seed)
        single_s = one_team_s = float("inf")
        team_s = {split: float("inf") for split in SPLITS}
        last: dict[str, TeamResult] = {}
        single_moves = 0
        for _ in range(repeat):
            one = run_scenario(scn, agents=1)
            assert isinstance(one, RunResult)
            single_s = min(single_s, one.planner.seconds)
            single_moves = one.metrics.moves
            # The team's kernel with one agent: the same run, so the gap to the single
            # agent is the team loop's own overhead, apart from what K agents add.
            one_team_s = min(one_team_s, team(scn, 1, "equal").planner.seconds)
            for split in SPLITS:
                last[split] = team(scn, k, split)
                team_s[split] = min(team_s[split], last[split].planner.seconds)
        for split in SPLITS:
            m = last[split].metrics
            rows.append({"iteration": iteration, "cells": scn.blocked_mask().size,
                         "fraction": frac, "agents": k, "split": split,
                         "single_seconds": significant(single_s),
                         "team_seconds": significant(team_s[split]),
                         "team_k1_seconds": significant(one_team_s),
                         "ratio": round(team_s[split] / single_s, 3),
                         "single_moves": single_moves, "makespan": m.makespan,
                         "total_moves": m.total_moves, "speedup": round(m.speedup, 3),
                         "waits": m.waits, "overlap": m.overlap,
                         "steals": last[split].planner.steals,
                         "exchanges": last[split].planner.exchanges,
                         "bar": 3.0 if frac == 0.3 else None})
    return rows


def _pct(f: float) -> str:
    return f"{f:.0%}"


def markdown(result: dict) -> str:
    lines = [f"Machine: {result['machine']}", ""]
    s = result["settings"]
    lines += [f"Hilbert iteration {s['iteration']}, uniform random obstacles, mean over "
              f"{s['seeds']} seeded maps (one map at 0 %); balanced / equal split.", "",
              "| obstacles | K | makespan | total moves | overlap | waits | speed-up "
              "| min speed-up | agent 0 walled in | speed-up, other maps |",
              "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    by = {(r["fraction"], r["agents"], r["split"]): r for r in result["table"]}
    for frac in s["fractions"]:
        for k in s["agents"]:
            b, e = by[frac, k, "balanced"], by[frac, k, "equal"]

            def pair(key: str, fmt: str, b: dict = b, e: dict = e) -> str:
                return " / ".join("-" if r[key] is None else f"{r[key]:{fmt}}" for r in (b, e))

            lines.append(f"| {_pct(frac)} | {k} | {pair('makespan', ',.1f')} | "
                         f"{pair('total_moves', ',.1f')} | {pair('overlap', ',.1f')} | "
                         f"{pair('waits', ',.1f')} | {pair('speedup', '.2f')} | "
                         f"{pair('speedup_min', '.2f')} | {pair('walled_in_maps', 'd')} | "
                         f"{pair('speedup_open_maps', '.2f')} |")
    lines += ["", "| bar | split | speed-up | met |", "|---|---|---:|---|"]
    for r in result["bars"]:
        lines.append(f"| K = {r['agents']} at {_pct(r['fraction'])}: >= {r['bar']} "
                     f"| {r['split']} | {r['speedup']:.2f} | {'yes' if r['met'] else 'NO'} |")
    if result.get("planning"):
        head = ("iteration", "obstacles", "K", "split", "one agent s",
                "team loop, K = 1, s", "K agents s", "ratio",
                "one agent's moves", "makespan", "total moves", "waits", "overlap", "steals",
                "exchanges", "speed-up")
        lines += ["", "| " + " | ".join(head) + " |",
                  "|" + "|".join("---" if h == "split" else "---:" for h in head) + "|"]
        for r in result["planning"]:
            bar = f" (bar <= {r['bar']:g})" if r["bar"] else ""
            lines.append(f"| {r['iteration']} | {_pct(r['fraction'])} | {r['agents']} | "
                         f"{r['split']} | {r['single_seconds']:.3g} | {r['team_k1_seconds']:.3g} "
                         f"| {r['team_seconds']:.3g} "
                         f"| {r['ratio']:.2f}{bar} | {r['single_moves']:,} | {r['makespan']:,} "
                         f"| {r['total_moves']:,} | {r['waits']:,} | {r['overlap']:,} "
                         f"| {r['steals']:,} | {r['exchanges']:,} | {r['speedup']:.2f} |")
    return "\n".join(lines)


def _list(text: str, kind: type) -> list:
    return [kind(v) for v in text.split(",") if v.strip()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iteration", type=int, default=6, help="the table's iteration")
    ap.add_argument("--fractions", default="0,0.1,0.3", help="obstacle fractions of the table")
    ap.add_argument("--agents", default="1,2,4,8", help="K of the table")
    ap.add_argument("--seeds", type=int, default=20, help="seeded maps per obstacle fraction")
    ap.add_argument("--plan-iteration", type=int, default=10)
    ap.add_argument("--plan-fractions", default="0,0.1,0.3")
    ap.add_argument("--plan-agents", type=int, default=8)
    ap.add_argument("--plan-seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=1, help="planning time: best of N")
    ap.add_argument("--no-planning", action="store_true", help="the table and bars only")
    ap.add_argument("--json", type=Path, metavar="PATH", help="also write the figures here")
    args = ap.parse_args(argv)

    settings = {"iteration": args.iteration, "fractions": _list(args.fractions, float),
                "agents": _list(args.agents, int), "seeds": args.seeds}
    rows = table(settings["iteration"], settings["fractions"], settings["agents"], args.seeds)
    result: dict[str, Any] = {"machine": machine(), "settings": settings, "table": rows,
                              "bars": bars(rows)}
    if not args.no_planning:
        result["planning"] = planning(args.plan_iteration, _list(args.plan_fractions, float),
                                      args.plan_agents, args.plan_seed, args.repeat)
    print(markdown(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Voxels (issue 13): planning time at iterations 6 and 7, per-move time against iteration 4,
and revisits at order 4 against the obstacle density.

    .venv/bin/python benchmarks/bench_3d.py [--json out.json] [--repeat 3] [--maps 20]

Everything runs through the library: ``curve_cells``, ``lattice_graph`` (G, 6-neighbour),
``random_mask`` and ``plan``; nothing here plans.  Obstacles are ``random_mask``'s uniform
clutter (clustering 0): exactly round(f * N) voxels drawn without replacement in row-major
order, the start (waypoint 0, voxel (0, 0, 0) on every 3D curve) kept free, so one seed gives
the same voxels on every curve: the comparisons are paired.

  - plan time at iteration 6 (262,144 voxels, bar <= 2 s) and 7 (2,097,152, bar <= 15 s),
    30 % obstacles: the whole job from nothing (the curve, G and the planner's run; the
    map's draw left out) and ``planner.seconds`` alone (the kernels), best of ``--repeat``;
    numba's compile is paid on a tiny map first;
  - per-move time, ``planner.seconds / moves``, at iteration 7 against iteration 4 (bar: the
    ratio <= 2), 30 % obstacles; iteration 4 summed over ``--maps`` maps so that its few
    milliseconds are measurable, best of ``--repeat``;
  - revisits (moves - distinct + 1) at 5, 10, 20 and 30 % obstacles, order 4 (4,096
    voxels), mean +- sd over ``--maps`` maps, for hilbert3d / paper, boustrophedon3d /
    paper and hilbert3d / ba-star (BA*'s 3D motion order: north, south, east, west, then up,
    down: layer by layer), with gilbert3d / paper and hilbert3d / nearest for context.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sfc_core.curves import get_curve  # noqa: E402
from sfc_core.curves import curve_cells as _cached_cells  # noqa: E402
from sfc_core.experiments.bench import machine  # noqa: E402
from sfc_core.grid import lattice_graph  # noqa: E402
from sfc_core.map import random_mask  # noqa: E402
from sfc_core.planner import plan  # noqa: E402

COMBOS = (("hilbert3d", "paper"), ("boustrophedon3d", "paper"), ("hilbert3d", "ba-star"),
          ("gilbert3d", "paper"), ("hilbert3d", "nearest"))
FRACTIONS = (0.05, 0.10, 0.20, 0.30)
BARS = {6: 2.0, 7: 15.0}


def fresh_cells(curve: str, k: int) -> np.ndarray:
    """The curve built anew (the registry caches it; a timed run must not reuse it)."""
    return get_curve(curve).build(k)


def warm_up() -> None:
    g = lattice_graph(_cached_cells("hilbert3d", 1))
    for s in ("paper", "nearest", "ba-star"):
        plan(g, np.zeros(g.n, bool), 0, s)


def open_seed(cells: np.ndarray, fraction: float) -> int:
    """The first seed whose map lets the start reach at least half the free voxels: at 30 %
    the corner voxel (0, 0, 0) is walled in by its three neighbours on one map in 37, and a
    run that ends at once times nothing."""
    graph = lattice_graph(cells)
    for seed in range(100):
        blocked = random_mask(graph.n, fraction=fraction, seed=seed, cells=cells)
        if 2 * graph.reachable_count(0, blocked) >= (~blocked).sum():
            return seed
    raise RuntimeError("no open map in 100 seeds")


def plan_time(curve: str, k: int, fraction: float, repeat: int) -> dict:
    seed = open_seed(_cached_cells(curve, k), fraction)
    best_total = best_kernel = float("inf")
    moves = n = 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        cells = fresh_cells(curve, k)
        graph = lattice_graph(cells)
        t1 = time.perf_counter()
        blocked = random_mask(graph.n, fraction=fraction, seed=seed, cells=cells)
        t2 = time.perf_counter()
        p = plan(graph, blocked, 0, "paper")
        t3 = time.perf_counter()
        best_total = min(best_total, (t1 - t0) + (t3 - t2))
        best_kernel = min(best_kernel, p.seconds)
        moves, n = p.moves, graph.n
        assert p.visited.sum() == graph.reachable_count(0, blocked)  # Lemma 1, at full size
        del graph, p
    return {"curve": curve, "iteration": k, "voxels": n, "fraction": fraction, "seed": seed,
            "moves": int(moves), "total_s": best_total, "planner_s": best_kernel,
            "bar_s": BARS.get(k), "ok": best_total <= BARS.get(k, float("inf"))}


def per_move(curve: str, k: int, fraction: float, maps: int, repeat: int) -> float:
    """Best of ``repeat`` of (sum of planner.seconds) / (sum of moves) over ``maps`` maps."""
    graph = lattice_graph(_cached_cells(curve, k))
    masks: list[np.ndarray] = []
    seed = 0
    while len(masks) < maps:  # open maps only (see open_seed)
        m = random_mask(graph.n, fraction=fraction, seed=seed, cells=graph.cells)
        if 2 * graph.reachable_count(0, m) >= (~m).sum():
            masks.append(m)
        seed += 1
    best = float("inf")
    for _ in range(repeat):
        secs = moves = 0.0
        for m in masks:
            p = plan(graph, m, 0, "paper")
            secs += p.seconds
            moves += p.moves
        best = min(best, secs / moves)
    return best


def revisits(k: int, maps: int) -> list[dict]:
    graphs = {c: lattice_graph(_cached_cells(c, k)) for c, _ in COMBOS}
    rows = []
    for f in FRACTIONS:
        cellsets = []
        for curve, strategy in COMBOS:
            g = graphs[curve]
            vals = []
            for seed in range(maps):
                blocked = random_mask(g.n, fraction=f, seed=seed, cells=g.cells)
                if seed == 0:
                    cellsets.append({tuple(v) for v in g.cells[blocked].tolist()})
                p = plan(g, blocked, 0, strategy)
                vals.append(p.moves - int(p.visited.sum()) + 1)
            a = np.asarray(vals, float)
            rows.append({"curve": curve, "strategy": strategy, "fraction": f,
                         "mean": float(a.mean()), "sd": float(a.std(ddof=1)), "maps": maps})
        assert all(s == cellsets[0] for s in cellsets)  # paired: the same voxels everywhere
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--maps", type=int, default=20)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--no-7", action="store_true", help="skip iteration 7 (2.1M voxels)")
    args = ap.parse_args(argv)
    warm_up()
    out: dict = {"machine": machine()}
    print(f"machine: {out['machine']}")

    out["plan"] = []
    for k in (6,) if args.no_7 else (6, 7):
        for curve in ("hilbert3d", "gilbert3d", "boustrophedon3d"):
            r = plan_time(curve, k, 0.30, args.repeat if k < 7 else max(1, args.repeat - 1))
            out["plan"].append(r)
            print(f"plan  {curve:16s} it {k} ({r['voxels']:,} voxels, 30 %): "
                  f"{r['total_s']:.2f} s from nothing, planner {r['planner_s']:.2f} s, "
                  f"{r['moves']:,} moves, seed {r['seed']} (bar <= {r['bar_s']:g} s: "
                  f"{'met' if r['ok'] else 'MISSED'})", flush=True)

    top = 6 if args.no_7 else 7
    small = per_move("hilbert3d", 4, 0.30, args.maps, 2 * args.repeat)
    big = per_move("hilbert3d", top, 0.30, 1, args.repeat)
    out["per_move"] = {"iteration_4_ns": small * 1e9, f"iteration_{top}_ns": big * 1e9,
                       "ratio": big / small, "bar": 2.0}
    print(f"per move hilbert3d/paper, 30 %: it 4 {small * 1e9:.0f} ns, it {top} "
          f"{big * 1e9:.0f} ns, ratio {big / small:.2f} (bar <= 2: "
          f"{'met' if big / small <= 2 else 'MISSED'})", flush=True)

    out["revisits"] = rows = revisits(4, args.maps)
    print(f"\nrevisits at order 4 (4,096 voxels), mean +- sd over {args.maps} maps")
    print("| obstacles | " + " | ".join(f"{c} / {s}" for c, s in COMBOS) + " |")
    print("|---" * (len(COMBOS) + 1) + "|")
    for f in FRACTIONS:
        cells = [f"{r['mean']:.0f} ± {r['sd']:.0f}" for r in rows if r["fraction"] == f]
        print(f"| {f:.0%} | " + " | ".join(cells) + " |")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

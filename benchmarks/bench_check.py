"""``sfc-viewer check`` over a folder of generated cases (issue 30): ``--workers 2`` against 1.

    .venv/bin/python benchmarks/bench_check.py [--cases 200] [--iteration 6] [--repeat 3]
                                               [--json out.json]

The cases are written to a temporary folder: Hilbert at ``--iteration`` (4,096 cells at 6),
seeded random clutter (``obstacles.random``, 5 to 35 % of the cells, seed = the case's
number), each with an ``expect`` from its own run (``sfc_core.expect.expect_from_values``,
margin 0), so every case passes.  Each timing is the whole ``sfc-viewer check DIR --quiet``
process (its start, its pool, every load, run and bound), best of ``--repeat``, with the
CPU seconds it and its workers used; the load average is read before and after: on a machine
whose cores are taken by other work a second worker finds no core to run on.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sfc_core.case import measure  # noqa: E402
from sfc_core.expect import expect_from_values  # noqa: E402
from sfc_core.experiments.bench import machine  # noqa: E402
from sfc_core.scenario import parse_scenario  # noqa: E402

KEYS = ["coverage", "moves", "revisits", "detected", "undetected", "finished", "reachable"]
CLI = [sys.executable, "-c", "from app.cli import main; raise SystemExit(main())"]


def write_cases(folder: Path, count: int, iteration: int) -> None:
    for i in range(count):
        doc = {"name": f"generated {i}", "curve": "hilbert", "iteration": iteration,
               "start": 0, "obstacles": {"random": {"fraction": 0.05 + 0.3 * (i % 7) / 6,
                                                    "seed": i}}}
        values, _ = measure(parse_scenario(json.dumps({**doc, "expect": {"finished": True}})),
                            KEYS)
        doc["expect"] = expect_from_values(values, 0.0, keys=KEYS)
        (folder / f"case_{i:03d}.json").write_text(json.dumps(doc))


def time_check(folder: Path, workers: int, repeat: int) -> tuple[list[float], list[float]]:
    """(wall seconds, CPU seconds of the process and its workers) of each round."""
    out, cpu = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        ran = subprocess.run([*CLI, "check", str(folder), "--workers", str(workers), "--quiet"],
                             cwd=REPO, capture_output=True, text=True)
        out.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if ran.returncode != 0:
            raise SystemExit(f"check failed ({ran.returncode}): {ran.stderr or ran.stdout}")
    return out, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--iteration", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="write the figures here too")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="sfc-check-bench-") as d:
        folder = Path(d)
        write_cases(folder, args.cases, args.iteration)
        time_check(folder, 1, 1)  # warm: numba's cache on disk, the page cache
        load_before = os.getloadavg()
        one, cpu_one = time_check(folder, 1, args.repeat)
        two, cpu_two = time_check(folder, 2, args.repeat)
        load_after = os.getloadavg()
    table = {"machine": machine(), "cases": args.cases, "iteration": args.iteration,
             "repeat": args.repeat, "workers_1_seconds": one, "workers_2_seconds": two,
             "workers_1_cpu_seconds": cpu_one, "workers_2_cpu_seconds": cpu_two,
             "best_1": min(one), "best_2": min(two), "speedup": min(one) / min(two),
             "load_average_before": load_before, "load_average_after": load_after}
    print(json.dumps(table, indent=1))
    print(f"{args.cases} cases at iteration {args.iteration}: --workers 1 {min(one):.2f} s, "
          f"--workers 2 {min(two):.2f} s ({min(one) / min(two):.2f}x), best of {args.repeat}; "
          f"CPU {min(cpu_one):.2f} s against {min(cpu_two):.2f} s; "
          f"load average {load_before[0]:.2f} -> {load_after[0]:.2f}", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

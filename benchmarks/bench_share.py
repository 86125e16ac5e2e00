"""Shared replays (issue 23): how big ``sfc-viewer share`` files are and how long they take.

    .venv/bin/python benchmarks/bench_share.py [--json out.json] [--repeat 3]

Everything runs through ``app.pipeline.replay`` (a headless controller plans, the viewer's
SceneView draws each frame, viser's serializer writes the page).  Timed from the scenario to
the written file, numba's compile and viser's import paid first on a tiny run; best of
``--repeat``.  Bars: Example 1 <= 6 MB and <= 3 s; a 64 x 64 run at 20 % obstacles <= 25 MB;
a run too big for ``--max-mb`` is thinned to fit.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from app.pipeline.replay import ShareOptions, build_replay, client_bytes  # noqa: E402
from sfc_core.experiments.bench import machine  # noqa: E402
from sfc_core.scenario import parse_scenario  # noqa: E402


def clutter(iteration: int, fraction: float, seed: int = 0):
    doc = {"name": f"{2 ** iteration}x{2 ** iteration} at {fraction:.0%}", "curve": "hilbert",
           "iteration": iteration, "start": 0,
           "obstacles": {"random": {"fraction": fraction, "seed": seed}}}
    return parse_scenario(json.dumps(doc).encode())


def timed(scenario, options: ShareOptions, repeat: int, out: Path) -> dict:
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = build_replay(scenario, options)
        r.save(out)
        dt = time.perf_counter() - t0
        if best is None or dt < best[0]:
            best = (dt, r)
    assert best is not None
    dt, r = best
    return {"seconds": round(dt, 3), "bytes": out.stat().st_size,
            "mb": round(out.stat().st_size / 1e6, 2), "frames": r.frames,
            "steps": r.total, "steps_per_frame": r.steps_per_frame, "thinned": r.thinned}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "run.html"
        build_replay(clutter(2, 0.0), ShareOptions())  # compile and import first
        rows = {
            "example1": timed("example1", ShareOptions(), args.repeat, out),
            "64x64_20pct": timed(clutter(6, 0.2), ShareOptions(), 1, out),
            "64x64_20pct_every_step": timed(clutter(6, 0.2), ShareOptions(steps_per_frame=1),
                                            1, out),
            "128x128_20pct_max_mb_5": timed(clutter(7, 0.2), ShareOptions(max_mb=5), 1, out),
        }
    doc = {"machine": machine(), "client_bytes": client_bytes(), "rows": rows}
    print(json.dumps(doc, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

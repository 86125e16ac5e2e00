"""Recorded runs (issue 15): how long ``sfc-viewer record`` takes, start to file.

    .venv/bin/python benchmarks/bench_record.py [--json out.json] [--repeat 3]

Everything runs through ``app.pipeline.record`` (the timeline's run, its frames, the encoder);
nothing here renders or plans.  Timed from the scenario to the finished file, numba's
compile paid first on a tiny run; best of ``--repeat``:

  - Example 1 (static_scenarios/example1.json, 66 events, one frame each) as an 800 px GIF
    (bar <= 5 s);
  - an iteration-6 Hilbert run (64 x 64 cells, 20 % uniform clutter, seed 0) at 50 steps
    per frame, as an 800 px GIF (bar <= 30 s), and as an MP4 where imageio-ffmpeg is
    installed.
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

from app.pipeline.record import RecordOptions, have_ffmpeg, record_run, scenario_run  # noqa: E402
from app.session.timeline import Run  # noqa: E402
from sfc_core.experiments.bench import machine  # noqa: E402
from sfc_core.layout import lattice_layout  # noqa: E402
from sfc_core.map.clutter import random_mask  # noqa: E402
from sfc_core.scenario import load_scenario  # noqa: E402

EXAMPLE1 = REPO / "static_scenarios" / "example1.json"


def example1_run() -> Run:
    return scenario_run(load_scenario(EXAMPLE1))


def iteration6_run() -> Run:
    layout = lattice_layout("hilbert", 6)
    mask = random_mask(layout.n, fraction=0.2, seed=0)
    run = Run(layout, mask, 0)
    while run.advance(1 << 20):
        pass
    return run


def timed(make, out: Path, options: RecordOptions, repeat: int) -> dict:
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        run = make()
        res = record_run(run, out, options, title="bench")
        s = time.perf_counter() - t0
        if best is None or s < best["seconds"]:
            best = {"seconds": round(s, 3), "frames": res.frames, "events": res.events,
                    "bytes": res.bytes}
    assert best is not None
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        record_run(example1_run(), tmp / "warm.gif", RecordOptions(size=64))  # compile
        rows = {
            "example1_gif": dict(timed(example1_run, tmp / "e1.gif", RecordOptions(),
                                       args.repeat), bar_seconds=5),
            "iteration6_gif_50": dict(timed(iteration6_run, tmp / "i6.gif",
                                            RecordOptions(steps_per_frame=50), args.repeat),
                                      bar_seconds=30),
        }
        if have_ffmpeg():
            rows["iteration6_mp4_50"] = dict(timed(
                iteration6_run, tmp / "i6.mp4", RecordOptions(steps_per_frame=50),
                args.repeat), bar_seconds=30)
    out = {"machine": machine(), "repeat": args.repeat, "size_px": 800, "fps": 20,
           "rows": rows}
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    for name, r in rows.items():
        ok = "ok" if r["seconds"] <= r["bar_seconds"] else "OVER THE BAR"
        print(f"{name}: {r['seconds']:.2f} s ({r['frames']} frames of {r['events']} events, "
              f"{r['bytes'] / 1024:.0f} KiB), bar {r['bar_seconds']} s: {ok}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The viewer's trajectory (issue 14) on the server: time to smooth + draw a finished run at
iterations 6 and 8 (25 % clustered random obstacles), per method; prints one JSON table.

    .venv/bin/python benchmarks/bench_trajectory_viewer.py [--iterations 6,8] [--methods arc,dubins]

For each: the waypoints, ``smooth_s`` (``smooth_snapshot``: the core's smooth + certify on
the snapshot), ``draw_s`` (the scene layer turning that result into nodes: the footprint
image and, up to 64 x 64, the curve's line segments), ``frame_s`` (a whole refresh with the
trajectory due: snapshot, smoothing, drawing and the panel's certificate), the line
segments and PNG bytes sent.  The first smoothing of a process compiles the core's numba
kernels, so a warm-up run on Example 1 comes first.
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


def scenario(k: int) -> bytes:
    return json.dumps({
        "name": f"bench: iteration {k}, clustered 25%", "curve": "hilbert", "iteration": k,
        "start": 0, "obstacles": {"random": {"fraction": 0.25, "clustering": 0.6,
                                             "seed": 7}}}).encode()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", default="6,8")
    ap.add_argument("--methods", default="arc,dubins")
    args = ap.parse_args()
    from app.session.trajectory import METHOD_DEFAULT_R, TrajectorySettings, smooth_snapshot
    from app.viewer import build_app

    tmp = Path(tempfile.mkdtemp())
    app = build_app("127.0.0.1", 0, None, tmp / "last.json", start_loop=False)
    rows = []
    try:
        c, view, panel = app.controller, app.view, app.panel
        layer = view.trajectory
        c.load_static("example1")
        c.run_to_end()
        for m in args.methods.split(","):  # warm-up: numba compiles
            smooth_snapshot(c.snapshot(), TrajectorySettings(m, METHOD_DEFAULT_R[m], 0.25))
        for k in (int(v) for v in args.iterations.split(",")):
            c.load_upload(f"it{k}.json", scenario(k))
            c.run_to_end()
            app.refresh()
            for m in args.methods.split(","):
                settings = TrajectorySettings(m, METHOD_DEFAULT_R[m], 0.25)
                snap = c.snapshot()
                t0 = time.perf_counter()
                res = smooth_snapshot(snap, settings)
                smooth_s = time.perf_counter() - t0
                layer.overlay.set_enabled(True)
                layer.overlay.set_settings(method=m, turning_radius=settings.turning_radius)
                layer.overlay.result = res  # drawn as is: the layer's own cost
                layer.clear()
                before = view.traffic.bytes.get("trajectory", 0)
                t0 = time.perf_counter()
                layer.update(snap, layer.grid_key)
                draw_s = time.perf_counter() - t0
                sent = view.traffic.bytes.get("trajectory", 0) - before
                layer.overlay.result = None  # a whole frame with the smoothing due
                t0 = time.perf_counter()
                app.refresh()
                panel.sync(c.snapshot(), force=True)
                frame_s = time.perf_counter() - t0
                a = res.agents[0]
                rows.append({
                    "iteration": k, "method": m, "waypoints": a.waypoints,
                    "samples": len(a.trajectory.samples), "smooth_s": round(smooth_s, 3),
                    "draw_s": round(draw_s, 3), "frame_s": round(frame_s, 3),
                    "line_segments": sum(len(h.points) for h in layer.lines.values()),
                    "bytes": sent, "fallbacks": res.fallbacks,
                    "violations": res.violations})
                layer.overlay.set_enabled(False)
                app.refresh()
    finally:
        app.stop()
    print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

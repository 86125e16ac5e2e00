"""The 3D viewer's bars (issue 13) at iteration 5 (32,768 voxels): server time of a planner
step (controller step + scene draw + panel sync, as the viewer loop does per frame) and the
time until headless Chromium shows the first frame of the voxels.

    python benchmarks/bench_voxels.py [--iteration 5] [--steps 400] [--no-browser]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--curve", default="hilbert3d")
    ap.add_argument("--iteration", type=int, default=5)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args()
    from app.viewer import build_app

    tmp = Path(tempfile.mkdtemp())
    app = build_app("127.0.0.1", 0, None, tmp / "last.json", start_loop=False)
    try:
        c = app.controller
        c.set_curve(args.curve)
        c.set_iteration(args.iteration)
        t0 = time.perf_counter()
        app.refresh()
        print(f"{args.curve} iteration {args.iteration}: {len(c.snapshot().cells):,} voxels; "
              f"first frame built on the server in {time.perf_counter() - t0:.3f} s")
        for _ in range(20):  # warm-up
            c.step(1)
            app.refresh()
        ts = []
        for _ in range(args.steps):
            t = time.perf_counter()
            c.step(1)
            app.refresh()
            ts.append(time.perf_counter() - t)
        ms = np.array(ts) * 1e3
        print(f"step (server): median {np.median(ms):.2f} ms, mean {ms.mean():.2f} ms, "
              f"p95 {np.percentile(ms, 95):.2f} ms over {args.steps} steps")
        if args.no_browser:
            return
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            b = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=[
                "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync"])
            page = b.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(120_000)
            t = time.perf_counter()
            page.goto(app.url)
            page.wait_for_function(
                "() => window.__viserMutable && "
                "window.__viserMutable.nodeRefFromName['/voxels/obstacles/0']")
            page.wait_for_function("() => window.__viserTestpoints.rendererInfo.render"
                                   ".triangles > 10000")
            print(f"first frame in Chromium (goto to voxels rendered): "
                  f"{time.perf_counter() - t:.2f} s")
            b.close()
    finally:
        app.stop()


if __name__ == "__main__":
    main()

"""Frames a second a tab renders while playing at 100 steps/s (issue 22 §5), in Debian's
Chromium with software GL (SwiftShader), at 64 x 64, 256 x 256 and 1024 x 1024 with 20 %
random obstacles.  The tab's own renderer counts its frames (three.js renderer.info), over
``--seconds`` of play after a warm-up.  Prints one JSON line per size with the load average.

    .venv/bin/python benchmarks/bench_fps.py [--seconds 10] [--iterations 6 8 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--iterations", type=int, nargs="+", default=[6, 8, 10])
    ap.add_argument("--speed", type=float, default=100.0)
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    from app.viewer import build_app

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        for k in args.iterations:
            with tempfile.TemporaryDirectory() as tmp:
                app = build_app("127.0.0.1", 0, None, Path(tmp) / "last.json")
                try:
                    c = app.controller
                    c.set_iteration(k)
                    c.set_random(0.2, 0.0, 1)
                    ctx = b.new_context(viewport={"width": 1280, "height": 800})
                    page = ctx.new_page()
                    page.set_default_timeout(300_000)
                    page.goto(app.url)
                    page.wait_for_function(
                        "() => window.__viserTestpoints && "
                        "window.__viserTestpoints.rendererInfo.render.frame > 3")
                    time.sleep(3.0)
                    frame = ("() => [window.__viserTestpoints.rendererInfo.render.frame,"
                             " performance.now()]")
                    c.set_speed(args.speed)
                    c.play()
                    time.sleep(2.0)  # warm-up
                    f0, t0 = page.evaluate(frame)
                    s0 = c.snapshot().t
                    time.sleep(args.seconds)
                    f1, t1 = page.evaluate(frame)
                    s1 = c.snapshot().t
                    c.pause()
                    print(json.dumps({
                        "side": 2 ** k, "fps": round((f1 - f0) / ((t1 - t0) / 1000), 1),
                        "steps_per_s": round((s1 - s0) / args.seconds, 1),
                        "server_frames_held": app.view.cell_layer.holds,
                        "overlay_cells": app.view.cell_layer.overlay_cells,
                        "load_avg_1min": round(os.getloadavg()[0], 1),
                        "cpus": os.cpu_count(), "python": platform.python_version()}),
                        flush=True)
                    ctx.close()
                finally:
                    app.stop()
        b.close()


if __name__ == "__main__":
    main()

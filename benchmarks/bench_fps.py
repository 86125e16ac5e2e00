"""Frames a second a tab renders while playing at 100 steps/s (issue 22 §5), in Debian's
Chromium with software GL (SwiftShader), at 64 x 64, 256 x 256 and 1024 x 1024 with 20 %
random obstacles.  The tab's own renderer counts its frames (three.js renderer.info), over
``--seconds`` of play after a warm-up.  Prints one JSON line per size with the load average.

The frame rate alone swings with the machine's load (other work shares its two cores), so
each line also gives the CPU time a rendered frame cost Chromium's GPU process
(SwiftShader draws the frame there, on several threads) and its renderer (the page's
JavaScript: viser's messages, React, three.js), and the CPU time a second this server
took.  Those hold far steadier under load; ``fps_if_alone`` is what two idle cores could
render with them: (2 cores - the server's share) / (GPU + renderer per frame), an upper
bound that assumes they overlap perfectly.

    .venv/bin/python benchmarks/bench_fps.py [--seconds 10] [--iterations 6 8 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import tempfile
import time
from pathlib import Path


def _cpu_seconds() -> dict[str, float]:
    """CPU seconds so far of this process ("server") and of each kind of Chromium process
    under it (``--type=gpu-process``, ``renderer``, ...), read from /proc."""
    tck = os.sysconf("SC_CLK_TCK")
    parent: dict[int, int] = {}
    for d in os.listdir("/proc"):
        try:
            with open(f"/proc/{d}/stat") as f:
                st = f.read()
            parent[int(d)] = int(st[st.rindex(")") + 2:].split()[1])
        except (OSError, ValueError):
            continue
    me = os.getpid()
    mine, todo = [], [me]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        mine += kids
        todo += kids
    t = os.times()
    out = {"server": t.user + t.system}
    for pid in mine:
        try:
            with open(f"/proc/{pid}/cmdline") as f:
                cmd = f.read().replace("\0", " ")
            with open(f"/proc/{pid}/stat") as f:
                st = f.read()
        except OSError:
            continue
        if "chromium" not in cmd:
            continue
        m = re.search(r"--type=(\S+)", cmd)
        kind = m.group(1) if m else "browser"
        fields = st[st.rindex(")") + 2:].split()
        out[kind] = out.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tck
    return out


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
                    calls = "() => window.__viserTestpoints.rendererInfo.render.calls"
                    c.set_speed(args.speed)
                    c.play()
                    time.sleep(2.0)  # warm-up
                    f0, t0 = page.evaluate(frame)
                    s0 = c.snapshot().t
                    cpu0 = _cpu_seconds()
                    time.sleep(args.seconds)
                    f1, t1 = page.evaluate(frame)
                    cpu1 = _cpu_seconds()
                    draw_calls = page.evaluate(calls)  # in the last frame drawn
                    s1 = c.snapshot().t
                    frames = max(1, f1 - f0)
                    per = {k: round(1000 * (cpu1.get(k, 0.0) - cpu0.get(k, 0.0)) / frames, 1)
                           for k in ("gpu-process", "renderer")}
                    server = 1000 * (cpu1["server"] - cpu0["server"]) / args.seconds
                    c.pause()
                    print(json.dumps({
                        "side": 2 ** k, "fps": round((f1 - f0) / ((t1 - t0) / 1000), 1),
                        "steps_per_s": round((s1 - s0) / args.seconds, 1),
                        "cpu_ms_per_frame": per,
                        "server_cpu_ms_per_s": round(server), "draw_calls": draw_calls,
                        "fps_if_alone": round(max(0.0, 2000 - server)
                                              / max(1e-3, sum(per.values())), 1),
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

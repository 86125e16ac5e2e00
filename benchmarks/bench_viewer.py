"""Viewer benchmarks at iteration 8 (65,536 cells); prints one JSON table.

    .venv/bin/python benchmarks/bench_viewer.py [--speeds 300,1000,10000] [--no-browser]
    .venv/bin/python benchmarks/bench_viewer.py --startup 5   # Example 1's first frame only

Server side (no browser connected, the real Controller, SceneView and Panel):
  - scene_build_s: the first draw of an iteration-8 scenario (cell image, markers, layers)
    and the redraw after switching 5 -> 8 (target <= 0.5 s);
  - frame_ms: one animation frame while playing a whole run: controller.tick + snapshot,
    then view.draw + panel.sync inside server.atomic() (target <= 5 ms);
  - bytes: everything queued for the wire while animating the whole run, measured twice:
    the view's own count (array payload + a per-message estimate) and viser's messages
    serialised exactly as its websocket does (msgpack + binary buffers), scene and GUI
    apart; compared with the final path (line segments) plus the final cell image
    (target <= 3x).
Headless Debian chromium (skipped with --no-browser or when /usr/bin/chromium is missing):
  - startup_to_first_frame_s: from starting the ``sfc-viewer`` command to the first frame
    that shows the cell image (target <= 5 s), for Example 1 and an iteration-8 scenario;
  - switch_5_to_10_s: typing 10 into the Iteration box at iteration 5 until the new
    1024 x 1024 texture is on screen (target <= 6 s).
Run to end at iteration 10 (1,048,576 cells, 30 % random obstacles; ``--run-to-end`` runs
only this part), in the real viewer (controller, view, panel and the drawing loop):
  - end_to_end_s: from Run to end until the loop has drawn the finished run, against the
    headless planner on the same map (target <= 3x);
  - cancel_latency_s: from a Cancel at several points of the run until the run is paused
    (target <= 0.5 s);
  - the longest wait for the controller's lock and the longest stall of a 10 ms ticker
    thread while the run goes on (how long another tab or callback could be kept waiting);
  - with chromium: the same run and a Cancel clicked in the page.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

CHROMIUM = "/usr/bin/chromium"
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update",
               "--disable-sync"]
SCENARIO_8 = {
    "name": "bench: iteration 8, clustered 25%",
    "curve": "hilbert",
    "iteration": 8,
    "start": 0,
    "obstacles": {"random": {"fraction": 0.25, "clustering": 0.6, "seed": 7}},
}


def _stats(values) -> dict:
    a = np.asarray(values, float) * 1e3
    return {"mean": round(float(a.mean()), 3), "p50": round(float(np.percentile(a, 50)), 3),
            "p95": round(float(np.percentile(a, 95)), 3), "max": round(float(a.max()), 3),
            "frames": int(len(a))}


class WireMeter:
    """Wraps viser's outgoing queue and sizes each message the way its websocket
    serialises it (msgpack of the message dict + the raw binary buffers)."""

    def __init__(self, server) -> None:
        import msgspec

        self.enc = msgspec.msgpack.encode
        self.ws = server._websock_server  # benchmark-only peek at viser's internals
        self.orig = self.ws.queue_message
        self.scene = 0
        self.gui = 0
        self.on = False
        self.ws.queue_message = self._queue

    def _queue(self, message) -> None:
        if self.on:
            buffers: list = []
            d = message.as_serializable_dict(buffers)
            n = len(self.enc(d)) + sum(b.nbytes for b in buffers)
            if type(message).__name__.startswith("Gui"):
                self.gui += n
            else:
                self.scene += n
        self.orig(message)


def bench_server(speeds: list[float]) -> dict:
    import viser

    from app.gui import Panel
    from app.scene.view import SceneView
    from app.session import Controller

    out: dict = {}
    tmp = Path(tempfile.mkdtemp(prefix="sfc-bench-"))
    scen = tmp / "it8.json"
    scen.write_text(json.dumps(SCENARIO_8))

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        meter = WireMeter(server)
        c = Controller(scen, autosave=False)
        view = SceneView(server)
        panel = Panel(server, c, view)
        snap = c.snapshot()
        t0 = time.perf_counter()
        with server.atomic():
            view.draw(snap)
        build_first = time.perf_counter() - t0
        it5 = json.dumps(dict(SCENARIO_8, iteration=5)).encode()
        c.load_upload("it5.json", it5)
        with server.atomic():
            view.draw(c.snapshot())
        t0 = time.perf_counter()
        c.set_iteration(8)
        t1 = time.perf_counter()
        snap = c.snapshot()
        t2 = time.perf_counter()
        with server.atomic():
            view.draw(snap)
            panel.sync(snap, force=True)
        t3 = time.perf_counter()
        out["scene_build_s"] = {
            "first_draw_iteration_8": round(build_first, 4),
            "switch_5_to_8_view_draw": round(t3 - t2, 4),
            "switch_5_to_8_controller": round(t1 - t0 + t2 - t1, 4),
            "target": 0.5,
        }

        # Back to the iteration-8 scenario itself (coarsening to 5 and back loses clutter).
        c.load_upload("it8.json", json.dumps(SCENARIO_8).encode())
        out["scenario"] = {"blocked": int(c.snapshot().blocked.sum()), **SCENARIO_8}
        runs = []
        sim_end = [0.0]
        for speed in speeds:
            c.reset()
            c.set_speed(speed)
            snap = c.snapshot()
            with server.atomic():
                view.draw(snap)
            view.traffic.reset()
            meter.scene = meter.gui = 0
            meter.on = True
            c.play()
            ctrl_s, view_s, total_s = [], [], []
            # Played in simulated time (faster than real time): the view's and the panel's
            # throttles read this clock, which advances one frame per frame.
            dt = 1.0 / view.frame_rate(speed)
            sim = [max(time.perf_counter(), sim_end[0])]  # never going back in time
            sim0 = sim[0]
            view.clock = panel.clock = lambda: sim[0]  # noqa: B023 (this run's clock until the next)
            while True:
                sim[0] += dt
                t0 = time.perf_counter()
                c.tick(dt)
                snap = c.snapshot()
                t1 = time.perf_counter()
                with server.atomic():
                    view.draw(snap)
                    panel.sync(snap)
                t2 = time.perf_counter()
                ctrl_s.append(t1 - t0)
                view_s.append(t2 - t1)
                total_s.append(t2 - t0)
                if getattr(snap.mode, "value", snap.mode) != "running":
                    break
            meter.on = False
            sim_end[0] = sim[0]
            view.clock = panel.clock = time.perf_counter
            final_path = view.path.count * 2 * 3 * 4  # float32 line segments
            # From 128 x 128 the older path is one image (PathImage): the final scene holds it
            # instead of those segments, so the ratios below stay "sent / what is drawn".
            final_path_image = len(view.path_image.last_png or b"")
            final_png = len(view.last_png or b"")
            final = final_path + final_path_image + final_png
            runs.append({
                "speed_steps_per_s": speed,
                "events": int(snap.t),
                "moves": int(snap.metrics["moves"]),
                "frames": len(total_s),
                "frame_rate_hz": view.frame_rate(speed),
                "simulated_play_s": round(sim[0] - sim0, 1),
                "frame_ms_view_and_panel": _stats(view_s),
                "frame_ms_controller_tick_and_snapshot": _stats(ctrl_s),
                "frame_ms_total": _stats(total_s),
                "final_bytes": {"path_segments": final_path, "path_image_png": final_path_image,
                                "cell_image_png": final_png, "sum": final},
                "sent_bytes_view_count": view.traffic.total,
                "sent_bytes_view_by_layer": dict(view.traffic.bytes),
                "sent_bytes_wire_scene": meter.scene,
                "sent_bytes_wire_gui": meter.gui,
                "ratio_view_count": round(view.traffic.total / final, 3),
                "ratio_wire_scene": round(meter.scene / final, 3),
                "ratio_wire_scene_and_gui": round((meter.scene + meter.gui) / final, 3),
                "path_nodes_at_end": view.path.nodes,
                "image_refreshes": view.image_refreshes,
            })
        out["animation"] = runs
        out["frame_target_ms"] = 5.0
        out["bytes_ratio_target"] = 3.0
    finally:
        server.stop()
    return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


READY_JS = """() => {
  const m = window.__viserMutable, tp = window.__viserTestpoints;
  if (!m || !tp || !tp.rendererInfo) return false;
  const node = m.nodeRefFromName['/cells'];
  if (!node || tp.rendererInfo.render.triangles <= 0) return false;
  let w = 0;
  node.traverse((o) => { if (o.material && o.material.map && o.material.map.image)
                           w = o.material.map.image.width; });
  return w > 0 ? {w: w, frame: tp.rendererInfo.render.frame} : false;
}"""

TEXTURE_WIDTH_JS = """(want) => {
  const m = window.__viserMutable;
  const node = m && m.nodeRefFromName['/cells'];
  if (!node) return false;
  let w = 0;
  node.traverse((o) => { if (o.material && o.material.map && o.material.map.image)
                           w = o.material.map.image.width; });
  return w === want ? window.__viserTestpoints.rendererInfo.render.frame : false;
}"""


def _wait_rendered(page, first_frame_js: str, arg=None, timeout_s: float = 120.0):
    """Wait for the JS condition, then for two more rendered frames; returns its value."""
    h = page.wait_for_function(first_frame_js, arg=arg, timeout=timeout_s * 1e3,
                               polling="raf")
    v = h.json_value()
    frame = v["frame"] if isinstance(v, dict) else int(v)
    page.wait_for_function(
        "(f) => window.__viserTestpoints.rendererInfo.render.frame >= f + 2", arg=frame,
        timeout=timeout_s * 1e3, polling="raf")
    return v


def bench_startup(browser, scenario: Path | None, label: str) -> dict:
    port = _free_port()
    home = Path(tempfile.mkdtemp(prefix="sfc-home-"))
    env = dict(os.environ, HOME=str(home), SFC_VIEWER_AUTOSAVE=str(home / "last.json"))
    exe = REPO / ".venv" / "bin" / "sfc-viewer"
    # Without the checkout's own venv (a git worktree), the same entry point from this
    # checkout's code: sfc-viewer from another venv would run that venv's copy.
    cmd = ([str(exe)] if exe.exists() else [sys.executable, "-m", "app.cli"]) + \
        ["--port", str(port)]
    if scenario is not None:
        cmd += ["--scenario", str(scenario)]
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            cwd=str(REPO))
    try:
        url = f"http://127.0.0.1:{port}/"
        while True:  # the URL answers once the server is up
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                    break
            except OSError:
                if proc.poll() is not None:
                    assert proc.stdout is not None  # stdout=PIPE
                    raise RuntimeError(proc.stdout.read().decode()) from None
                if time.perf_counter() - t0 > 30:
                    raise RuntimeError("sfc-viewer did not start") from None
                time.sleep(0.02)
        t_up = time.perf_counter() - t0
        page.goto(url)
        v = _wait_rendered(page, READY_JS)
        t_frame = time.perf_counter() - t0
        return {"scenario": label, "server_listening_s": round(t_up, 3),
                "first_frame_s": round(t_frame, 3), "texture_width": v["w"], "target": 5.0}
    finally:
        page.close()
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


def bench_switch(browser) -> dict:
    from app.viewer import build_app

    tmp = Path(tempfile.mkdtemp(prefix="sfc-bench-"))
    scen = tmp / "it5.json"
    scen.write_text(json.dumps(dict(SCENARIO_8, name="bench: iteration 5", iteration=5)))
    app = build_app("127.0.0.1", 0, scen, tmp / "last.json")
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        page.goto(app.url)
        v = _wait_rendered(page, READY_JS)
        assert v["w"] == 512, v
        page.get_by_role("tab", name="Edit").click()
        lab = page.locator("label", has_text="Iteration").first
        box = page.locator(f'[id="{lab.get_attribute("for")}"]').locator("xpath=..").locator(
            "input.mantine-NumberInput-input")
        box.fill("10")
        t0 = time.perf_counter()
        box.press("Enter")
        deadline = time.time() + 60
        while app.controller.snapshot().iteration != 10:
            if time.time() > deadline:
                raise RuntimeError("iteration 10 never reached the server")
            time.sleep(0.005)
        t_server = time.perf_counter() - t0
        _wait_rendered(page, TEXTURE_WIDTH_JS, arg=1024)
        t_total = time.perf_counter() - t0
        return {"switch_5_to_10_s": round(t_total, 3),
                "server_has_iteration_10_s": round(t_server, 3),
                "view_build_s_iteration_10": round(app.view.last_build_seconds, 3),
                "png_bytes_iteration_10": len(app.view.last_png), "target": 6.0}
    finally:
        page.close()
        app.stop()


SCENARIO_10 = {
    "name": "bench: iteration 10, 30% random",
    "curve": "hilbert",
    "iteration": 10,
    "start": 0,
    "obstacles": {"random": {"fraction": 0.3, "clustering": 0.0, "seed": 1}},
}


class _Probe:
    """Another tab, as far as the server can tell: a thread that takes the controller's
    lock every 10 ms and records how long it waited, and how late its own ticks came (the
    GIL held elsewhere)."""

    def __init__(self, lock) -> None:
        import threading

        self.lock = lock
        self.lock_wait = 0.0
        self.stall = 0.0
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            t0 = time.perf_counter()
            with self.lock:
                pass
            t1 = time.perf_counter()
            self.lock_wait = max(self.lock_wait, t1 - t0)
            time.sleep(0.01)
            self.stall = max(self.stall, time.perf_counter() - t1 - 0.01)

    def stop(self) -> dict:
        self._stop.set()
        self._th.join()
        return {"max_lock_wait_s": round(self.lock_wait, 4),
                "max_ticker_stall_s": round(max(self.stall, 0.0), 4)}


def _wait_drawn(app, timeout: float = 120.0):
    """Wait until the loop has drawn the controller's newest snapshot, not busy."""
    deadline = time.perf_counter() + timeout
    while time.perf_counter() < deadline:
        snap = app.controller.snapshot()
        drawn = app._drawn_version
        if not snap.busy and not app.panel.running_to_end and drawn is not None \
                and drawn[0] == snap.version:
            return snap
        time.sleep(0.002)
    raise RuntimeError("the viewer never drew the end of the run")


def bench_run_to_end(repeat: int = 3, browser=None) -> dict:
    from app.viewer import build_app
    from sfc_core.metrics import compute_metrics
    from sfc_core.planner import plan
    from sfc_core.grid import graph_for

    tmp = Path(tempfile.mkdtemp(prefix="sfc-bench-"))
    scen = tmp / "it10.json"
    scen.write_text(json.dumps(SCENARIO_10))
    app = build_app("127.0.0.1", 0, scen, tmp / "last.json")
    c, panel = app.controller, app.panel
    try:
        snap = _wait_drawn(app)
        blocked, start = snap.blocked.copy(), int(snap.start)
        graph = graph_for("hilbert", 10)
        headless, metrics_s, events = [], [], 0
        viewer, phases, probes = [], [], []
        for _ in range(repeat):  # interleaved, so a busy spell weighs on both alike
            t0 = time.perf_counter()
            run = plan(graph, blocked, start)
            t1 = time.perf_counter()
            compute_metrics(run)
            headless.append(t1 - t0)
            metrics_s.append(time.perf_counter() - t1)
            events = len(run.log)
            del run
            c.reset()
            _wait_drawn(app)
            probe = _Probe(c.lock)
            t0 = time.perf_counter()
            panel.run.run_to_end(None)  # what the button's callback does
            while panel.running_to_end:
                time.sleep(0.001)
            t_thread = time.perf_counter() - t0
            snap = _wait_drawn(app)
            viewer.append(time.perf_counter() - t0)
            probes.append(probe.stop())
            assert snap.finished and snap.t == events, (snap.t, events)
            phases.append({"run_to_end_returned_s": round(t_thread, 3),
                           "last_frame_draw_s": round(app.view.last_frame_seconds, 3)})
        best_h, best_v = min(headless), min(viewer)
        out = {
            "scenario": SCENARIO_10, "cells": graph.n, "events": events,
            "headless_plan_s": {"best": round(best_h, 3), "all": [round(x, 3) for x in headless]},
            "headless_metrics_s": round(min(metrics_s), 3),
            "end_to_end_s": {"best": round(best_v, 3), "all": [round(x, 3) for x in viewer]},
            "ratio_best": round(best_v / best_h, 2),
            "ratio_target": 3.0,
            "phases": phases,
            "responsiveness": probes,
        }

        cancels = []
        for delay in (0.05, 0.15, 0.3):
            c.reset()
            _wait_drawn(app)
            panel.run.run_to_end(None)
            time.sleep(delay)
            t0 = time.perf_counter()
            panel.run.cancel_clicked()
            while c.busy:
                time.sleep(0.0005)
            t_paused = time.perf_counter() - t0
            snap = _wait_drawn(app)
            t_drawn = time.perf_counter() - t0
            cancels.append({"after_s": delay, "paused_s": round(t_paused, 4),
                            "drawn_s": round(t_drawn, 4), "mode": snap.mode.value,
                            "paused_at_event": int(snap.t)})
        out["cancel_latency_s"] = cancels
        out["cancel_target_s"] = 0.5
        if browser is not None:
            def time_headless() -> float:
                t0 = time.perf_counter()
                plan(graph, blocked, start)
                return time.perf_counter() - t0

            out["browser"] = _bench_run_to_end_browser(browser, app, events, repeat,
                                                       time_headless)
        return out
    finally:
        app.stop()


def _wait_page_idle(page, frames: int = 3) -> None:
    """Let the page render the last update (a new 1024 x 1024 texture keeps software WebGL
    busy for a while) before the next click is timed."""
    f = page.evaluate("() => window.__viserTestpoints.rendererInfo.render.frame")
    page.wait_for_function(
        "(f) => window.__viserTestpoints.rendererInfo.render.frame >= f", arg=f + frames,
        polling="raf")


def _bench_run_to_end_browser(browser, app, events: int, repeat: int, headless) -> dict:
    """The same with a real page open: click Run to end until the server has drawn the
    end, against the headless planner timed with the page open too (software WebGL keeps
    chromium busy on the same two cores); then, in compare mode, Cancel."""
    c = app.controller
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        page.set_default_timeout(120_000)
        page.goto(app.url)
        _wait_rendered(page, READY_JS)
        # When the click reaches the server's callback (the page itself can be slow to
        # send it while software WebGL keeps its main thread busy).
        arrived: list[float] = []
        started = threading.Event()
        start_run = app.panel.run.run_to_end

        def timed(client):
            t = time.perf_counter()
            start_run(client)
            arrived.append(t)
            started.set()

        app.panel.run.run_to_end = timed
        plan_s, click_s, server_s = [], [], []
        for _ in range(repeat):
            plan_s.append(headless())
            c.reset()
            _wait_drawn(app)
            _wait_page_idle(page)
            arrived.clear()
            started.clear()
            t0 = time.perf_counter()
            page.get_by_role("button", name="Run to end").click()
            if not started.wait(60):
                raise RuntimeError("the Run to end click never reached the server")
            snap = _wait_drawn(app)
            t1 = time.perf_counter()
            click_s.append(t1 - t0)
            server_s.append(t1 - arrived[0])
            assert snap.finished and snap.t == events
        app.panel.run.run_to_end = start_run
        # Cancel: with compare on (B on moore, also iteration 10) the run lasts long enough
        # for a click that has to wait for the button to show.
        c.set_compare("moore", None)
        _wait_drawn(app)
        _wait_page_idle(page)
        page.get_by_role("button", name="Run to end").click()
        cancel = page.get_by_role("button", name="Cancel run")
        cancel.wait_for(state="visible")
        t0 = time.perf_counter()
        cancel.click()
        while c.busy:
            time.sleep(0.0005)
        paused = time.perf_counter() - t0
        snap = _wait_drawn(app)
        c.set_compare(None, None)
        return {"headless_plan_page_open_s": {"best": round(min(plan_s), 3),
                                              "all": [round(x, 3) for x in plan_s]},
                "click_to_drawn_s": {"best": round(min(click_s), 3),
                                     "all": [round(x, 3) for x in click_s]},
                "click_arrived_to_drawn_s": {"best": round(min(server_s), 3),
                                             "all": [round(x, 3) for x in server_s]},
                "ratio_best": round(min(click_s) / min(plan_s), 2),
                "ratio_best_from_arrival": round(min(server_s) / min(plan_s), 2),
                "cancel_click_to_paused_s": round(paused, 4),
                "mode_after_cancel": snap.mode.value, "paused_at_event": int(snap.t)}
    finally:
        page.close()


def _cpu_busy() -> tuple[int, int]:
    """(busy, total) jiffies of the whole machine, from /proc/stat."""
    a = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    return sum(a) - a[3] - a[4], sum(a)


def _busy_over(seconds: float) -> float:
    b0, t0 = _cpu_busy()
    time.sleep(seconds)
    b1, t1 = _cpu_busy()
    return (b1 - b0) / max(t1 - t0, 1)


def bench_startup_repeated(n: int, quiet: float = 0.10, wait_s: float = 60.0) -> dict:
    """Example 1's first frame ``n`` times, each after waiting (up to ``wait_s``) for a
    second with the machine under ``quiet`` busy: on a shared machine other work moves this
    figure by seconds, so each start says how busy the machine was."""
    from playwright.sync_api import sync_playwright

    runs = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
        try:
            for _ in range(n):
                deadline = time.time() + wait_s
                while (before := _busy_over(1.0)) >= quiet and time.time() < deadline:
                    pass
                r = bench_startup(browser, None, "default (Example 1)")
                r.update(busy_before=round(before, 2), load_average_1min=os.getloadavg()[0])
                runs.append(r)
        finally:
            browser.close()
    t = sorted(r["first_frame_s"] for r in runs)
    return {"runs": runs, "first_frame_s_best": t[0],
            "first_frame_s_median": float(np.median(t)), "target": 5.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="300,1000,10000",
                    help="steps per second of the animated runs")
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--run-to-end", action="store_true",
                    help="only the iteration-10 run to end and Cancel benchmark")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--startup", type=int, metavar="N", default=0,
                    help="only Example 1's first frame, N times (best and median)")
    args = ap.parse_args(argv)
    if args.startup:
        json.dump(bench_startup_repeated(args.startup), sys.stdout, indent=1)
    elif args.run_to_end:
        from sfc_core.experiments.bench import machine

        result: dict[str, Any] = {"machine": machine()}
        if not args.no_browser and Path(CHROMIUM).exists():
            from playwright.sync_api import sync_playwright

            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                            args=LAUNCH_ARGS)
                try:
                    result["run_to_end"] = bench_run_to_end(args.repeat, browser)
                finally:
                    browser.close()
        else:
            result["run_to_end"] = bench_run_to_end(args.repeat)
        json.dump(result, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    speeds = [float(s) for s in args.speeds.split(",")]
    result = {"iteration": 8, "cells": 65536, "server": bench_server(speeds),
              "run_to_end": bench_run_to_end(args.repeat)}
    if not args.no_browser and Path(CHROMIUM).exists():
        from playwright.sync_api import sync_playwright

        tmp = Path(tempfile.mkdtemp(prefix="sfc-bench-"))
        scen = tmp / "it8.json"
        scen.write_text(json.dumps(SCENARIO_8))
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                        args=LAUNCH_ARGS)
            try:
                result["browser"] = {
                    "startup": [bench_startup(browser, None, "default (Example 1)"),
                                bench_startup(browser, scen, "iteration 8")],
                    "switch": bench_switch(browser),
                }
            finally:
                browser.close()
    else:
        result["browser"] = "skipped"
    json.dump(result, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

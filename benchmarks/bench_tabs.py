"""Many tabs on one viewer: how far behind the server each tab's status line falls.

    .venv/bin/python benchmarks/bench_tabs.py [--tabs 10] [--speed 10000] [--seconds 30]

One viewer (the real build_app: controller, view, panel, drawing loop) on an iteration-8
scenario (65,536 cells); N headless Debian chromium tabs open on it; then one run plays at
``--speed`` steps/s for at most ``--seconds`` (it stops itself).  Each tab records, with a
MutationObserver, every change of the "step N / M" in its status line and when it happened;
the server records when it put each step into its own status line.  Offline:

  - lag: at each 50 ms of the play, for each tab, how long ago the server's status moved on
    from the step the tab shows (0 when the tab shows the server's current status line);
    worst and 95th percentile over all tabs;
  - gap: the server's status step minus the tab's, at the same moments (worst, in steps);
  - spread: the largest difference between two tabs' steps at one moment (the issue's
    55,000-step figure);
  - CPU: the server process's CPU % over the play, chromium's (all its processes), and the
    whole machine's busy share; RSS of the server and of chromium at the end;
  - frames the loop drew, how many loop periods it held back for tabs still applying earlier
    ones, and the probe round trip (a frame sent -> a tab answering it has applied it);
  - ``--no-hold`` runs the loop as it was before it held frames back, for comparison.

``--render-cost``: one tab only; how many frames a second chromium draws when asked for them
continuously, at the start of the run, at its end (the whole path drawn: its last segments as
lines, the rest as the path image), and at the end with the path hidden: what a tab's frame
costs, which bounds its lag.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from benchmarks.bench_viewer import CHROMIUM, LAUNCH_ARGS, SCENARIO_8, _cpu_busy  # noqa: E402

STEP_RE = re.compile(r"step ([\d,]+) / ([\d,]+)")

# Records every change of the status line's step, with the wall clock (Date.now() and
# Python's time.time() share the machine's clock).
OBSERVER_JS = r"""
() => {
  window.__sfcSteps = [];
  const re = /step ([\d,]+) \/ ([\d,]+)/;
  let last = null;
  const read = () => {
    const m = re.exec(document.body.innerText);
    if (m) {
      const s = parseInt(m[1].replace(/,/g, ''));
      if (s !== last) { last = s; window.__sfcSteps.push([Date.now() / 1000, s]); }
    }
  };
  read();
  new MutationObserver(read).observe(document.body,
      {subtree: true, childList: true, characterData: true});
  return last;
}
"""


def _cpu_s(procs) -> float:
    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.Error:
            pass
    return total


def _rss_mb(procs) -> float:
    total = 0
    for p in procs:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return round(total / 2**20, 1)


RENDERS_JS = "() => window.__viserTestpoints.rendererInfo.render.frame"


def _chromium(me: psutil.Process) -> list[psutil.Process]:
    """This benchmark's own chromium (under Playwright's driver), not other users'."""
    return [q for q in me.children(recursive=True) if "chrom" in q.name().lower()]


def lags(server: list[tuple[float, int]], tabs: list[list[tuple[float, int]]],
         t0: float, t1: float, dt: float = 0.05) -> dict:
    """Staleness of each tab against the server's status history, on a dt grid."""
    st = np.array([t for t, _ in server])
    ss = np.array([s for _, s in server])
    grid = np.arange(t0, t1, dt)
    worst, all_lags, gaps, shown_at = 0.0, [], [], []
    for rec in tabs:
        if not rec:
            continue
        tt = np.array([t for t, _ in rec])
        ts = np.array([s for _, s in rec])
        i = np.searchsorted(tt, grid, side="right") - 1
        shown = np.where(i >= 0, ts[np.maximum(i, 0)], -1)
        shown_at.append(shown)
        j = np.searchsorted(st, grid, side="right") - 1
        server_now = ss[np.maximum(j, 0)]
        gaps.append(server_now - shown)
        # when did the server first show a step beyond the tab's?
        k = np.searchsorted(ss, shown, side="right")  # ss is non-decreasing during play
        superseded = np.where(k < len(st), st[np.minimum(k, len(st) - 1)], np.inf)
        lag = np.maximum(0.0, grid - superseded)
        all_lags.append(lag)
        worst = max(worst, float(lag.max()))
    a = np.concatenate(all_lags) if all_lags else np.zeros(1)
    sh = np.vstack(shown_at) if shown_at else np.zeros((1, 1))
    return {"worst_lag_s": round(worst, 3), "p95_lag_s": round(float(np.percentile(a, 95)), 3),
            "mean_lag_s": round(float(a.mean()), 3),
            "worst_gap_steps": int(np.concatenate(gaps).max()) if gaps else 0,
            "worst_spread_between_tabs_steps": int((sh.max(0) - sh.min(0)).max())}


def bench_tabs(n_tabs: int, speed: float, seconds: float, iteration: int = 8,
               depth: int | None = None, stall_s: float | None = None,
               hold: bool = True) -> dict:
    from playwright.sync_api import sync_playwright

    from app.viewer import build_app

    tmp = Path(tempfile.mkdtemp(prefix="sfc-bench-tabs-"))
    scen = tmp / "scenario.json"
    scen.write_text(json.dumps(dict(SCENARIO_8, iteration=iteration)))
    app = build_app("127.0.0.1", 0, scen, tmp / "autosave.json")
    if depth is not None:
        app.sync.depth = depth
    if stall_s is not None:
        app.sync.stall_s = stall_s
    if not hold:  # the loop as it was before the frame probes held frames back
        app.sync.ready = lambda: True  # type: ignore[method-assign]
    server_log: list[tuple[float, int]] = []
    panel = app.panel
    orig_sync = panel.sync

    def sync(snap, *, force: bool = False) -> None:
        orig_sync(snap, force=force)
        m = STEP_RE.search(panel.status.content)
        if m:
            s = int(m.group(1).replace(",", ""))
            if not server_log or server_log[-1][1] != s:
                server_log.append((time.time(), s))

    panel.sync = sync
    me = psutil.Process()
    out: dict = {"tabs": n_tabs, "speed": speed, "iteration": iteration,
                 "frame_depth": app.sync.depth, "stall_s": app.sync.stall_s, "hold": hold}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                        args=LAUNCH_ARGS)
            try:
                ctx = browser.new_context(viewport={"width": 1200, "height": 800})
                pages = [ctx.new_page() for _ in range(n_tabs)]
                t_open = time.time()
                for pg in pages:
                    pg.set_default_timeout(300_000)
                    pg.goto(app.url)
                for pg in pages:
                    pg.wait_for_function(
                        "() => window.__viserMutable && "
                        "window.__viserMutable.nodeRefFromName['/cells'] && "
                        "/step [\\d,]+ \\//.test(document.body.innerText)")
                    pg.evaluate(OBSERVER_JS)
                out["open_all_s"] = round(time.time() - t_open, 1)
                time.sleep(2.0)  # let the tabs settle on the paused scene
                chrome = _chromium(me)
                c = app.controller
                c.set_speed(speed)
                frames0 = app.frames
                rt0, skip0 = len(app.sync.round_trips), app.sync.skipped
                renders0 = [pg.evaluate(RENDERS_JS) for pg in pages]
                held0 = getattr(app, "frames_held", 0)
                cpu_me0, cpu_ch0 = _cpu_s([me]), _cpu_s(chrome)
                busy0 = _cpu_busy()
                t0 = time.time()
                c.play()
                ws = app.server._websock_server  # benchmark-only peek at viser's internals
                buf = ws._broadcast_buffer
                queued, unsent = [0], [0]
                while time.time() - t0 < seconds:
                    time.sleep(0.2)
                    # Where a backlog could sit on the server: broadcast messages a tab's
                    # window generator has not taken yet, and bytes in its socket buffer.
                    top = buf.message_counter - 1
                    queued.append(max((top - cur for cur in
                                       list(buf.generator_cursors.values())), default=0))
                    sizes = []
                    for conn in list(ws._live_connections.values()):
                        try:
                            sizes.append(conn.transport.get_write_buffer_size())
                        except Exception:
                            pass
                    unsent.append(max(sizes, default=0))
                    if c.snapshot().mode.value != "running":
                        break
                t1 = time.time()
                c.pause()
                wall = t1 - t0
                busy1 = _cpu_busy()
                out["played_s"] = round(wall, 1)
                out["final_step"] = int(c.snapshot().clock)
                out["server_cpu_pct"] = round(100 * (_cpu_s([me]) - cpu_me0) / wall, 1)
                out["chromium_cpu_pct"] = round(100 * (_cpu_s(chrome) - cpu_ch0) / wall, 1)
                out["machine_busy_pct"] = round(
                    100 * (busy1[0] - busy0[0]) / max(busy1[1] - busy0[1], 1), 1)
                out["server_rss_mb"] = _rss_mb([me])
                out["chromium_rss_mb"] = _rss_mb(chrome)
                out["frames"] = app.frames - frames0
                out["view"] = {k: v for k, v in app.view.stats().items() if k != "traffic_bytes"}
                out["server_queue_max_messages"] = int(max(queued))
                out["server_socket_unsent_max_bytes"] = int(max(unsent))
                out["frames_held"] = getattr(app, "frames_held", 0) - held0
                renders = [pg.evaluate(RENDERS_JS) - r for pg, r in zip(pages, renders0)]
                out["tab_renders_per_s"] = [round(r / wall, 1) for r in renders]
                rts = list(app.sync.round_trips)[rt0:] or [0.0]
                out["probe_round_trip_s"] = {"p50": round(float(np.median(rts)), 3),
                                             "p95": round(float(np.percentile(rts, 95)), 3),
                                             "max": round(float(max(rts)), 3)}
                out["tabs_not_waited_for"] = app.sync.skipped - skip0
                time.sleep(3.0)  # the tabs catch up after the pause
                recs = [pg.evaluate("() => window.__sfcSteps") for pg in pages]
                out.update(lags(server_log, recs, t0, t1))
                final = app.controller.snapshot().clock
                out["tabs_at_final_step_after_3s"] = sum(
                    1 for r in recs if r and r[-1][1] == final)
                ctx.close()
            finally:
                browser.close()
    finally:
        app.stop()
    return out


RATE_JS = """async () => {
  const m = window.__viserMutable, r = window.__viserTestpoints.rendererInfo.render;
  const f0 = r.frame, t0 = performance.now();
  const iv = setInterval(() => m.requestRender(), 50);
  await new Promise((done) => setTimeout(done, 4000));
  clearInterval(iv);
  return (r.frame - f0) / ((performance.now() - t0) / 1000);
}"""


def bench_render_cost(speed: float = 10_000, iteration: int = 8) -> dict:
    from playwright.sync_api import sync_playwright

    from app.viewer import build_app

    tmp = Path(tempfile.mkdtemp(prefix="sfc-bench-render-"))
    scen = tmp / "scenario.json"
    scen.write_text(json.dumps(dict(SCENARIO_8, iteration=iteration)))
    app = build_app("127.0.0.1", 0, scen, tmp / "autosave.json")
    out: dict = {"iteration": iteration}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                        args=LAUNCH_ARGS)
            try:
                pg = browser.new_context(viewport={"width": 1200, "height": 800}).new_page()
                pg.set_default_timeout(300_000)
                pg.goto(app.url)
                pg.wait_for_function("() => window.__viserMutable && "
                                     "window.__viserMutable.nodeRefFromName['/cells']")
                time.sleep(2.0)
                out["frames_per_s_start"] = round(pg.evaluate(RATE_JS), 2)
                c = app.controller
                c.set_speed(speed)
                c.play()
                deadline = time.time() + 120
                while c.snapshot().mode.value == "running" and time.time() < deadline:
                    time.sleep(0.2)
                time.sleep(3.0)
                st = app.view.stats()
                out["path_segments_end"] = st["path_segments"]
                # Of them, drawn as lines (the rest are painted into the path image).
                out["path_line_segments_end"] = st.get("path_line_segments", st["path_segments"])
                out["frames_per_s_end"] = round(pg.evaluate(RATE_JS), 2)
                with app.view.lock:
                    app.view.path.set_visible(False)
                    if hasattr(app.view, "path_image"):  # code before it had none
                        app.view.path_image.set_visible(False)
                app.request_redraw()
                time.sleep(3.0)
                out["frames_per_s_end_path_hidden"] = round(pg.evaluate(RATE_JS), 2)
            finally:
                browser.close()
    finally:
        app.stop()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tabs", type=int, default=10)
    ap.add_argument("--speed", type=float, default=10_000)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--iteration", type=int, default=8)
    ap.add_argument("--depth", type=int, help="frames a tab may have in flight")
    ap.add_argument("--stall", type=float, help="seconds before a tab is not waited for")
    ap.add_argument("--no-hold", action="store_true",
                    help="never hold frames back (the loop before the fix, for comparison)")
    ap.add_argument("--render-cost", action="store_true",
                    help="one tab's frames per second with the path short, long and hidden")
    args = ap.parse_args(argv)
    from sfc_core.experiments.bench import machine

    load = Path("/proc/loadavg").read_text().split()[:3]
    if args.render_cost:
        json.dump({"machine": machine(), "load_average_before": " ".join(load),
                   **bench_render_cost(args.speed, args.iteration)}, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    result = {"machine": machine(), "load_average_before": " ".join(load),
              **bench_tabs(args.tabs, args.speed, args.seconds, args.iteration, args.depth,
                            args.stall, not args.no_hold)}
    json.dump(result, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A class on one server (issue 28): 30 scripted websocket tabs and a presenter.

    .venv/bin/python benchmarks/bench_class.py [--clients 30] [--play-s 6] [--json out.json]

One class server (the real ``build_class``: per-tab sessions on viser's per-client scene and
GUI) on 127.0.0.1.  The presenter's tab plays Example 1 at iteration 5 at 20 steps/s.  Of
the ``--clients`` scripted tabs (``tests/gui/class_client.py``: they answer what viser's
browser client answers, no browser), the first half each open their own session on
Example 1, set iteration 4 with the slider, toggle three cells with scene clicks, press
Step five times, play at 20 steps/s and press Run to end; the other half press "Follow the
presenter".  Reported:

  - action-to-frame latency: from a tab sending an action (the iteration slider, a cell
    click, Step, Play) to that tab receiving the frame that shows it; p50 and p95 over all
    of them, and each client's p95 (the worst one printed); Run to end (a whole run) and
    Follow (a whole new panel) are reported apart, by action; a latency ends at the arrival
    of the window that shows it; a press the tab refuses (another of its actions still
    working: the panel refuses rather than queue) is pressed again, counted in ``refused``;
  - the server's CPU (% of one core over the run) and RSS: idle (server up, no tab), with
    every tab attached, and the difference per session;
  - the presenter's frame rate: frames (probes) its tab received per second while playing
    with the followers attached, and the loop's own drawn frames;
  - how long the new panels waited for the tabs' actions in flight (``builds_waited_s``:
    a panel is built between other tabs' actions, ``app.foreground``);
  - the host's speed before the run (``machine_probe_s``: ten million additions in pure
    Python, lower is faster), as runs hours apart differ by the host;
  - leaks: every message every tab received is checked for another session's state (the
    status line's iteration: own sessions 3 or 4, the presenter's 5; the Undo label's
    cell: only the tab's own).  Any leak is printed and makes the exit code 1.

Bars (issue 28): p95 <= 150 ms, RSS <= 40 MB a session above the idle server, no leak.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "gui"))

from class_client import ClassTab  # type: ignore[import-not-found]  # noqa: E402

# At import, not in the first click: imported there, the viewer's package (numpy, viser,
# the kernels) loaded inside the first toggle's timing, in the tabs' process, 15 threads
# at once: every tab's first click read 1-12 s.
from app.scene.geometry import WORLD  # noqa: E402

ITER_RE = re.compile(r"iteration (\d+) \(")
UNDO_RE = re.compile(r"Undo toggle \((\d+), (\d+)\)")
STEP_RE = re.compile(r"\*\*(\w+)\*\* · step ([\d,]+) / ([\d,]+)")


def presenter_app(app):
    """The presenter's tab's App once its panel is built (None before)."""
    for tab in list(app.classroom.tabs.values()):
        if tab.kind == "presenter" and (a := tab.app) is not None:
            return a
    return None


def wait(fn, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = fn()
        if got:
            return got
        time.sleep(0.02)
    raise TimeoutError("waited in vain")


class Watch:
    """The newest status (mode, step, iteration) and Undo label a tab has received."""

    def __init__(self, tab: ClassTab) -> None:
        self.tab = tab

    def status(self):
        text = self.tab.status_text
        m = STEP_RE.search(text)
        if m:
            it = ITER_RE.search(text)
            return (m.group(1), int(m.group(2).replace(",", "")),
                    int(m.group(3).replace(",", "")), int(it.group(1)) if it else None)
        return None

    def labels(self) -> list[str]:
        with self.tab.lock:
            return [str(p.get("label", "")) for p in self.tab.gui.values()]


KINDS: dict[str, list[float]] = {}  # action -> latencies (s) over all clients
_KINDS_LOCK = threading.Lock()


REFUSED: list[str] = []  # "action (try n)" of each press refused as another still worked
RETRIES = 5


def timed(tab: ClassTab, send, until, lat: list[float], timeout=180.0, kind="") -> None:
    """Send an action, wait for the frame that shows it; its latency into ``lat`` (the
    interactive actions) or only into its kind's list (Run to end, Follow: whole runs and
    whole panels, reported apart).  A press the tab refuses (another of its actions still
    working, ``Panel.guard``) is pressed again once the refusal arrives, as a user would,
    up to RETRIES times; the latency runs from the first press, and each refusal is
    counted (``refused`` in the report)."""
    t0 = time.monotonic()
    for attempt in range(RETRIES + 1):
        seen = tab.refusals()
        send()
        # the frame's arrival, not the next poll after it (a 20 ms poll added 0-20 ms)
        at = tab.when(lambda n=seen: until() or tab.refusals() > n, timeout)
        if until():
            break
        with _KINDS_LOCK:
            REFUSED.append(f"{kind} (try {attempt + 1})")
        time.sleep(0.3)  # the other action has worked 0.3 s already: a user reads the note
    else:
        raise TimeoutError(f"{kind}: refused {RETRIES + 1} times")
    dt = at - t0
    if kind not in ("run to end", "follow"):
        lat.append(dt)
    with _KINDS_LOCK:
        KINDS.setdefault(kind, []).append(dt)


def click_cell(tab: ClassTab, app, x: int, y: int) -> None:
    cell = WORLD / 16  # iteration 4's cell: a ray straight down onto (x, y)
    tab.send({"type": "ScenePointerMessage", "event_type": "click",
              "ray_origin": [(x + 0.5) * cell, (y + 0.5) * cell, 50.0],
              "ray_direction": [0.0, 0.0, -1.0], "screen_pos": [[0.5, 0.5]],
              "modifier": None})


def gui_set(tab: ClassTab, label: str, value) -> None:
    uuid = tab.wait_for(lambda: tab.find(label))
    tab.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})


def own_client(app, tab: ClassTab, i: int, lat: list[float], errors: list[str]) -> None:
    w = Watch(tab)
    try:
        timed(tab, lambda: gui_set(tab, "Iteration", 4),
              lambda: (s := w.status()) and s[3] == 4, lat, kind="iteration")
        for k in range(3):
            x, y = (i % 16), 15 - k  # a cell only this client toggles
            timed(tab, lambda x=x, y=y: click_cell(tab, app, x, y),
                  lambda x=x, y=y: f"Undo toggle ({x}, {y})" in w.labels(), lat,
                  kind="toggle")
        for _ in range(5):
            before = w.status()[1]
            timed(tab, lambda: tab.click("Step"),
                  lambda b=before: (s := w.status()) and s[1] > b, lat, kind="step")
        gui_set(tab, "Speed, steps/s", 20)
        wait(lambda: "· 20 steps/s" in tab.status_text)
        before = w.status()[1]
        timed(tab, lambda: tab.click("Play"),
              lambda b=before: (s := w.status()) and s[0] == "running", lat, kind="play")
        time.sleep(PLAY_S)
        timed(tab, lambda: tab.click("Run to end"),
              lambda: (s := w.status()) and s[0] == "finished" and s[1] == s[2], lat,
              timeout=120, kind="run to end")
    except Exception as e:
        notes = "; ".join(f"{t}: {b}" for _, t, b in tab.notices[-3:]) or "none"
        errors.append(f"own {i}: {type(e).__name__}: {e} (after {len(lat)} actions; "
                      f"its last notices: {notes}; its status: {tab.status_text[-80:]!r})")
        print(errors[-1], file=sys.stderr, flush=True)


def follow_client(app, tab: ClassTab, i: int, lat: list[float], errors: list[str]) -> None:
    w = Watch(tab)
    try:
        timed(tab, lambda: tab.click("Follow the presenter"),
              lambda: (s := w.status()) and s[3] == 5, lat, kind="follow")
        tab.switched = time.monotonic()
    except Exception as e:
        errors.append(f"follow {i}: {type(e).__name__}: {e}")
        print(errors[-1], file=sys.stderr, flush=True)


def leaks(tab: ClassTab, kind: str, i: int, since: float | None) -> list[str]:
    """Every message the tab received that carries another session's state."""
    out = []
    with tab.lock:
        log = list(tab.log)
    for t, msg in log:
        texts = []
        for part in (msg.get("props", {}), msg.get("updates", {})):
            if isinstance(part, dict):
                texts += [str(v) for k, v in part.items()
                          if k in ("markdown", "_markdown", "content", "label")]
        for text in texts:
            it = ITER_RE.search(text) if STEP_RE.search(text) else None
            if it:
                n = int(it.group(1))
                if kind == "own" and n not in (3, 4):
                    out.append(f"own {i}: a status line of iteration {n}")
                if kind == "follow" and since is not None and t > since and n != 5:
                    out.append(f"follower {i}: after following, a status of iteration {n}")
            for m in UNDO_RE.finditer(text):
                x, y = int(m.group(1)), int(m.group(2))
                if kind != "own" or x != i % 16:
                    out.append(f"{kind} {i}: an Undo label of another's cell ({x}, {y})")
    return out


PLAY_S = 6.0


def clients_process(port: int, n: int, play_s: float, conn) -> None:
    """The scripted tabs, in a process of their own (their decoding must not share the
    server's interpreter lock): the presenter's tab first, then ``n`` tabs, then the
    actions; the figures go back through ``conn``."""
    global PLAY_S
    PLAY_S = play_s
    presenter = ClassTab(port)
    presenter.wait_for(lambda: presenter.find("Hand out this map"), timeout=300)
    conn.send(("presenter", presenter.sid))
    assert conn.recv() == "go"
    tb = time.monotonic()
    tabs = [ClassTab(port) for _ in range(n)]
    for t in tabs:
        t.wait_for(lambda t=t: t.find("Follow the presenter"), timeout=600)
    conn.send(("built", time.monotonic() - tb))
    assert conn.recv() == "start"
    half = n // 2
    lat_by: dict[int, list[float]] = {i: [] for i in range(n)}
    errors: list[str] = []
    frames0 = sum(1 for _, m in list(presenter.log) if m.get("type") == "RunJavascriptMessage")
    t0 = time.monotonic()
    threads = []
    for i, t in enumerate(tabs):
        fn = own_client if i < half else follow_client
        th = threading.Thread(target=fn, args=(None, t, i, lat_by[i], errors), daemon=True)
        th.start()
        threads.append(th)
    for th in threads:
        th.join(900)
    t1 = time.monotonic()
    frames = sum(1 for _, m in list(presenter.log)
                 if m.get("type") == "RunJavascriptMessage") - frames0
    found = []
    for i, t in enumerate(tabs):
        found += leaks(t, "own" if i < half else "follow", i, getattr(t, "switched", None))
    found += [x for x in leaks(presenter, "presenter", -1, None) if "Undo" in x]
    conn.send(("done", {"lat_by": lat_by, "kinds": KINDS, "refused": REFUSED,
                        "errors": errors, "leaks": found,
                        "presenter_fps": frames / (t1 - t0), "run_s": t1 - t0}))
    for t in tabs + [presenter]:
        t.close()


def machine_probe_s() -> float:
    """Seconds for ten million additions in pure Python: the host's speed at the moment
    (this project's machine read 0.36-0.48 s on 25 Dec 2026 while its host ran at about
    half speed, and every latency here grew with it), so that runs hours apart can be
    compared: lower is faster."""
    t0 = time.perf_counter()
    total = 0
    for i in range(10_000_000):
        total += i
    return time.perf_counter() - t0


def main(argv=None) -> int:
    import multiprocessing as mp

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=30)
    ap.add_argument("--play-s", type=float, default=6.0)
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--profile", help="py-spy the server (GIL holders, raw stacks) over the "
                    "class's run only, into this file (needs py-spy; not paused: paused, the "
                    "server read p95 3 s against 0.66 s unprofiled)")
    args = ap.parse_args(argv)
    from app.foreground import FOREGROUND
    from app.viewer import build_class

    probe_s = machine_probe_s()
    proc = psutil.Process(os.getpid())
    tmp = Path(tempfile.mkdtemp(prefix="bench-class-"))
    app = build_class("127.0.0.1", 0, None, tmp / "last.json", sessions="per-tab",
                      max_sessions=args.clients)
    # The kernels compile (or load from numba's cache) in a thread: an action timed before
    # they are ready measures the compiler (the first Iteration change waited 16 s on it).
    app.kernels_warm.wait(900)
    time.sleep(1.0)
    rss_idle = proc.memory_info().rss
    load0 = os.getloadavg()
    here, there = mp.get_context("spawn").Pipe()
    child = mp.get_context("spawn").Process(
        target=clients_process, args=(app.port, args.clients, args.play_s, there))
    child.start()
    kind, _sid = here.recv()
    pc = app.controller
    pc.set_iteration(5)
    pc.set_speed(20)
    here.send("go")
    kind, built = here.recv()
    time.sleep(2.0)
    rss_all = proc.memory_info().rss
    cpu0 = proc.cpu_times()
    tabs_proc = psutil.Process(child.pid)
    tabs_cpu0 = tabs_proc.cpu_times()
    t0 = time.monotonic()
    # The presenter's App, held: a tab's ``app`` is None until its panel is built and
    # again once it is detached (app.classroom), so it is read once it is there.
    pres_app = wait(lambda: presenter_app(app))
    loop_frames0 = pres_app.frames
    spy = None
    if args.profile:
        import shutil
        import subprocess

        spy = subprocess.Popen([shutil.which("py-spy") or str(Path(sys.executable).parent
                                                             / "py-spy"),
                                "record", "--gil", "--nonblocking", "--rate", "200",
                                "--format", "raw",
                                "--pid", str(os.getpid()), "-o", args.profile],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(1.0)  # attached
    pc.play()
    here.send("start")
    kind, res = here.recv()
    t1 = time.monotonic()
    cpu1 = proc.cpu_times()
    tabs_cpu1 = tabs_proc.cpu_times()
    rss_end = proc.memory_info().rss
    loop_frames = pres_app.frames - loop_frames0
    load1 = os.getloadavg()
    if spy is not None:
        import signal

        spy.send_signal(signal.SIGINT)
        spy.wait(60)
    child.join(60)
    lat_by = res["lat_by"]
    lat = np.array([x for v in lat_by.values() for x in v] or [np.nan]) * 1000
    per_client_p95 = [float(np.percentile(v, 95)) * 1000 for v in lat_by.values() if v] or [
        float("nan")]
    sessions = 1 + args.clients
    cpu_s = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    found = res["leaks"]
    fig = {
        "clients": args.clients, "own": args.clients // 2,
        "followers": args.clients - args.clients // 2, "actions": int(np.isfinite(lat).sum()),
        "latency_ms": {"p50": round(float(np.percentile(lat, 50)), 1),
                       "p95": round(float(np.percentile(lat, 95)), 1),
                       "max": round(float(lat.max()), 1),
                       "worst_client_p95": round(max(per_client_p95), 1)},
        "by_action_ms": {k: {"n": len(v), "p50": round(float(np.percentile(v, 50)) * 1000, 1),
                             "p95": round(float(np.percentile(v, 95)) * 1000, 1)}
                         for k, v in sorted(res["kinds"].items())},
        "server_cpu_percent_of_one_core": round(100 * cpu_s / (t1 - t0), 1),
        "server_cpu_s": round(cpu_s, 1),
        # the scripted tabs' own process (decoding every message of 31 tabs): when it has
        # no CPU left, acks and reads lag and every latency with them
        "tabs_cpu_percent_of_one_core": round(
            100 * ((tabs_cpu1.user - tabs_cpu0.user) + (tabs_cpu1.system - tabs_cpu0.system))
            / (t1 - t0), 1),
        "rss_mb": {"idle": round(rss_idle / 2**20, 1), "all_tabs": round(rss_all / 2**20, 1),
                   "end": round(rss_end / 2**20, 1),
                   "per_session": round((max(rss_all, rss_end) - rss_idle) / 2**20
                                        / sessions, 2)},
        "presenter_fps": round(res["presenter_fps"], 1),
        "presenter_loop_fps": round(loop_frames / (t1 - t0), 1),
        "tabs_built_s": round(built, 1), "run_s": round(t1 - t0, 1),
        # what the tabs' panels being built or cleared waited for other tabs' actions in
        # flight (app.foreground), over the whole benchmark
        "builds_waited_s": round(FOREGROUND.yielded_s, 2),
        "refused": res["refused"], "errors": res["errors"], "leaks": found[:20],
        "leak_count": len(found),
        "machine_probe_s": round(probe_s, 2),
        "loadavg_before": [round(x, 2) for x in load0],
        "loadavg_after": [round(x, 2) for x in load1], "cpus": os.cpu_count(),
    }
    fig["bars"] = {"p95<=150ms": fig["latency_ms"]["p95"] <= 150,
                   "rss<=40MB/session": fig["rss_mb"]["per_session"] <= 40,
                   "no leaks": not found}
    print(json.dumps(fig, indent=2))
    if args.json:  # with every latency, in the order sent (the printout has the summary)
        fig["every_ms"] = {k: [round(x * 1000, 1) for x in v]
                           for k, v in sorted(res["kinds"].items())}
        fig["every_ms_by_client"] = {i: [round(x * 1000, 1) for x in v]
                                     for i, v in lat_by.items()}
        Path(args.json).write_text(json.dumps(fig, indent=2))
    app.stop()
    return 0 if not found and not res["errors"] else 1


if __name__ == "__main__":
    sys.exit(main())

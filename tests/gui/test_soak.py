"""The soak test of the live server (issue 25): 8 scripted websocket tabs upload valid and
invalid files, a vandal opens tabs that send malformed messages, and a driver clicks cells,
changes curves and iterations, steps, plays, runs to the end and cancels, at random, for 10
minutes ($SFC_SOAK_SECONDS), while one real Chromium tab watches.  Marked ``soak``: ``make
test`` skips it, ``make soak`` runs it.

Passes when the server's RSS at the end is within 10 % of its value after the first minute,
no exception reaches the log beyond the expected one-line refusals, every tab (the scripted
ones and Chromium) has applied the server's last frame, Chromium's scene holds every node of
the server's with its position, visibility and number of points, and the autosave loads
back to the final map.

The clock starts once the viewer's kernels are compiled (``App.kernels_warm``): the soak
measures the server as it runs, not one first compile (which under load took minutes).
Figures (RSS, actions, refusals, the event loop's longest stall, load) are printed at the
end and recorded in docs/security.md."""

from __future__ import annotations

import collections
import importlib.util
import json
import logging
import os
import random
import threading
import time
from pathlib import Path

import pytest
import numpy as np
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from test_uploads_per_tab import Tab, ros_pair, scenario

from app.session import Controller, UserError
from app.viewer import build_app

pytestmark = [pytest.mark.soak,
              pytest.mark.skipif(not os.environ.get("SFC_SOAK"), reason="make soak runs it")]

SECONDS = float(os.environ.get("SFC_SOAK_SECONDS", "600"))
TABS = 8


def _rss() -> int:
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


class Errors(logging.Handler):
    """Every record with a traceback, and every error, from any logger."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.bad: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info or record.levelno >= logging.ERROR:
            import traceback

            where = ""
            if isinstance(record.exc_info, tuple):
                where = " | ".join(traceback.format_exception(*record.exc_info)[-3:])
            self.bad.append(f"{record.name}: {record.getMessage()[:200]} {where[-600:]}")


class Refusals(logging.Handler):
    """The one-line refusals (uploads refused, malformed messages), counted."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        if not record.exc_info and record.levelno == logging.WARNING:
            self.count += 1


class SoakTab(Tab):
    """A scripted tab that says why its connection ended (a notice that never comes is
    then told apart from a tab the server closed)."""

    ended: str = ""

    def __init__(self, app, answers: bool = False) -> None:
        super().__init__(app, answers)
        # The types of the last messages only: this process's RSS is the server's.
        self.types = collections.deque(self.types, maxlen=1000)  # type: ignore[assignment]

    def _read(self) -> None:
        super()._read()
        self.ended = f"connection ended ({self.ws.close_code} {self.ws.close_reason!r})"

    def upload_notice(self, timeout: float = 120.0) -> str:
        try:
            return super().upload_notice(timeout)
        except Exception:
            raise AssertionError(f"no upload notice in {timeout:.0f} s; "
                                 f"{self.ended or 'still connected'}") from None


# Chromium's scene, read node by node: its position, whether it is visible and, for a
# point cloud, its number of points (viser's client keeps each node's three.js object in
# window.__viserMutable.nodeRefFromName).
_PAGE_NODES_JS = """(names) => { const m = window.__viserMutable; const out = {};
  for (const n of names) { const o = m.nodeRefFromName[n];
    if (!o) { out[n] = null; continue; }
    let pts = -1;
    o.traverse((c) => { if (c.isPoints && c.geometry && c.geometry.attributes.position)
      pts = Math.max(pts, c.geometry.attributes.position.count); });
    out[n] = {p: [o.position.x, o.position.y, o.position.z], v: o.visible, pts: pts}; }
  return out; }"""


def scene_differences(app, page) -> list[str]:
    """Where Chromium's scene differs from the server's (labels, drawn as HTML, aside)."""
    handles = dict(app.server.scene._handle_from_node_name)  # viser's own index of nodes
    names = sorted(n for n, h in handles.items() if type(h).__name__ != "LabelHandle")
    got = page.evaluate(_PAGE_NODES_JS, names)
    out = []
    for n in names:
        h, g = handles[n], got.get(n)
        kind = type(h).__name__
        pos = np.asarray(h.position, float)
        pts = len(h.points) if kind == "PointCloudHandle" else None
        if g is None:
            out.append(f"{n} ({kind}): not in the page")
        elif (not np.allclose(g["p"], pos, atol=1e-3) or g["v"] != bool(h.visible)
              or (pts is not None and g["pts"] != pts)):
            out.append(f"{n} ({kind}): server {pos.round(3).tolist()} {h.visible} {pts}, "
                       f"page {g}")
    return out


def _census(app) -> dict[str, int]:
    """What could grow: viser's persistent buffer and client states, and Python's objects by
    type (the soak prints what grew most when RSS does)."""
    import gc

    ws = app.server._websock_server  # viser's own structures
    out = {"buffer messages": len(ws._broadcast_buffer.message_from_id),
           "client states": len(ws._client_state_from_id),
           "scene nodes": len(app.server.scene._handle_from_node_name)}
    out.update(collections.Counter(type(o).__name__ for o in gc.get_objects()))
    return out


def _load() -> str:
    return " ".join(open("/proc/loadavg").read().split()[:3])


def test_the_server_holds_up_for_ten_minutes(tmp_path) -> None:
    from playwright.sync_api import sync_playwright

    # The browser tests' Page helper (their conftest, under a name of its own: "conftest"
    # is tests/conftest.py here).
    spec = importlib.util.spec_from_file_location(
        "browser_conftest", Path(__file__).resolve().parents[1] / "browser" / "conftest.py")
    assert spec is not None and spec.loader is not None
    browser_conftest = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(browser_conftest)
    CHROMIUM, LAUNCH_ARGS, Page = (browser_conftest.CHROMIUM, browser_conftest.LAUNCH_ARGS,
                                   browser_conftest.Page)

    errors = Errors()
    refusals = Refusals()
    logging.getLogger().addHandler(errors)
    logging.getLogger().addHandler(refusals)
    autosave = tmp_path / "last.json"
    app = build_app("127.0.0.1", 0, None, autosave)
    assert app.kernels_warm.wait(900), "the kernels were not compiled in 15 minutes"
    stop = threading.Event()
    done: dict[str, int] = {}
    problems: list[str] = []

    def uploader(k: int) -> None:
        rng = random.Random(k)
        tab = SoakTab(app, answers=True)
        tabs.append(tab)
        r = 0
        while not stop.is_set():
            r += 1
            kind = rng.choice(["json", "bad", "ros", "junk"])
            try:
                # Each upload's own notice, in order: its file loaded, its refusal named.
                if kind == "json":
                    name = f"t{k}_{r}.json"
                    tab.upload(name, scenario(name, k % 4))
                    want = f"loaded {name}"
                elif kind == "bad":
                    tab.upload(f"bad{k}.json", b'{"iteration": 99, "start": -1}')
                    want = "iteration"
                elif kind == "ros":
                    stem = f"b{k}_{r}"
                    yaml, png = ros_pair(stem, k % 8)
                    tab.upload(f"{stem}.yaml", yaml, part=4096)
                    first = tab.upload_notice(timeout=120)
                    if first != f"{stem}.yaml: now upload its image, {stem}.png":
                        problems.append(f"tab {k} {stem}.yaml was told {first!r}")
                    tab.upload(f"{stem}.png", png, part=4096)
                    want = f"loaded {stem}.png"
                else:  # a junk upload: announced 5 parts for 5 bytes, refused at its start
                    tab.upload(f"junk{k}.json", b"xxxxx", part=1)
                    want = "announced 5 parts for 5 bytes"
                body = tab.upload_notice(timeout=120)
                if want not in body:
                    problems.append(f"tab {k} {kind} was told {body!r}, not {want!r}")
                done[kind] = done.get(kind, 0) + 1
            except Exception as e:  # a notice that never came
                problems.append(f"tab {k} {kind} at {time.time() - t0:.0f} s: {e}")
            time.sleep(rng.uniform(0.2, 2.0))

    def driver() -> None:
        rng = random.Random(99)
        c = app.controller
        while not stop.is_set():
            action = rng.choice(["click", "curve", "iteration", "step", "play", "end",
                                 "cancel", "static"])
            try:
                snap = c.snapshot()
                side = int(getattr(snap, "side", 0) or 16)
                if action == "click":
                    c.toggle_cell(rng.randrange(side), rng.randrange(side))
                elif action == "curve":
                    c.set_curve(rng.choice(["hilbert", "moore", "zorder"]))
                elif action == "iteration":
                    c.set_iteration(rng.choice([3, 4, 5, 6]))
                elif action == "step":
                    c.step(rng.randrange(1, 50))
                elif action == "play":
                    c.set_speed(200)
                    c.play()
                    time.sleep(rng.uniform(0.2, 1.0))
                    c.pause()
                elif action in ("end", "cancel"):
                    app.panel.run.run_to_end(None) if hasattr(app.panel, "run") else None
                    time.sleep(rng.uniform(0.0, 0.5))
                    if action == "cancel":
                        app.panel.cancel_run(wait=5.0)
                else:
                    c.load_static(rng.choice(["example1", "sparse_100", "door"]))
                done[action] = done.get(action, 0) + 1
            except UserError:
                pass  # an expected refusal (a run already going, say)
            except Exception as e:
                problems.append(f"driver {action}: {e!r}")
            time.sleep(rng.uniform(0.05, 0.5))

    def vandal() -> None:
        """Tabs that send a message that does not decode (viser closes each)."""
        rng = random.Random(7)
        while not stop.wait(rng.uniform(2.0, 6.0)):
            try:
                with connect(f"ws://127.0.0.1:{app.port}",
                             origin=f"http://127.0.0.1:{app.port}",
                             subprotocols=[f"viser-v{viser.__version__}"],
                             open_timeout=60) as ws:
                    ws.send(b"\x93not msgpack at all" * rng.randint(1, 50))
                    while True:
                        ws.recv(timeout=60)  # the replay, until viser closes it
            except ConnectionClosed:
                pass  # closed, as it should be
            except Exception as e:
                problems.append(f"malformed message: {e!r}")
            done["malformed"] = done.get("malformed", 0) + 1

    stall = {"max": 0.0}

    def loop_lag() -> None:
        """The event loop's longest stall: how long a callback waits to run on it."""
        loop = app.server._websock_server._background_event_loop  # viser's own loop
        while not stop.wait(0.5):
            ran = threading.Event()
            t = time.monotonic()
            loop.call_soon_threadsafe(ran.set)
            ran.wait(300)
            stall["max"] = max(stall["max"], time.monotonic() - t)

    tabs: list = []
    threads = [threading.Thread(target=uploader, args=(k,), daemon=True) for k in range(TABS)]
    threads += [threading.Thread(target=f, daemon=True) for f in (driver, vandal, loop_lag)]
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
    try:
        watch = Page(browser.new_page(viewport={"width": 1024, "height": 700}), app)
        watch.open()
        watcher = max(app.server.get_clients())  # the newest client is Chromium
        load_start = _load()
        t0 = time.time()
        for t in threads:
            t.start()
        time.sleep(min(60.0, SECONDS / 2))
        rss_first = _rss()
        census_first = _census(app)
        time.sleep(max(0.0, SECONDS - (time.time() - t0)))
        stop.set()
        for t in threads:
            t.join(180)
        app.panel.cancel_run(wait=10.0)
        app.controller.pause_if_running()
        time.sleep(2.0)  # the last frame goes out
        app.request_redraw()
        time.sleep(2.0)
        rss_end = _rss()
        census_end = _census(app)
        final = app.controller.scenario_json()
        frame = app.sync.frame
        # Chromium applies the last frame in its own time (software GL, under load).
        deadline = time.time() + 120
        while app.sync.acked().get(watcher, -1) < frame and time.time() < deadline:
            time.sleep(0.2)
        acked = app.sync.acked()
        differences = scene_differences(app, watch.page)
        watch.page.screenshot(path=str(tmp_path / "watcher.png"))
        load_end = _load()
    finally:
        stop.set()
        for tab in tabs:
            tab.close()
        browser.close()
        pw.stop()
        app.stop()  # flushes the autosave
        logging.getLogger().removeHandler(errors)
        logging.getLogger().removeHandler(refusals)
    print(f"soak {SECONDS:.0f} s: RSS {rss_first >> 20} -> {rss_end >> 20} MB, frame {frame}, "
          f"actions {dict(sorted(done.items()))}, {refusals.count} one-line refusals, "
          f"event loop's longest stall {stall['max']:.2f} s, load {load_start} -> {load_end}")
    grew = sorted(((census_end.get(k, 0) - v, k) for k, v in census_first.items()),
                  reverse=True)[:12]
    print("grew most from minute 1 to the end:", grew)
    assert (problems, errors.bad) == ([], []), (problems[:10], errors.bad[:10])
    assert done.get("json", 0) > 0 and done.get("click", 0) > 0, done
    assert abs(rss_end - rss_first) <= 0.10 * rss_first, (rss_first >> 20, rss_end >> 20)
    assert len(acked) == TABS + 1 and all(f == frame for f in acked.values()), (frame, acked)
    assert differences == [], differences[:10]
    back = Controller(autosave_path=autosave)
    try:
        assert json.loads(back.scenario_json()) == json.loads(final)
    finally:
        back.close()

"""The soak test of the live server (issue 25): for 10 minutes ($SFC_SOAK_SECONDS) 8 scripted
websocket tabs, at random, upload valid and invalid files and click cells, change curves
and iterations, step, play, run to the end, cancel and load scenarios, a vandal opens tabs
that send malformed messages, and one real Chromium tab watches.  Every action goes through
the websocket as the browser sends it (a scene click is a ``ScenePointerMessage``; a button,
dropdown, slider or number a ``GuiUpdateMessage`` with the element's uuid, found by its
label), and counts as taking effect only when the server's state then changed as it should;
each kind must take effect a few times.  Marked ``soak``: ``make test`` skips it, ``make
soak`` runs it.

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
import queue
import random
import threading
import time
import uuid as uuid_mod
from pathlib import Path

import pytest
import numpy as np
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from class_client import ClassTab
from test_uploads_per_tab import ros_pair, scenario

from app.gui.run_tab import SPEED_LABEL
from app.session import Controller
from app.session.mode import Mode
from app.viewer import build_app

pytestmark = [pytest.mark.soak,
              pytest.mark.skipif(not os.environ.get("SFC_SOAK"), reason="make soak runs it")]

SECONDS = float(os.environ.get("SFC_SOAK_SECONDS", "600"))
TABS = 8
UPLOAD_LABEL = "Upload scenario (.json / .map)"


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


class SoakTab(ClassTab):
    """A scripted tab (tests/gui/class_client.py's, which runs the frame probes and keeps
    every GUI element it is sent) that also uploads as viser's browser client does, keeps
    its notices, and says why its connection ended (a notice that never comes is then told
    apart from a tab the server closed)."""

    def __init__(self, port: int) -> None:
        self.notices: queue.Queue = queue.Queue()
        super().__init__(port)
        # The last messages only: this process's RSS is the server's.
        self.log = collections.deque(maxlen=200)  # type: ignore[assignment]

    @property
    def ended(self) -> str:
        if not self.closed.is_set():
            return ""
        return f"connection ended ({self.ws.close_code} {self.ws.close_reason!r})"

    def _take(self, now: float, msg: dict) -> None:
        if msg.get("type") == "NotificationShowMessage":
            p = msg["props"]
            self.notices.put((p["title"], p["body"]))
        super()._take(now, msg)

    def find_all(self, label: str) -> list[str]:
        with self.lock:
            return [u for u, p in self.gui.items() if p.get("label") == label]

    def props(self, uuid: str) -> dict:
        with self.lock:
            return dict(self.gui.get(uuid, {}))

    def set_value(self, uuid: str, value) -> None:
        """What the browser sends when a dropdown, slider, number or checkbox changes."""
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    def press(self, uuid: str) -> None:
        self.set_value(uuid, True)

    def click_cell(self, x: int, y: int, cell: float) -> None:
        """A click on cell (x, y) as the browser sends it: the ray from the camera through
        the pixel, straight down onto the cell's centre."""
        self.send({"type": "ScenePointerMessage", "event_type": "click",
                   "ray_origin": [(x + 0.5) * cell, (y + 0.5) * cell, 10.0],
                   "ray_direction": [0.0, 0.0, -1.0], "screen_pos": [[0.5, 0.5]],
                   "modifier": None})

    def upload(self, name: str, content: bytes, part: int = 2048) -> None:
        tid = str(uuid_mod.uuid4())
        parts = [content[i:i + part] for i in range(0, len(content), part)]
        src = self.wait_for(lambda: self.find(UPLOAD_LABEL))
        self.send({"type": "FileTransferStartUpload", "source_component_uuid": src,
                   "transfer_uuid": tid, "filename": name, "mime_type": "application/json",
                   "part_count": len(parts), "size_bytes": len(content)})
        for i, p in enumerate(parts):
            self.send({"type": "FileTransferPart", "source_component_uuid": src,
                       "transfer_uuid": tid, "part_index": i, "content": p})

    def notice(self, title: str, timeout: float = 120.0) -> str:
        deadline = time.time() + timeout
        try:
            while True:
                t, body = self.notices.get(timeout=max(0.1, deadline - time.time()))
                if t == title:
                    return body
        except queue.Empty:
            raise AssertionError(f"no {title!r} notice in {timeout:.0f} s; "
                                 f"{self.ended or 'still connected'}") from None

    def upload_notice(self, timeout: float = 120.0) -> str:
        return self.notice("Upload", timeout)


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

    took: collections.Counter = collections.Counter()  # actions that changed the server

    def until(cond, timeout: float = 15.0) -> bool:
        """Whether the server's state meets ``cond(snapshot)`` within ``timeout``."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            if cond(app.controller.snapshot()):
                return True
            time.sleep(0.1)
        return False

    def upload(k: int, r: int, rng: random.Random, tab: SoakTab) -> str:
        kind = rng.choice(["json", "bad", "ros", "junk"])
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
        elif kind in ("json", "ros"):
            took[kind] += 1
        return kind

    def drive(rng: random.Random, tab: SoakTab) -> str:
        """One action as a browser sends it: a click on the scene, or a GUI element's new
        value.  ``took`` counts it when the server's state then changed as it should (the
        same map still shown, so another tab's load is not taken for it)."""
        action = rng.choice(["click", "curve", "iteration", "step", "play", "end",
                             "cancel", "static"])
        before = app.controller.snapshot()
        if action == "click" and before.cells.shape[1] != 2:
            action = "static"  # a 3D map (a shipped one) is clicked layer by layer: load a 2D one

        def same(s) -> bool:
            return (s.scenario_name == before.scenario_name
                    and s.grid_version == before.grid_version)

        if action == "click":
            v = rng.randrange(len(before.cells))
            x, y = (int(c) for c in before.cells[v][:2])
            was = bool(before.blocked[v])
            tab.click_cell(x, y, app.view._cell)  # the world size of a cell, as drawn
            ok = until(lambda s: same(s) and bool(s.blocked[v]) != was)
        elif action == "curve":
            u = tab.wait_for(lambda: tab.find("Curve"))
            # The 2D curves on 2^n grids (the uploads' 16x16 ROS maps load as they are).
            want = rng.choice([c for c in tab.props(u)["options"]
                               if c in ("hilbert", "moore", "zorder") and c != before.curve])
            tab.set_value(u, want)
            ok = until(lambda s: s.curve == want and s.scenario_name == before.scenario_name)
        elif action == "iteration":
            # Two sliders say "Iteration" (Edit's and Experiments'): the Edit tab's one.
            u = app.panel.edit.iteration._impl.uuid
            assert u in tab.wait_for(lambda: tab.find_all("Iteration")), "no Iteration slider"
            want = rng.choice([i for i in (3, 4, 5, 6) if i != before.iteration])
            tab.set_value(u, want)
            ok = until(lambda s: s.iteration == want
                       and s.scenario_name == before.scenario_name)
        elif action == "step":
            tab.press(tab.wait_for(lambda: tab.find("Step")))
            ok = until(lambda s: same(s) and s.t > before.t, 5.0)
        elif action == "play":
            tab.set_value(tab.wait_for(lambda: tab.find(SPEED_LABEL)), 200)
            play = tab.wait_for(lambda: tab.find("Play") or tab.find("Pause"))
            tab.press(play)
            ok = until(lambda s: same(s) and s.mode == Mode.RUNNING, 5.0)
            time.sleep(rng.uniform(0.2, 1.0))
            if app.controller.snapshot().mode == Mode.RUNNING:
                tab.press(play)  # the same button now says Pause
        elif action == "end":
            tab.press(tab.wait_for(lambda: tab.find("Run to end")))
            ok = until(lambda s: same(s) and s.mode == Mode.FINISHED)
        elif action == "cancel":
            # A run long enough to cancel: iteration 8 (65,536 cells) first, then Run to
            # end and Cancel (on iteration 3-6 the run often ended before Cancel came).
            u = app.panel.edit.iteration._impl.uuid
            tab.set_value(u, 8)
            if until(lambda s: s.iteration == 8 and not s.busy):
                before = app.controller.snapshot()
            cancel = tab.wait_for(lambda: tab.find("Cancel run"))
            tab.press(tab.wait_for(lambda: tab.find("Run to end")))
            time.sleep(rng.uniform(0.05, 0.3))
            tab.press(cancel)
            ok = until(lambda s: same(s) and not s.busy and s.mode != Mode.FINISHED, 10.0)
        else:  # a shipped scenario: the Files tab's dropdown, then its Load button
            u = tab.wait_for(lambda: tab.find("Scenario"))
            want = rng.choice([o for o in tab.props(u)["options"][1:]
                               if o != before.scenario_name])
            tab.set_value(u, want)
            time.sleep(0.1)
            tab.press(tab.wait_for(lambda: tab.find("Load scenario")))
            ok = until(lambda s: s.scenario_name != before.scenario_name)
        if ok:
            took[action] += 1
        return action

    def tab_loop(k: int) -> None:
        """One of the 8 scripted tabs: it uploads and drives, at random."""
        rng = random.Random(k)
        tab = SoakTab(app.port)
        tabs.append(tab)
        r = 0
        while not stop.is_set():
            r += 1
            what = "upload" if rng.random() < 0.4 else "drive"
            try:
                kind = upload(k, r, rng, tab) if what == "upload" else drive(rng, tab)
                done[kind] = done.get(kind, 0) + 1
            except Exception as e:  # a notice that never came, an element never shown
                problems.append(f"tab {k} {what} at {time.time() - t0:.0f} s: {e!r}")
            time.sleep(rng.uniform(0.2, 2.0))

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
    threads = [threading.Thread(target=tab_loop, args=(k,), daemon=True) for k in range(TABS)]
    threads += [threading.Thread(target=f, daemon=True) for f in (vandal, loop_lag)]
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
          f"actions {dict(sorted(done.items()))}, took effect {dict(sorted(took.items()))}, "
          f"{refusals.count} one-line refusals, "
          f"event loop's longest stall {stall['max']:.2f} s, load {load_start} -> {load_end}")
    grew = sorted(((census_end.get(k, 0) - v, k) for k, v in census_first.items()),
                  reverse=True)[:12]
    print("grew most from minute 1 to the end:", grew)
    assert (problems, errors.bad) == ([], []), (problems[:10], errors.bad[:10])
    # Every kind of action changed the server's state a few times: messages it ignored
    # (a malformed click, a stale uuid) would leave its count at 0.
    kinds = ("json", "ros", "click", "curve", "iteration", "step", "play", "end", "cancel",
             "static")
    assert all(took[k] >= 3 for k in kinds), ({k: took[k] for k in kinds}, done)
    assert abs(rss_end - rss_first) <= 0.10 * rss_first, (rss_first >> 20, rss_end >> 20)
    assert len(acked) == TABS + 1 and all(f == frame for f in acked.values()), (frame, acked)
    assert differences == [], differences[:10]
    back = Controller(autosave_path=autosave)
    try:
        assert json.loads(back.scenario_json()) == json.loads(final)
    finally:
        back.close()

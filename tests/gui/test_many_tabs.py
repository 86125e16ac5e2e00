"""Many tabs (issue 17, item 5): a tab that applies frames slowly gets no backlog of old
frames.  Real viewer on 127.0.0.1 with scripted websocket tabs that behave as viser's browser
client does: read the socket eagerly, apply the queued windows in order, and run each frame's
probe (answer its frame number) when they reach it."""

from __future__ import annotations

import json
import queue
import re
import threading
import time

import msgspec
import pytest
import viser
from class_client import messages  # one viser window decoded, as a tab reads it
from websockets.sync.client import connect

from app.viewer import FRAME_DEPTH, STALL_S, SfcFrameAck, build_app

PROBE = re.compile(r"frame: (\d+)")


class ScriptedTab:
    """A websocket tab.  ``apply_s``: seconds it takes to apply each window it received;
    ``answers``: whether it runs the probes (a tab that runs no JavaScript does not)."""

    def __init__(self, app, apply_s: float = 0.0, answers: bool = True) -> None:
        self.apply_s = apply_s
        self.answers = answers
        self.ws = connect(f"ws://127.0.0.1:{app.port}", origin=f"http://127.0.0.1:{app.port}",
                          subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                          open_timeout=10)
        # viser lists a client (get_clients, on_client_connect) once it has sent its camera.
        self.ws.send(msgspec.msgpack.encode({
            "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [0.0, 0.0, 10.0], "fov": 0.5, "near": 0.01, "far": 1000.0,
            "image_height": 600, "image_width": 800, "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 1.0, 0.0]}))
        self.inbox: queue.Queue = queue.Queue()
        self.received: list[int] = []  # frame numbers of the probes, as they arrive
        self.applied = 0
        self.max_unapplied = 0  # most probes received and not yet applied, at any moment
        self.closed = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=self._apply, daemon=True).start()

    def _read(self) -> None:
        try:
            for raw in self.ws:
                frames = [int(m.group(1)) for msg in messages(raw)
                          if msg.get("type") == "RunJavascriptMessage"
                          for m in [PROBE.search(msg.get("source", ""))] if m]
                self.received += frames
                self.inbox.put(frames)
        except Exception:
            pass
        self.closed.set()
        self.inbox.put(None)

    def _apply(self) -> None:
        while True:
            frames = self.inbox.get()
            if frames is None:
                return
            self.max_unapplied = max(self.max_unapplied,
                                     sum(1 for f in self.received if f > self.applied))
            time.sleep(self.apply_s)
            for f in frames:
                self.applied = max(self.applied, f)
                if self.answers:
                    try:
                        self.ws.send(msgspec.msgpack.encode({"type": "SfcFrameAck",
                                                             "frame": f}))
                    except Exception:
                        return

    def close(self) -> None:
        self.ws.close()


SCENARIO = {"name": "many tabs", "curve": "hilbert", "iteration": 6, "start": 0,
            "obstacles": {"random": {"fraction": 0.2, "clustering": 0.5, "seed": 3}}}


@pytest.fixture()
def app(tmp_path):
    scen = tmp_path / "scenario.json"
    scen.write_text(json.dumps(SCENARIO))
    a = build_app("127.0.0.1", 0, scen, tmp_path / "last.json")
    yield a
    a.stop()


def _play(app, seconds: float) -> None:
    c = app.controller
    c.set_speed(500)
    c.play()
    deadline = time.time() + seconds
    while time.time() < deadline:
        time.sleep(0.05)
    c.pause()


def _wait(pred, timeout: float = 10.0) -> None:
    deadline = time.time() + timeout
    while not pred():
        assert time.time() < deadline, "timed out"
        time.sleep(0.02)


def test_a_slow_tab_gets_no_backlog_of_old_frames(app) -> None:
    slow = ScriptedTab(app, apply_s=0.25)  # about 4 windows a second against 60 drawn
    fast = ScriptedTab(app)
    try:
        _wait(lambda: len(app.sync.acked()) == 2)  # both have applied the replayed state
        frames0, held0 = app.frames, app.frames_held
        _play(app, 3.0)
        drawn = app.frames - frames0
        # The loop held frames back for the slow tab instead of queueing them for it...
        assert app.frames_held - held0 > 0
        assert drawn < 3.0 * 60 / 2
        # ...so the slow tab never had more than the allowed frames waiting, and it has
        # applied all but the last few frames drawn.
        assert slow.max_unapplied <= FRAME_DEPTH + 1
        assert app.sync.frame - app.sync.acked()[max(app.sync.acked())] <= FRAME_DEPTH + 1
        # The fast tab saw every frame too (one broadcast stream), just as few of them.
        assert fast.received and fast.received[-1] >= app.sync.frame - FRAME_DEPTH
    finally:
        slow.close()
        fast.close()


def test_a_tab_that_never_answers_holds_nothing_back(app) -> None:
    mute = ScriptedTab(app, answers=False)  # a script, or a page still loading
    try:
        _wait(lambda: mute.received)
        frames0, held0 = app.frames, app.frames_held
        # Until 20 frames are drawn, however long a loaded machine takes (a fixed 1.5 s drew
        # only 17 at load 7): what is held is the question, not the rate.
        c = app.controller
        c.set_speed(500)
        c.play()
        try:
            _wait(lambda: app.frames - frames0 > 20, timeout=60.0)
        finally:
            c.pause()
        assert app.frames_held == held0
        assert app.sync.behind() == []
    finally:
        mute.close()


def test_a_hung_tab_stops_holding_back_the_others(app) -> None:
    tab = ScriptedTab(app)
    try:
        _wait(lambda: app.sync.acked())
        tab.answers = False  # it answered once, then hangs
        frames0 = app.frames
        _play(app, STALL_S + 2.0)
        # held for about STALL_S, then the loop draws again at its own rate
        assert app.frames - frames0 > 30
        assert app.sync.behind() == []
    finally:
        tab.close()


def test_a_closed_tab_is_forgotten(app) -> None:
    tabs = [ScriptedTab(app) for _ in range(3)]
    _wait(lambda: len(app.sync.acked()) == 3)
    for t in tabs:
        t.close()
    _wait(lambda: not app.server.get_clients())
    _wait(lambda: not app.sync.acked())
    frames0 = app.frames
    _play(app, 1.0)
    assert app.frames - frames0 > 20


def test_an_answer_for_a_frame_never_probed_is_ignored_and_the_tab_kept(app) -> None:
    """viser decodes an answer before the loop sees it (``frame: "x"``, ``None`` or ``[1]``
    does not decode, and viser drops that tab), so what reaches ``FrameSync._ack`` is a
    whole number: one that no probe asked for (0, negative, or from the future) must not
    count as applied, or a tab that said "frame 10**9" would never be waited for again."""
    tab = ScriptedTab(app, answers=False)
    heard: list[int] = []  # every answer viser handed on, after FrameSync's own handler
    app.sync._ws.register_handler(SfcFrameAck, lambda cid, msg: heard.append(msg.frame))

    def say(*frames: int) -> None:
        want = len(heard) + len(frames)
        for f in frames:
            tab.ws.send(msgspec.msgpack.encode({"type": "SfcFrameAck", "frame": f}))
        _wait(lambda: len(heard) >= want)  # handled (FrameSync's handler ran first)

    try:
        _wait(lambda: tab.received and app.server.get_clients())
        (cid,) = app.server.get_clients()
        future = app.sync.frame + 1000
        say(future, 0, -5, 2**62)
        assert app.sync.acked() == {}
        # the tab is kept, and its true answer is heard; a lie after it changes nothing
        real = tab.received[-1]
        say(real)
        assert app.sync.acked() == {cid: real}
        say(app.sync.frame + 1000)
        assert app.sync.acked() == {cid: real}
        assert not tab.closed.is_set() and cid in app.server.get_clients()
    finally:
        tab.close()

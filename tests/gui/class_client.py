"""A scripted class tab (issue 28): a websocket client that behaves as viser's browser
client does for what the class server asks of a tab: it sends its camera, answers the
session question with its sessionStorage id, runs the frame probes, and records every
message with the time it arrived.  Used by tests/gui/test_classroom.py and
benchmarks/bench_class.py."""

from __future__ import annotations

import json
import re
import threading
import time

import msgspec
import viser
import zstandard
from websockets.sync.client import connect

PROBE = re.compile(r"frame: (\d+)")
OFFER = re.compile(r"id = (\"[^\"]*\"); window\.sessionStorage")
STEP = re.compile(r"step ([\d,]+) / ([\d,]+)")


def messages(raw: bytes, arrays: bool = False) -> list[dict]:
    """The messages of one viser window (16-byte header, zstd msgpack, binary tail).
    ``arrays``: each array's placeholder (``{"__binary_index": i, "dtype": ...}``) becomes
    the flat numpy array it stands for, read from the tail (8-byte aligned, in order)."""
    size = int.from_bytes(raw[0:8], "little")
    clen = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + clen], max_output_size=size)
    window = msgspec.msgpack.decode(inner)
    if not arrays:
        return window["messages"]
    import numpy as np

    bufs, at = [], 16 + clen
    for n in window.get("binaryBufferLengths", ()):
        at += (8 - at % 8) % 8
        bufs.append(raw[at:at + n])
        at += n

    def fill(v):
        if isinstance(v, dict):
            if "__binary_index" in v and "dtype" in v:
                return np.frombuffer(bufs[v["__binary_index"]], dtype=np.dtype(v["dtype"]))
            return {k: fill(x) for k, x in v.items()}
        if isinstance(v, list):
            return [fill(x) for x in v]
        return v

    return [fill(m) for m in window["messages"]]


class ClassTab:
    """One tab.  ``sid``: the id in its sessionStorage (None: take the server's offer, as a
    new tab does); ``token``: put on the websocket's URL; ``arrays``: keep the arrays the
    messages carry (the points of a cloud), for tests that read them."""

    def __init__(self, port: int, sid: str | None = None, token: str | None = None,
                 arrays: bool = False) -> None:
        self.port = port
        self.sid = sid
        self.arrays = arrays  # decode the arrays messages carry (``messages``)
        path = f"/?token={token}" if token else "/"
        self.ws = connect(f"ws://127.0.0.1:{port}{path}", origin=f"http://127.0.0.1:{port}",
                          subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                          open_timeout=30)
        self._send_lock = threading.Lock()
        self.send({"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
                   "position": [0.0, 0.0, 10.0], "fov": 0.5, "near": 0.01, "far": 1000.0,
                   "image_height": 600, "image_width": 800, "look_at": [0.0, 0.0, 0.0],
                   "up_direction": [0.0, 1.0, 0.0]})
        self.log: list[tuple[float, dict]] = []  # (arrival time, message), every one
        self.gui: dict[str, dict] = {}  # uuid -> the GUI element's props as last sent
        self.steps: list[tuple[float, int]] = []  # (time, step) of the status line
        self.closed = threading.Event()
        self.answered = threading.Event()  # the session question was answered
        self.status_text = ""  # the newest status line ("**ready** · step 0 / 0 ...")
        self.notices: list[tuple[float, str, str]] = []  # (arrival, title, body): every one
        self.lock = threading.Lock()
        # (condition, event, arrival times) that ``when`` waits on: tried after each window
        self._watches: list[tuple] = []
        self._watch_lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def send(self, msg: dict) -> None:
        with self._send_lock:
            self.ws.send(msgspec.msgpack.encode(msg))

    def _read(self) -> None:
        try:
            for raw in self.ws:
                now = time.monotonic()
                for msg in messages(raw, self.arrays):
                    self._take(now, msg)
                self._try_watches(now)
        except Exception:
            pass
        self.closed.set()

    def _take(self, now: float, msg: dict) -> None:
        with self.lock:
            self.log.append((now, msg))
        t = msg.get("type", "")
        if t == "RunJavascriptMessage":
            src = msg.get("source", "")
            m = OFFER.search(src)
            if m and "SfcSessionHello" in src:
                if self.sid is None:
                    self.sid = json.loads(m.group(1))
                self.send({"type": "SfcSessionHello", "id": self.sid})
                self.answered.set()
            elif "SfcLinkParams" in src:
                self.send({"type": "SfcLinkParams", "search": ""})
            else:
                p = PROBE.search(src)
                if p:
                    self.send({"type": "SfcFrameAck", "frame": int(p.group(1)),
                               "loaded": -1})
        elif t == "NotificationShowMessage":
            props = msg.get("props", {})
            self.notices.append((now, str(props.get("title", "")), str(props.get("body", ""))))
        elif t.startswith("Gui") and "uuid" in msg:
            uuid = msg["uuid"]
            with self.lock:
                if t == "GuiUpdateMessage":
                    props = self.gui.setdefault(uuid, {})
                    props.update(msg.get("updates", {}))
                elif t == "GuiRemoveMessage":
                    self.gui.pop(uuid, None)
                    props = {}
                else:
                    props = dict(msg.get("props", {}))
                    props["_type"] = t
                    self.gui[uuid] = props
            self._status(now, props)

    def _status(self, now: float, props: dict) -> None:
        """Only the element that changed is read (a tab has hundreds)."""
        text = str(props.get("_markdown", props.get("markdown", "")))
        m = STEP.search(text)
        if m:
            self.status_text = text
            step = int(m.group(1).replace(",", ""))
            if not self.steps or self.steps[-1][1] != step:
                self.steps.append((now, step))

    def refusals(self) -> int:
        """How many "not done: ... is still working" notices came (``Panel.guard``)."""
        return sum(body.startswith("not done:") for _, _, body in self.notices)

    def _try_watches(self, now: float) -> None:
        with self._watch_lock:
            watches = list(self._watches)
        for until, done, at in watches:
            try:
                held = not done.is_set() and until()
            except Exception:  # a condition that cannot be read yet (a half-built panel)
                held = False
            if held:
                at.append(now)
                done.set()

    def when(self, until, timeout: float = 60.0) -> float:
        """The arrival time (``time.monotonic``) of the first window after which
        ``until()`` holds (now, if it holds already): tried by the reader as each window is
        taken, so a latency is not rounded up to a poll's period."""
        done, at = threading.Event(), []
        watch = (until, done, at)
        with self._watch_lock:
            self._watches.append(watch)
        try:
            if until() and not done.is_set():
                at.append(time.monotonic())
                done.set()
            if not done.wait(timeout):
                raise TimeoutError(f"a class tab waited {timeout:.0f} s in vain")
            return at[0]
        finally:
            with self._watch_lock:
                self._watches.remove(watch)

    # -- what the tab shows
    def find(self, label: str) -> str | None:
        """The uuid of the GUI element with this label (None: not shown)."""
        with self.lock:
            for uuid, props in self.gui.items():
                if props.get("label") == label:
                    return uuid
        return None

    def texts(self) -> list[str]:
        with self.lock:
            return [str(p.get("_markdown", p.get("markdown", p.get("content", ""))))
                    for p in self.gui.values()]

    def click(self, label: str) -> float:
        """Press a button as the browser does; returns when it was sent."""
        uuid = self.wait_for(lambda: self.find(label))
        t = time.monotonic()
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}})
        return t

    def set_value(self, label: str, value) -> float:
        """Set a control (a checkbox, a dropdown, a slider) as the browser does."""
        uuid = self.wait_for(lambda: self.find(label))
        t = time.monotonic()
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        return t

    def value(self, label: str):
        """The value this tab shows in the control with this label (None: not shown)."""
        with self.lock:
            for props in self.gui.values():
                if props.get("label") == label:
                    return props.get("value")
        return None

    def wait_for(self, fn, timeout: float = 60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            got = fn()
            if got:
                return got
            time.sleep(0.05)
        raise TimeoutError(f"a class tab waited {timeout:.0f} s in vain")

    def close(self) -> None:
        try:
            self.ws.close()
        except Exception:
            pass


def followers_process(port: int, n: int, conn) -> None:
    """``n`` tabs in a process of their own (their decoding must not share the server's
    interpreter lock): connected, then told ``("end", text, timeout)``, each waits until its
    status line shows the run finished with ``text`` (within ``timeout`` seconds, for all of
    them); the tabs' shortfalls go back through ``conn`` (an empty list: every tab saw it)."""
    tabs = [ClassTab(port) for _ in range(n)]
    try:
        conn.send("connected")
        msg = conn.recv()
        if msg[0] != "end":
            return
        _, end, timeout = msg
        deadline = time.monotonic() + timeout  # one for all: they follow one run
        missing = []
        for i, t in enumerate(tabs):
            try:
                t.wait_for(lambda t=t: "**finished**" in t.status_text
                           and end in t.status_text,
                           timeout=max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                missing.append(f"follower {i} shows {t.status_text!r}")
        conn.send(missing)
    finally:
        for t in tabs:
            t.close()

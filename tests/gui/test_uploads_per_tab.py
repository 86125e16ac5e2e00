"""Each upload belongs to the tab that sent it (issue 25, items 2 and 7).  Real viewer on
127.0.0.1, scripted websocket tabs that upload as viser's browser client does
(FileTransferStartUpload, then its parts), and read what the server sends them.

Before: the upload callback read the upload button's one shared ``value`` (18 of 120 notices
named the other tab's file), the ROS yaml + image slot was one for all tabs, and every part's
acknowledgement was broadcast into viser's persistent buffer and replayed to each new tab."""

from __future__ import annotations

import io
import json
import queue
import re
import threading
import time
import uuid

import msgspec
import numpy as np
import pytest
import viser
import zstandard
from websockets.sync.client import connect

from app.viewer import build_app


def _messages(raw: bytes) -> list[dict]:
    """The messages of one viser window (16-byte header, zstd msgpack, binary tail)."""
    size = int.from_bytes(raw[0:8], "little")
    clen = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + clen], max_output_size=size)
    return msgspec.msgpack.decode(inner)["messages"]


class Tab:
    """A websocket tab: it counts every message it receives, keeps its notices, uploads."""

    def __init__(self, app, answers: bool = False) -> None:
        self.app = app
        self.answers = answers  # run the frame probes, as the browser does (the soak test)
        self.ws = connect(f"ws://127.0.0.1:{app.port}", origin=f"http://127.0.0.1:{app.port}",
                          subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                          open_timeout=30)
        self.ws.send(msgspec.msgpack.encode({
            "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [0.0, 0.0, 10.0], "fov": 0.5, "near": 0.01, "far": 1000.0,
            "image_height": 600, "image_width": 800, "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 1.0, 0.0]}))
        self.count = 0
        self.types: list[str] = []
        self.notices: queue.Queue = queue.Queue()
        self.replayed = threading.Event()  # viser's end-of-replay marker arrived
        self.backlog = -1  # how many messages came before it
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        try:
            for raw in self.ws:
                for m in _messages(raw):
                    self.count += 1
                    self.types.append(m.get("type", ""))
                    if m.get("type") == "NotificationShowMessage":
                        p = m["props"]
                        self.notices.put((p["title"], p["body"]))
                    if self.answers and m.get("type") == "RunJavascriptMessage":
                        probe = re.search(r"frame: (\d+)", m.get("source", ""))
                        if probe:
                            self.ws.send(msgspec.msgpack.encode(
                                {"type": "SfcFrameAck", "frame": int(probe.group(1))}))
                    if m.get("type") == "ReplayDoneMessage" and not self.replayed.is_set():
                        self.backlog = self.count - 1
                        self.replayed.set()
        except Exception:
            pass

    def upload(self, name: str, content: bytes, part: int = 2048) -> None:
        tid = str(uuid.uuid4())
        parts = [content[i:i + part] for i in range(0, len(content), part)]
        src = self.app.panel.files.upload._impl.uuid
        self.ws.send(msgspec.msgpack.encode({
            "type": "FileTransferStartUpload", "source_component_uuid": src,
            "transfer_uuid": tid, "filename": name, "mime_type": "application/json",
            "part_count": len(parts), "size_bytes": len(content)}))
        for i, p in enumerate(parts):
            self.ws.send(msgspec.msgpack.encode({
                "type": "FileTransferPart", "source_component_uuid": src,
                "transfer_uuid": tid, "part_index": i, "content": p}))

    def upload_notice(self, timeout: float = 120.0) -> str:
        deadline = time.time() + timeout
        while True:
            title, body = self.notices.get(timeout=max(0.1, deadline - time.time()))
            if title == "Upload":
                return body

    def close(self) -> None:
        self.ws.close()


def scenario(name: str, k: int) -> bytes:
    """A small scenario, padded to three parts of 2 KB so the parts of the tabs interleave."""
    doc = {"name": name, "curve": "hilbert", "iteration": 4, "start": 0,
           "obstacles": {"indices": [5 + k, 40 + k]}}
    text = json.dumps(doc)
    return (text + " " * (5000 - len(text))).encode()


def ros_pair(stem: str, k: int) -> tuple[bytes, bytes]:
    from PIL import Image

    img = np.full((16, 16), 254, dtype=np.uint8)
    img[k, : k + 1] = 0
    buf = io.BytesIO()
    Image.fromarray(img, "L").save(buf, format="PNG")
    yaml = (f"image: {stem}.png\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n").encode()
    return yaml, buf.getvalue()


@pytest.fixture()
def app(tmp_path):
    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json")
    yield a
    a.stop()


def _all_at_once(tabs, fn) -> list:
    """``fn(k, tab)`` in one thread per tab, released together; their results."""
    gate = threading.Barrier(len(tabs))
    out: list = [None] * len(tabs)
    errors: list = []

    def go(k, tab):
        try:
            gate.wait(30)
            out[k] = fn(k, tab)
        except Exception as e:  # reported below, with the tab
            errors.append((k, repr(e)))

    threads = [threading.Thread(target=go, args=(k, t)) for k, t in enumerate(tabs)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert not errors, errors
    return out


def test_four_tabs_uploading_at_once_each_get_their_own_file_and_notice(app) -> None:
    tabs = [Tab(app) for _ in range(4)]
    try:
        deadline = time.time() + 30
        while len(app.server.get_clients()) < 4:
            assert time.time() < deadline
            time.sleep(0.05)
        loaded = []
        real = app.controller.files.load_upload

        def spy(filename, content, owner=None):
            loaded.append((owner, filename, bytes(content)))
            return real(filename, content, owner)

        app.controller.files.load_upload = spy
        wrong = []
        for r in range(50):
            if r % 2 == 0:
                def json_round(k, tab, r=r):
                    name = f"t{k}_r{r}.json"
                    tab.upload(name, scenario(name, k))
                    return name, tab.upload_notice()

                for name, notice in _all_at_once(tabs, json_round):
                    if notice != f"loaded {name}":
                        wrong.append((r, name, notice))
            else:
                def ros_round(k, tab, r=r):
                    stem = f"b{k}_r{r}"
                    yaml, png = ros_pair(stem, k)
                    tab.upload(f"{stem}.yaml", yaml, part=4096)
                    first = tab.upload_notice()
                    tab.upload(f"{stem}.png", png, part=4096)
                    return stem, first, tab.upload_notice()

                for stem, first, second in _all_at_once(tabs, ros_round):
                    if first != f"{stem}.yaml: now upload its image, {stem}.png":
                        wrong.append((r, stem, first))
                    if second != f"loaded {stem}.png":
                        wrong.append((r, stem, second))
        assert wrong == [], wrong[:10]
        # Every file was loaded for the tab that sent it, with the content it sent.
        ids = sorted(app.server.get_clients())  # in the order the tabs connected
        assert len(loaded) == 4 * (25 + 2 * 25)
        for owner, filename, head in loaded:
            k = ids.index(owner)
            assert filename.split("_")[0] in (f"t{k}", f"b{k}"), (owner, filename)
            if filename.endswith(".json"):
                assert json.loads(head)["name"] == filename
    finally:
        for t in tabs:
            t.close()



def _backlog(app) -> tuple[int, list[str]]:
    """How many messages a new tab is sent before viser's end-of-replay marker, and their
    types."""
    tab = Tab(app)
    try:
        assert tab.replayed.wait(60)
        return tab.backlog, tab.types[:tab.backlog]
    finally:
        tab.close()


def _settled_backlog(app) -> tuple[int, list[str]]:
    """``_backlog`` once the drawing of the last load has all gone out: the same count
    twice, a second apart (under load, 0.5 s after a load caught it half drawn: 508 or 882
    messages, then 1,054)."""
    last = _backlog(app)
    for _ in range(60):
        time.sleep(1.0)
        now = _backlog(app)
        if now[0] == last[0]:
            return now
        last = now
    raise AssertionError(f"the backlog never settled ({last[0]} messages)")


def test_a_new_tab_gets_as_many_messages_after_a_hundred_uploads_as_before(app) -> None:
    """One 8 MB upload added 17 acknowledgements to the persistent buffer, for good; after
    a flood, a new tab was sent 5,553 messages instead of 411, with the other tabs'
    transfer ids and sizes."""
    tab = Tab(app)
    try:
        content = scenario("same.json", 0)
        tab.upload("same.json", content)
        assert tab.upload_notice() == "loaded same.json"
        before, _ = _settled_backlog(app)
        for _ in range(100):
            tab.upload("same.json", content)
            assert tab.upload_notice() == "loaded same.json"
        after, types = _settled_backlog(app)
        assert "FileTransferPartAck" not in types
        assert after == before, (before, after)
        # The tab that uploaded was told of each of its parts all the same.
        assert tab.types.count("FileTransferPartAck") == 101 * 3
    finally:
        tab.close()


def test_malformed_messages_are_one_rate_limited_line_each_in_the_log(app, caplog) -> None:
    """About 14 lines of traceback each (issue 25, item 9); the server still serves."""
    import logging

    from app.quiet_log import install

    flt = install()
    flt._last, flt.lines, flt.held = -float("inf"), 0, 0
    caplog.set_level(logging.INFO, logger="websockets.server")
    for payload in (b"\x00junk", msgspec.msgpack.encode({"type": "NoSuchMessage"}),
                    msgspec.msgpack.encode({"type": "FileTransferPart", "x": 1}),
                    msgspec.msgpack.encode([1, 2, 3])) * 3:
        tab = Tab(app)
        try:
            tab.ws.send(payload)
            deadline = time.time() + 10
            while time.time() < deadline and tab.ws.close_code is None:
                time.sleep(0.05)
        finally:
            tab.close()
    deadline = time.time() + 10
    while flt.lines + flt.held < 12 and time.time() < deadline:
        time.sleep(0.05)
    records = [r for r in caplog.records
               if r.name == "websockets.server" and r.levelno >= logging.WARNING]
    assert flt.lines == 1 and flt.held == 11, (flt.lines, flt.held)
    assert len(records) == 1 and records[0].exc_info is None
    line = records[0].getMessage()
    assert line.startswith("a tab's message did not decode (") and "\n" not in line
    good = Tab(app)  # and a good tab is served
    try:
        assert good.replayed.wait(60)
    finally:
        good.close()

"""No client can make the server buffer more than the upload limit (issue 17, item 1c).
viser trusts a client's announced part count; the handlers it registers are wrapped
(app.upload_limits), and these tests speak to those handlers as a hostile raw client would,
with viser's own message classes."""

from __future__ import annotations

import pytest
from viser import _messages

from app.session import MAX_UPLOAD


@pytest.fixture
def served(tmp_path):
    from app.viewer import build_app

    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    yield a
    a.stop()


def _send(app, message, client_id=7) -> None:
    for h in app.server._websock_server._incoming_handlers[type(message)]:
        h(client_id, message)


def _start(app, uuid: str, size: int, parts: int, name="x.json"):
    _send(app, _messages.FileTransferStartUpload(
        source_component_uuid=app.panel.upload._impl.uuid, transfer_uuid=uuid,
        filename=name, mime_type="application/json", part_count=parts, size_bytes=size))


def _part(app, uuid: str, i: int, content: bytes, client_id=7):
    _send(app, _messages.FileTransferPart(source_component_uuid=app.panel.upload._impl.uuid,
                                          transfer_uuid=uuid, part_index=i, content=content),
          client_id)


def _buffered(app) -> int:
    states = app.server.gui._current_file_upload_states
    return sum(len(p) for s in states.values() for p in s["parts"].values())


def test_an_upload_announced_over_the_limit_is_refused_at_its_start(served) -> None:
    _start(served, "big", MAX_UPLOAD + 1, 200)
    assert "big" not in served.server.gui._current_file_upload_states
    _part(served, "big", 0, b"x" * 65536)
    assert _buffered(served) == 0
    assert "over the 64 MB limit" in served.server.upload_limits.refused[-1][1]


def test_a_hundred_thousand_parts_for_a_small_file_are_refused(served) -> None:
    _start(served, "many", 1000, 100_000)
    for i in range(50):
        _part(served, "many", i, b"y" * 8192)
    assert _buffered(served) == 0
    assert "announced 100,000 parts" in served.server.upload_limits.refused[-1][1]


def test_more_bytes_than_announced_drop_the_transfer(served) -> None:
    _start(served, "lie", 10_000, 3)
    _part(served, "lie", 0, b"z" * 8192)
    assert _buffered(served) == 8192
    _part(served, "lie", 1, b"z" * 8192)  # 16 KB of an announced 10 KB
    assert _buffered(served) == 0 and "lie" not in served.server.gui._current_file_upload_states
    _part(served, "lie", 2, b"z" * 8192)
    assert _buffered(served) == 0
    reason = served.server.upload_limits.refused[-1][1]
    assert "more bytes arrived than the 10,000 announced" in reason


def test_at_most_two_uploads_in_flight_per_tab(served) -> None:
    for k in range(3):
        _start(served, f"t{k}", 5000, 2)
    assert set(served.server.gui._current_file_upload_states) == {"t0", "t1"}
    assert "already in progress" in served.server.upload_limits.refused[-1][1]
    _start(served, "other", 5000, 2, name="y.json")  # another tab may still upload
    _send(served, _messages.FileTransferStartUpload(
        source_component_uuid=served.panel.upload._impl.uuid, transfer_uuid="o2",
        filename="y.json", mime_type="x", part_count=1, size_bytes=10), client_id=8)
    assert "o2" in served.server.gui._current_file_upload_states


def test_a_real_upload_within_the_limit_still_loads(served) -> None:
    doc = (b'{"name": "up", "iteration": 3, "start": 0, '
           b'"obstacles": {"indices": [5, 6]}}')
    # the panel's callback needs a real tab (the browser test has one): here, that viser
    # assembled the file and set the button's value
    _start(served, "ok", len(doc), 1, name="up.json")
    _part(served, "ok", 0, doc)
    assert "ok" not in served.server.gui._current_file_upload_states  # assembled
    assert served.panel.upload.value.content == doc


def test_an_upload_is_parsed_and_rasterised_without_the_lock(ctl, monkeypatch) -> None:
    """A big upload (a 10^5-vertex polygon took 29 s) must not stall the other tabs: while
    it is being read, the controller's lock is free (the loader is held at that point)."""
    import threading

    import app.session.files as controller_module

    parsing, go = threading.Event(), threading.Event()
    real = controller_module.parse_scenario

    def slow_parse(*args, **kwargs):
        parsing.set()
        assert go.wait(10)
        return real(*args, **kwargs)

    monkeypatch.setattr(controller_module, "parse_scenario", slow_parse)
    doc = b'{"name": "big", "iteration": 3, "obstacles": {"indices": [9]}}'
    done = threading.Thread(target=ctl.load_upload, args=("big.json", doc))
    done.start()
    assert parsing.wait(10)
    got = ctl.lock.acquire(timeout=5)  # another tab's click, say
    if got:
        ctl.lock.release()
    go.set()
    done.join(10)
    assert got, "the lock was held while the upload was read"
    assert ctl.snapshot().scenario_name == "big"


def test_all_tabs_together_buffer_at_most_the_global_cap(served) -> None:
    """10 tabs x 2 uploads of 63.5 MB held unfinished reached 1.53 GB (issue 25, item 3):
    the announced bytes of every tab's uploads in flight are capped together."""
    from app.upload_limits import MAX_TOTAL_BYTES

    size = int(63.5 * (1 << 20))
    admitted = []
    for client in range(10):
        for k in range(2):
            uuid = f"c{client}-{k}"
            _send(served, _messages.FileTransferStartUpload(
                source_component_uuid=served.panel.upload._impl.uuid, transfer_uuid=uuid,
                filename="big.json", mime_type="application/json", part_count=128,
                size_bytes=size), client)
            if uuid in served.server.gui._current_file_upload_states:
                admitted.append(uuid)
    assert len(admitted) * size <= MAX_TOTAL_BYTES
    assert len(admitted) == MAX_TOTAL_BYTES // size
    assert "takes at most 160 MB at once" in served.server.upload_limits.refused[-1][1]
    # One finished or dropped upload makes room for another.
    served.server.upload_limits.forget_client(0)
    served.server.gui._drop_uploads_from_client(0)
    _send(served, _messages.FileTransferStartUpload(
        source_component_uuid=served.panel.upload._impl.uuid, transfer_uuid="late",
        filename="big.json", mime_type="application/json", part_count=128,
        size_bytes=size), 9)
    assert "late" in served.server.gui._current_file_upload_states

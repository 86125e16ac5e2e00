"""Cross-site pages may not drive the viewer (issue 17, item 1): the websocket handshake is
refused unless its Origin is the viewer's own page (or --allow-origin), on a real server on
127.0.0.1, with real websocket clients."""

from __future__ import annotations

import http.client
import time

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from app.cli import main as cli_main
from app.origin import OriginGuard, normal_origin


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from app.viewer import build_app

    a = build_app("127.0.0.1", 0, None, tmp_path_factory.mktemp("o") / "last.json",
                  start_loop=False, allow_origins=("https://viewer.lab",))
    yield a
    a.stop()


def _handshake(app, origin: str | None) -> int:
    """The HTTP status of a websocket handshake from ``origin`` (101: it opened)."""
    try:
        with connect(f"ws://127.0.0.1:{app.port}", origin=origin, open_timeout=10,
                     subprotocols=["viser-v1.1.1"]) as ws:
            ws.close()
            return 101
    except InvalidStatus as e:
        return e.response.status_code


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1:1",
                                    "http://localhost.evil.example", "https://127.0.0.1",
                                    "file://", "http://127.0.0.1.evil.example:8080"])
def test_a_foreign_origin_is_refused(server, origin) -> None:
    before = server.server.origin_guard.refused
    assert _handshake(server, origin) == 403
    assert server.server.origin_guard.refused == before + 1


def test_the_pages_own_origin_and_allowed_ones_connect(server) -> None:
    port = server.port
    for origin in (f"http://127.0.0.1:{port}", f"http://localhost:{port}",
                   f"http://LOCALHOST:{port}/", f"http://[::1]:{port}", "https://viewer.lab"):
        assert _handshake(server, origin) == 101, origin
    assert _handshake(server, None) == 101  # a script, not a browser


def test_no_client_is_attached_by_a_refused_handshake(server) -> None:
    n = len(server.server.get_clients())
    for _ in range(5):
        assert _handshake(server, "http://evil.example") == 403
    time.sleep(0.2)
    assert len(server.server.get_clients()) == n
    # and the viewer still works for its own page
    assert _handshake(server, f"http://127.0.0.1:{server.port}") == 101


def test_plain_http_with_a_foreign_origin_is_refused_and_the_page_itself_served(server) -> None:
    def get(headers: dict) -> int:
        c = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
        c.request("GET", "/", headers=headers)
        status = c.getresponse().status
        c.close()
        return status

    assert get({}) == 200
    assert get({"Origin": f"http://127.0.0.1:{server.port}"}) == 200
    assert get({"Origin": "http://evil.example"}) == 403


def test_the_rule_for_a_wildcard_bind() -> None:
    g = OriginGuard("0.0.0.0")
    assert g.allows("http://192.168.1.7:8080", "192.168.1.7:8080", 8080)  # its own page
    assert g.allows("http://127.0.0.1:8080", "127.0.0.1:8080", 8080)
    assert not g.allows("http://evil.example", "192.168.1.7:8080", 8080)
    # DNS rebinding: evil.example resolving to this machine looks same-origin, but the
    # name is neither an address nor this machine's
    assert not g.allows("http://evil.example:8080", "evil.example:8080", 8080)
    assert not g.allows("http://192.168.1.7:9999", "192.168.1.7:9999", 8080)
    assert not g.allows("null", "192.168.1.7:8080", 8080)


def test_origins_are_normalised_and_junk_is_named() -> None:
    assert normal_origin("HTTP://Example.com:80/") == "http://example.com"
    assert normal_origin("https://x.lab:443") == "https://x.lab"
    for bad in ("null", "example.com", "ftp://x", "http://x/path", ""):
        with pytest.raises(ValueError):
            normal_origin(bad)


def test_cli_refuses_a_bad_allow_origin(capsys) -> None:
    assert cli_main(["serve", "--port", "0", "--allow-origin", "evil.example"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sfc-viewer: error: --allow-origin:") and "evil.example" in err


@pytest.mark.subprocess
def test_a_wildcard_bind_prints_its_real_address_and_asks_a_token(tmp_path) -> None:
    import os
    import signal
    import subprocess
    import sys

    env = {**os.environ, "SFC_VIEWER_AUTOSAVE": str(tmp_path / "a.json")}
    p = subprocess.Popen([sys.executable, "-m", "app.cli", "--host", "0.0.0.0", "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = ""
        while not line.startswith("sfc-viewer:"):  # after viser's own banner
            line = p.stdout.readline()
            assert line, "the server exited early"
        assert line.startswith("sfc-viewer: serving on http://") and "127.0.0.1" not in line
        assert "every address of this machine" in line
    finally:
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
    # issue 28: beyond loopback a join token is asked for (tests/gui/test_join_token.py),
    # so the old "no login" warning is only for --no-token
    assert "no login" not in err and "NO join token" not in err
    assert p.returncode == 0


def test_host_0_is_read_as_every_address() -> None:
    """``--host 0`` printed "serving on http://0:PORT/" and its Origin check did not treat
    0 as all addresses (issue 25, item 9): the socket library binds "0" as 0.0.0.0."""
    from app.origin import canonical_host
    from app.viewer import serving_url

    assert canonical_host("0") == "0.0.0.0" and canonical_host("127.1") == "127.0.0.1"
    assert canonical_host("localhost") == "localhost" and canonical_host("::1") == "::1"
    g = OriginGuard("0")
    assert g.allows("http://192.168.1.7:8080", "192.168.1.7:8080", 8080)  # its own page
    assert not g.allows("http://evil.example", "192.168.1.7:8080", 8080)
    assert "every address of this machine" in serving_url(canonical_host("0"), 8080)

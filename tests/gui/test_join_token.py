"""The join token (issue 28): beyond loopback a websocket without the token is refused with
403 and one log line that holds no token; loopback asks none.  Real servers on 127.0.0.1
with real websocket clients; token mode is forced on loopback with ``token=`` (as --token
does), and the CLI is run for real on a wildcard bind."""

from __future__ import annotations

import http.client
import logging
import os
import re
import signal
import subprocess
import sys

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from app.cli import main as cli_main
from app.join_token import PRESENTER, STUDENT, JoinTokens, make_tokens, role_of

TOKEN = "students-only-123"


@pytest.fixture(scope="module")
def gated(tmp_path_factory):
    from app.viewer import build_app

    a = build_app("127.0.0.1", 0, None, tmp_path_factory.mktemp("t") / "last.json",
                  start_loop=False, token=TOKEN)
    yield a
    a.stop()


def _open(app, path: str = "/", headers: dict | None = None):
    """(status, websocket or None): a handshake as viser's client makes it."""
    try:
        ws = connect(f"ws://127.0.0.1:{app.port}{path}", open_timeout=10,
                     origin=f"http://127.0.0.1:{app.port}", subprotocols=["viser-v1.1.1"],
                     additional_headers=headers or {})
    except InvalidStatus as e:
        return e.response.status_code, None
    return 101, ws


def _get(app, path: str, headers: dict | None = None):
    c = http.client.HTTPConnection("127.0.0.1", app.port, timeout=10)
    c.request("GET", path, headers=headers or {})
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, dict(r.getheaders()), body


def test_loopback_asks_no_token(app) -> None:
    assert not app.tokens.required
    status, ws = _open(app)
    assert status == 101
    ws.close()


@pytest.mark.parametrize("path,headers", [
    ("/", None),
    ("/?token=wrong-token-99", None),
    ("/?token=", None),
    ("/", {"Cookie": "sfc_join_1=also-wrong-1"}),
])
def test_a_websocket_without_the_token_is_refused_with_403_and_one_clean_line(
        gated, path, headers, caplog) -> None:
    before = gated.server.token_gate.refused
    with caplog.at_level(logging.INFO, logger="sfc_viewer"):
        status, ws = _open(gated, path, headers)
    assert status == 403 and ws is None
    assert gated.server.token_gate.refused == before + 1
    lines = [r.getMessage() for r in caplog.records if "join token" in r.getMessage()]
    assert len(lines) == 1 and "refused a websocket" in lines[0]
    for secret in (TOKEN, gated.tokens.presenter, "wrong-token-99", "also-wrong-1"):
        assert secret not in caplog.text


def test_the_right_tokens_open_and_give_their_role(gated) -> None:
    import time

    port = gated.port
    for path, headers, role in [
        (f"/?token={TOKEN}", None, STUDENT),
        ("/", {"Cookie": f"sfc_join_{port}={gated.tokens.presenter}"}, PRESENTER),
    ]:
        # Connections, not get_clients(): viser lists a client only once it has sent its
        # camera, so the student's connection, closed but not yet gone, read as the
        # presenter's new one (a clean CI: role None).  The role is per connection.
        conns = gated.server._websock_server._live_connections
        before = set(conns)
        status, ws = _open(gated, path, headers)
        assert status == 101
        deadline = time.monotonic() + 10
        new = []
        while time.monotonic() < deadline and not new:
            new = [cid for cid in conns if cid not in before]
            time.sleep(0.05)
        assert len(new) == 1 and role_of(gated.server, new[0]) == role
        ws.close()


def test_the_page_with_the_token_sets_the_cookie_the_websocket_then_carries(gated) -> None:
    status, headers, _ = _get(gated, "/")
    assert status == 403  # no page for a stranger either
    status, headers, body = _get(gated, f"/?token={TOKEN}")
    assert status == 200 and body
    cookie = headers["Set-Cookie"]
    assert cookie.startswith(f"sfc_join_{gated.port}={TOKEN};")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    status, ws = _open(gated, "/", {"Cookie": cookie.split(";")[0]})
    assert status == 101
    ws.close()


def test_tokens_are_random_distinct_and_never_printed_by_repr() -> None:
    a, b = make_tokens(False), make_tokens(False)
    assert a.required and a.presenter != a.student and a.student != b.student
    assert len(a.student or "") >= 24
    assert not make_tokens(True).required  # loopback
    assert make_tokens(False, no_token=True) == JoinTokens(None, None)
    t = make_tokens(True, token=TOKEN)
    assert t.student == TOKEN and t.presenter != TOKEN
    assert TOKEN not in repr(t) and TOKEN not in str(t)
    assert t.role(TOKEN) == STUDENT and t.role(t.presenter) == PRESENTER
    assert t.role("x" + TOKEN) is None and t.role(None) is None


def test_cli_refuses_a_short_token_and_both_flags(capsys) -> None:
    assert cli_main(["serve", "--port", "0", "--token", "abc"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sfc-viewer: error: --token:") and "abc" not in err.split(":", 2)[2]
    assert cli_main(["serve", "--port", "0", "--token", TOKEN, "--no-token"]) == 2
    assert "contradict" in capsys.readouterr().err


def test_the_token_never_reaches_the_autosave(tmp_path) -> None:
    from app.viewer import build_app

    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False,
                  token=TOKEN)
    try:
        status, ws = _open(a, f"/?token={TOKEN}")
        assert status == 101
        a.controller.toggle_cell(3, 5)
        ws.close()
    finally:
        a.stop()
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written  # the autosave was written
    for p in written:
        text = p.read_bytes()
        assert TOKEN.encode() not in text and a.tokens.presenter.encode() not in text


def _run_cli(args, tmp_path):
    env = {**os.environ, "SFC_VIEWER_AUTOSAVE": str(tmp_path / "a.json")}
    p = subprocess.Popen([sys.executable, "-m", "app.cli", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env)
    lines = []
    try:
        while len([x for x in lines if x.startswith("sfc-viewer:")]) < 3:
            line = p.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "serving on" in line and "--no-token" in args:
                break
    finally:
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
    return "".join(lines) + out, err, p.returncode


@pytest.mark.subprocess
def test_a_wildcard_bind_prints_two_links_with_the_real_address_and_refuses_strangers(
        tmp_path) -> None:
    env = {**os.environ, "SFC_VIEWER_AUTOSAVE": str(tmp_path / "a.json")}
    p = subprocess.Popen([sys.executable, "-m", "app.cli", "--host", "0.0.0.0", "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        got: dict[str, str] = {}
        while len(got) < 2:
            line = p.stdout.readline()
            assert line, "the server exited early"
            m = re.match(r"sfc-viewer: (presenter|students): +(\S+)", line)
            if m:
                got[m.group(1)] = m.group(2)
        pres, stud = got["presenter"], got["students"]
        for url in (pres, stud):
            assert re.match(r"http://[^/]+:\d+/\?token=[A-Za-z0-9_-]{24,}$", url), url
            assert "0.0.0.0" not in url
        assert pres != stud
        port = int(re.search(r":(\d+)/", stud).group(1))
        token = stud.split("token=")[1]

        class _A:
            pass

        a = _A()
        a.port = port  # type: ignore[attr-defined]
        assert _open(a)[0] == 403  # loopback is one of "every address", still refused
        status, ws = _open(a, f"/?token={token}")
        assert status == 101
        ws.close()
    finally:
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
    assert p.returncode == 0
    assert token not in err and pres.split("token=")[1] not in err  # only stdout's link line
    assert "refused a websocket" in err


@pytest.mark.subprocess
def test_no_token_beyond_loopback_warns_loudly(tmp_path) -> None:
    out, err, code = _run_cli(["--host", "0.0.0.0", "--port", "0", "--no-token"], tmp_path)
    assert code == 0
    assert "WARNING: --no-token" in err and "NO join token" in err
    assert "token=" not in out

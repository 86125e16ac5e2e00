"""The page viser serves carries our script first in its head (app/page_patch.py): the
plain and the gzip response of ``/`` and ``/index.html``, with the right length; every
other response as viser gave it."""

from __future__ import annotations

import gzip
import urllib.request

import pytest
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from app import page_patch

HTML = b"<!doctype html><html><head><title>x</title></head><body>viser</body></html>"


def _response(body: bytes, encoding: str = "identity", status: int = 200) -> Response:
    return Response(status, "OK", Headers({"Content-Type": "text/html", "Content-Encoding":
                                           encoding, "Content-Length": str(len(body))}), body)


def _serve(path: str, response: Response) -> Response:
    return page_patch.wrap(lambda conn, req: response)(None, Request(path, Headers()))


@pytest.mark.parametrize("path", ["/", "/index.html", "/?scenario=door"])
def test_the_page_gets_the_script_first_in_its_head(path):
    out = _serve(path, _response(HTML))
    assert out.body.startswith(b"<!doctype html><html><head>" + page_patch.SCRIPT + b"<title>")
    assert out.body.endswith(b"<title>x</title></head><body>viser</body></html>")
    assert out.headers["Content-Length"] == str(len(out.body))
    assert out.headers.get_all("Content-Length") == [str(len(out.body))]


def test_a_gzip_page_is_patched_and_compressed_again():
    out = _serve("/", _response(gzip.compress(HTML), "gzip"))
    assert out.headers["Content-Encoding"] == "gzip"
    assert gzip.decompress(out.body) == page_patch.patch_html(HTML)
    assert out.headers["Content-Length"] == str(len(out.body))


@pytest.mark.parametrize("path, status", [("/other.js", 200), ("/", 404)])
def test_other_responses_are_left_alone(path, status):
    given = _response(HTML, status=status)
    out = _serve(path, given)
    assert out is given and out.body == HTML


def test_no_response_stays_none():
    # a websocket handshake: viser's hook answers None, and the handshake goes on
    assert page_patch.wrap(lambda conn, req: None)(None, Request("/", Headers())) is None
    assert page_patch.wrap(None)(None, Request("/", Headers())) is None


def test_the_viewer_serves_the_patched_page(tmp_path):
    from app.viewer import build_app

    app = build_app("127.0.0.1", 0, None, tmp_path / "last.json")
    try:
        for enc in ("identity", "gzip", "identity", "gzip"):  # each, made and then cached
            req = urllib.request.Request(app.url, headers={"Accept-Encoding": enc})
            with urllib.request.urlopen(req, timeout=30) as r:
                body = r.read()
                if r.headers.get("Content-Encoding") == "gzip":
                    body = gzip.decompress(body)
            head = body[:body.find(b"</head>")]
            assert head.count(page_patch.SCRIPT) == 1
            assert head.find(page_patch.SCRIPT) < head.find(b"<script", head.find(
                page_patch.SCRIPT) + len(page_patch.SCRIPT))
    finally:
        app.stop()

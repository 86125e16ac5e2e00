"""A hostile page in real Chromium (issue 17, item 1): a page served from another origin on
127.0.0.1 opens a websocket to the viewer, as any site the user visits could; the handshake
is refused and no client appears, while the viewer's own page keeps working."""

from __future__ import annotations

import http.server
import threading

import pytest

pytestmark = pytest.mark.browser

HOSTILE = """<!doctype html><title>hostile</title><script>
window.result = "pending";
const ws = new WebSocket("ws://127.0.0.1:%d", ["viser-v1.1.1"]);
ws.onopen = () => { window.result = "opened"; };
ws.onerror = () => { window.result = "refused"; };
</script>"""


@pytest.fixture
def hostile_site(viewer):
    page = (HOSTILE % viewer.port).encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (the stdlib's name)
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


def test_a_page_from_another_origin_cannot_open_the_viewers_websocket(
        browser, viewer, hostile_site):
    guard = viewer.server.origin_guard
    refused, clients = guard.refused, len(viewer.server.get_clients())
    ctx = browser.new_context()
    try:
        p = ctx.new_page()
        p.goto(hostile_site)
        p.wait_for_function("() => window.result !== 'pending'", timeout=30_000)
        assert p.evaluate("() => window.result") == "refused"
    finally:
        ctx.close()
    assert guard.refused == refused + 1
    assert len(viewer.server.get_clients()) == clients


def test_the_viewers_own_page_still_connects(page):
    # the shared page fixture opened the viewer at its own origin and saw it render
    assert page.page.evaluate("() => location.origin") == page.app.url.rstrip("/")
    page.page.get_by_role("button", name="Step").click()
    page.wait_server(lambda s: s.t >= 1, what="a step from the viewer's own page")

"""The page viser serves, with one script of ours in its head: no multisampling on software GL.

Why: on a machine with no GPU (a VM, a remote desktop, an old laptop: the slowest a class
meets) Chromium draws WebGL with SwiftShader, on the CPU, and react-three-fiber asks for a
4x multisampled drawing buffer.  Resolving it was 40 % of a frame there: Example 1 playing in
a 1400 x 900 tab drew 151 frames in 10 s with it and 253 without, for the same CPU
(docs/performance.md).  The cells are squares on the axes, and viser's lines carry their own
antialiasing pass, so little is lost.  Multisampling can only be chosen when the canvas'
context is made, before the page's own scripts run, hence a script in the page itself rather
than one sent over the websocket.  On a real GPU nothing changes.

viser (1.1.1) serves its client as one ``index.html``; ``wrap`` wraps its ``process_request``
hook (``app.origin.guarding`` installs it) and rewrites that one response.  A shared replay
(``sfc-viewer share``: viser's client inlined in one file, opened with nothing installed)
gets the same script (``patch_text``).
"""

from __future__ import annotations

import gzip
from urllib.parse import urlsplit

# Runs before viser's own script: each WebGL context a canvas asks for is made without
# multisampling when the renderer is a software one (probed once, on a canvas of its own).
SCRIPT = b"""<script>(() => {
  const get = HTMLCanvasElement.prototype.getContext;
  let soft = null;
  const software = () => {
    if (soft !== null) return soft;
    soft = false;
    try {
      const gl = get.call(document.createElement('canvas'), 'webgl');
      const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
      const name = gl ? String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL
                                                    : gl.RENDERER)) : '';
      soft = /swiftshader|llvmpipe|softpipe|software/i.test(name);
      const lose = gl && gl.getExtension('WEBGL_lose_context');
      if (lose) lose.loseContext();
    } catch (e) { soft = false; }
    return soft;
  };
  HTMLCanvasElement.prototype.getContext = function (type, attrs) {
    if ((type === 'webgl2' || type === 'webgl') && software()) {
      attrs = Object.assign({}, attrs || {}, {antialias: false});
    }
    return get.call(this, type, attrs);
  };
  window.__sfcSoftwareGL = () => software();
})();</script>"""

PAGES = ("/", "/index.html")


def patch_html(html: bytes) -> bytes:
    """``html`` with SCRIPT first in its head (unchanged when it has no ``<head>``)."""
    at = html.find(b"<head>")
    if at < 0:
        return html
    at += len(b"<head>")
    return html[:at] + SCRIPT + html[at:]


def patch_text(html: str) -> str:
    """``patch_html`` of a page held as text (a shared replay, ``app.pipeline.replay``)."""
    return patch_html(html.encode("utf-8")).decode("utf-8")


def wrap(process_request):
    """viser's ``process_request`` with its page (``PAGES``) patched; every other response
    as viser gives it."""
    cache: dict[tuple[int, int, str], bytes] = {}

    def patched(connection, request):
        response = None if process_request is None else process_request(connection, request)
        if response is None or response.status_code != 200 or \
                urlsplit(request.path).path not in PAGES:
            return response
        body = bytes(response.body or b"")
        encoding = response.headers.get("Content-Encoding", "identity")
        key = (id(response.body), len(body), encoding)
        if key not in cache:  # viser serves the same cached bytes each time, per encoding
            plain = gzip.decompress(body) if encoding == "gzip" else body
            new = patch_html(plain)
            if len(cache) >= 2:  # (a plain and a gzip page: kept both, not made again)
                cache.clear()
            cache[key] = gzip.compress(new) if encoding == "gzip" else new
        out = cache[key]
        if "Content-Length" in response.headers:
            del response.headers["Content-Length"]
        response.headers["Content-Length"] = str(len(out))
        response.body = out
        return response

    return patched

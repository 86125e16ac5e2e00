"""Refuse cross-site pages: the viewer's websocket only opens for the viewer's own page.

A browser lets any web page open a websocket to ws://127.0.0.1:8080, so binding to loopback
does not stop a page the user happens to visit from driving the viewer (reading the map,
uploading, clearing it, overwriting the autosave).  Browsers always send the page's
``Origin`` with a websocket handshake and never let a page forge it, so the handshake is
refused (HTTP 403) unless its Origin is the server's own:

- ``http://HOST:PORT`` for the host it serves, and, when bound to loopback, the same with
  ``localhost``, ``127.0.0.1`` and ``[::1]``;
- bound to a wildcard address (``0.0.0.0``, ``::``), the page's own address as the request
  names it (``Origin`` equal to ``http://`` + ``Host``), provided that Host is an IP address
  or this machine's name: a DNS-rebinding name, which would make a hostile page look
  same-origin, is refused;
- any origin given with ``--allow-origin`` (e.g. a reverse proxy's ``https://viewer.lab``).

A handshake without an Origin (a script, not a browser) is let through: a script can send
any Origin it likes, and is no cross-site threat.  ``Origin: null`` (sandboxed frames,
``file://`` pages) is refused.  Plain HTTP requests only fetch the viewer's static client,
which carries no state; those that carry a foreign Origin are refused all the same.

viser (1.1.1) has no option for this, so ``guarding`` wraps the ``process_request`` hook it
hands to ``websockets.asyncio.server.serve`` while the server starts, without forking it.
"""

from __future__ import annotations

import contextlib
import http
import ipaddress
import logging
import socket
import threading
from collections.abc import Iterable, Iterator
from urllib.parse import urlsplit

from . import page_patch

log = logging.getLogger("sfc_viewer")

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "[::1]")
WILDCARDS = ("0.0.0.0", "::", "")


def normal_origin(origin: str) -> str:
    """``scheme://host[:port]`` in lower case, with the scheme's default port dropped;
    ValueError for anything else."""
    parts = urlsplit(origin.strip())
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ValueError(f"{origin!r} is not an origin like http://host:port")
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username:
        raise ValueError(f"{origin!r} is not an origin: it has more than scheme://host:port")
    host = parts.hostname.lower()
    if ":" in host:
        host = f"[{host}]"
    port = parts.port
    default = 80 if parts.scheme == "http" else 443
    return f"{parts.scheme}://{host}" + ("" if port in (None, default) else f":{port}")


def canonical_host(host: str) -> str:
    """The address the system binds for ``host``, written out: ``0`` is 0.0.0.0 (all
    addresses) and ``127.1`` is 127.0.0.1 to the socket library (inet_aton's short forms),
    so the origin check and the printed address must read them so too.  Names and IPv6
    stay as given."""
    import socket

    h = host.strip()
    if h and all(c in "0123456789.xXabcdefABCDEF" for c in h):
        try:
            return socket.inet_ntoa(socket.inet_aton(h))
        except OSError:
            return h
    return h


def is_loopback(host: str) -> bool:
    h = host.strip("[]")
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


class OriginGuard:
    """Decides whether a request's Origin is the server's own (module docstring)."""

    def __init__(self, host: str, allow_origins: Iterable[str] = ()) -> None:
        self.host = canonical_host(host)
        self.allowed_extra = {normal_origin(o) for o in allow_origins}
        self.refused = 0  # handshakes refused so far (the tests read it)

    def _own_hosts(self, port: int) -> set[str]:
        h = self.host.lower()
        hosts = {f"[{h}]" if ":" in h else h}
        if is_loopback(h) or h in WILDCARDS:
            hosts |= set(LOOPBACK_NAMES)
        return {normal_origin(f"http://{x}:{port}") for x in hosts if x not in WILDCARDS}

    def _machine_host(self, host: str) -> bool:
        """An IP literal, or this machine's own name: not a name an attacker's DNS points."""
        h = host.strip("[]").lower()
        try:
            ipaddress.ip_address(h)
            return True
        except ValueError:
            pass
        names = {socket.gethostname().lower(), socket.getfqdn().lower(), "localhost"}
        return h in names

    def allows(self, origin: str | None, host_header: str | None, port: int) -> bool:
        if origin is None:
            return True  # not a browser (module docstring)
        try:
            o = normal_origin(origin)
        except ValueError:
            return False  # "null", or junk
        if o in self.allowed_extra or o in self._own_hosts(port):
            return True
        if self.host.lower() in WILDCARDS and host_header:
            try:
                same = normal_origin(f"http://{host_header}")
            except ValueError:
                return False
            parts = urlsplit(same)
            return (o == same and (parts.port or 80) == port
                    and self._machine_host(parts.hostname or ""))
        return False

    def wrap(self, process_request):
        """viser's ``process_request`` behind the Origin check."""
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        def guarded(connection, request):
            origin = request.headers.get("Origin")
            try:
                port = int(connection.local_address[1])
            except Exception:
                port = 0
            if not self.allows(origin, request.headers.get("Host"), port):
                self.refused += 1
                log.warning("refused a %s from Origin %r (not this viewer's page; see "
                            "--allow-origin)", "websocket" if request.headers.get(
                                "Upgrade", "").lower() == "websocket" else "request", origin)
                body = (b"sfc-viewer: this page's origin may not use the viewer; open it at "
                        b"its own address, or start it with --allow-origin\n")
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden",
                                Headers({"Content-Type": "text/plain; charset=utf-8",
                                         "Content-Length": str(len(body))}), body)
            return None if process_request is None else process_request(connection, request)

        return guarded


_patch_lock = threading.Lock()


@contextlib.contextmanager
def guarding(guard: OriginGuard, gate=None) -> Iterator[None]:
    """While the body starts a viser server, its websocket server checks origins (and,
    with ``gate``, an ``app.join_token.TokenGate``, the join token after the origin).

    viser calls ``websockets.asyncio.server.serve(..., process_request=...)`` from its own
    thread and waits for the port to be bound before its constructor returns, so the wrapper
    is only in place for that call."""
    import websockets.asyncio.server as ws_server

    with _patch_lock:
        original = ws_server.serve

        def serve(*args, **kwargs):
            inner = page_patch.wrap(kwargs.get("process_request"))  # the page, patched
            if gate is not None:
                inner = gate.wrap(inner)
            kwargs["process_request"] = guard.wrap(inner)
            return original(*args, **kwargs)

        # A function in place of websockets' serve class, for viser's one call to it.
        ws_server.serve = serve  # type: ignore[misc, assignment]
        try:
            yield
        finally:
            ws_server.serve = original  # type: ignore[misc]

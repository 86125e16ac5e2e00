"""The join token (issue 28): beyond loopback, only people given the link may use the viewer.

The Origin check (``app.origin``) keeps out other sites' pages, not people: bound to
``--host 0.0.0.0`` anyone on the network could drive the map.  So, as Jupyter does when it
listens beyond loopback, the server makes random tokens (``secrets``) and prints two links:

- the presenter's ``http://HOST:PORT/?token=P`` (that tab is the presenter, issue 28), and
- the students' ``http://HOST:PORT/?token=S``.

viser's browser client opens its websocket on the page's address without the query, so the
token cannot ride the handshake's URL.  The page's own GET carries it instead: a valid
``?token=`` is answered with the page and a cookie (``HttpOnly``, ``SameSite=Strict``), and
the browser sends that cookie with the websocket handshake.  A script may instead put
``?token=`` on the websocket's URL or send the cookie itself.  Any request without a valid
token is refused with HTTP 403 and one line in the log that never holds a token.  On loopback
no token is asked for, as before.  The role a handshake's token gave is kept per connection
(``role_of``) for the session manager.
"""

from __future__ import annotations

import dataclasses
import hmac
import http
import logging
import secrets
import socket
import weakref
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

log = logging.getLogger("sfc_viewer")

PRESENTER = "presenter"
STUDENT = "student"
TOKEN_BYTES = 18  # 24 URL-safe characters: far beyond guessing over a network
MIN_TOKEN = 8  # a --token shorter than this is refused (guessable)


def cookie_name(port: int) -> str:
    # Cookies are per host, not per port: two viewers on one machine keep their own.
    return f"sfc_join_{port}"


@dataclasses.dataclass(frozen=True)
class JoinTokens:
    """The presenter's and the students' tokens (never equal), or none at all."""

    presenter: str | None
    student: str | None

    @property
    def required(self) -> bool:
        return self.student is not None

    def role(self, token: str | None) -> str | None:
        """``PRESENTER``, ``STUDENT`` or None (wrong or missing), in constant time."""
        if not token or not self.required:
            return None
        t = token.encode("utf-8", "replace")
        # Both compared every time, so the time taken does not say which one was close.
        is_p = hmac.compare_digest(t, (self.presenter or "").encode())
        is_s = hmac.compare_digest(t, (self.student or "").encode())
        return PRESENTER if is_p else STUDENT if is_s else None

    def __repr__(self) -> str:  # never a token in a log or a traceback
        return f"JoinTokens(required={self.required})"


class TokenError(ValueError):
    pass


def make_tokens(host_is_loopback: bool, token: str | None = None,
                no_token: bool = False) -> JoinTokens:
    """The tokens for a server: none on loopback (unless ``token`` forces them, as tests
    do), random beyond it, ``token`` as the students' token when given; ``no_token`` turns
    them off (the caller warns loudly)."""
    if token is not None and no_token:
        raise TokenError("--token and --no-token contradict each other; pass one")
    if no_token:
        return JoinTokens(None, None)
    if token is not None:
        token = token.strip()
        if len(token) < MIN_TOKEN or not all(c.isalnum() or c in "-_." for c in token):
            raise TokenError(f"--token: must be at least {MIN_TOKEN} characters of letters, "
                             "digits, '-', '_' or '.' (it goes into a link)")
    elif host_is_loopback:
        return JoinTokens(None, None)
    student = token or secrets.token_urlsafe(TOKEN_BYTES)
    presenter = secrets.token_urlsafe(TOKEN_BYTES)
    while presenter == student:  # pragma: no cover - 1 in 2**144
        presenter = secrets.token_urlsafe(TOKEN_BYTES)
    return JoinTokens(presenter, student)


def outward_address(host: str) -> str:
    """The address other machines reach this one at: the bound host, or for a wildcard
    bind the address of the interface a route out would use (a UDP "connect" sends no
    packet), else this machine's name."""
    if host not in ("0.0.0.0", "::", ""):
        return f"[{host}]" if ":" in host else host
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("10.254.254.254", 1))  # no packet is sent for a UDP connect
            addr = s.getsockname()[0]
        if addr and not addr.startswith("127."):
            return addr
    except OSError:
        pass
    return socket.gethostname()


def join_urls(tokens: JoinTokens, host: str, port: int) -> tuple[str, str]:
    """(presenter URL, student URL) with the real address."""
    base = f"http://{outward_address(host)}:{port}/"
    if not tokens.required:
        return base, base
    return f"{base}?token={tokens.presenter}", f"{base}?token={tokens.student}"


def _token_from(request) -> tuple[str | None, bool]:
    """(token, from_query) of a request: ``?token=`` on its path, else the cookie."""
    q = parse_qs(urlsplit(request.path).query)
    if q.get("token"):
        return q["token"][-1], True
    raw = request.headers.get("Cookie")
    if raw:
        try:
            jar = SimpleCookie()
            jar.load(raw)
        except CookieError:
            return None, False
        for name, morsel in jar.items():
            if name.startswith("sfc_join_"):
                return morsel.value, False
    return None, False


class TokenGate:
    """The websocket server's check of the join token (module docstring)."""

    def __init__(self, tokens: JoinTokens) -> None:
        self.tokens = tokens
        self.refused = 0  # requests refused so far (tests read it)
        self._roles: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def role_of_connection(self, connection) -> str | None:
        return self._roles.get(connection)

    def wrap(self, process_request):
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        def gated(connection, request):
            upgrade = request.headers.get("Upgrade", "").lower() == "websocket"
            if not self.tokens.required:
                return None if process_request is None else process_request(connection,
                                                                            request)
            token, from_query = _token_from(request)
            role = self.tokens.role(token)
            if role is None:
                self.refused += 1
                try:
                    peer = str(connection.remote_address[0])
                except Exception:
                    peer = "?"
                # One line, and never the token (neither the wrong one nor the right one).
                log.warning("refused a %s from %s: %s join token (open the link the "
                            "server printed)", "websocket" if upgrade else "page request",
                            peer, "a wrong" if token else "no")
                body = (b"sfc-viewer: this viewer needs its join link (the address with "
                        b"?token=... that the server printed); ask the presenter for it\n")
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden",
                                Headers({"Content-Type": "text/plain; charset=utf-8",
                                         "Content-Length": str(len(body))}), body)
            self._roles[connection] = role
            response = None if process_request is None else process_request(connection,
                                                                             request)
            if response is not None and from_query and not upgrade:
                try:
                    port = int(connection.local_address[1])
                except Exception:
                    port = 0
                response.headers["Set-Cookie"] = (
                    f"{cookie_name(port)}={token}; Path=/; HttpOnly; SameSite=Strict")
            return response

        return gated


def role_of(server, client_id: int) -> str | None:
    """The role the client's handshake token gave (None on a server without tokens)."""
    gate = getattr(server, "token_gate", None)
    if gate is None:
        return None
    conn = server._websock_server._live_connections.get(client_id)  # viser 1.1 (private)
    return None if conn is None else gate.role_of_connection(conn)

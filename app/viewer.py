"""``sfc-viewer``: the viser server, one shared Controller, the scene view, the GUI panel and
the animation loop.

    serve(host, port, scenario)   blocks until Ctrl+C; exit code 0, or 2 on a busy port
    build_app(...)                the same app without blocking (tests, benchmarks); .stop()

The loop thread is the only one that draws.  GUI callbacks (viser's thread pool) call the
controller, which serialises them with its lock; the controller's subscriber only records the
newest Snapshot and wakes the loop.  While the run is playing the loop calls
``controller.tick(dt)`` at about 60 Hz and draws each frame inside ``server.atomic()``.

Many tabs: viser's browser client reads its websocket eagerly and queues what it has not yet
applied, so nothing on the server drops frames for a slow tab (the broadcast buffer only
coalesces what a tab's sender has not yet taken, and the socket is drained at once).  A tab
starved of CPU then applies frames seconds old.  So every frame ends with a probe
(``FrameSync``): a line of JavaScript that the tab runs once it has applied everything before
it, and that answers with the frame's number.  The loop keeps ticking the run but draws a new
frame only when no tab would then have more than FRAME_DEPTH frames sent and not yet applied,
so the slowest tab sets the frame rate and no tab gets a backlog of old frames.
"""

from __future__ import annotations

import collections
import dataclasses
import errno
import logging
import signal
import socket
import sys
import threading
import time
from pathlib import Path
from collections.abc import Callable
from typing import Any

from viser import _messages as _m  # the frame probes' message types (FrameSync)

from .foreground import FOREGROUND
from .scene.opaque_base import patch_js

log = logging.getLogger("sfc_viewer")

FPS = 60.0
IDLE_WAIT = 0.05  # seconds between polls of the controller when idle (its snapshot is cached)
FRAME_DEPTH = 1  # frames a tab may have in flight (sent, not yet applied) before we hold back
REDRAW_S = 0.25  # playing, a frame with no new state is drawn again this often (see _loop)
STALL_S = 2.0  # a tab that has not applied a frame this long after it was sent stops holding
# the others back (a hung or throttled tab) until it answers again


class PortBusyError(OSError):
    pass


def check_port_free(host: str, port: int) -> None:
    """Raise PortBusyError if ``host:port`` cannot be bound (before viser silently moves on
    to port + 1).  Port 0 (any free port) is always fine."""
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        # Same option asyncio's server sets, so a port in TIME_WAIT is not called busy.
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                raise PortBusyError(exc.errno, f"port {port} on {host} is already in use "
                                    "(another sfc-viewer?); pass --port to choose another"
                                    ) from None
            raise


@dataclasses.dataclass
class SfcFrameAck(_m.Message, include_in_scene_serialization=False):
    """Tab -> server: this tab has applied every message up to the end of frame ``frame``,
    and (``loaded``) the token of the hidden cell base the frame asked about if this tab
    has decoded its texture, else -1 (``scene.cells``).  (viser decodes incoming messages
    by class name over all Message subclasses.)"""

    frame: int
    loaded: int = -1
    # whether the tab shows the panel (its metrics and legend block, ``.sfc-now``, is on the
    # page): 1 yes, 0 no (folded away: viser unmounts the panel's content at the click,
    # before the canvas grows), -1 not said
    panel: int = -1


@dataclasses.dataclass
class RunJavascriptMessage(_m.RunJavascriptMessage, include_in_scene_serialization=False):
    """viser's own "run this JavaScript" message (the wire type is the class name), with
    one slot in the broadcast buffer instead of one per message: a newer probe replaces
    the older, and a tab that connects later replays only the newest."""

    def redundancy_key(self) -> str:
        return "sfc-viewer-frame-probe"


# The subclass list is cached on first use; make sure it includes SfcFrameAck.
_m.Message._subclass_from_type_string.cache_clear()

# Runs in the tab's main thread when the tab's queue reaches it (in order, after the frame's
# scene and GUI messages); sendMessage is viser's own client-to-server path.  ``watch``: the
# hidden image node whose texture the tab reports as decoded (its material has the map).
# (the panel's block shown: on the page with a width, inside the window)
_PANEL_JS = ("(() => { const e = document.querySelector('.sfc-now'); if (!e) return 0; "
             "const b = e.getBoundingClientRect(); "
             "return b.width > 0 && b.right > 0 && b.left < innerWidth ? 1 : 0; })()")
_PROBE_JS = ("const m = window.__viserMutable; "
             "if (m && m.sendMessage) m.sendMessage({type: 'SfcFrameAck', frame: %d, "
             "loaded: -1, panel: " + _PANEL_JS.replace("%", "%%") + "});")
_BASE_PATCH_JS = patch_js()
_PROBE_WATCH_JS = (
    "const m = window.__viserMutable; if (m && m.sendMessage) { let ok = -1; "
    "const g = m.nodeRefFromName && m.nodeRefFromName[%s]; "
    "if (g) g.traverse((o) => { const t = o.material && o.material.map; "
    "if (t && t.image && (t.image.naturalWidth || t.image.width)) ok = %d; }); "
    "m.sendMessage({type: 'SfcFrameAck', frame: %d, loaded: ok, panel: "
    + _PANEL_JS.replace("%", "%%") + "}); }")


class FrameSync:
    """Which frame each tab has applied, from the probes that end each frame.

    ``mark()`` (inside the frame's ``server.atomic()``) numbers the frame and queues its
    probe; ``ready()`` says whether every tab is within ``depth`` frames of the newest.  A
    tab that has never answered (still loading, or a client that runs no JavaScript) and a
    tab that has not answered within ``stall_s`` of the frame it owes do not hold back."""

    def __init__(self, server, depth: int = FRAME_DEPTH, stall_s: float = STALL_S,
                 clock=time.monotonic) -> None:
        self.server = server
        self.depth = depth
        self.stall_s = stall_s
        self.clock = clock
        self.frame = 0  # the newest frame probed
        self._sent_at: collections.deque[tuple[int, float]] = collections.deque(maxlen=1024)
        self._acked: dict[int, int] = {}  # client id -> newest frame it has applied
        self._loaded: dict[int, int] = {}  # client id -> newest watched token it decoded
        # client id -> whether its panel is shown (SfcFrameAck.panel), once it has said so;
        # ``on_panel_change`` is called (on viser's loop) when a tab's answer changes
        self._panel: dict[int, bool] = {}
        self.on_panel_change: Callable[[], None] = lambda: None
        # seconds from a frame's probe to a tab's answer (the newest, for benchmarks)
        self.round_trips: collections.deque[float] = collections.deque(maxlen=4096)
        self.skipped = 0  # times a tab behind was not waited for (hung or throttled)
        self._lock = threading.Lock()
        # viser's websocket layer (private; viser 1.1) is the only place that can hand an
        # unknown incoming message type to us.
        self._ws = server._websock_server
        self._ws.register_handler(SfcFrameAck, self._ack)

    def _ack(self, client_id: int, message: SfcFrameAck) -> None:
        # On viser's event loop: record only.
        # viser has decoded ``frame`` as an int already (a tab whose answer does not decode
        # is dropped before it gets here); what is left to refuse is a frame never probed.
        now = self.clock()
        frame = message.frame
        loaded = message.loaded
        with self._lock:
            if not 0 < frame <= self.frame:
                return  # no probe of ours asked for it: a tab that says so is not believed
            if loaded > self._loaded.get(client_id, -1):
                self._loaded[client_id] = loaded
            # A tab's panel counts as folded only after it has once been seen shown (its
            # content arrives after the first frames).
            shown = message.panel == 1
            changed = False
            if message.panel in (0, 1) and (shown or client_id in self._panel) and \
                    self._panel.get(client_id) != shown:
                self._panel[client_id] = shown
                changed = True
            if frame > self._acked.get(client_id, -1):
                self._acked[client_id] = frame
                t = next((t for f, t in reversed(self._sent_at) if f == frame), None)
                if t is not None:
                    self.round_trips.append(now - t)
        if changed:
            self.on_panel_change()

    def panel_folded(self) -> bool:
        """Whether some connected tab has its panel folded away (its legend out of view)."""
        live = set(self.server.get_clients())
        with self._lock:
            return any(not shown for cid, shown in self._panel.items() if cid in live)

    def forget(self, client_id: int) -> None:
        with self._lock:
            self._acked.pop(client_id, None)
            self._loaded.pop(client_id, None)
            self._panel.pop(client_id, None)

    def mark(self, watch: tuple[str, int] | None = None) -> int:
        """Number this frame and queue its probe (call inside ``server.atomic()``);
        ``watch`` = (node name, token): the probe also asks whether that image is decoded."""
        with self._lock:
            self.frame += 1
            frame = self.frame
            self._sent_at.append((frame, self.clock()))
        if watch is None:
            js = _PROBE_JS % frame
        else:
            import json

            js = _PROBE_WATCH_JS % (json.dumps(watch[0]), int(watch[1]), frame)
        # The cell bases set up opaque and unfiltered first (scene.opaque_base: speed only).
        self._ws.queue_message(RunJavascriptMessage(source=_BASE_PATCH_JS + js))
        return frame

    def all_have(self, token: int) -> bool:
        """Whether every tab that answers probes has decoded the watched image ``token``
        (a tab that never answered, or stopped answering, does not count; no tab: True)."""
        live = set(self.server.get_clients())
        now = self.clock()
        with self._lock:
            sent = dict(self._sent_at)
            for cid, got in self._acked.items():
                if cid not in live or self._loaded.get(cid, -1) >= token:
                    continue
                t = sent.get(got + 1)
                if got < self.frame and (t is None or now - t > self.stall_s):
                    continue  # hung or throttled
                return False
            return True

    def acked(self) -> dict[int, int]:
        with self._lock:
            return dict(self._acked)

    def behind(self) -> list[int]:
        """Ids of the connected tabs that hold back the next frame."""
        live = set(self.server.get_clients())
        now = self.clock()
        with self._lock:
            owed = self.frame - self.depth + 1  # each tab must have applied this frame
            if owed <= 0:
                return []
            sent = dict(self._sent_at)
            out = []
            for cid, got in self._acked.items():
                if cid not in live or got >= owed:
                    continue
                # When was the oldest frame it has not applied sent?  Long ago (or so long
                # that it is no longer listed): hung or throttled, stop waiting for it.
                t = sent.get(got + 1)
                if t is None or now - t > self.stall_s:
                    self.skipped += 1
                    continue
                out.append(cid)
            return out

    def ready(self) -> bool:
        return not self.behind()


class _Served:
    """Where a viewer (one shared map, or a class server) is served: its ``server`` (viser)
    and ``tokens`` (app.join_token) are set by the subclass."""

    server: Any  # viser.ViserServer (imported late, for start-up)
    tokens: Any

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def join_urls(self) -> tuple[str, str]:
        """(presenter URL, student URL), with the token when one is asked for."""
        from .join_token import join_urls

        return join_urls(self.tokens, self.server.get_host(), self.port)

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.port}/"


class App(_Served):
    """The running viewer: unpacks as ``server, controller, view, panel``."""

    def __init__(self, server, controller, view, panel, *, ticks: bool = True) -> None:
        self.server = server
        self.ticks = ticks  # False: another thread ticks the controller (app.classroom)
        self.controller = controller
        self.view = view
        self.panel = panel
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._latest = None
        self._latest_lock = threading.Lock()
        self._drawn_version: tuple | None = None
        # Bumped by every request_redraw: part of what a frame was drawn for, so a request
        # made while a frame is being drawn (a run to end's end, read by that frame's buttons
        # too early) brings one more frame rather than being overwritten by that frame's key.
        self._redraws = 0
        self._refreshed_at = -1e9  # perf_counter of the last frame drawn
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.frames_held = 0  # loop periods that drew nothing because a tab was behind
        self.sync = FrameSync(server)
        self.frame_seconds: list[float] = []  # server time of recent frames (draw + sync)
        self.links: Any = None  # the link parameters' reader (app.gui.link_params)
        # run first in every frame drawn (a follower's tab mirrors the presenter's View tab)
        self.before_draw: Any = None
        # set once sfc_core.warm has compiled (or loaded) every kernel (build_app)
        self.kernels_warm = threading.Event()
        self.tokens: Any = None  # the join tokens (app.join_token.JoinTokens)
        controller.subscribe(self._on_change)

    def __iter__(self):
        return iter((self.server, self.controller, self.view, self.panel))

    # -- loop
    def _on_change(self, snap) -> None:
        with self._latest_lock:
            self._latest = snap
        self._wake.set()

    def request_redraw(self) -> None:
        self._redraws += 1
        self._wake.set()

    def refresh(self, snap=None) -> None:
        """Draw the newest state now (in the caller's thread; the loop does this itself)."""
        if snap is None:
            snap = self.controller.snapshot()
        t0 = time.perf_counter()
        asked = self._redraws
        if self.before_draw is not None:
            self.before_draw()
        with self.server.atomic():
            # The panel's text and the scene's (Compare's titles) change in one frame, and
            # only in a frame whose scene is drawn: they always show the same step.
            text = self.panel.text_due(snap)
            drawn = self.view.draw(snap, self.sync.all_have, text=text) is not False
            self.panel.sync(snap, text=text and drawn)
            self.sync.mark(self.view.watch())
        self._refreshed_at = time.perf_counter()
        if drawn:
            FOREGROUND.drawn(self.controller, t0)
        self.frame_seconds.append(self._refreshed_at - t0)
        del self.frame_seconds[:-600]
        # Not drawn: the view waits for the tabs to decode a new cell base; try again.
        self._drawn_version = (snap.version, self.view.show_truth, self.view.mode_3d,
                               self.view.show_curve, asked) if drawn else None
        self.frames += drawn

    def start(self) -> App:
        self.refresh(self.controller.snapshot())
        self._thread = threading.Thread(target=self._loop, name="sfc-viewer-loop", daemon=True)
        self._thread.start()
        return self

    def _loop(self) -> None:
        from .heap import TRIM_EVERY_S, trim

        last = time.perf_counter()
        trimmed = last
        while not self._stop.is_set():
            if last - trimmed > TRIM_EVERY_S:  # freed memory back to the system (app.heap)
                trimmed = last
                trim()
            running = self._mode() == "running"
            period = 1.0 / min(FPS, self.view.frame_rate())
            if running:
                wait = max(0.0, last + period - time.perf_counter())
                self._stop.wait(wait)
            else:
                self._wake.wait(IDLE_WAIT)
            self._wake.clear()
            if self._stop.is_set():
                break
            now = time.perf_counter()
            dt = min(now - last, 0.1)
            last = now
            try:
                if running:
                    if self.ticks:
                        self.controller.tick(dt)
                    if not self.sync.ready():
                        # A tab is still applying earlier frames: the run goes on, and
                        # the next frame drawn carries everything since.
                        self.frames_held += 1
                        continue
                # Always ask the controller (its snapshot is cached per version): the
                # subscription only wakes the loop early.
                snap = self.controller.snapshot()
                with self._latest_lock:
                    self._latest = snap
                key = (snap.version, self.view.show_truth, self.view.mode_3d,
                       self.view.show_curve, self._redraws)
                # Playing, a frame with no new state is drawn only now and then, for what
                # is throttled by the clock (the text at TEXT_HZ, batched detections): at
                # 20 steps/s two frames in three were the same state sent again, to every
                # tab (a class server's 31 loops spent their time so).
                if key != self._drawn_version or (
                        running and now - self._refreshed_at >= REDRAW_S):
                    self.refresh(snap)
            except Exception:  # the loop must survive anything
                log.exception("animation frame failed")
                time.sleep(0.05)

    def _mode(self) -> str:
        with self._latest_lock:
            snap = self._latest
        if snap is None:
            return ""
        return getattr(snap.mode, "value", snap.mode)

    def _stop_loop(self) -> None:
        """The loop and any run to end or sweep stop (waited for, a few seconds at most)."""
        self._stop.set()
        self._wake.set()
        try:
            self.panel.cancel_run(wait=5.0)
            self.panel.experiments.close(wait=5.0)
        except Exception:
            log.exception("cancelling the run failed")
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(5.0)

    def detach(self) -> None:
        """A tab's loop stops (app.classroom): the loop, its run to end, its subscription
        and its handlers; the controller and the server go on."""
        self._stop_loop()
        unsubscribe = getattr(self.controller, "unsubscribe", None)
        if unsubscribe is not None:
            unsubscribe(self._on_change)

    def stop(self) -> None:
        """Stop the loop, any run to end, and the server; safe to call twice."""
        self._stop_loop()
        try:
            self.server.stop()
        except Exception:
            log.exception("stopping the server failed")
        close = getattr(self.controller, "close", None)
        if close is not None:  # flushes the autosave
            try:
                close()
            except Exception:
                log.exception("closing the controller failed")


def build_app(host: str = "127.0.0.1", port: int = 0, scenario=None,
              autosave_path: Path | str | None = None, *, start_loop: bool = True,
              allow_origins: tuple[str, ...] = (), token: str | None = None,
              no_token: bool = False, sessions: str = "shared",
              max_sessions: int | None = None, grace_s: float | None = None) -> App:
    """Build controller + server + view + panel and start the loop; does not block.

    Beyond loopback the websocket needs a join token (``app.join_token``): random ones are
    made (``app.tokens``, ``app.join_urls``); ``token`` sets the students' token (and on
    loopback turns the check on, as tests do), ``no_token`` turns it off.

    ``sessions="shared"`` (the default here, and what the tests of one shared map rely on):
    one Controller, drawn into viser's shared scene and GUI, so every tab drives one map.
    ``"per-tab"`` or ``"follow"``: a class server (``app.classroom``); use ``build_class``,
    which returns it typed as a ``ClassApp`` (``app.controller`` is the presenter's).

    The port is checked and the scenario opened (a bad file raises UserError) before
    anything is bound.  ``autosave_path=None`` keeps the controller's default
    (``$SFC_VIEWER_AUTOSAVE`` or ~/.sfc-viewer/last.json).  The websocket opens only for
    the viewer's own page and ``allow_origins`` (``app.origin``)."""
    from .origin import canonical_host

    from .join_token import TokenGate, make_tokens
    from .origin import is_loopback

    from .classroom import SESSION_MODES

    if sessions not in SESSION_MODES:
        raise ValueError(f"--sessions: {sessions!r} is not one of {', '.join(SESSION_MODES)}")
    host = canonical_host(host)  # `--host 0` is 0.0.0.0, all addresses
    tokens = make_tokens(is_loopback(host), token, no_token)  # TokenError: a bad --token
    check_port_free(host, port)
    from .session import Controller

    # The kernels a later scenario needs (several agents, a changing map) are compiled now,
    # in a thread holding no lock: compiled by that scenario's load, under the controller's
    # lock, a cold cache stalled every tab for minutes (sfc_core.warm, issue 25's soak).
    kernels_warm = threading.Event()
    from .heap import limit_arenas

    limit_arenas()  # before the server's threads start (app.heap: the soak's RSS)

    def warm() -> None:
        try:
            from sfc_core.warm import warm_kernels

            warm_kernels()
        except Exception:  # a viewer without them still works: each compiles when needed
            log.exception("compiling the kernels failed")
        finally:
            kernels_warm.set()

    threading.Thread(target=warm, name="warm-kernels", daemon=True).start()
    kwargs: dict[str, Any] = {}
    if autosave_path is not None:
        kwargs["autosave_path"] = Path(autosave_path)
    controller = Controller(scenario, **kwargs)

    import viser

    from .gui import Panel
    from .origin import OriginGuard, guarding
    from .scene import SceneView
    from .session import MAX_UPLOAD
    from .upload_limits import UploadLimits

    from .loop_events import install as loop_safe_wakeups
    from .quiet_log import install as quiet_handler_errors

    from .image_message import install as images_in_one_message
    from .prop_hints import install as hints_once

    quiet_handler_errors()  # a malformed message: one line in the log, rate-limited
    hints_once()  # viser's per-handle type hints, once per class (app.prop_hints)
    images_in_one_message()  # our PNG bytes, not viser's encoder (app.image_message)
    loop_safe_wakeups()  # viser's push from our threads must not touch the loop's Event
    guard = OriginGuard(host, allow_origins)
    gate = TokenGate(tokens)
    with guarding(guard, gate):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    server.origin_guard = guard
    server.token_gate = gate
    if sessions != "shared":
        klass = _build_class(server, controller, tokens, scenario, sessions,
                             max_sessions, grace_s)
        klass.kernels_warm = kernels_warm
        return klass  # type: ignore[return-value]
    try:
        if port != 0 and server.get_port() != port:
            got = server.get_port()
            raise PortBusyError(errno.EADDRINUSE, f"port {port} on {host} is already in use "
                                f"(viser would have moved to {got}); pass --port to choose "
                                "another")
        # The theme (no share button, the panel's width) is configured once, by the Panel:
        # a second call raced the first in the browser and the panel's width varied.
        view = SceneView(server)
        view.apply_camera(None)
        app_ref: dict = {}
        panel = Panel(server, controller, view,
                      request_redraw=lambda: app_ref["app"].request_redraw() if app_ref else None)
        app = App(server, controller, view, panel)
        app.kernels_warm = kernels_warm
        app.tokens = tokens
        app_ref["app"] = app
        view.on_legend_change = app.request_redraw  # the panel's legend follows the scene's
        # A tab's panel folded away (or back): the scene draws the legend (or leaves it).
        view.panel_folded = app.sync.panel_folded
        app.sync.on_panel_change = app.request_redraw
        limits = UploadLimits(
            MAX_UPLOAD, lambda cid, reason: panel.notify(server.get_clients().get(cid),
                                                         "Upload", reason))
        limits.install(server)  # before any tab can connect and send
        server.upload_limits = limits
        from .gui.link_params import LinkParams

        links = LinkParams(server, controller, panel.notify)  # ?scenario=NAME&speed=S
        app.links = links
    except BaseException:
        server.stop()
        close = getattr(controller, "close", None)
        if close is not None:
            close()
        raise

    @server.on_client_disconnect
    def _(client) -> None:
        limits.forget_client(client.client_id)
        controller.forget_uploads(client.client_id)
        app.sync.forget(client.client_id)

    @server.on_client_connect
    def _(client) -> None:
        try:
            view.apply_camera(client.camera)
        except Exception:
            log.exception("setting a new client's camera failed")
        panel.greet(client)
        try:
            links.greet(client)
        except Exception:
            log.exception("asking a new client for its link failed")

    for client in server.get_clients().values():  # tabs that connected during the build
        try:
            view.apply_camera(client.camera)
        except Exception:
            log.exception("setting a client's camera failed")
    if start_loop:
        app.start()
    else:
        app.refresh(controller.snapshot())
    return app


def build_class(host: str = "127.0.0.1", port: int = 0, scenario=None,
                autosave_path: Path | str | None = None, *, sessions: str = "per-tab",
                **kwargs: Any) -> ClassApp:
    """``build_app`` for a class server (``sessions`` per-tab or follow)."""
    if sessions == "shared":
        raise ValueError("build_class: sessions='shared' is build_app's")
    return build_app(host, port, scenario, autosave_path, sessions=sessions,  # type: ignore
                     **kwargs)


class ClassApp(_Served):
    """A class server (``app.classroom``): no shared view or panel; a tab's own are in
    ``classroom.tabs``."""

    def __init__(self, server, controller, classroom, tokens) -> None:
        self.server = server
        self.controller = controller  # the presenter's
        self.classroom = classroom
        self.tokens = tokens
        self.links: Any = None
        # set once sfc_core.warm has compiled (or loaded) every kernel (build_app)
        self.kernels_warm = threading.Event()

    def stop(self) -> None:
        try:
            self.classroom.stop()
        except Exception:
            log.exception("stopping the class failed")
        try:
            self.server.stop()
        except Exception:
            log.exception("stopping the server failed")
        try:
            self.controller.close()
        except Exception:
            log.exception("closing the controller failed")


def _build_class(server, controller, tokens, scenario, mode, max_sessions,
                 grace_s) -> ClassApp:
    from .classroom import GRACE_S, MAX_SESSIONS, Classroom
    from .session import MAX_UPLOAD
    from .upload_limits import UploadLimits

    try:
        server.gui.configure_theme(show_share_button=False, control_width="large")
        classroom = Classroom(server, controller, mode=mode, scenario=scenario,
                              max_sessions=MAX_SESSIONS if max_sessions is None
                              else max_sessions,
                              grace_s=GRACE_S if grace_s is None else grace_s,
                              has_tokens=tokens.required)

        def refused(cid, reason) -> None:
            client = server.get_clients().get(cid)
            if client is not None:
                client.add_notification("Upload", reason, color="red")

        limits = UploadLimits(MAX_UPLOAD, refused)
        limits.install(server)
        server.upload_limits = limits
    except BaseException:
        server.stop()
        controller.close()
        raise
    app = ClassApp(server, controller, classroom, tokens)

    @server.on_client_disconnect
    def _(client) -> None:
        limits.forget_client(client.client_id)
        controller.forget_uploads(client.client_id)
        classroom.disconnect(client.client_id)

    @server.on_client_connect
    def _(client) -> None:
        try:
            classroom.connect(client)
        except Exception:
            log.exception("greeting a new tab failed")

    for client in server.get_clients().values():
        classroom.connect(client)
    classroom.start()
    return app


def serving_url(host: str, port: int) -> str:
    """The address the viewer really serves on: the bound host, or for a wildcard bind this
    machine's name (any of its addresses works)."""
    if host in ("0.0.0.0", "::", ""):
        return f"http://{socket.gethostname()}:{port}/ (every address of this machine)"
    return f"http://{'[' + host + ']' if ':' in host else host}:{port}/"


def serve(host: str = "127.0.0.1", port: int = 8080, scenario=None,
          autosave_path: Path | str | None = None, allow_origins: tuple[str, ...] = (),
          token: str | None = None, no_token: bool = False, sessions: str = "per-tab",
          max_sessions: int | None = None) -> int:
    """Run the viewer until Ctrl+C.  Returns the exit code (2 when the port is busy or the
    scenario cannot be opened)."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    log.setLevel(logging.INFO)
    from .origin import canonical_host

    host = canonical_host(host)  # `--host 0` serves on every address, and says so
    try:
        app: Any = build_app(host, port, scenario, autosave_path,
                             allow_origins=allow_origins, token=token, no_token=no_token,
                             sessions=sessions, max_sessions=max_sessions)
    except PortBusyError as exc:
        print(f"sfc-viewer: error: {exc.strerror}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"sfc-viewer: error: cannot serve on {host}:{port}: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # UserError / ScenarioError from the scenario file
        print(f"sfc-viewer: error: {exc}", file=sys.stderr)
        return 2
    for w in getattr(app.controller, "startup_warnings", []) or []:
        print(f"sfc-viewer: warning: {w}", file=sys.stderr)
    from .origin import is_loopback

    if not is_loopback(host) and not app.tokens.required:
        bar = "!" * 78
        print(f"{bar}\nsfc-viewer: WARNING: --no-token: bound to {host} with NO join token. "
              "Anyone who can reach this port can open the viewer and edit the map.\n"
              f"{bar}", file=sys.stderr, flush=True)
    done = threading.Event()
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (kill, systemd, docker stop) stops as cleanly as Ctrl+C: the autosave is
        # flushed and the port released.
        signal.signal(signal.SIGTERM, lambda *_: done.set())
    print(f"sfc-viewer: serving on {serving_url(host, app.port)}  (Ctrl+C to stop)",
          flush=True)
    if sessions != "shared":
        print(f"sfc-viewer: sessions: {sessions} (the first tab, or the presenter's link, "
              f"presents; up to {app.classroom.max_sessions} students)", flush=True)
    if app.tokens.required:
        # The one place a token is ever written out (never in the log or the autosave).
        presenter, student = app.join_urls
        print(f"sfc-viewer: presenter: {presenter}\nsfc-viewer: students:  {student}",
              flush=True)
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        print("sfc-viewer: stopping", flush=True)
        app.stop()
    return 0

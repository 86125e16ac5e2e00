"""``sfc-viewer``: the viser server, one shared Controller, the scene view, the GUI panel and
the animation loop.

    serve(host, port, scenario)   blocks until Ctrl+C; exit code 0, or 2 on a busy port
    build_app(...)                the same app without blocking (tests, benchmarks); .stop()

The loop thread is the only one that draws.  GUI callbacks (viser's thread pool) call the
controller, which serialises them with its lock; the controller's subscriber only records the
newest Snapshot and wakes the loop.  While the run is playing the loop calls
``controller.tick(dt)`` at about 60 Hz and draws each frame inside ``server.atomic()``.
"""

from __future__ import annotations

import errno
import logging
import signal
import socket
import sys
import threading
import time
from pathlib import Path

log = logging.getLogger("sfc_viewer")

FPS = 60.0
IDLE_WAIT = 0.05  # seconds between polls of the controller when idle (its snapshot is cached)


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


class App:
    """The running viewer: unpacks as ``server, controller, view, panel``."""

    def __init__(self, server, controller, view, panel) -> None:
        self.server = server
        self.controller = controller
        self.view = view
        self.panel = panel
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._latest = None
        self._latest_lock = threading.Lock()
        self._drawn_version = None
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.frame_seconds: list[float] = []  # server time of recent frames (draw + sync)
        controller.subscribe(self._on_change)

    def __iter__(self):
        return iter((self.server, self.controller, self.view, self.panel))

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.port}/"

    # -- loop
    def _on_change(self, snap) -> None:
        with self._latest_lock:
            self._latest = snap
        self._wake.set()

    def request_redraw(self) -> None:
        self._drawn_version = None
        self._wake.set()

    def refresh(self, snap=None) -> None:
        """Draw the newest state now (in the caller's thread; the loop does this itself)."""
        if snap is None:
            snap = self.controller.snapshot()
        t0 = time.perf_counter()
        with self.server.atomic():
            self.view.draw(snap)
            self.panel.sync(snap)
        self.frame_seconds.append(time.perf_counter() - t0)
        del self.frame_seconds[:-600]
        self._drawn_version = (snap.version, self.view.show_truth, self.view.mode_3d,
                               self.view.show_curve)
        self.frames += 1

    def start(self) -> "App":
        self.refresh(self.controller.snapshot())
        self._thread = threading.Thread(target=self._loop, name="sfc-viewer-loop", daemon=True)
        self._thread.start()
        return self

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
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
                    self.controller.tick(dt)
                # Always ask the controller (its snapshot is cached per version): the
                # subscription only wakes the loop early.
                snap = self.controller.snapshot()
                with self._latest_lock:
                    self._latest = snap
                key = (snap.version, self.view.show_truth, self.view.mode_3d,
                       self.view.show_curve)
                if key != self._drawn_version or running:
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

    def stop(self) -> None:
        """Stop the loop, any run to end, and the server; safe to call twice."""
        self._stop.set()
        self._wake.set()
        try:
            self.panel.cancel_run(wait=5.0)
            self.panel.experiments.close(wait=5.0)
        except Exception:
            log.exception("cancelling the run failed")
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(5.0)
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
              allow_origins: tuple[str, ...] = ()) -> App:
    """Build controller + server + view + panel and start the loop; does not block.

    The port is checked and the scenario opened (a bad file raises UserError) before
    anything is bound.  ``autosave_path=None`` keeps the controller's default
    (``$SFC_VIEWER_AUTOSAVE`` or ~/.sfc-viewer/last.json).  The websocket opens only for
    the viewer's own page and ``allow_origins`` (``app.origin``)."""
    check_port_free(host, port)
    from .controller import Controller

    kwargs = {}
    if autosave_path is not None:
        kwargs["autosave_path"] = Path(autosave_path)
    controller = Controller(scenario, **kwargs)

    import viser

    from .controller import MAX_UPLOAD
    from .panel import Panel
    from .upload_limits import UploadLimits
    from .view import SceneView

    from .origin import OriginGuard, guarding

    guard = OriginGuard(host, allow_origins)
    with guarding(guard):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    server.origin_guard = guard
    try:
        if port != 0 and server.get_port() != port:
            got = server.get_port()
            raise PortBusyError(errno.EADDRINUSE, f"port {port} on {host} is already in use "
                                f"(viser would have moved to {got}); pass --port to choose "
                                "another")
        server.gui.configure_theme(show_share_button=False)
        view = SceneView(server)
        view.apply_camera(None)
        app_ref: dict = {}
        panel = Panel(server, controller, view,
                      request_redraw=lambda: app_ref["app"].request_redraw() if app_ref else None)
        app = App(server, controller, view, panel)
        app_ref["app"] = app
        limits = UploadLimits(
            MAX_UPLOAD, lambda cid, reason: panel._notify(server.get_clients().get(cid),
                                                          "Upload", reason))
        limits.install(server)  # before any tab can connect and send
        server.upload_limits = limits
    except BaseException:
        server.stop()
        close = getattr(controller, "close", None)
        if close is not None:
            close()
        raise

    @server.on_client_disconnect
    def _(client) -> None:
        limits.forget_client(client.client_id)

    @server.on_client_connect
    def _(client) -> None:
        try:
            view.apply_camera(client.camera)
        except Exception:
            log.exception("setting a new client's camera failed")
        panel.greet(client)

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


def serving_url(host: str, port: int) -> str:
    """The address the viewer really serves on: the bound host, or for a wildcard bind this
    machine's name (any of its addresses works)."""
    if host in ("0.0.0.0", "::", ""):
        return f"http://{socket.gethostname()}:{port}/ (every address of this machine)"
    return f"http://{'[' + host + ']' if ':' in host else host}:{port}/"


def stop(app: App) -> None:
    app.stop()


def serve(host: str = "127.0.0.1", port: int = 8080, scenario=None,
          autosave_path: Path | str | None = None, allow_origins: tuple[str, ...] = ()) -> int:
    """Run the viewer until Ctrl+C.  Returns the exit code (2 when the port is busy or the
    scenario cannot be opened)."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    log.setLevel(logging.INFO)
    try:
        app = build_app(host, port, scenario, autosave_path, allow_origins=allow_origins)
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

    if not is_loopback(host):
        print(f"sfc-viewer: warning: bound to {host}, so other machines can reach the viewer, "
              "and it has no login: anyone who can reach this port can edit the map",
              file=sys.stderr, flush=True)
    done = threading.Event()
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (kill, systemd, docker stop) stops as cleanly as Ctrl+C: the autosave is
        # flushed and the port released.
        signal.signal(signal.SIGTERM, lambda *_: done.set())
    print(f"sfc-viewer: serving on {serving_url(host, app.port)}  (Ctrl+C to stop)",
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

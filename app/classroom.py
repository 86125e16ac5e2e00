"""A class server (issue 28): a session per tab, a presenter, followers, and a cap.

``--sessions shared`` is the viewer as it always was: one Controller drawn into viser's
shared ``server.scene`` and ``server.gui``, so every tab shows and drives one map.  With
``per-tab`` (the command line's default) or ``follow``, nothing is drawn into the shared
scene: each tab gets its own scene view, panel and draw loop on viser's per-client
``client.scene`` and ``client.gui``, bound to a session:

- the **presenter's** session: the first tab (on loopback), or every tab opened with the
  presenter's token (``app.join_token``); it has the server's autosave;
- an **own session**: a Controller of its own (map, run, undo, timeline), autosaved under
  ``sessions/<id>/`` beside the presenter's autosave; the default for every other tab with
  ``per-tab``;
- **following** the presenter (the default for the other tabs with ``follow``): the tab
  draws the presenter's Controller and refuses every action; one button ("My own session
  from here") gives it an own session that starts from the presenter's map and step.

A tab's session id lives in its ``sessionStorage`` (per tab, kept over a reload): each new
tab is asked for it with a line of JavaScript, as ``app.gui.link_params`` asks for the
query, and a tab that has none stores the one the server offers.  A tab that comes back
with its id within ``GRACE_S`` finds its session as it left it; later, from its autosave.
At most ``max_sessions`` student tabs are served at once; the next one is told so in its
panel.  Saved sessions are capped in number and bytes, the oldest deleted first.

One thread ticks every playing Controller (the tabs' loops only draw), so a session with
two tabs, or the presenter's with 29 followers, advances once per tick.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import re
import secrets
import shutil
import threading
import time
from pathlib import Path
from typing import Any

from viser import _messages as _m  # a tab's message to us (its session id)

from .foreground import BUILD_YIELD_S, FOREGROUND, Yielding
from .gui import Panel

log = logging.getLogger("sfc_viewer")

SESSION_MODES = ("shared", "per-tab", "follow")
MAX_SESSIONS = 30  # student tabs served at once (the presenter's are not counted)
GRACE_S = 45.0  # a session without tabs is freed this long after its last tab left
MAX_SAVED = 60  # saved student sessions kept on disk, the oldest dropped first
MAX_SAVED_BYTES = 64 << 20  # ... and their bytes together (instances: max_saved, ...)
TICK_HZ = 60.0
ID_RE = re.compile(r"^[A-Za-z0-9_-]{16,64}$")
PRESENTER = "presenter"
OWN = "own"
FOLLOW = "follow"


@dataclasses.dataclass
class SfcSessionHello(_m.Message, include_in_scene_serialization=False):
    """Tab -> server: the session id in this tab's sessionStorage."""

    id: str


_m.Message._subclass_from_type_string.cache_clear()  # so viser decodes SfcSessionHello

_HELLO_JS = (
    "const m = window.__viserMutable; if (m && m.sendMessage) { let id = ''; try { "
    "id = window.sessionStorage.getItem('sfc-viewer-session') || ''; if (!id) { id = %s; "
    "window.sessionStorage.setItem('sfc-viewer-session', id); } } catch (e) { id = %s; } "
    "m.sendMessage({type: 'SfcSessionHello', id: id}); }")


def hello_js(offer: str) -> str:
    return _HELLO_JS % (json.dumps(offer), json.dumps(offer))


class _ClientWs:
    """viser's websocket interface as one tab's objects need it: messages go to this tab
    only, and handlers hear this tab only (and are removed with it)."""

    def __init__(self, server, client) -> None:
        self._server_ws = server._websock_server  # viser 1.1 (private): custom messages
        self._client = client
        self._handlers: list[tuple[type, Any]] = []

    def register_handler(self, cls, callback) -> None:
        cid = self._client.client_id

        def mine(client_id, message):
            if client_id == cid:
                return callback(client_id, message)
            return None

        self._server_ws.register_handler(cls, mine)
        self._handlers.append((cls, mine))

    def queue_message(self, message) -> None:
        # viser 1.1 (private): its public run-JavaScript goes to every tab, not one
        self._client._websock_connection.queue_message(message)

    def close(self) -> None:
        for cls, cb in self._handlers:
            with contextlib.suppress(Exception):
                self._server_ws.unregister_handler(cls, cb)
        self._handlers.clear()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._server_ws, name)


class _NoCamera:
    """The "initial camera" of a tab's own view: its real camera is set per client."""

    def __setattr__(self, name: str, value: Any) -> None:
        pass


class ClientServer:
    """The parts of ``viser.ViserServer`` the scene view, the panel and the draw loop use,
    for one tab: its ``client.scene`` and ``client.gui``, its ``atomic()``, itself as the
    only client."""

    def __init__(self, server, client) -> None:
        self.real = server
        self.client = client
        # While the tab is built, each element waits for the class's actions in flight
        # (app.foreground): hundreds of them, and the clicks of the tabs already working
        # would wait behind them.
        self.scene = Yielding(client.scene)
        self.gui = Yielding(client.gui)
        self.initial_camera = _NoCamera()
        self.ws = _ClientWs(server, client)  # what its objects see as server._websock_server
        self.gone = False

    def building(self, on: bool) -> None:
        self.scene.building(on)
        self.gui.building(on)

    def atomic(self):
        return self.client.atomic()

    def flush(self) -> None:
        self.client.flush()

    def get_clients(self) -> dict:
        if self.gone:
            return {}
        return {self.client.client_id: self.client}

    def get_host(self) -> str:
        return self.real.get_host()

    def get_port(self) -> int:
        return self.real.get_port()

    def stop(self) -> None:  # a tab never stops the server
        pass

    def __getattr__(self, name: str) -> Any:
        if name == "_websock_server":  # viser's private interface, as FrameSync uses it
            return self.ws
        return getattr(self.real, name)


@dataclasses.dataclass(eq=False)
class Session:
    """One map and run (a Controller), and the tabs that show it."""

    sid: str
    kind: str  # PRESENTER or OWN; a follower tab has no session of its own
    controller: Any
    tabs: set = dataclasses.field(default_factory=set)
    left_at: float | None = None  # when its last tab left
    created: float = dataclasses.field(default_factory=time.monotonic)


class Tab:
    """One browser tab: its view, panel and draw loop on its own client scene and GUI."""

    def __init__(self, manager: Classroom, client, sid: str, kind: str, session) -> None:
        self.manager = manager
        self.client = client
        self.sid = sid
        self.kind = kind  # PRESENTER, OWN or FOLLOW
        self.session = session  # the Session drawn (the presenter's for a follower)
        self.app: Any = None
        self.facade: ClientServer | None = None
        self.bar: Any = None
        self.limits: Any = None  # the upload limits on its own GUI
        self.lock = threading.Lock()

    @property
    def controller(self):
        return self.session.controller


class Classroom:
    """The sessions of a class server (module docstring)."""

    def __init__(self, server, presenter_controller, *, mode: str = "per-tab",
                 scenario=None, max_sessions: int = MAX_SESSIONS, grace_s: float = GRACE_S,
                 sessions_dir: Path | None = None, has_tokens: bool = False,
                 clock=time.monotonic) -> None:
        if mode not in ("per-tab", "follow"):
            raise ValueError(f"--sessions: {mode!r} is not one of {', '.join(SESSION_MODES)}")
        self.server = server
        self.mode = mode
        self.scenario = scenario
        self.max_sessions = int(max_sessions)
        self.grace_s = float(grace_s)
        self.has_tokens = has_tokens
        self.clock = clock
        base = getattr(presenter_controller, "autosave_path", None)
        self.sessions_dir = (Path(sessions_dir) if sessions_dir is not None else
                             (Path(base).parent / "sessions" if base is not None else None))
        self.presenter = Session("", PRESENTER, presenter_controller)
        self.presenter_sid: str | None = None  # the tab id that claimed it (no tokens)
        self.sessions: dict[str, Session] = {}  # own sessions by id
        self.tabs: dict[int, Tab] = {}  # client id -> tab
        self.followers: set[int] = set()
        self.presenter_view: Any = None  # the presenter's View-tab switches (a ViewState)
        self.max_saved = MAX_SAVED
        self.max_saved_bytes = MAX_SAVED_BYTES
        self.refused_full = 0  # tabs told the class is full
        self.freed = 0  # sessions freed after their grace
        self.lock = threading.RLock()
        # One tab's view and panel built at a time (a join, Follow, an own session): bulk
        # work, hundreds of GUI elements each.  Fifteen built at once shared the one
        # interpreter lock with the clicks and Steps of the tabs already working, and those
        # waited behind them (benchmarks/bench_class.py); queued, they share it with one.
        self.build_lock = threading.Lock()
        self._offers: dict[int, str] = {}  # client id -> id offered to a new tab
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        # viser 1.1 (private): the only way a tab's own message reaches us
        server._websock_server.register_handler(SfcSessionHello, self._hello)

    # ------------------------------------------------------------------ life
    def start(self) -> Classroom:
        self._thread = threading.Thread(target=self._tick_loop, name="sfc-viewer-class",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        with self.lock:
            tabs = list(self.tabs.values())
            self.tabs.clear()
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for tab in tabs:
            self._detach(tab)
        for s in sessions:
            self._close(s)

    def _tick_loop(self) -> None:
        from .session import Mode

        last = time.perf_counter()
        while not self._stop.wait(1.0 / TICK_HZ):
            now = time.perf_counter()
            dt = min(now - last, 0.1)
            last = now
            with self.lock:
                controllers = [self.presenter.controller] + [
                    s.controller for s in self.sessions.values()]
            for c in controllers:
                try:
                    if c.mode == Mode.RUNNING:
                        c.tick(dt)
                except Exception:
                    log.exception("ticking a session failed")
            try:
                self.reap()
            except Exception:
                log.exception("freeing sessions failed")

    def reap(self) -> list[str]:
        """Free the own sessions whose last tab left over ``grace_s`` ago (autosaved)."""
        now = self.clock()
        gone = []
        # Under the lock: a tab coming back meanwhile waits, then finds the autosave.
        with self.lock:
            for sid, s in list(self.sessions.items()):
                if not s.tabs and s.left_at is not None and now - s.left_at >= self.grace_s:
                    # Saved and counted before it leaves the table: whoever sees it gone
                    # (without the lock) sees it freed.
                    self._close(s)
                    self.freed += 1
                    del self.sessions[sid]
                    gone.append(sid)
        return gone

    def _close(self, s: Session) -> None:
        try:
            s.controller.close()  # writes its autosave
        except Exception:
            log.exception("closing a session failed")
        self.trim_saved()

    # ------------------------------------------------------------------ tabs arrive
    def connect(self, client) -> None:
        """A new tab: ask it for its session id (it answers with SfcSessionHello)."""
        offer = secrets.token_urlsafe(16)
        with self.lock:
            self._offers[client.client_id] = offer
        # viser 1.1 (private): one tab only; its public run-JavaScript goes to every tab
        client._websock_connection.queue_message(
            _m.RunJavascriptMessage(source=hello_js(offer)))

    def _hello(self, client_id: int, message: SfcSessionHello) -> None:
        # On viser's event loop: building a tab's panel takes a while, so not here.
        threading.Thread(target=self.join, args=(client_id, str(message.id)),
                         name="sfc-viewer-join", daemon=True).start()

    def join(self, client_id: int, sid: str) -> Tab | None:
        """Give the tab its session (its id from sessionStorage), build its view."""
        from .join_token import PRESENTER as ROLE_PRESENTER
        from .join_token import role_of

        client = self.server.get_clients().get(client_id)
        if client is None:
            return None
        with self.lock:
            offer = self._offers.pop(client_id, None)
            if client_id in self.tabs:
                return self.tabs[client_id]  # asked twice: the first answer counts
            if not ID_RE.match(sid):
                if offer is None:
                    return None
                sid = offer  # a tab with no usable storage: a new session each load
            role = role_of(self.server, client_id)
            if self.has_tokens:
                presenter = role == ROLE_PRESENTER
            else:
                if self.presenter_sid is None:
                    self.presenter_sid = sid
                presenter = sid == self.presenter_sid
            if presenter:
                kind, session = PRESENTER, self.presenter
            elif sid in self.sessions:
                kind, session = OWN, self.sessions[sid]
            elif self.mode == "follow" and not self._saved(sid):
                kind, session = FOLLOW, self.presenter
            else:
                kind, session = OWN, None
            if kind != PRESENTER and self.students() >= self.max_sessions:
                self.refused_full += 1
                full = True
            else:
                full = False
            if kind == OWN and session is None and not full:
                session = self._new_session(sid)
            tab = None
            if not full:
                tab = Tab(self, client, sid, kind, session)
                self.tabs[client_id] = tab
                if kind == FOLLOW:
                    self.followers.add(client_id)
                if kind != FOLLOW and session is not None:
                    session.tabs.add(client_id)
                    session.left_at = None
        if full:
            self._tell_full(client)
            return None
        assert tab is not None
        self._build(tab)
        return tab

    def students(self) -> int:
        """Student tabs served now (own sessions' tabs and followers)."""
        return sum(1 for t in self.tabs.values() if t.kind != PRESENTER)

    def _saved(self, sid: str) -> bool:
        d = self._dir(sid)
        return d is not None and (d / "last.json").exists()

    def _dir(self, sid: str) -> Path | None:
        if self.sessions_dir is None or not ID_RE.match(sid):
            return None
        return self.sessions_dir / sid

    def _new_session(self, sid: str, start_from: Any = None) -> Session:
        from .session import Controller

        d = self._dir(sid)
        kwargs: dict[str, Any] = {}
        if d is not None:
            d.mkdir(parents=True, exist_ok=True)
            kwargs["autosave_path"] = d / "last.json"
        else:
            kwargs["autosave"] = False
        restored = d is not None and (d / "last.json").exists()
        c = Controller(None if restored else self.scenario, **kwargs)
        if start_from is not None:
            data, t = start_from
            c.load_upload("presenter.json", data)
            if t > 0:
                with contextlib.suppress(Exception):
                    c.step(t)
        s = Session(sid, OWN, c)
        self.sessions[sid] = s
        return s

    def _tell_full(self, client) -> None:
        msg = (f"This class server is full: {self.max_sessions} sessions are open. "
               "Ask the presenter, or reload this page when someone has left.")
        try:
            client.gui.add_markdown(f"**{msg}**")
            client.add_notification("Class full", msg, color="red", auto_close_seconds=None)
        except Exception:
            log.exception("telling a tab the class is full failed")
        log.warning("a tab was turned away: the class is full (%d sessions)",
                    self.max_sessions)

    # ------------------------------------------------------------------ a tab's view
    def _build(self, tab: Tab, clear: bool = False) -> None:
        """The tab's panel and view; ``clear``: its old ones removed first (in turn, as
        the build: hundreds of elements whose removal the class's clicks would wait for)."""
        with self.build_lock, tab.lock:
            if clear:
                budget = [BUILD_YIELD_S]
                for api in (tab.client.gui, tab.client.scene):
                    FOREGROUND.wait_idle(budget)
                    with contextlib.suppress(Exception):
                        api.reset()
            facade = ClientServer(self.server, tab.client)
            tab.facade = facade
            facade.building(True)
            try:
                self._build_in(tab, facade)
            finally:
                facade.building(False)

    def _build_in(self, tab: Tab, facade: ClientServer) -> None:
            limits = getattr(self.server, "upload_limits", None)
            if limits is not None and getattr(tab, "limits", None) is None:
                tab.limits = limits.for_client(tab.client)  # once per tab: it wraps
            self._add_bar(tab)
            mirror = None
            if tab.kind == FOLLOW:
                def mirror(tab=tab) -> None:
                    app = tab.app
                    if app is not None:
                        app.panel.mirror_view(self.presenter_view, tab.client)
            tab.app = app = build_tab(facade, tab.controller, read_only=tab.kind == FOLLOW,
                                      notify_client=tab.client, before_draw=mirror)
            if tab.kind == FOLLOW:
                # built before tab.app was set: the first frame could not mirror yet
                app.request_redraw()
            elif tab.kind == PRESENTER:
                app.panel.view_listener = self._presenter_view
                self._presenter_view(app.panel.view_tab.state())

    def _presenter_view(self, state) -> None:
        """A presenter's tab changed its View tab (or opened): every follower shows it,
        drawn in its next frame."""
        self.presenter_view = state
        with self.lock:
            apps = [t.app for t in self.tabs.values() if t.kind == FOLLOW]
        for app in apps:
            if app is not None:
                app.request_redraw()

    def _add_bar(self, tab: Tab) -> None:
        """The class bar at the top of the tab's panel: who this tab is, and its button."""
        gui = tab.client.gui
        if tab.kind == PRESENTER:
            text = "**Presenter** · the class follows or copies this map"
            btn = gui.add_button("Hand out this map", hint="Load this map into every "
                                 "student's own session")
            btn.on_click(lambda e: self._guarded(tab, "Hand out", self.hand_out))
        elif tab.kind == FOLLOW:
            text = "**Following the presenter** · read-only"
            btn = gui.add_button("My own session from here", hint="Your own map and run, "
                                 "starting from what the presenter shows")
            btn.on_click(lambda e: self._off_pool(tab, "Own session",
                                                  lambda: self.own_session(tab)))
        else:
            text = "**Your own session** · only you see and change this map"
            btn = gui.add_button("Follow the presenter", hint="Watch the presenter's map "
                                 "(this session is kept)")
            btn.on_click(lambda e: self._off_pool(tab, "Follow",
                                                  lambda: self.follow(tab)))
        md = gui.add_markdown(text)
        tab.bar = (md, btn)

    def _off_pool(self, tab: Tab, title: str, fn) -> None:
        """A new panel for the tab, built in a thread of its own: waiting its turn for
        ``build_lock`` in viser's callback pool, a class's Follow presses would hold the
        pool's threads the other tabs' clicks need."""
        threading.Thread(target=self._guarded, args=(tab, title, fn),
                         name="sfc-viewer-rebuild", daemon=True).start()

    def _guarded(self, tab: Tab, title: str, fn) -> None:
        try:
            fn()
        except ValueError as exc:
            tab.client.add_notification(title, str(exc), color="red")
        except Exception as exc:
            log.exception("%s failed", title)
            tab.client.add_notification(title, f"internal error: {type(exc).__name__}",
                                        color="red")

    def _detach(self, tab: Tab) -> None:
        """The tab's loop and handlers stop; its elements stay until ``_build`` clears
        them in its turn (or the tab is gone)."""
        with tab.lock:
            app, tab.app = tab.app, None
            if app is not None:
                app.detach()
            if tab.facade is not None:
                tab.facade.ws.close()
                tab.facade.gone = True

    # ------------------------------------------------------------------ actions
    def own_session(self, tab: Tab) -> None:
        """A follower's one button: its own session from the presenter's map and step."""
        if tab.kind != FOLLOW:
            raise ValueError("own session: this tab has its own session already")
        p = self.presenter.controller
        start = (p.scenario_json(), int(p.snapshot().clock))
        self._detach(tab)
        with self.lock:
            s = self.sessions.get(tab.sid)
            if s is None:
                s = self._new_session(tab.sid, start)
            elif start is not None:
                s.controller.load_upload("presenter.json", start[0])
            tab.kind, tab.session = OWN, s
            s.tabs.add(tab.client.client_id)
            s.left_at = None
            self.followers.discard(tab.client.client_id)
        self._build(tab, clear=True)

    def follow(self, tab: Tab) -> None:
        """An own session's tab follows the presenter (its session is kept for its id)."""
        if tab.kind != OWN:
            raise ValueError("follow: only a student's own session can follow the presenter")
        self._detach(tab)
        with self.lock:
            s = tab.session
            s.tabs.discard(tab.client.client_id)
            if not s.tabs:
                s.left_at = self.clock()
            tab.kind, tab.session = FOLLOW, self.presenter
            self.followers.add(tab.client.client_id)
        self._build(tab, clear=True)

    def hand_out(self) -> int:
        """The presenter's map into every live own session; returns how many got it."""
        data = self.presenter.controller.scenario_json()
        with self.lock:
            targets = [(s, [self.tabs[c] for c in s.tabs if c in self.tabs])
                       for s in self.sessions.values()]
        n = 0
        for s, tabs in targets:
            try:
                s.controller.load_upload("presenter.json", data)
                n += 1
            except Exception:
                log.exception("handing out the map failed for a session")
                continue
            for t in tabs:
                with contextlib.suppress(Exception):
                    t.client.add_notification("Handed out", "The presenter handed out a "
                                              "map: it is now yours (Undo brings yours "
                                              "back).", color="blue",
                                              auto_close_seconds=8.0)
        return n

    # ------------------------------------------------------------------ tabs leave
    def disconnect(self, client_id: int) -> None:
        with self.lock:
            self._offers.pop(client_id, None)
            tab = self.tabs.pop(client_id, None)
            self.followers.discard(client_id)
            if tab is None:
                return
            s = tab.session
            if tab.kind != FOLLOW and s is not None:
                s.tabs.discard(client_id)
                if not s.tabs:
                    s.left_at = self.clock()
        self._detach(tab)

    def trim_saved(self) -> list[Path]:
        """Saved student sessions over ``max_saved`` or ``max_saved_bytes``: the oldest first
        (a live session's folder is never deleted)."""
        root = self.sessions_dir
        if root is None or not root.is_dir():
            return []
        with self.lock:
            live = set(self.sessions)
        entries = []
        for d in root.iterdir():
            if not d.is_dir() or not ID_RE.match(d.name):
                continue
            try:
                files = [f for f in d.iterdir() if f.is_file()]
                size = sum(f.stat().st_size for f in files)
                mtime = max((f.stat().st_mtime for f in files), default=d.stat().st_mtime)
            except OSError:
                continue
            entries.append((mtime, d, size))
        entries.sort()
        total = sum(e[2] for e in entries)
        count = len(entries)
        dropped = []
        for _mtime, d, size in entries:
            if count <= self.max_saved and total <= self.max_saved_bytes:
                break
            if d.name in live:
                continue
            shutil.rmtree(d, ignore_errors=True)
            dropped.append(d)
            count -= 1
            total -= size
        return dropped


def build_tab(facade: ClientServer, controller, *, read_only: bool = False,
              notify_client=None, before_draw=None):
    """One tab's scene view, panel and draw loop (``app.viewer.App``, not ticking: the
    class's one thread ticks) on its own client scene and GUI; started."""
    from .gui.link_params import LinkParams
    from .scene import SceneView
    from .viewer import App

    view = SceneView(facade)
    app_ref: dict = {}
    cls = ReadOnlyPanel if read_only else Panel
    panel = cls(facade, controller, view,
                request_redraw=lambda: app_ref["app"].request_redraw() if app_ref else None)
    app = App(facade, controller, view, panel, ticks=False)
    app.before_draw = before_draw
    app_ref["app"] = app
    client = facade.client
    try:
        view.apply_camera(client.camera)
    except Exception:
        log.exception("setting a tab's camera failed")
    panel.greet(client)
    if not read_only:  # ?scenario=NAME&speed=S applies to the tab's own session
        links = LinkParams(facade, controller, panel.notify)
        app.links = links
        try:
            links.greet(client)
        except Exception:
            log.exception("asking a tab for its link failed")
    return app.start()


class ReadOnlyPanel(Panel):
    """A follower's panel: it shows the presenter's state and refuses every action (nothing
    reaches the presenter's Controller from this tab)."""

    def guard(self, title, fn, client, *, wait: bool = False) -> None:
        self.refused_clicks += 1
        self.notify(client, title, "not done: this tab follows the presenter and only "
                    "watches; press \"My own session from here\" to change the map",
                    color="yellow", error=False)

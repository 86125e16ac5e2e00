"""The GUI panel: every control of the viewer, wired to the shared Controller.

All controls live in ``server.gui``, so every tab sees and drives one scenario and one run.
The panel builds the header (title, status, Undo and Redo, the restored-session offer), one
object per tab (Run, Edit, Files, View, Experiments; their modules are next to this one)
and the legend.  Every callback goes through the panel's guard (``GuardedCallbacks``): a
``UserError`` becomes a notification to the client that caused it, any other exception is
logged and notified, and the server keeps serving.  Programmatic updates of a control
(``sync``) also fire viser's ``on_update`` with ``client=None``; those are ignored, so only
real user input reaches the controller.
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..callbacks import GuardedCallbacks
from ..foreground import FOREGROUND
from ..session import Mode, UserError
from .common import LOG_STYLE, NOTICE_STYLE, TabContext, mode_of
from .edit_tab import EditTab
from .experiments_tab import ExperimentsPanel, build_experiments_tab
from .files_tab import FilesTab
from .lesson_panel import LessonPanel
from .now_panel import NOW_STYLE, NowPanel
from .panel_fit import legend_bottom_px, narration_lines, transport_bottom_px
from .run_tab import RunTab
from .view_settings import ViewSettings, ViewSettingsStore
from ..scene.follow import parse_zoom
from .view_tab import LEGEND_OF_LABEL, ViewTab
from .words import rate

if TYPE_CHECKING:
    from viser import (
        GuiButtonHandle,
        GuiHtmlHandle,
        GuiMarkdownHandle,
        GuiTabGroupHandle,
    )

    from ..scene import SceneView

PANEL_WIDTH_PX = 24 * 16  # viser's control_width="large" (24em of 16 px)
BUSY_AFTER_S = 0.3  # an action taking longer says it is working, and refuses other clicks
UPLOAD_WAIT_S = 300.0  # an upload waits this long for the action working before it
TEXT_HZ = 2.0  # timeline, metrics and log refresh rate while playing
DEFAULT_TITLE = "Example 1"  # the default scenario, as the restored-session offer names it


class Panel(GuardedCallbacks):
    """The whole panel.  A control is reached as ``panel.<name>`` whichever tab holds it
    (``panel.timeline``, ``panel.sense_md``, ...), as well as ``panel.run.timeline``."""

    user_errors = (UserError,)

    title: GuiHtmlHandle
    status: GuiMarkdownHandle
    restored_md: GuiMarkdownHandle
    problem_md: GuiMarkdownHandle
    btn_fresh: GuiButtonHandle
    btn_undo: GuiButtonHandle
    btn_redo: GuiButtonHandle
    about_md: GuiMarkdownHandle
    tabs: GuiTabGroupHandle
    run: RunTab
    edit: EditTab
    files: FilesTab
    view_tab: ViewTab
    experiments: ExperimentsPanel
    busy_html: GuiHtmlHandle
    _busy: tuple[str, float] | None
    _view_published: Any  # the View-tab switches last told to ``view_listener``

    def after_callback(self) -> None:
        self.request_redraw()
        listener = self.view_listener
        if listener is not None:  # a presenter's tab: the class mirrors its View tab
            state = self.view_tab.state()
            if state != self._view_published:
                self._view_published = state
                listener(state)

    def mirror_view(self, state, client) -> None:
        """Show another tab's View-tab switches (``ViewState``) here: a follower shows what
        the presenter shows (app.classroom); nothing is saved."""
        if state is None or state == self.view_tab.state():
            return
        if state.presentation != self.view.presentation:
            self.view.set_presentation(state.presentation)
            self.now.big = state.presentation
        self.view_tab.mirror(state, client)
        self.request_redraw()

    # ---------------------------------------------------------------- busy
    def guard(self, title: str, fn: Callable[[], None], client, *, wait: bool = False) -> None:
        """Run one user action at a time.  An action still working after BUSY_AFTER_S says
        so at the top of the panel (``busy_html``, every tab); a click made meanwhile is
        not queued behind it, unseen, to apply seconds later: it is refused, with a note
        to the tab that made it.  ``wait``: an upload, a file the user handed over, waits
        its turn (up to UPLOAD_WAIT_S) instead, and its notice says how it went (issue 25
        item 2: four tabs uploading at once each get their own file loaded)."""
        FOREGROUND.begin(self.controller)  # bulk work (a tab's panel being built) waits
        try:
            self._guard(title, fn, client, wait)
        finally:
            FOREGROUND.end(self.controller)

    def _guard(self, title: str, fn: Callable[[], None], client, wait: bool) -> None:
        if not self._work.acquire(timeout=UPLOAD_WAIT_S if wait else BUSY_AFTER_S):
            self._refuse(title, client)
            return
        outer = self._busy is None  # a guard inside a guard (same thread) is one action
        timer = None
        if outer:
            self._busy = (title, self.clock())
            timer = threading.Timer(BUSY_AFTER_S, self._show_busy)
            timer.daemon = True
            timer.start()
        try:
            GuardedCallbacks.guard(self, title, fn, client)
        finally:
            if outer:
                if timer is not None:
                    timer.cancel()
                self._busy = None
                self._hide_busy()
            self._work.release()

    @property
    def busy(self) -> str | None:
        """The action working now (its title), or None."""
        b = self._busy
        return None if b is None else b[0]

    def _refuse(self, title: str, client) -> None:
        b = self._busy
        what = b[0] if b is not None else "another action"
        since = self.clock() - b[1] if b is not None else 0.0
        key = id(client)
        now = self.clock()
        if now - self._refused.get(key, -1e9) < 1.0:  # a held key: one note a second
            self.refused_clicks += 1
            return
        self._refused[key] = now
        self.refused_clicks += 1
        self.notify(client, title, f"not done: {what} is still working ({since:.1f} s so "
                    "far); nothing was queued, try again when it has finished",
                    color="yellow", error=False)

    def _show_busy(self) -> None:
        with self._busy_lock:
            b = self._busy
            if b is None:
                return
            self.busy_html.content = (
                f'<div class="sfc-busy" data-busy="{html.escape(b[0])}">⏳ {html.escape(b[0])}'
                ": working… Other clicks are refused until it is done.</div>")
            self.busy_html.visible = True

    def _hide_busy(self) -> None:
        with self._busy_lock:
            if self.busy_html.visible:
                self.busy_html.visible = False

    def __init__(self, server, controller, view: SceneView, *,
                 request_redraw: Callable[[], None] = lambda: None) -> None:
        self.server = server
        self.controller = controller
        self.view = view
        self.request_redraw = request_redraw
        self.gui = server.gui
        self._text_time = 0.0
        self._text_mode = ""  # the mode the text shown last was drawn in
        self._transport_layout: tuple | None = None  # the blocks the transport estimate saw
        self.clock = time.perf_counter  # "now" for the text throttle (a benchmark's clock)
        self._problem: str | None = None
        self._work = threading.RLock()  # one user action at a time (``guard``)
        self._busy = None  # (title, since) of the action working
        self._busy_lock = threading.Lock()
        self._refused: dict[int, float] = {}  # client -> when its last refusal was told
        self.refused_clicks = 0
        self._about: tuple | None = None
        # Told the View tab's switches (a ViewState) after a user changed them, when set.
        self.view_listener: Callable[[Any], None] | None = None
        self._view_published = None
        GuardedCallbacks.__init__(self)
        self._build()

    # ---------------------------------------------------------------- layout
    def _build(self) -> None:
        gui = self.gui
        c = self.controller
        snap = c.snapshot()
        # The view as it was left (view.json beside the autosave), before any control
        # shows it.
        self.view_settings = ViewSettingsStore(getattr(c, "autosave_path", None))
        self._apply_view_settings(self.view_settings.settings)
        gui.configure_theme(show_share_button=False, control_width="large")
        gui.main_panel.dock_right()  # keep the grid clear of the panel
        # The docked region's width, explicitly: a dock that the browser applied before the
        # theme's control_width kept viser's default 20em (323 px instead of 387 px, in
        # about 3 loads of 25).
        gui.main_panel.set_width(PANEL_WIDTH_PX)
        # The event log's style rides once with the title (always shown), so the log's
        # frequent updates carry only its lines.
        self.title = gui.add_html(
            LOG_STYLE + NOTICE_STYLE + NOW_STYLE
            + '<div style="font-weight:700;font-size:14px;padding:0 4px">'
            "Online obstacle evasion on a space-filling curve</div>")
        self.busy_html = gui.add_html("", visible=False)  # an action over BUSY_AFTER_S
        self.status = gui.add_markdown("")
        ctx = TabContext(server=self.server, controller=c, view=self.view, on=self.on,
                         guard=self.guard, notify=self.notify,
                         request_redraw=lambda: self.request_redraw(),
                         stop_run=lambda: self.run.stop())
        # What a class must see beside the grid in every tab (issue 22 §2): the lesson's
        # Next and text while it runs, the key metrics, the narration and the legend of
        # what is drawn; the transport opens the Run tab just below.
        self.now = NowPanel(gui, self.view)
        self.lesson = LessonPanel(ctx)
        self.now.add_narration(gui)
        # What the map is and where it came from: a restored session, Undo and Redo of
        # every map edit, and the scenario's own description.
        self.restored_md = gui.add_markdown("", visible=False)
        self.problem_md = gui.add_markdown("", visible=False)  # the autosave is failing
        self.btn_fresh = gui.add_button(f"Start from {DEFAULT_TITLE} instead", visible=False,
                                        hint="Leave the restored session (Undo brings it back)")
        self.btn_undo = gui.add_button("Undo", disabled=True, visible=False,
                                       hint="Undo the last map edit")
        self.btn_redo = gui.add_button("Redo", disabled=True, visible=False,
                                       hint="Redo the last undone edit")
        with gui.add_folder("About this scenario", expand_by_default=False):
            self.about_md = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Run"):
            self.run = RunTab(ctx, snap, self.lesson)
        with tabs.add_tab("Edit"):
            self.edit = EditTab(ctx, snap)
        with tabs.add_tab("Files"):
            self.files = FilesTab(ctx)
        with tabs.add_tab("View"):
            self.view_tab = ViewTab(ctx)
        self._wire_view_settings()
        self.experiments = build_experiments_tab(self.server, tabs.add_tab("Experiments"),
                                                 get_map_info=self.controller.snapshot)
        self.tabs = tabs
        on = self.on
        on(self.btn_undo, "Undo", lambda e: self._history(e.client, c.undo, "Undo"), button=True)
        on(self.btn_redo, "Redo", lambda e: self._history(e.client, c.redo, "Redo"), button=True)
        on(self.btn_fresh, "Start afresh", lambda e: c.start_fresh(), button=True)

    def _apply_view_settings(self, vs: ViewSettings) -> None:
        v = self.view
        v.set_show_truth(vs.show_truth)
        v.set_show_curve(vs.show_curve)
        v.set_3d(vs.mode_3d)
        v.set_presentation(vs.presentation)
        v.set_zoom(vs.zoom)
        v.set_follow(vs.follow)
        v.set_legend_mode(vs.scene_legend)
        if vs.mode_3d:
            v.apply_camera(None)  # new tabs open on the 3D camera

    def _wire_view_settings(self) -> None:
        vt = self.view_tab
        self.now.big = self.view.presentation
        self.on(vt.presentation, "Presentation mode",
                lambda e: self.set_presentation(bool(vt.presentation.value)))
        for h in (vt.truth, vt.show_curve, vt.mode3d, vt.zoom, vt.follow, vt.scene_legend):
            self.on(h, "View settings", lambda e: self.save_view_settings())
        # Reset camera sets zoom 1 and follow off (after the View tab's own callback)
        self.on(vt.btn_camera, "View settings", lambda e: self.save_view_settings(),
                button=True)

    def set_presentation(self, on: bool) -> None:
        """Presentation mode: the scene's sizes and colours, the panel's type, saved."""
        self.view.set_presentation(on)
        self.now.big = on
        if bool(self.view_tab.presentation.value) != on:
            self.view_tab.presentation.value = on  # type: ignore[misc]
        self.save_view_settings()
        self.request_redraw()
        self.sync(self.controller.snapshot(), force=True)

    def save_view_settings(self) -> None:
        vt = self.view_tab
        self.view_settings.update(show_truth=bool(vt.truth.value),
                                  show_curve=bool(vt.show_curve.value),
                                  mode_3d=bool(vt.mode3d.value),
                                  presentation=bool(vt.presentation.value),
                                  zoom=parse_zoom(vt.zoom.value),
                                  follow=bool(vt.follow.value),
                                  scene_legend=LEGEND_OF_LABEL[vt.scene_legend.value])

    def __getattr__(self, name: str) -> Any:
        # Only for names the panel itself lacks: a tab's control or state by its name.
        for tab in ("run", "edit", "files", "view_tab"):
            obj = self.__dict__.get(tab)
            if obj is not None and name in vars(obj):
                return vars(obj)[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ---------------------------------------------------------------- actions
    @property
    def running_to_end(self) -> bool:
        return self.run.running_to_end

    def cancel_run(self, wait: float = 5.0) -> None:
        self.run.cancel_run(wait)

    def greet(self, client) -> None:
        """A new tab on a restored session is told so (the panel keeps the offer to leave
        it until the first edit)."""
        snap = self.controller.snapshot()
        for w in getattr(self.controller, "startup_warnings", []):
            if w.startswith("autosave"):  # the user's last session, ignored or partial
                self.notify(client, "Autosave", w, color="yellow", error=False)
        if snap.autosave_error:
            self.notify(client, "Autosave failed", snap.autosave_error, color="red",
                        error=False)
        at = snap.restored_at
        if at is not None:
            self.notify(client, "Restored your last session",
                        f"Autosaved {time.strftime('%H:%M', time.localtime(at))}, with its "
                        f"Undo history. \"Start from {DEFAULT_TITLE} instead\" leaves it.",
                        color="blue", error=False)

    def _history(self, client, action: Callable[[], str], title: str) -> None:
        label = action()
        snap = self.controller.snapshot()
        body = f"{title}: {label}."
        if snap.lattice_note:
            body += " " + snap.lattice_note[0].upper() + snap.lattice_note[1:] + "."
        self.notify(client, title, body, color="blue", error=False)

    # ---------------------------------------------------------------- sync from a snapshot
    def text_due(self, snap) -> bool:
        """Whether this frame brings the text (timeline, metrics, log) up to date: always
        unless playing, and then at TEXT_HZ, and in the first frame of a run (the status
        says "running" with the Play press that started it: held to TEXT_HZ, a class's
        Play showed in its status line half a second late).  The scene's text (Compare's
        titles) follows the same answer, so the panel and the scene never show two steps in
        one frame."""
        mode = mode_of(snap)
        return (mode != Mode.RUNNING.value or mode != self._text_mode
                or self.clock() - self._text_time >= 1.0 / TEXT_HZ)

    def sync(self, snap, *, force: bool = False, text: bool | None = None) -> None:
        """Bring every control in line with the snapshot.  While playing, only the Play /
        Pause button follows every frame; the rest (timeline, metrics, log) at TEXT_HZ
        (``text``: the caller's ``text_due`` of this frame; None: asked here)."""
        self.run.sync_buttons(snap)
        if self.now.legend_in_scene != self.view.scene_legend.enabled:
            # the scene took the legend over, or gave it back: the panel's follows now
            self.now.legend_in_scene = self.view.scene_legend.enabled
            force = True
        if not force and not (self.text_due(snap) if text is None else text):
            return
        self._text_time = self.clock()
        self._text_mode = mode_of(snap)
        self.run.sync(snap)
        self.edit.sync(snap)
        self.files.sync(snap)
        self.view_tab.sync(snap)
        self.now.sync(snap, self.lesson.active)
        self._sync_map(snap)
        self.status.content = self._status_text(snap)
        # Where the panel's legend and the transport end (as if the legend were shown):
        # the scene draws the legend, and the panel leaves it out, for a tab too short.
        legend = legend_bottom_px(self.status.content, 1 if snap.compare is None else 2,
                                  list(self.now.legend_texts), big=self.now.big)
        transport = self.view.panel_transport_px
        buttons = int(bool(self.btn_undo.visible)) + int(bool(self.btn_redo.visible))
        layout = (snap.compare is not None, self.lesson.active, buttons, self.now.big)
        if transport is None or layout != self._transport_layout or mode_of(snap) not in (
                Mode.RUNNING.value, Mode.PAUSED.value, Mode.FINISHED.value):
            # decided before a run plays, and kept while it plays, is paused and once it is
            # over, unless the panel's blocks change: the legend (and the camera framing
            # it) does not move during a run (the status's lines once paused moved a
            # 64 x 64 run's legend into the scene, and the grid with it, as the teacher
            # paused to explain)
            self._transport_layout = layout
            transport = transport_bottom_px(
                legend, narration_lines(snap.compare is not None, self.lesson.active,
                                        self.now.narration_shown, self.now.big),
                buttons, big=self.now.big)
        self.view.set_panel_legend_bottom(legend, transport)
        if self.now.legend_in_scene != self.view.scene_legend.enabled:
            self.now.legend_in_scene = self.view.scene_legend.enabled
            self.now.sync(snap, self.lesson.active)

    def _sync_map(self, snap) -> None:
        """Undo and Redo, the restored-session offer, the autosave's trouble, the about."""
        undo, redo = snap.undo_label, snap.redo_label
        # Shown only when there is something to undo or redo: the room is the demo's.
        self.btn_undo.disabled = undo is None
        self.btn_undo.visible = undo is not None
        self.btn_undo.label = f"Undo {undo}" if undo else "Undo"
        self.btn_redo.disabled = redo is None
        self.btn_redo.visible = redo is not None
        self.btn_redo.label = f"Redo {redo}" if redo else "Redo"
        at = snap.restored_at
        self.restored_md.visible = self.btn_fresh.visible = at is not None
        if at is not None:
            self.restored_md.content = (f"*Restored your last session (autosaved "
                                        f"{time.strftime('%H:%M', time.localtime(at))}).*")
        problem = snap.autosave_error
        if problem != self._problem:
            self._problem = problem
            self.problem_md.content = f"**⚠ {html.escape(problem)}**" if problem else ""
            self.problem_md.visible = bool(problem)
            for client in list(self.server.get_clients().values()):
                if problem:
                    self.notify(client, "Autosave failed", problem, color="red", error=False)
                else:
                    self.notify(client, "Autosave", "your edits are being saved again",
                                color="green", error=False)
        about = (snap.scenario_name, snap.description)
        if about != self._about:
            self._about = about
            self.about_md.content = (f"**{snap.scenario_name or 'untitled'}**  \n"
                                     f"{snap.description or '(no description)'}")

    def _status_text(self, snap) -> str:
        mode = mode_of(snap)
        start_xy = ", ".join(str(int(v)) for v in snap.cells[snap.start])
        regions = snap.regions
        side = (f"{snap.side}×{snap.side}×{snap.side} voxels" if getattr(snap, "dim", 2) == 3
                else f"{snap.side}×{snap.side}")
        grid = (f"mosaic of {len(regions)} regions, iterations "
                f"{', '.join(str(r.iteration) for r in regions)} (finest {snap.side}×{snap.side})"
                if regions else
                f"{snap.curve} iteration {snap.iteration} ({side})")
        edited = " (edited)" if snap.edited else ""
        text = (f"**{snap.scenario_name or 'untitled'}{edited}** · {grid} · {snap.strategy}"
                f" · start "
                f"{snap.start} ({start_xy})  \n"
                f"**{mode}** · step {snap.clock:,} / {snap.clock_total:,} · "
                f"{rate(snap.speed)}")
        cmp = snap.compare
        if cmp is not None:
            state = "finished" if cmp.finished and cmp.t == cmp.total else f"step {cmp.t:,}"
            grid_b = (f"the same regions, {cmp.crossing} crossing" if regions else
                      f"{cmp.curve} iteration {cmp.iteration} ({cmp.side}×{cmp.side}"
                      + (f"×{cmp.side} voxels)" if getattr(snap, "dim", 2) == 3 else ")"))
            text += f"  \n**compare** · B: {grid_b} · {cmp.strategy} · {state}"
        notice = self.view.notice
        return text + (f"  \n*{notice}*" if notice else "")

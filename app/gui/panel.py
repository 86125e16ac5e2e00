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
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..callbacks import GuardedCallbacks
from ..session import Mode, UserError
from .common import LOG_STYLE, NOTICE_STYLE, TabContext, mode_of
from .edit_tab import EditTab
from .experiments_tab import ExperimentsPanel, build_experiments_tab
from .files_tab import FilesTab
from .lesson_panel import LessonPanel
from .now_panel import NOW_STYLE, NowPanel
from .run_tab import RunTab
from .view_tab import ViewTab

if TYPE_CHECKING:
    from viser import (
        GuiButtonHandle,
        GuiHtmlHandle,
        GuiMarkdownHandle,
        GuiTabGroupHandle,
    )

    from ..scene import SceneView

PANEL_WIDTH_PX = 24 * 16  # viser's control_width="large" (24em of 16 px)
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

    def after_callback(self) -> None:
        self.request_redraw()

    def __init__(self, server, controller, view: SceneView, *,
                 request_redraw: Callable[[], None] = lambda: None) -> None:
        self.server = server
        self.controller = controller
        self.view = view
        self.request_redraw = request_redraw
        self.gui = server.gui
        self._text_time = 0.0
        self.clock = time.perf_counter  # "now" for the text throttle (a benchmark's clock)
        self._problem: str | None = None
        self._about: tuple | None = None
        GuardedCallbacks.__init__(self)
        self._build()

    # ---------------------------------------------------------------- layout
    def _build(self) -> None:
        gui = self.gui
        c = self.controller
        snap = c.snapshot()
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
        self.experiments = build_experiments_tab(self.server, tabs.add_tab("Experiments"),
                                                 get_map_info=self.controller.snapshot)
        self.tabs = tabs
        on = self.on
        on(self.btn_undo, "Undo", lambda e: self._history(e.client, c.undo, "Undo"), button=True)
        on(self.btn_redo, "Redo", lambda e: self._history(e.client, c.redo, "Redo"), button=True)
        on(self.btn_fresh, "Start afresh", lambda e: c.start_fresh(), button=True)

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
    def sync(self, snap, *, force: bool = False) -> None:
        """Bring every control in line with the snapshot.  While playing, only the Play /
        Pause button follows every frame; the rest (timeline, metrics, log) at TEXT_HZ."""
        running = mode_of(snap) == Mode.RUNNING.value
        self.run.sync_buttons(snap)
        now = self.clock()
        if not force and running and now - self._text_time < 1.0 / TEXT_HZ:
            return
        self._text_time = now
        self.run.sync(snap)
        self.edit.sync(snap)
        self.files.sync(snap)
        self.view_tab.sync(snap)
        self.now.sync(snap, self.lesson.active)
        self._sync_map(snap)
        self.status.content = self._status_text(snap)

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
                f"{snap.speed:g} steps/s")
        cmp = snap.compare
        if cmp is not None:
            state = "finished" if cmp.finished and cmp.t == cmp.total else f"step {cmp.t:,}"
            grid_b = (f"the same regions, {cmp.crossing} crossing" if regions else
                      f"{cmp.curve} iteration {cmp.iteration} ({cmp.side}×{cmp.side})")
            text += f"  \n**compare** · B: {grid_b} · {cmp.strategy} · {state}"
        notice = self.view.notice
        return text + (f"  \n*{notice}*" if notice else "")

"""The Run tab's guided lesson ("Lesson: Example 1"): the run's decisions one at a time,
with Next and Back, the viewer's cursor on each decision and the cells its text names
outlined.  The texts come from ``app.session.lesson``, off the run's own events."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..scene.geometry import WORLD, Z_MARK, square
from ..scene.palette import ROUTE_RGB, SENSING_RGB
from ..session import UserError
from ..session.lesson import LessonStep, lesson_steps
from ..session.timeline import Run
from .common import TabContext

if TYPE_CHECKING:
    from viser import GuiButtonHandle, GuiMarkdownHandle

LESSON_SCENARIO = "example1"
MAX_CELLS = 128 * 128  # a lesson plans the whole run up front: small maps only
Z_LESSON = (Z_MARK + 0.002) * WORLD


class LessonPanel:
    """Start, Next, Back and End of the lesson, its text panel and its outlines."""

    btn_start: GuiButtonHandle
    btn_next: GuiButtonHandle
    btn_back: GuiButtonHandle
    btn_end: GuiButtonHandle
    text_md: GuiMarkdownHandle

    def __init__(self, ctx: TabContext) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self.steps: list[LessonStep] = []
        self.index = 0
        self._run: Run | None = None  # the run the lesson tells; another one ends it
        self._nodes: list = []
        # Built at the top of the panel (issue 22: the lesson's text and its Next are in
        # view beside the grid, in every tab); the start button goes in the Run tab
        # (``add_start``).
        gui = ctx.gui
        self.btn_next = gui.add_button("Next", visible=False, hint="The next decision")
        self.btn_back = gui.add_button("Back", visible=False, hint="The previous decision")
        self.text_md = gui.add_markdown("", visible=False)
        self.btn_end = gui.add_button("End lesson", visible=False)
        on = ctx.on
        on(self.btn_next, "Lesson", lambda e: self.go(self.index + 1), button=True)
        on(self.btn_back, "Lesson", lambda e: self.go(self.index - 1), button=True)
        on(self.btn_end, "Lesson", lambda e: self.end(), button=True)

    def add_start(self, gui) -> None:
        """The lesson's start button, where the caller's context puts it (the Run tab)."""
        self.btn_start = gui.add_button(
            "Lesson: Example 1", hint="Step through the paper's Example 1 one decision at a "
            "time (on the map shown, when it is Example 1 or an edit of it)")
        self.ctx.on(self.btn_start, "Lesson", lambda e: self.start(), button=True)

    @property
    def active(self) -> bool:
        return bool(self.steps)

    def start(self) -> None:
        """Example 1 (kept as edited, when the map shown is it), the paper's rule, one
        agent; the whole run planned, then its first step."""
        c = self.controller
        snap = c.snapshot()
        self.ctx.stop_run()
        if snap.static_name != LESSON_SCENARIO:
            c.load_static(LESSON_SCENARIO)
        if c.agents != 1:
            c.set_agents(1)
        if c.strategy != "paper":
            c.set_strategy("paper")
        c.set_compare(None, None)
        snap = c.snapshot()
        if getattr(snap, "dim", 2) == 3 or snap.dynamic or snap.regions:
            raise UserError("lesson: it tells a one-agent run on a static 2D lattice")
        if len(snap.cells) > MAX_CELLS:
            raise UserError(f"lesson: {len(snap.cells):,} cells are too many for a lesson "
                            f"(up to {MAX_CELLS:,})")
        c.reset()
        while not c.snapshot().finished:
            c.step(1 << 16)
        with c.lock:
            run = c.run
            if not isinstance(run, Run):
                raise UserError("lesson: it tells a one-agent run on a static map")
            lg = run.planner.log
            kind, cell, src, tgt = (a.copy() for a in (lg.kind, lg.cell, lg.source, lg.target))
            graph, start = run.layout.graph, run.start
            name = c.maps.name
        self.steps = lesson_steps(kind, cell, src, tgt, graph, start, name=_short(name))
        self._run = run
        for h in (self.btn_back, self.btn_next, self.btn_end, self.text_md):
            h.visible = True
        self.go(0)

    def go(self, i: int) -> None:
        """Show step i: the cursor at its event count, its text and its outlines."""
        if not self.steps:
            raise UserError("lesson: press Lesson: Example 1 first")
        if self.controller.run is not self._run:
            self.end()
            raise UserError("lesson: the run changed (a load, an edit or a reset); "
                            "press Lesson: Example 1 to begin again")
        i = max(0, min(int(i), len(self.steps) - 1))
        self.index = i
        step = self.steps[i]
        self.controller.scrub(step.t)
        self.text_md.content = f"**{step.title}**\n\n{step.text}"
        self.btn_back.disabled = i == 0
        self.btn_next.disabled = i == len(self.steps) - 1
        self._outline(step)

    def end(self) -> None:
        self.steps = []
        self._run = None
        self._clear()
        for h in (self.btn_back, self.btn_next, self.btn_end, self.text_md):
            h.visible = False

    def sync(self, snap) -> None:
        """A lesson whose run was replaced (a load, an edit, a reset) ends quietly."""
        if self.steps and self.controller.run is not self._run:
            self.end()

    # ---------------------------------------------------------------- outlines
    def _clear(self) -> None:
        for h in self._nodes:
            h.remove()
        self._nodes = []

    def _outline(self, step: LessonStep) -> None:
        """p in the route's orange, the cell it is sensed from in the sensing teal, the
        route's other cells thinly: the cells the text names (V and A(V, G) - O are the
        viewer's own colours)."""
        self._clear()
        snap = self.controller.snapshot()
        side = snap.side
        cs = WORLD / side
        scene = self.ctx.server.scene
        roles = [("route", ROUTE_RGB, 2.0, 0.30), ("sensed_from", SENSING_RGB, 5.0, 0.06),
                 ("target", ROUTE_RGB, 6.0, 0.02)]
        for role, rgb, width, inset in roles:
            cells = step.highlight.get(role, ())
            if role == "route":
                cells = tuple(v for v in cells[1:-1])  # c and p have their own marks
            if not cells:
                continue
            segs = []
            for v in cells:
                x, y = (int(a) for a in snap.cells[v][:2])
                d = inset * cs
                segs.append(square(x * cs + d, y * cs + d, (x + 1) * cs - d, (y + 1) * cs - d,
                                   Z_LESSON))
            pts = np.concatenate(segs).astype(np.float32)
            colours = np.broadcast_to(np.array(rgb, np.uint8), (*pts.shape[:2], 3))
            self._nodes.append(scene.add_line_segments(
                f"/lesson/{role}", pts, np.ascontiguousarray(colours), thickness=width,
                thickness_units="screen"))


def _short(name: str) -> str:
    """"Example 1: normal obstacles" -> "Example 1" for the lesson's title."""
    return name.split(":")[0] if name else "the map shown"

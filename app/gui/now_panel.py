"""The top of the panel (issue 22 §2): what a class must see beside the grid without
scrolling, in every tab: the key metrics (step, moves, revisits, coverage), the narration
(the event log's newest line in the paper's words; the lesson's own text while a lesson
runs, shown just above) and a legend of only what the scene draws now.

One html element, rewritten only when its text changes (at the panel's text rate while
playing), so it costs one small message a refresh."""

from __future__ import annotations

import html
from typing import TYPE_CHECKING

from ..scene.legend import entries, legend_html
from .run_tab import log_numbering  # each run names cells in its own numbering

if TYPE_CHECKING:
    from viser import GuiHtmlHandle

# Rides once with the title (see Panel._build): the block's layout, and presentation mode's
# larger type (the class "sfc-big" on the block's root).
NOW_STYLE = (
    "<style>.sfc-now{padding:0 6px 2px 6px}"
    ".sfc-metrics{display:grid;grid-template-columns:repeat(4,1fr);gap:4px;margin:2px 0 4px}"
    ".sfc-metrics div{background:#f1f3f5;border-radius:4px;padding:2px 4px;"
    "text-align:center;line-height:1.15}"
    ".sfc-metrics b{display:block;font-size:15px;font-variant-numeric:tabular-nums}"
    ".sfc-metrics span{display:block;font-size:10px;color:#555}"
    ".sfc-narration{font-size:12px;line-height:1.35;background:#fff8e1;border-left:3px solid"
    " #f77f00;padding:3px 6px;margin:2px 0 4px;border-radius:2px}"
    ".sfc-narration i{color:#666}"
    ".sfc-legend{display:grid;grid-template-columns:1fr 1fr;column-gap:8px;row-gap:1px;"
    "font-size:11px;line-height:1.25}"
    ".sfc-legend-row{display:flex;align-items:center;gap:4px}"
    ".sfc-legend-row .sws{display:inline-flex;flex:none;gap:1px;align-items:center}"
    ".sfc-legend .sw{display:inline-block;border:1px solid #777;border-radius:2px;"
    "box-sizing:border-box}"
    # A colour map's scale (the visit counts): each swatch with its number under it.
    ".sfc-step{display:inline-flex;flex-direction:column;align-items:center;gap:0}"
    ".sfc-step i{font-style:normal;font-size:9px;line-height:1;color:#333}"
    ".sfc-busy{font-size:12px;font-weight:600;color:#8a4b00;background:#fff3cd;"
    "border:1px solid #f0c36d;border-radius:4px;padding:3px 6px;margin:2px 6px}"
    # A slider's number box (viser: an inline 3rem) holds 7 digits: the timeline's step
    # 1694204 of a 1024 x 1024 run, not "169420".
    ".mantine-NumberInput-root[style*='width: 3rem']{width:4.6rem!important}"
    # Presentation mode: larger type, black on white, heavier borders.
    ".sfc-big .sfc-metrics div{background:#fff;border:2px solid #000}"
    ".sfc-big .sfc-metrics b{font-size:24px;color:#000}"
    ".sfc-big .sfc-metrics span{font-size:13px;color:#000;font-weight:600}"
    ".sfc-big .sfc-narration{font-size:16px;color:#000;background:#fff;"
    "border-left:5px solid #000}"
    ".sfc-big .sfc-legend{font-size:14px;color:#000;grid-template-columns:1fr}"
    ".sfc-big .sfc-legend .sw{border:2px solid #000}</style>")


def metrics_html(snap) -> str:
    """Step, moves, revisits and coverage, as four big numbers (A's; B's below them with
    compare on)."""

    def row(m, step: str, who: str = "") -> str:
        m = m or {}

        def g(key: str, fmt: str = "{:,}") -> str:
            v = m.get(key)
            return "–" if v is None else fmt.format(v)

        cov = g("coverage", "{:.1f}")
        cells = [(step, "step"), (g("moves"), "moves"), (g("revisits"), "revisits"),
                 (f"{cov} %" if cov != "–" else cov, "coverage")]
        return (f'<div class="sfc-metrics"{who}>' + "".join(
            f"<div><span>{html.escape(k)}</span><b>{html.escape(v)}</b></div>"
            for v, k in cells) + "</div>")

    # A's own step, min(clock, A's total), as its moves and coverage are (and its title
    # in the scene): not the shared clock, which runs on while B is still going.
    out = row(snap.metrics, f"{int(snap.t):,}", ' data-run="A"')
    cmp = snap.compare
    if cmp is not None:
        out = (out.replace("<span>step</span>", "<span>step (A)</span>")
               + row(cmp.metrics, f"{int(cmp.t):,}", ' data-run="B"').replace(
                   "<span>step</span>", "<span>step (B)</span>"))
    return out


def narration_text(snap) -> str:
    """The newest event in the paper's words; before the first, what the run will do."""
    log = list(snap.log)
    if not log:
        if int(snap.t) == 0:
            return (f"The agent stands on the start, waypoint {int(snap.start)}, and knows "
                    "nothing of the map. At each decision it picks the target p = min(A(V, G) "
                    "− O), the lowest-numbered frontier cell, walks through visited cells "
                    "to the cell before p and senses p. Press Step or Play.")
        return "(no event log for this run)"
    line = log[-1]
    if snap.compare is not None and snap.compare.log:
        a, b = log_numbering(snap)
        return f"A ({a}): {line}\nB ({b}): {snap.compare.log[-1]}"
    return line


class NowPanel:
    """The metrics and the legend of what is drawn (``html``), and below them (after the
    lesson's controls, built by the caller in between) the narration (``narration``),
    hidden while a lesson tells the step in its own words."""

    html: GuiHtmlHandle
    narration: GuiHtmlHandle

    def __init__(self, gui, view) -> None:
        self.view = view
        self.big = False
        self.html = gui.add_html("")
        self._shown: tuple[str, str] | None = None
        self.legend_roles: tuple[str, ...] = ()
        self.legend_texts: tuple[str, ...] = ()
        # The scene draws the legend beside the grid (``SceneView.legend_wanted``): the
        # panel leaves its own out, so the transport below moves up into view.
        self.legend_in_scene = False
        self.narration_shown = ""  # the narration's plain text now ("" with a lesson's)

    def add_narration(self, gui) -> None:
        self.narration = gui.add_html("")

    def render(self, snap, lesson_active: bool) -> tuple[str, str]:
        items = entries(snap, self.view)
        self.legend_roles = tuple(e.role for e in items)
        self.legend_texts = tuple(e.text for e in items)
        cls = "sfc-now sfc-big" if self.big else "sfc-now"
        top = (f'<div class="{cls}">' + metrics_html(snap)
               + ("" if self.legend_in_scene else legend_html(items, size=18 if self.big
                                                              else 12)) + "</div>")
        if lesson_active:  # the lesson's text is shown just above, in its own words
            self.narration_shown = ""
            return top, ""
        self.narration_shown = narration_text(snap)
        text = html.escape(self.narration_shown).replace("\n", "<br>")
        return top, (f'<div class="{cls}"><div class="sfc-narration" data-t="{int(snap.t)}">'
                     f"{text}</div></div>")

    def sync(self, snap, lesson_active: bool) -> None:
        top, narration = self.render(snap, lesson_active)
        old = self._shown or ("", None)
        if top != old[0]:
            self.html.content = top
        if narration != old[1]:
            self.narration.content = narration
            self.narration.visible = bool(narration)
        self._shown = (top, narration)

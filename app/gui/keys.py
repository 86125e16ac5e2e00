"""Keyboard control of the run and its compact toolbar (the Run tab).

viser (1.1.1) sends no key events to Python, and has no plugin API for client code.  What
it does have is ``gui.add_html``, which the client renders with React's
``dangerouslySetInnerHTML``: a ``<script>`` element inserted that way never runs, but an
inline event handler does, so a one-pixel ``<img src="data:,">`` whose ``onerror`` installs
one ``keydown`` listener is a small client-side addition without a fork.  The listener
only clicks the toolbar's own buttons (found by their labels), so every key goes through
viser's ordinary GUI messages and the panel's guarded callbacks, over the same websocket
(and the same origin check, ``app.origin``); it loads nothing and calls nowhere.  Without
JavaScript the toolbar's buttons do the same.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

from ..session import Mode, UserError
from .common import TabContext, mode_of

if TYPE_CHECKING:
    from viser import GuiButtonGroupHandle, GuiHtmlHandle

# Toolbar labels (unique on the page: the key listener finds the buttons by them), in
# glyphs that plain fonts have (headless Chromium drew the media-control ones as boxes).
START, BACK, PLAY, STEP, END, RESET = "|◀", "◀", "▶ ‖", "▶", "▶|", "⟲"
TOOLBAR = (START, BACK, PLAY, STEP, END, RESET)
# Speed presets, keys 1-9, each labelled with its rate in steps per second (unique button
# labels: the key listener finds the buttons by them).
SPEEDS = (1, 2, 5, 10, 20, 50, 100, 1000, 10000)


def rate_label(speed: float) -> str:
    """"5/s", "1k/s", "10k/s": a preset's label, its rate in steps per second."""
    v = int(speed)
    return f"{v // 1000}k/s" if v >= 1000 and v % 1000 == 0 else f"{v}/s"


PRESETS = tuple(rate_label(s) for s in SPEEDS)
KEYS = {" ": PLAY, "ArrowRight": STEP, "ArrowLeft": BACK, "Home": START, "End": END,
        "r": RESET, "R": RESET, **{str(i): PRESETS[i - 1] for i in range(1, 10)}}

KEY_HELP = (
    "**Keys:** space play/pause · → ← one step · Home / End start / end · R reset · "
    "1–9 speed (" + ", ".join(f"{i} = {s:,}" for i, s in enumerate(SPEEDS, 1)) + " steps/s)")

# Installed once per page (``window.__sfcKeys``): the panel may render the element again.
# Keys typed into a text field, or with Ctrl, Alt or Meta (Ctrl+R reloads), are left alone;
# a handled key's default (space pressing a focused button, arrows rotating viser's camera)
# is prevented and it goes no further.
_SCRIPT = """
if(!window.__sfcKeys){window.__sfcKeys=true;var m=%s;
var form=function(e){var t=e&&e.tagName;return t==='INPUT'||t==='TEXTAREA'||t==='SELECT'||
(e&&e.isContentEditable);};
var h=function(ev){if(ev.ctrlKey||ev.altKey||ev.metaKey||form(ev.target)||
form(document.activeElement))return;var want=m[ev.key];if(!want)return;
ev.preventDefault();ev.stopImmediatePropagation();if(ev.type!=='keydown')return;
var bs=document.querySelectorAll('button');for(var i=0;i<bs.length;i++){
if(bs[i].textContent.trim()===want&&!bs[i].disabled){bs[i].click();return;}}};
window.addEventListener('keydown',h,true);window.addEventListener('keyup',h,true);}
"""


def key_html() -> str:
    """The invisible element whose ``onerror`` installs the key listener."""
    script = (_SCRIPT % json.dumps(KEYS)).replace("\n", "")
    attr = script.replace("&", "&amp;").replace('"', "&quot;")
    return f'<img src="data:," alt="" style="display:none" onerror="{attr}">'


class KeyToolbar:
    """The toolbar (start, back, play/pause, step, end, reset), the speed presets
    (``add_presets``), the key help and the key listener (``add_help``); the caller places
    the speed box and the timeline between them."""

    toolbar: GuiButtonGroupHandle
    presets: GuiButtonGroupHandle
    help_md: GuiHtmlHandle

    def __init__(self, ctx: TabContext, run_to_end, play_pause, reset) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self._run_to_end = run_to_end
        self._play_pause = play_pause
        self._reset = reset
        gui = ctx.gui
        self.toolbar = gui.add_button_group(
            "Steps", TOOLBAR, hint="Start, one step back, play/pause, one step, end, reset "
            "(keys Home, ←, space, →, End, R)")
        ctx.on(self.toolbar, "Keys", lambda e: self.press(e.target.value, e.client),
               button=True)

    def add_presets(self, gui) -> None:
        self.presets = gui.add_button_group("Presets", PRESETS, hint="Steps per second; "
                                            "keys 1–9 choose them in this order")
        self.ctx.on(self.presets, "Speed", lambda e: self.preset(e.target.value), button=True)

    def add_help(self, gui) -> None:
        self.help_md = gui.add_html(
            '<div class="sfc-keys" style="font-size:11px;padding:0 8px;color:#555">'
            + _md_to_html(KEY_HELP) + "</div>" + key_html())

    def press(self, label: str, client=None) -> None:
        """One toolbar button (or its key)."""
        c = self.controller
        snap = c.snapshot()
        if label == PLAY:
            self._play_pause()
        elif label == STEP:
            if mode_of(snap) != Mode.FINISHED.value:  # at the end there is nothing to step
                c.step(1)
        elif label == BACK:
            if snap.clock > 0:
                c.scrub(snap.clock - 1)
        elif label == START:
            c.scrub(0)
        elif label == END:
            if snap.finished:
                c.scrub(snap.clock_total)
            else:
                self._run_to_end(client)  # the end is not planned yet: plan it
        elif label == RESET:
            self._reset()
        else:
            raise UserError(f"keys: {label!r} is no toolbar button")

    def preset(self, label: str) -> None:
        if label not in PRESETS:
            raise UserError(f"speed: {label!r} is no preset")
        self.controller.set_speed(float(SPEEDS[PRESETS.index(label)]))


def _md_to_html(text: str) -> str:
    """The key help's bold words, for an html element (markdown is not parsed there)."""
    parts = text.split("**")
    return "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))

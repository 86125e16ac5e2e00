"""The Run tab's lesson, the key toolbar and the Files tab's Record button, driven through
the panel (no browser): the lesson's cursor and outlines follow its steps, the toolbar's
buttons move the run, and a recording arrives as a GIF while the server stays free."""

from __future__ import annotations

import io

import numpy as np
import pytest

from app.gui.keys import BACK, END, KEYS, PLAY, PRESETS, RESET, SPEEDS, START, STEP, key_html
from app.scene.geometry import WORLD

pytest.importorskip("PIL")
from PIL import Image  # noqa: E402


def test_lesson_steps_move_the_cursor_and_outline_the_named_cells(app):
    les = app.panel.run.lesson
    c = app.controller
    c.load_static("annulus")  # the lesson loads Example 1 when another map is shown
    les.start()
    app.refresh()
    snap = c.snapshot()
    assert snap.static_name == "example1" and snap.finished
    assert les.text_md.visible and "Lesson: Example 1" in les.text_md.content
    les.go(1)
    assert "V = {0}" in les.text_md.content and c.snapshot().clock == 0
    les.go(4)  # decision 23: from 20, 23 is blocked
    snap = c.snapshot()
    assert "p = 23**" in les.text_md.content
    assert snap.current == 20 and snap.target == 23
    target = next(h for h in les._nodes if h.name == "/lesson/target")
    pts = np.asarray(target.points)
    cs = WORLD / snap.side
    x, y = snap.cells[23]
    np.testing.assert_allclose(pts[..., :2].mean(axis=(0, 1)), ((x + .5) * cs, (y + .5) * cs),
                               atol=1e-5)
    les.go(-5)  # clamped to the first step
    assert les.index == 0 and les.btn_back.disabled
    les.go(10**6)
    assert les.index == len(les.steps) - 1 and les.btn_next.disabled
    assert les.text_md.content.startswith("**The end**")


def test_an_edited_example1_keeps_its_edit_in_the_lesson(app):
    c = app.controller
    c.load_static("example1")
    x, y = c.snapshot().cells[5]
    c.toggle_cell(int(x), int(y))  # block waypoint 5
    les = app.panel.run.lesson
    les.start()
    assert c.snapshot().edited
    text = "\n".join(s.text for s in les.steps)
    assert "from 4, 5 is **blocked**" in text


def test_a_reset_ends_the_lesson(app):
    les = app.panel.run.lesson
    les.start()
    app.panel.run.keys.press(RESET)
    app.refresh()
    assert not les.active and not les.text_md.visible and les._nodes == []


def test_toolbar_buttons_step_the_run(app):
    c = app.controller
    keys = app.panel.run.keys
    keys.press(STEP)
    keys.press(STEP)
    assert c.snapshot().clock == 2
    keys.press(BACK)
    assert c.snapshot().clock == 1
    keys.press(START)
    assert c.snapshot().clock == 0
    keys.press(PLAY)
    assert c.snapshot().mode.value == "running"
    keys.press(PLAY)
    assert c.snapshot().mode.value != "running"
    for label, speed in zip(PRESETS, SPEEDS):
        keys.preset(label)
        assert c.snapshot().speed == speed
    keys.press(END)  # not planned yet: a run to end in the background
    app.panel.run._run_thread.join(30)
    snap = c.snapshot()
    assert snap.finished and snap.clock == snap.clock_total
    keys.press(START)
    keys.press(END)  # planned: straight to the end
    assert c.snapshot().clock == snap.clock_total


def test_every_key_names_a_toolbar_button_and_the_listener_is_inert_html():
    labels = {START, BACK, PLAY, STEP, END, RESET, *PRESETS}
    assert set(KEYS.values()) <= labels
    assert {k for k in KEYS} >= {" ", "ArrowRight", "ArrowLeft", "Home", "End", "r",
                                 *"123456789"}
    html = key_html()
    assert html.startswith('<img src="data:,"') and "<script" not in html
    assert "http" not in html and "WebSocket" not in html  # it only clicks buttons


def test_record_button_sends_a_gif_of_the_whole_run(app):
    c = app.controller
    c.step(5)  # the recording plans the rest on a copy; the live run stays at 5
    rec = app.panel.files.recorder
    rec.record(None)
    assert rec.btn.disabled
    rec.thread.join(60)
    assert c.snapshot().clock == 5 and not c.snapshot().finished
    im = Image.open(io.BytesIO(rec.last))
    assert im.format == "GIF" and im.n_frames == 67  # 66 events: t = 0..66
    assert not rec.btn.disabled

"""The pictures the README and the docs show, taken in real Chromium at 1280 x 800 (a
class's projector), each after checking that the page shows what its caption says.

``make screenshots`` writes them into docs/screenshots (``SFC_DOCS_SHOTS=1``); ``make test``
runs the same checks and writes them to a temporary folder."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytestmark = [pytest.mark.browser, pytest.mark.screenshots]


def test_viewer_mid_run(class_page, docs_shot):
    page = class_page
    page.load_example1("Run")
    before = page.canvas_pixels()
    step = page.page.get_by_role("button", name="Step", exact=True)
    for _ in range(24):  # through the first detection (22, from 21) and on
        step.click()
    page.wait_server(lambda s: s.t == 24, what="24 steps")
    # the canvas shows the steps (visited shading, the path), not the opening frame
    page.wait_pixels_change(before, min_changed=2000)
    page.wait_frames(3)
    docs_shot(page.page, "viewer")


def test_lesson_third_decision(class_page, docs_shot):
    page = class_page
    page.load_example1("Run")
    pg = page.page
    pg.get_by_role("button", name="Lesson: Example 1").click()
    page.wait_text("Lesson: Example 1")
    nxt = pg.get_by_role("button", name="Next", exact=True)
    for _ in range(3):
        nxt.click()
    page.wait_text("Decisions 3–22 of 59", "p = 22", "from 21, 22 is blocked")
    page.wait_server(lambda s: s.clock == 21, what="the lesson's cursor at 21")
    page.wait_frames(3)
    docs_shot(pg, "lesson")
    pg.get_by_role("button", name="End lesson").click()
    page.wait_server(lambda s: not page.app.panel.run.lesson.active, what="lesson ended")


def test_a_map_drawn_by_hand(class_page, docs_shot):
    page = class_page
    page.load_example1("Edit")
    blocked0 = np.asarray(page.snapshot().blocked, bool).copy()
    cells = [(3, 1), (3, 2), (3, 3), (4, 3), (5, 3)]
    for x, y in cells:
        page.page.mouse.click(*page.cell_xy(x, y))
        time.sleep(0.3)  # a click is a click, not a double click
    snap = page.wait_server(
        lambda s: int(np.asarray(s.blocked, bool).sum()) == int(blocked0.sum()) + len(cells),
        what="five cells blocked by clicks")
    order = {tuple(map(int, c)): i for i, c in enumerate(np.asarray(snap.cells))}
    assert all(bool(np.asarray(snap.blocked)[order[c]]) for c in cells)
    page.wait_frames(3)
    docs_shot(page.page, "edit")

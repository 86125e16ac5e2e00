"""Tight spaces in real headless Chromium: on tight_space.json the Edit tab's Refine button
shows the table of iteration against sealed area, moves and coverage, and the viewer moves to
iteration 4, where the sealed pocket opens; the sensing disc then shows around the agent."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from app.scene.palette import SENSING_RGB

pytestmark = pytest.mark.browser


def _wait_body(page, pattern: str, timeout: float = 30.0) -> str:
    deadline = time.time() + timeout
    body = ""
    while time.time() < deadline:
        body = page.page.inner_text("body")
        if re.search(pattern, body):
            return body
        time.sleep(0.2)
    raise AssertionError(f"the panel never showed {pattern!r}; it shows:\n{body[-3000:]}")


def test_refine_button_opens_the_tight_space(page, shots_dir):
    c = page.app.controller
    c.load_static("tight_space")
    page.wait_server(lambda s: s.iteration == 3 and s.t == 0 and s.scenario_name.startswith(
        "Tight space"), what="tight_space loaded")
    page.page.get_by_role("tab", name="Edit").click()
    button = page.page.get_by_role("button", name="Refine", exact=True)
    button.scroll_into_view_if_needed()
    button.click()
    page.wait_server(lambda s: s.iteration == 4, what="the viewer at iteration 4")

    body = _wait_body(page, r"iteration\s+sealed area\s+moves\s+coverage")
    assert re.search(r"3\s+14\.06 %\s+57\s+100\.0 %", body)
    assert re.search(r"4\s+0 %\s+273\s+100\.0 %", body)
    assert re.search(r"5\s+0 %\s+1,041\s+100\.0 %", body)
    assert "minimum at iteration 4" in body
    _wait_body(page, r"hilbert iteration 4 \(16×16\)")  # the status line

    # The sensing disc around the agent, in its own colour on the canvas.
    page.page.get_by_label("Show sensing disc").check()
    deadline = time.time() + 30
    img = page.canvas_pixels()
    def near(im):
        return int((np.abs(im - np.array(SENSING_RGB, np.int16)).sum(axis=2) < 60).sum())

    while near(img) < 100 and time.time() < deadline:
        time.sleep(0.25)
        img = page.canvas_pixels()
    page.page.screenshot(path=str(shots_dir / "20_refine.png"))
    assert near(img) >= 100, "the sensing disc is not on the canvas"
    assert page.app.view.sensing_disc is not None and page.app.view.sensing_disc.visible

"""Issue 12 in real headless Chromium: door.json loaded from the Files tab, Run to end, then
the timeline scrubbed back before t = 40 shows the door's cells blocked (the span's brown,
drawn over the detections), and after 40 it does not: the obstacles drawn are those at the
cursor's time."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from app.scene.palette import SPAN_RGB

pytestmark = pytest.mark.browser

DOOR = [(4, 4), (5, 4)]


def _choose(page, label: str, option: str) -> None:
    page.page.get_by_label(label, exact=True).click()
    page.page.get_by_role("option", name=option, exact=True).click()


def _door_colours(page) -> list[np.ndarray]:
    """The canvas' colour inside each door cell, a third of a cell off its centre (the curve
    and the path run through the centres): a 3 x 3 patch's median."""
    img = page.canvas_pixels()
    box = page.canvas_box()
    out = []
    for x, y in DOOR:
        px, py = page.cell_xy(x, y)
        qx, qy = page.cell_xy(x + 1, y + 1)
        px, py = px + (qx - px) / 3, py + (qy - py) / 3
        u, v = int(round(px - box["x"])), int(round(py - box["y"]))
        out.append(np.median(img[v - 1: v + 2, u - 1: u + 2].reshape(-1, 3), axis=0))
    return out


def _is_span(rgb: np.ndarray) -> bool:
    return float(np.abs(rgb - np.array(SPAN_RGB)).sum()) < 40


def _wait_door(page, shut: bool, timeout: float = 30.0) -> list[np.ndarray]:
    deadline = time.time() + timeout
    while True:
        colours = _door_colours(page)
        if all(_is_span(c) == shut for c in colours):
            return colours
        if time.time() > deadline:
            page.page.screenshot(path="/tmp/sfc-viewer-shots/door_failed.png")
            raise AssertionError(f"the door cells are drawn {colours}, "
                                 f"{'not' if shut else 'still'} the span's {SPAN_RGB}")
        time.sleep(0.25)


def _scrub(page, t: int) -> None:
    box = page.slider_number_box("Timeline")
    # The box shows the server's cursor first: an update of it still on its way (Run to
    # end's last frame) wrote over the typed number before Enter in the CI of 68f02e0.
    now = f"{page.snapshot().t}"
    deadline = time.time() + 30
    while box.input_value().replace(",", "") != now:
        assert time.time() < deadline, f"the Timeline box never showed {now}"
        time.sleep(0.1)
    box.fill(str(t))
    box.press("Enter")
    page.wait_server(lambda s: s.t == t, what=f"the cursor at {t}")


def test_the_door_is_drawn_shut_before_40_and_open_after(page, shots_dir):
    page.page.get_by_role("tab", name="Files").click()
    _choose(page, "Scenario", "door")
    page.wait_server(lambda s: s.static_name == "door" and s.dynamic, what="door.json loaded")
    page.page.get_by_role("tab", name="Run").click()
    page.page.get_by_role("button", name="Run to end").click()
    snap = page.wait_server(lambda s: s.mode.value == "finished", what="the run to finish")
    assert snap.total > 45 and snap.metrics["coverage"] == 100.0

    _scrub(page, 30)
    _wait_door(page, shut=True)
    page.page.screenshot(path=str(shots_dir / "30_door_shut.png"))
    _scrub(page, 45)
    _wait_door(page, shut=False)
    page.page.screenshot(path=str(shots_dir / "31_door_open.png"))
    _scrub(page, 39)  # and back: shut again at the last step before it opens
    _wait_door(page, shut=True)
    assert all(u.startswith("http://127.0.0.1") or u.startswith("ws://127.0.0.1")
               or u.startswith("data:") or u.startswith("blob:") for u in page.requests)


def test_the_page_says_when_the_agent_can_never_move_again(page, shots_dir):
    """A dead end at (1, 0) and a mover that takes the exit behind the agent and wants in:
    Run to end stops there, and the event log on the page says why."""
    spec = {"name": "dead end", "curve": "hilbert", "iteration": 3, "start": 0, "retry": 8,
            "obstacles": {"cells": [[2, 0], [1, 1]]},
            "dynamic": [{"mover": [[0, 1], [0, 0], [1, 0]], "loop": False}]}
    page.app.controller.load_upload("dead_end.json", json.dumps(spec).encode())
    page.wait_server(lambda s: s.dynamic and s.t == 0, what="dead_end.json loaded")
    page.page.get_by_role("tab", name="Run").click()
    page.page.get_by_role("button", name="Run to end").click()
    snap = page.wait_server(lambda s: s.mode.value == "finished", what="the run to finish")
    assert snap.total < 20
    page.page.wait_for_function("(t) => document.body.innerText.includes(t)",
                                arg="it can never move again; finished", timeout=30_000)
    page.page.screenshot(path=str(shots_dir / "32_standoff.png"))

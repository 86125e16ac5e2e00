"""Several agents in real headless Chromium (issue 11): Agents set to 4 in the Run tab,
Step, Stop agent while paused, Run to end; the page shows four agent markers in four
colours and four per-agent rows, the stopped agent's row saying so."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from app.scene.palette import AGENT_COLOURS

pytestmark = pytest.mark.browser


def _colour_pixels(img: np.ndarray, rgb) -> int:
    return int((np.abs(img - np.array(rgb, np.int16)).sum(axis=2) < 40).sum())


def _choose(page, label: str, option: str) -> None:
    page.page.get_by_label(label, exact=True).click()
    page.page.get_by_role("option", name=option, exact=True).click()


def _rows(page, selector: str) -> int:
    return int(page.page.evaluate(f"() => document.querySelectorAll('{selector}').length"))


def _wait_rows(page, selector: str, n: int, timeout: float = 30.0) -> None:
    deadline = time.time() + timeout
    while _rows(page, selector) != n:
        if time.time() > deadline:
            raise AssertionError(f"the page shows {_rows(page, selector)} of {selector}, "
                                 f"not {n}")
        time.sleep(0.2)


def test_four_agents_stop_one_while_paused(page, shots_dir):
    c = page.app.controller
    page.load_example1("Run")
    box = page.page.get_by_label("Agents", exact=True)
    box.fill("4")
    box.press("Enter")
    page.wait_server(lambda s: s.k == 4 and len(s.agents) == 4, what="4 agents")
    for _ in range(3):
        page.page.get_by_role("button", name="Step", exact=True).click()
    page.wait_server(lambda s: s.t == 3, what="three clock steps")
    _wait_rows(page, "tr[data-agent]", 4)

    _choose(page, "Stop which agent", "agent 2")
    page.page.get_by_role("button", name="Stop agent").click()
    page.wait_server(lambda s: s.agents[2].status == "failed", what="agent 2 stopped")
    _wait_rows(page, 'tr[data-agent="2"][data-status="failed"]', 1)
    assert "stopped at 3" in page.page.inner_text("body")

    page.page.get_by_role("button", name="Run to end").click()
    snap = page.wait_server(lambda s: s.mode.value == "finished", what="the run to finish")
    assert snap.metrics["coverage"] == 100.0
    assert c.run.planner.failed_at[2] == 3

    # Four markers, one node each, drawn in four colours; four rows in the metrics.
    page.page.wait_for_function(
        "() => [0, 1, 2, 3].every(i => window.__viserMutable.nodeRefFromName"
        "['/marks/agents/' + i])")
    _wait_rows(page, "tr[data-agent]", 4)
    deadline = time.time() + 30
    counts: list[int] = []
    while time.time() < deadline:
        img = page.canvas_pixels()
        counts = [_colour_pixels(img, AGENT_COLOURS[i]) for i in range(4)]
        if min(counts) >= 150:
            break
        time.sleep(0.25)
    page.page.screenshot(path=str(shots_dir / "20_agents.png"))
    assert min(counts) >= 150, f"not every agent's colour is on the canvas: {counts}"
    assert _colour_pixels(img, AGENT_COLOURS[4]) < 20  # no fifth agent
    assert all(u.startswith("http://127.0.0.1") or u.startswith("ws://127.0.0.1")
               or u.startswith("data:") or u.startswith("blob:") for u in page.requests)


def test_an_uploaded_scenario_with_three_agents_shows_three_markers(page, tmp_path):
    """The scenario's "agents": 3 (and its starts) set the Agents control and the run: three
    marker nodes, the third one not there before, and three per-agent rows."""
    c = page.app.controller
    page.load_example1("Files")
    page.wait_server(lambda s: s.k == 1, what="one agent")
    doc = {"name": "three", "curve": "hilbert", "iteration": 3, "start": 0, "agents": 3,
           "starts": [[7, 0], [0, 7]], "obstacles": {"indices": [22, 23, 24, 25]}}
    f = tmp_path / "three.json"
    f.write_text(json.dumps(doc))
    page.page.locator("input[type=file]").first.set_input_files(str(f))
    snap = page.wait_server(lambda s: s.k == 3 and s.scenario_name == "three",
                            what="the three-agent scenario loaded")
    assert [a.start for a in snap.agents][:2] == c.run.given_starts
    page.page.get_by_role("tab", name="Run").click()
    page.page.wait_for_function(
        "() => [0, 1, 2].every(i => window.__viserMutable.nodeRefFromName"
        "['/marks/agents/' + i]) && !window.__viserMutable.nodeRefFromName['/marks/agents/3']")
    assert page.page.get_by_label("Agents", exact=True).input_value() == "3"
    page.page.get_by_role("button", name="Step", exact=True).click()
    page.wait_server(lambda s: s.t == 1, what="one clock step")
    _wait_rows(page, "tr[data-agent]", 3)
    assert all(u.startswith("http://127.0.0.1") or u.startswith("ws://127.0.0.1")
               or u.startswith("data:") or u.startswith("blob:") for u in page.requests)

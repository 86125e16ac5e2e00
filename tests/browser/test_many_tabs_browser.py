"""Many tabs in real Chromium (issue 17, item 5): every tab answers the frame probes, and
tabs closed abruptly mid-play (a context torn down, no unload) leave the server healthy: a
new tab opens, the controller answers, the loop logs no exception, get_clients() drops them.
The lag figures with 10 tabs are the benchmark's (benchmarks/bench_tabs.py), not a test's."""

from __future__ import annotations

import json
import logging
import time

import pytest
from conftest import Page

SCENARIO = {"name": "many tabs", "curve": "hilbert", "iteration": 6, "start": 0,
            "obstacles": {"random": {"fraction": 0.2, "clustering": 0.5, "seed": 3}}}


@pytest.fixture()
def app6(tmp_path):
    from app.viewer import build_app

    scen = tmp_path / "scenario.json"
    scen.write_text(json.dumps(SCENARIO))
    a = build_app("127.0.0.1", 0, scen, tmp_path / "last.json")
    yield a
    a.stop()


def _wait(pred, timeout: float = 60.0, what: str = "condition") -> None:
    deadline = time.time() + timeout
    while not pred():
        assert time.time() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def test_tabs_closed_mid_play_leave_the_server_healthy(browser, app6, caplog) -> None:
    caplog.set_level(logging.ERROR)
    contexts, pages = [], []
    for _ in range(3):
        ctx = browser.new_context(viewport={"width": 900, "height": 700})
        p = Page(ctx.new_page(), app6)
        p.open()
        contexts.append(ctx)
        pages.append(p)
    _wait(lambda: len(app6.server.get_clients()) == 3, what="3 clients")
    c = app6.controller
    c.set_speed(300)
    c.play()
    # Every tab runs the probes: the server hears each one apply frames while playing.
    first = app6.sync.frame
    _wait(lambda: len(app6.sync.acked()) == 3
          and min(app6.sync.acked().values()) > first, what="every tab to answer")
    # Close them abruptly while frames are in flight: no beforeunload, no websocket close
    # from the page's side (the browser context and its renderer processes go away).
    for ctx in contexts:
        ctx.close()
    _wait(lambda: not app6.server.get_clients(), what="get_clients() to drop the tabs")
    _wait(lambda: not app6.sync.acked(), what="the frame sync to forget them")
    assert c.snapshot().mode.value == "running"
    frames = app6.frames
    _wait(lambda: app6.frames > frames + 10, what="the loop to draw on")  # nobody holds it
    c.pause()
    assert c.snapshot().mode.value == "paused"  # the controller answers
    # A new tab gets the scene and a working panel.
    ctx = browser.new_context(viewport={"width": 900, "height": 700})
    try:
        p = Page(ctx.new_page(), app6)
        p.open()
        p.page.get_by_role("button", name="Step").click()
        p.wait_server(lambda s: s.mode.value == "paused" and s.clock > 0, what="a step")
        step = c.snapshot().clock
        p.page.wait_for_function(
            "(n) => document.body.innerText.includes('step ' + n.toLocaleString('en-US'))",
            arg=int(step))
        assert len(app6.server.get_clients()) == 1
    finally:
        ctx.close()
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR], \
        [r.getMessage() for r in caplog.records]

"""Many tabs in real Chromium (issue 17, item 5): every tab answers the frame probes, and
tabs closed abruptly mid-play (a context torn down, no unload) leave the server healthy: a
new tab opens, the controller answers, the loop logs no exception, get_clients() drops them.
The lag figures with 10 tabs are the benchmark's (benchmarks/bench_tabs.py), not a test's."""

from __future__ import annotations

import json
import logging
import time

import numpy as np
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


def _reddish(px: np.ndarray, rgb) -> np.ndarray:
    """Pixels near the colour ``rgb``."""
    return np.abs(px - np.asarray(rgb, np.int16)).sum(axis=-1) < 90


def test_a_long_path_is_drawn_as_an_image_that_shows_in_the_page(browser, tmp_path) -> None:
    """Iteration 7: past PATH_LIVE_MAX steps the older path is one transparent image.  In the
    page it shows the path's red line where the run went, and the cells (visit heat) through
    it everywhere else."""
    from app.scene.palette import DETECTED, PALETTE, PATH_RGB, VISIT0
    from app.scene.path_image import PATH_LIVE_MAX
    from app.viewer import build_app

    scen = tmp_path / "scenario.json"
    scen.write_text(json.dumps(dict(SCENARIO, iteration=7)))
    app = build_app("127.0.0.1", 0, scen, tmp_path / "last.json")
    ctx = browser.new_context(viewport={"width": 1400, "height": 900})
    try:
        c, view = app.controller, app.view
        c.run_to_end()
        _wait(lambda: view.path_image.baked > 5 * PATH_LIVE_MAX, what="the path painted")
        p = Page(ctx.new_page(), app)
        p.open()
        p.page.wait_for_function(
            "() => window.__viserMutable.nodeRefFromName['/path/image']")
        with view.lock:
            view.path.set_visible(False)  # only the image draws the path now
        p.wait_frames(3)
        time.sleep(1.0)
        shown = p.canvas_pixels()
        snap = c.snapshot()
        path = np.asarray(snap.path)[: view.path_image.baked + 1]
        pick = path[np.linspace(0, len(path) - 1, 60).astype(int)]
        pick = pick[(pick != snap.start) & (pick != snap.current)]  # markers sit there
        box = p.canvas_box()
        xy = np.array([p.cell_xy(*snap.cells[v]) for v in pick])
        xy = (xy - (box["x"], box["y"])).astype(int)
        inside = (xy >= 0).all(axis=1) & (xy[:, 0] < shown.shape[1]) & (xy[:, 1] < shown.shape[0])
        assert inside.mean() > 0.9  # the grid is on screen
        at = shown[xy[inside, 1], xy[inside, 0]]
        assert _reddish(at, PATH_RGB).mean() >= 0.8, at  # the line through the centres
        heat = [PALETTE[VISIT0 + i] for i in range(6)]

        def visited(px) -> int:
            return int(sum(_reddish(px, rgb).sum() for rgb in heat))

        with view.lock:
            view.path_image.set_visible(False)
        p.wait_pixels_change(shown, min_changed=500)
        time.sleep(1.0)
        hidden = p.canvas_pixels()
        assert _reddish(shown, PATH_RGB).sum() > 20 * max(_reddish(hidden, PATH_RGB).sum(), 1)
        # Transparent off the line: inside the detected obstacles (which the path never
        # crosses, away from their anti-aliased borders) the page looks the same through
        # the image, and the visit heat still shows beside the line.

        def blocked(px) -> np.ndarray:
            return _reddish(px, PALETTE[DETECTED])
        inner = blocked(hidden)
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                inner = inner & np.roll(blocked(hidden), (dy, dx), axis=(0, 1))
        assert inner.sum() > 2000 and blocked(shown)[inner].mean() > 0.97, \
            (int(inner.sum()), float(blocked(shown)[inner].mean()))
        assert visited(shown) > 0.2 * visited(hidden) > 5000, (visited(shown), visited(hidden))
    finally:
        ctx.close()
        app.stop()

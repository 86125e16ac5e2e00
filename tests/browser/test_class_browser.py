"""A class server in real Chromium (issue 28): three tabs, a presenter, a follower and an
own session.  The follower shows the presenter's step; the own-session tab shows its own
edit; a click in either of those changes nothing in the presenter's view (its pixels and
its map)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import Page


@pytest.fixture()
def klass(tmp_path):
    from app.viewer import build_class

    a = build_class("127.0.0.1", 0, None, tmp_path / "last.json", sessions="per-tab")
    yield a
    a.stop()


def _tab(app, page: Page):
    """The server's Tab for a page (its id in the page's sessionStorage)."""
    sid = page.page.evaluate("() => window.sessionStorage.getItem('sfc-viewer-session')")
    deadline = time.time() + 60
    while time.time() < deadline:
        for t in list(app.classroom.tabs.values()):
            if t.sid == sid and t.app is not None:
                return t
        time.sleep(0.1)
    raise AssertionError("no served tab for the page")


def _cell_xy(tab, page: Page, x: int, y: int) -> tuple[float, float]:
    view = tab.app.view
    u, v, depth = view.project(tab.client.camera, view.cell_centres_world([(x, y)]))
    assert depth[0] > 0
    box = page.canvas_box()
    return box["x"] + float(u[0]) * box["width"], box["y"] + float(v[0]) * box["height"]


def _open(browser, app) -> Page:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    p = Page(ctx.new_page(), app)
    p.open()
    return p


def test_presenter_follower_and_own_session_in_three_tabs(browser, klass) -> None:
    presenter = _open(browser, klass)
    pt = _tab(klass, presenter)
    assert pt.kind == "presenter"
    follower = _open(browser, klass)
    own = _open(browser, klass)
    ot = _tab(klass, own)
    assert ot.kind == "own"
    # The second tab follows the presenter with its one button.
    follower.page.get_by_role("button", name="Follow the presenter").click()
    follower.wait_text("Following the presenter")
    ft = _tab(klass, follower)
    assert ft.kind == "follow"
    follower.wait_frames(3)

    # The presenter steps; the follower shows that step, the own session does not move.
    for _ in range(3):
        presenter.page.get_by_role("button", name="Step").click()
    presenter.wait_text("step 3 /")
    follower.wait_text("step 3 /", timeout=60)
    assert "step 0 /" in own.page.inner_text("body")

    presenter.wait_frames(5)
    time.sleep(1.0)
    before_map = klass.controller.scenario_json()
    before_px = presenter.canvas_pixels()

    # The own session's tab: a click on a free cell not yet sensed toggles it there.
    own_px = own.canvas_pixels()
    own.page.mouse.click(*_cell_xy(ot, own, 6, 1))
    own.wait_text("Undo toggle (6, 1)", timeout=60)
    assert ot.controller.scenario_json() != before_map
    own.wait_pixels_change(own_px, timeout=60)

    # The follower's click and Step are refused; the presenter's map stays.
    follower.page.mouse.click(*_cell_xy(ft, follower, 6, 1))
    follower.page.get_by_role("button", name="Step").click()
    deadline = time.time() + 30
    follower_app = ft.app  # held: a tab's app is None again once detached
    while follower_app.panel.refused_clicks < 2:
        assert time.time() < deadline, "the follower's actions were not refused"
        time.sleep(0.1)
    assert klass.controller.scenario_json() == before_map
    assert klass.controller.snapshot().clock == 3

    # ... and the presenter's view: the same pixels as before either click.
    presenter.wait_frames(5)
    time.sleep(1.0)
    after_px = presenter.canvas_pixels()
    changed = int((np.abs(after_px - before_px).sum(axis=2) > 30).sum())
    assert changed < 20, f"{changed} pixels of the presenter's view changed"
    assert "step 3 /" in presenter.page.inner_text("body")
    assert "Undo toggle" not in presenter.page.inner_text("body")
    for p in (presenter, follower, own):
        assert all(u.startswith(f"http://127.0.0.1:{klass.port}") or u.startswith("data:")
                   or u.startswith("blob:") for u in p.requests), p.requests
        p.page.context.close()


def test_the_presenters_frames_are_each_one_state_with_29_followers(browser, tmp_path,
                                                                     shots_dir) -> None:
    """The frame check (framecheck.py: every frame the presenter's Chromium tab renders
    while playing is one state of ``run --json``, never going back; the finished run shows
    the final state) with 29 scripted followers attached (class_client.ClassTab, as
    benchmarks/bench_class.py drives them), each following the presenter to the end."""
    import sys
    from pathlib import Path

    from framecheck import CAPTURE_JS, play, run_cli

    from app.viewer import build_class

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "gui"))
    import multiprocessing as mp

    from class_client import followers_process

    a = build_class("127.0.0.1", 0, None, tmp_path / "last.json", sessions="follow",
                    max_sessions=29)
    ctx = browser.new_context(viewport={"width": 1100, "height": 760})
    here, there = mp.get_context("spawn").Pipe()
    # The 29 followers in a process of their own (as benchmarks/bench_class.py runs them):
    # in this one, decoding every message 29 times over, they shared the server's
    # interpreter lock and slowed the very frames being checked (35-62 s under load).
    tabs = mp.get_context("spawn").Process(target=followers_process,
                                           args=(a.port, 29, there), daemon=True)
    try:
        ctx.add_init_script(CAPTURE_JS)
        p = Page(ctx.new_page(), a)
        p.open()
        pt = _tab(a, p)
        assert pt.kind == "presenter"
        p.app = pt.app  # the page's view, controller and frame probes are its tab's
        tabs.start()
        assert here.poll(120) and here.recv() == "connected"
        deadline = time.time() + 120
        while sum(1 for t in list(a.classroom.tabs.values())
                  if t.kind == "follow" and t.app is not None) < 29:
            assert time.time() < deadline, "the 29 followers' tabs were not all built"
            time.sleep(0.1)
        c = a.controller
        c.load_static("example1")
        p.wait_server(lambda s: s.iteration == 3 and s.t == 0, what="Example 1 loaded")
        run = run_cli(c.scenario_json(), tmp_path)
        p.page.get_by_role("tab", name="Run").click()
        play([p], run, shots_dir, "class_29_followers", 20, min_frames=4)
        # ... and every follower was shown the run to its end.
        here.send(("end", f"step {run.events} / {run.events}", 60))
        assert here.poll(120), "the followers' process did not answer"
        missing = here.recv()
        assert not missing, missing
    finally:
        if tabs.is_alive():
            here.send(("stop",))
            tabs.join(30)
        if tabs.is_alive():
            tabs.terminate()
        ctx.close()
        a.stop()

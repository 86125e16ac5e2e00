"""Every frame a tab shows is ONE state of the run (issue 22 §1), in real Chromium with
software GL: every frame a tab renders while playing is read back cell by cell, and the
agent's disc found, and each must be one event prefix of ``sfc-viewer run --json``
(framecheck.py), never going back.  The finished run must show the final state (read from
a screenshot).  A tab that cannot keep up may skip states, never mix two."""

from __future__ import annotations

import time

import pytest
from conftest import Page
from framecheck import CAPTURE_JS, play, run_cli

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def page(frame_page):
    return frame_page


def _example1(page, tmp_path):
    c = page.app.controller
    c.load_static("example1")
    page.wait_server(lambda s: s.iteration == 3 and s.t == 0, what="Example 1 loaded")
    return run_cli(c.scenario_json(), tmp_path)


@pytest.mark.parametrize("speed, min_frames", [(5, 10), (20, 4), (50, 2)])
def test_every_frame_is_one_state_example1(page, tmp_path, shots_dir, speed, min_frames):
    run = _example1(page, tmp_path)
    assert run.events == 66
    page.page.get_by_role("tab", name="Run").click()
    # At 5 steps/s every state is drawn (about 2 frames each): R's timing is read where it
    # comes and goes, so R drawn a step late fails (shown with R from the snapshot before).
    play([page], run, shots_dir, f"example1_{speed}", speed, min_frames=min_frames,
         routes_seen=speed <= 5)


def test_every_frame_is_one_state_64x64_20_percent(page, tmp_path, shots_dir):
    c = page.app.controller
    c.load_static("example1")
    c.set_iteration(6)
    c.set_random(0.2, 0.0, 11)
    page.wait_server(lambda s: s.iteration == 6 and s.t == 0, what="iteration 6")
    run = run_cli(c.scenario_json(), tmp_path)
    assert run.side == 64 and 0.15 < run.blocked.mean() < 0.25
    # 10 s of play: about 200 steps at 20 steps/s (frames past step 40 are wanted)
    seen = play([page], run, shots_dir, "64x64", 20, min_frames=10, finish=False,
                 max_seconds=10)
    assert max(seen) > 40
    # ... while its cell base is drawn opaque, nearest-filtered, without mipmaps (the
    # frame rate of issue 22 §5; scene/opaque_base.py): the frames above read it so.
    bases = page.page.evaluate(_BASES_JS)
    assert bases and all(b == [False, NEAREST, NEAREST, False] for b in bases), bases


_BASES_JS = """() => { const m = window.__viserMutable, out = [];
  m.nodeRefFromName['/cells/base'].traverse((o) => { const t = o.material && o.material.map;
    if (t) out.push([o.material.transparent, t.minFilter, t.magFilter, t.generateMipmaps]); });
  return out; }"""
NEAREST = 1003  # three.js NearestFilter


def test_every_frame_is_one_state_in_three_tabs(browser, viewer, tmp_path, shots_dir):
    # Example 1 before the tabs open: each new tab would load the 64 x 64 map the case
    # before left (a minute of the three, in the suite)
    viewer.controller.load_static("example1")
    deadline = time.time() + 30
    while not (viewer.controller.snapshot().iteration == 3 and viewer.view.side == 8):
        assert time.time() < deadline, "Example 1 was not drawn"
        time.sleep(0.05)
    contexts, pages = [], []
    try:
        for _ in range(3):
            ctx = browser.new_context(viewport={"width": 1000, "height": 760})
            ctx.add_init_script(CAPTURE_JS)
            p = Page(ctx.new_page(), viewer)
            p.open()
            contexts.append(ctx)
            pages.append(p)
        run = _example1(pages[0], tmp_path)
        play(pages, run, shots_dir, "three_tabs", 10, min_frames=3)
    finally:
        for ctx in contexts:
            ctx.close()

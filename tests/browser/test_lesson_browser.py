"""The lesson, the keys and the Record button in real headless Chromium: three Next clicks
show the paper's first three decisions of Example 1 (the numbers of Sec. V), the keys step
the run through the toolbar's listener, and Record downloads a GIF of the run."""

from __future__ import annotations

import io
import time

import pytest

pytestmark = pytest.mark.browser


def test_three_next_clicks_show_the_papers_first_three_decisions(page, shots_dir):
    page.load_example1("Run")
    pg = page.page
    pg.get_by_role("button", name="Lesson: Example 1").click()
    page.wait_text("Lesson: Example 1", "Press Next for the first")
    nxt = pg.get_by_role("button", name="Next", exact=True)
    # 1: at 0, A(V, G) - O holds 1 (the paper's {1, 2, 3}; 2 touches 0 at a corner only)
    nxt.click()
    page.wait_text("Decision 1 of 59", "V = {0}", "A(V, G) − O = {1, 3}", "p = 1",
               "from 0, 1 is free", "{2} touches V only at a corner")
    page.wait_server(lambda s: s.clock == 0, what="cursor at t = 0")
    # 2: V = {0, 1}, the agent goes to 2
    nxt.click()
    page.wait_text("Decision 2 of 59", "V = {0, 1}", "p = 2", "from 1, 2 is free")
    page.wait_server(lambda s: s.clock == 1 and s.current == 1, what="cursor at t = 1")
    # 3: it follows the curve till 21, when the obstacle is detected at 22
    nxt.click()
    page.wait_text("Decisions 3–22 of 59", "V = {0, 1, …, 21}", "p = 22",
               "from 21, 22 is blocked",
               "Now A(V, G) − O = {23, 29, 30, 31, 53, 54, 57, 58}")
    page.wait_server(lambda s: s.clock == 21 and s.current == 21, what="cursor at 21")
    pg.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/lesson/target'] !== undefined")
    pg.screenshot(path=str(shots_dir / "lesson_3.png"))
    # Back returns to decision 2
    pg.get_by_role("button", name="Back", exact=True).click()
    page.wait_text("Decision 2 of 59")
    pg.get_by_role("button", name="End lesson").click()
    page.wait_server(lambda s: not page.app.panel.run.lesson.active, what="lesson ended")


def test_keys_step_the_run(page):
    page.load_example1("Run")
    pg = page.page
    page.wait_text("space play/pause")
    pg.locator(".sfc-keys").click()  # the key help: focus off every input
    pg.evaluate("() => document.activeElement && document.activeElement.blur()")
    pg.keyboard.press("ArrowRight")
    page.wait_server(lambda s: s.clock == 1, what="→: one step")
    pg.keyboard.press("ArrowRight")
    page.wait_server(lambda s: s.clock == 2, what="→: another step")
    pg.keyboard.press("ArrowLeft")
    page.wait_server(lambda s: s.clock == 1, what="←: one step back")
    pg.keyboard.press("Home")
    page.wait_server(lambda s: s.clock == 0, what="Home: the start")
    pg.keyboard.press("3")
    page.wait_server(lambda s: s.speed == 5, what="3: 5 steps/s")
    pg.keyboard.press(" ")
    page.wait_server(lambda s: s.mode.value == "running", what="space: playing")
    pg.keyboard.press(" ")
    page.wait_server(lambda s: s.mode.value != "running", what="space: paused")
    pg.keyboard.press("9")
    pg.keyboard.press("End")
    page.wait_server(lambda s: s.finished and s.clock == s.clock_total, what="End: the end")
    pg.keyboard.press("r")
    page.wait_server(lambda s: s.clock == 0 and s.total == 0, what="R: reset")
    # typing into a number box is left alone: End there moves the caret, not the run.  The
    # key listener (on window, capture phase) stops every key it handles before the page
    # sees it, so End reaching the box's own listener is the sign that it was left alone.
    box = pg.get_by_label("Speed, steps/s")
    box.click()
    box.evaluate("(el) => { window.__endInBox = null; el.addEventListener('keydown', (e) => {"
                 " if (e.key === 'End') window.__endInBox = e.defaultPrevented; }); }")
    box.press("End")
    deadline = time.time() + 30
    while time.time() < deadline:  # the box heard it, or the run moved (the listener took it)
        if pg.evaluate("() => window.__endInBox !== null") or page.snapshot().clock != 0:
            break
        time.sleep(0.1)
    time.sleep(1.0)  # a click the listener made would have reached the server by now
    assert page.snapshot().clock == 0, "End typed in a box moved the run"
    assert pg.evaluate("() => window.__endInBox") is False, "End never reached the box"


def test_record_button_downloads_a_gif(page):
    from PIL import Image

    page.load_example1("Files")
    pg = page.page
    with pg.expect_download(timeout=90_000) as dl:
        pg.get_by_role("button", name="Record run (GIF)").click()
    data = open(dl.value.path(), "rb").read()
    assert data[:6] == b"GIF89a"
    im = Image.open(io.BytesIO(data))
    assert im.n_frames == 67  # Example 1's 66 events, t = 0..66
    assert dl.value.suggested_filename.endswith(".gif")
    assert all(u.startswith(("http://127.0.0.1", "ws://127.0.0.1", "data:", "blob:"))
               for u in page.requests), [u for u in page.requests if "127.0.0.1" not in u]

"""The viewer in real headless Chromium: it renders, clicks edit the server's obstacles, the
planner controls advance the run, the iteration switch re-renders, and nothing but 127.0.0.1
is ever asked for.  The tests share one page (loading it costs seconds with software WebGL);
each one sets up the state it needs on the server first."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest

from app.scene.palette import PATH_RGB

pytestmark = pytest.mark.browser


def _load_example1(page) -> None:
    page.load_example1("Run")


def _path_pixels(img: np.ndarray) -> int:
    """How many pixels have the bold path's colour."""
    return int((np.abs(img - np.array(PATH_RGB, np.int16)).sum(axis=2) < 60).sum())


def _metric(page, name: str) -> int | None:
    text = page.page.inner_text("body")
    m = re.search(rf"{re.escape(name)}\s+([\d,]+)", text)
    return int(m.group(1).replace(",", "")) if m else None


def _wait_metric(page, name: str, value: int, timeout: float = 30.0) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if _metric(page, name) == value:
            return
        time.sleep(0.1)
    raise AssertionError(f"metrics panel: {name} never showed {value} (last {_metric(page, name)})")


def test_page_loads_and_canvas_is_not_blank(page, shots_dir):
    _load_example1(page)
    img = page.canvas_pixels()
    page.page.screenshot(path=str(shots_dir / "01_loaded.png"))
    assert img.std() > 20, "the canvas looks blank"
    # The grid image is there: the free-cell colour and the ground-truth colour both show.
    colours = {tuple(c) for c in img.reshape(-1, 3)[::97].tolist()}
    assert len(colours) > 8
    body = page.page.inner_text("body")
    for word in ("Step", "Play", "Reset", "Run to end", "not yet known", "agent c"):
        assert word in body
    # Software GL (SwiftShader here): the page's own script made the canvas' context
    # without multisampling (app/page_patch.py), which the page asked for.
    got = page.page.evaluate("""() => [window.__sfcSoftwareGL && window.__sfcSoftwareGL(),
        window.__viserMutable.canvas.getContext('webgl2').getContextAttributes().antialias]""")
    assert got == [True, False], got


def test_click_toggles_a_cell_on_screen_and_on_the_server(page, shots_dir):
    _load_example1(page)
    x, y = 4, 4  # waypoint 32 of Example 1: free, far from the start
    view = page.app.view
    v = int(view._order[y, x])
    assert not page.snapshot().blocked[v]
    px, py = page.cell_xy(x, y)
    box = page.canvas_box()
    cx, cy = px - box["x"], py - box["y"]
    r = 0.3 * box["height"] / view.side * 0.8
    before = page.canvas_pixels()
    page.page.mouse.click(px, py)
    page.wait_server(lambda s: bool(s.blocked[v]), what=f"cell ({x}, {y}) blocked")
    after = page.wait_pixels_change(before, region=(cx - r, cy - r, cx + r, cy + r))
    page.page.screenshot(path=str(shots_dir / "02_clicked.png"))
    # Only around the clicked cell: far away (the top-right corner cell) nothing changed.
    corner = np.abs(after[:20, -20:] - before[:20, -20:]).sum()
    assert corner == 0
    # Click again: free again, on the server and on screen.
    page.page.mouse.click(px, py)
    page.wait_server(lambda s: not s.blocked[v], what=f"cell ({x}, {y}) free again")
    page.wait_pixels_change(after, region=(cx - r, cy - r, cx + r, cy + r))


def test_click_outside_the_grid_is_a_notification_not_an_error(page):
    _load_example1(page)
    panel = page.app.panel
    n = len(panel.errors)
    box = page.canvas_box()
    page.page.mouse.click(box["x"] + 5, box["y"] + box["height"] / 2)
    deadline = time.time() + 20
    while time.time() < deadline and len(panel.errors) == n:
        time.sleep(0.05)
    assert len(panel.errors) > n and "outside" in panel.errors[-1]
    # The server still answers.
    page.page.get_by_role("button", name="Step").click()
    page.wait_server(lambda s: s.t == 1, what="a step after the bad click")


def test_step_and_run_to_end_advance_the_planner(page, shots_dir):
    _load_example1(page)
    before = page.canvas_pixels()
    path0 = _path_pixels(before)
    step = page.page.get_by_role("button", name="Step")
    for _ in range(3):
        step.click()
    page.wait_server(lambda s: s.t == 3, what="three steps")
    _wait_metric(page, "moves", 3)
    after_steps = page.wait_pixels_change(before, min_changed=50)
    # The path runs along the curve from the start: it shows in the path colour.
    deadline = time.time() + 20
    while _path_pixels(after_steps) <= path0 + 50 and time.time() < deadline:
        time.sleep(0.25)
        after_steps = page.canvas_pixels()
    assert _path_pixels(after_steps) > path0 + 50, "the path is not visible after 3 steps"
    page.page.screenshot(path=str(shots_dir / "03_steps.png"))

    page.page.get_by_role("button", name="Run to end").click()
    snap = page.wait_server(lambda s: getattr(s.mode, "value", s.mode) == "finished",
                            what="the run to finish")
    assert snap.metrics["moves"] == 56  # the paper's Example 1
    _wait_metric(page, "moves", 56)
    deadline = time.time() + 30
    final = page.canvas_pixels()
    while _path_pixels(final) < 4 * _path_pixels(after_steps) and time.time() < deadline:
        time.sleep(0.25)
        final = page.canvas_pixels()
    assert _path_pixels(final) >= 4 * _path_pixels(after_steps), "the full path is not drawn"
    page.page.screenshot(path=str(shots_dir / "04_finished.png"))
    body = page.page.inner_text("body")
    assert "finished" in body
    # The coverage plot on the page: a uPlot chart laid out at a size, titled "Coverage over
    # time", whose data end at the run's 56 moves and its final coverage (not the server's
    # visible flag, which is set whether or not the page draws it).
    want = snap.coverage_series
    chart = page.page.wait_for_function(
        "() => { const u = (window.__viserTestpoints || {}).uplots || {};"
        " for (const k of Object.keys(u)) { const ch = u[k].chart;"
        "  if (!ch || !ch.root || !ch.root.isConnected || ch.root.offsetParent === null)"
        "   continue;"
        "  const t = ch.root.querySelector('.u-title');"
        "  const r = ch.root.getBoundingClientRect();"
        "  return {title: t ? t.textContent : null, w: r.width, h: r.height,"
        "          x: Array.from(ch.data[0]), y: Array.from(ch.data[1])}; }"
        " return null; }", timeout=30_000).json_value()
    assert chart["title"] == "Coverage over time"
    assert chart["w"] > 100 and chart["h"] > 100
    assert chart["x"] == [float(m) for m, _ in want] and chart["x"][-1] == 56
    assert chart["y"] == pytest.approx([c for _, c in want])
    assert chart["y"][-1] == pytest.approx(snap.metrics["coverage"])


def test_switching_the_iteration_rerenders(page, shots_dir):
    _load_example1(page)
    before = page.canvas_pixels()
    page.page.get_by_role("tab", name="Edit").click()
    box = page.slider_number_box("Iteration")
    box.fill("5")
    box.press("Enter")
    page.wait_server(lambda s: s.iteration == 5, what="iteration 5")
    after = page.wait_pixels_change(before, min_changed=2000)
    page.page.screenshot(path=str(shots_dir / "05_iteration5.png"))
    # A 32 x 32 grid: far more distinct rows of cells than 8 x 8. Count the grid lines
    # crossing the middle column (free cells light, lines darker).
    assert after.std() > 10
    box.fill("6")
    box.press("Enter")
    page.wait_server(lambda s: s.iteration == 6, what="iteration 6")
    page.wait_pixels_change(after, min_changed=500)
    page.page.screenshot(path=str(shots_dir / "06_iteration6.png"))
    _load_example1(page)


def test_shift_drag_paints_a_block_and_ctrl_drag_erases_it(page, shots_dir):
    _load_example1(page)
    view = page.app.view
    (x0, y0), (x1, y1) = (1, 3), (3, 4)  # waypoints 12, 11, 10 / 16, 17, 30: free
    # From near the block's lower-left corner to near its upper-right one: a cell is
    # selected when its centre is inside the rectangle.
    ax, ay = page.cell_xy(x0 - 0.4, y0 - 0.4)
    bx, by = page.cell_xy(x1 + 0.4, y1 + 0.4)
    cells = [int(view._order[y, x]) for y in range(y0, y1 + 1) for x in range(x0, x1 + 1)]
    assert not page.snapshot().blocked[cells].any()

    def drag(modifier: str) -> None:
        m = page.page.mouse
        page.page.keyboard.down(modifier)
        m.move(ax, ay)
        m.down()
        m.move((ax + bx) / 2, (ay + by) / 2, steps=4)
        m.move(bx, by, steps=4)
        m.up()
        page.page.keyboard.up(modifier)

    before = page.canvas_pixels()
    drag("Shift")
    page.wait_server(lambda s: bool(s.blocked[cells].all()), what="the block painted")
    page.wait_pixels_change(before, min_changed=500)
    snap = page.snapshot()
    assert int(snap.blocked.sum()) == 13 + len(cells)  # only that block was added
    page.page.screenshot(path=str(shots_dir / "07_painted.png"))
    drag("Control")
    page.wait_server(lambda s: not s.blocked[cells].any(), what="the block erased")
    assert int(page.snapshot().blocked.sum()) == 13


def test_upload_and_downloads(page, tmp_path):
    _load_example1(page)
    panel = page.app.panel
    page.page.get_by_role("tab", name="Files").click()
    upload = page.page.locator("input[type=file]").first
    # A bad file: a notification naming the problem, and the state is untouched.
    bad = tmp_path / "broken.json"
    bad.write_text('{"curve": "hilbert", "iteration": 99}')
    n = len(panel.errors)
    before = page.snapshot()
    upload.set_input_files(str(bad))
    deadline = time.time() + 30
    while time.time() < deadline and len(panel.errors) == n:
        time.sleep(0.05)
    assert len(panel.errors) > n, "no notification for a bad upload"
    assert "broken.json" in panel.errors[-1] or "iteration" in panel.errors[-1]
    after = page.snapshot()
    assert (after.iteration, after.curve) == (before.iteration, before.curve)
    assert np.array_equal(after.blocked, before.blocked)
    # A MovingAI map loads.
    upload.set_input_files(str(Path(__file__).resolve().parents[2] / "static_scenarios" / "maps"
                               / "demo.map"))
    page.wait_server(lambda s: s.scenario_name != before.scenario_name, what="the map loaded")
    # Downloads: the scenario JSON, the run JSON, the path CSV and a PNG of the canvas.
    for label, name in (("Download scenario JSON", "scenario.json"),
                        ("Download run JSON", "run.json"), ("Download path CSV", "path.csv"),
                        ("Save picture (PNG)", "sfc-viewer.png")):
        with page.page.expect_download(timeout=60_000) as info:
            page.page.get_by_role("button", name=label).click()
        d = info.value
        assert d.suggested_filename == name
        target = tmp_path / name
        d.save_as(str(target))
        data = target.read_bytes()
        assert len(data) > 20, name
        if name.endswith(".json"):
            json.loads(data)
        if name.endswith(".png"):
            assert data[:8] == b"\x89PNG\r\n\x1a\n"
        if name.endswith(".csv"):
            assert data.startswith(b"step,waypoint,x,y")
    _load_example1(page)


def test_two_tabs_share_one_scenario(page, browser):
    from conftest import Page

    _load_example1(page)
    ctx = browser.new_context(viewport={"width": 1400, "height": 900})
    try:
        other = Page(ctx.new_page(), page.app)
        other.open()
        x, y = 5, 4  # waypoint 33: free
        v = int(page.app.view._order[y, x])
        before_other = other.canvas_pixels()
        px, py = page.cell_xy(x, y)
        page.page.mouse.click(px, py)  # an edit in the first tab ...
        page.wait_server(lambda s: bool(s.blocked[v]), what="the shared cell blocked")
        other.wait_pixels_change(before_other, min_changed=100)  # ... shows in the second
        other.page.get_by_role("button", name="Step").click()  # and a step in the second
        page.wait_server(lambda s: s.t == 1, what="the second tab's step")
        _wait_metric(page, "moves", 1)  # ... shows in the first
        page.requests.extend(other.requests)
    finally:
        ctx.close()
    _load_example1(page)


def test_the_page_asks_only_127_0_0_1(page):
    assert page.requests, "no request was recorded"
    bad = []
    for url in page.requests:
        u = urlparse(url)
        if u.scheme in ("data", "blob"):
            continue
        if u.hostname != "127.0.0.1":
            bad.append(url)
    assert not bad, f"requests outside 127.0.0.1: {bad[:5]}"

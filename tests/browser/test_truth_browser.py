"""Issue 9 in real headless Chromium, where only the browser shows it: a bad upload shows
only the red error (not viser's green "File uploaded successfully."), and notifications
stay off the grid."""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def live(page):
    """The shared page, with its notifications back (its fixture hides them all)."""
    page.page.evaluate(
        "() => document.querySelectorAll('style').forEach(s => {"
        " if (s.textContent.includes('.mantine-Notification-root{display:none')) s.remove(); })")
    return page


def _notices(p) -> list[dict]:
    """The notifications on screen: their text and page rectangle."""
    return p.page.evaluate(
        "() => Array.from(document.querySelectorAll('.mantine-Notification-root'))"
        ".map(n => { const r = n.getBoundingClientRect();"
        " return {text: n.innerText, shown: r.width > 0 && r.height > 0"
        " && getComputedStyle(n).display !== 'none',"
        " x0: r.left, y0: r.top, x1: r.right, y1: r.bottom}; })")


def _upload(p, tmp_path, name: str, content: bytes) -> None:
    f = tmp_path / name
    f.write_bytes(content)
    p.page.get_by_role("tab", name="Files").click()
    p.page.locator("input[type=file]").first.set_input_files(str(f))


def test_bad_upload_shows_only_the_red_error_and_notices_stay_off_the_grid(live, tmp_path):
    p = live
    _upload(p, tmp_path, "bad.map", b"hello")
    deadline = time.time() + 30
    shown = []
    while time.time() < deadline:
        notes = _notices(p)
        shown = [n for n in notes if n["shown"]]
        done = any("File uploaded successfully" in n["text"] for n in notes)
        if done and any("upload bad.map" in n["text"] for n in shown):
            break
        time.sleep(0.2)
    texts = [n["text"] for n in shown]
    assert any("upload bad.map: map:" in t for t in texts), texts
    assert not any("uploaded successfully" in t for t in texts), texts
    # Every notification stays off the panel's controls and over at most the grid's top
    # quarter.  It used to have to clear the grid entirely, which put the
    # notices over the panel, where three at once hid Seed and Generate (issue 22 §2); beside
    # a grid that fills the canvas there is no room for one, so they now stack over the
    # canvas' top right for a few seconds, and clicks pass through them to the cells.
    side = p.app.view.side
    xs, ys = zip(*(p.cell_xy(x, y) for x, y in ((0, 0), (side - 1, side - 1))))
    gx0, gx1, gy0, gy1 = min(xs), max(xs), min(ys), max(ys)
    canvas = p.canvas_box()
    for n in shown:
        assert n["x1"] <= canvas["x"] + canvas["width"] + 1, (n, canvas)  # not over the panel
        assert n["y1"] <= gy0 + (gy1 - gy0) / 4, (n, gx0, gx1, gy0, gy1)

    # A good upload: the panel's own word on it, still not viser's.
    _upload(p, tmp_path, "fine.map", b"type octile\nheight 8\nwidth 8\nmap\n" + b"........\n" * 8)
    p.wait_server(lambda s: s.scenario_name == "fine", what="fine.map loaded")
    deadline = time.time() + 30
    while time.time() < deadline:
        texts = [n["text"] for n in _notices(p) if n["shown"]]
        if any("loaded fine.map" in t for t in texts):
            break
        time.sleep(0.2)
    assert any("loaded fine.map" in t for t in texts), texts
    assert not any("uploaded successfully" in t for t in texts), texts


def test_coverage_plot_appears_at_its_full_height_with_b_beside_a(live):
    """The plot used to take its height from its width, 0 until the panel measured it, so
    it showed squashed for a moment; now its height is fixed from its first frame."""
    from app.gui.run_tab import PLOT_HEIGHT

    p = live
    c = p.app.controller
    c.load_static("example1")
    c.set_compare(None, "ba-star")
    p.page.get_by_role("tab", name="Run").click()
    c.run_to_end()
    sizes = []
    deadline = time.time() + 30
    while time.time() < deadline:
        size = p.page.evaluate(
            "() => { const u = (window.__viserTestpoints || {}).uplots || {};"
            " const k = Object.keys(u)[0]; if (!k) return null;"
            " const ch = u[k].chart; return [ch.width, ch.height, ch.series.length]; }")
        if size is not None:
            sizes.append(size)
            if size[0] > 0 and len(sizes) > 5:
                break
        time.sleep(0.03)
    assert sizes, "the coverage plot never appeared"
    assert all(h == PLOT_HEIGHT for _, h, _ in sizes), sizes
    assert sizes[-1][2] == 3  # moves, A's coverage and B's

"""Issue 22 §2, the demo is in view: at 1280 x 800 (a class's projector) the narration, the
key metrics and a legend of only what is drawn are inside the viewport, beside the grid,
without scrolling the panel: on the opening view, after steps, and after each Next of the
lesson.  No colour code is shown to the user.  The pictures go to the docs
(``make screenshots``)."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from app.scene.legend import entries as legend_entries

pytestmark = [pytest.mark.browser, pytest.mark.screenshots]

W, H = 1280, 800
HEX = re.compile(r"#[0-9a-fA-F]{6}\b")


def _box(pg, selector: str) -> dict | None:
    """The element's box in the viewport (None when it is not on the page or hidden)."""
    return pg.evaluate(
        """(sel) => { const e = document.querySelector(sel);
            if (!e) return null; const r = e.getBoundingClientRect();
            if (r.width === 0 || r.height === 0) return null;
            return {x: r.x, y: r.y, w: r.width, h: r.height,
                    text: e.innerText}; }""", selector)


def _in_view(pg, selector: str, what: str) -> dict:
    """The element is on the page, wholly inside the 1280 x 800 viewport, and not covered
    (the point at its middle hits it)."""
    b = _box(pg, selector)
    assert b is not None, f"{what}: not on the page ({selector})"
    assert b["x"] >= 0 and b["y"] >= 0 and b["x"] + b["w"] <= W + 0.5 \
        and b["y"] + b["h"] <= H + 0.5, f"{what} is outside the viewport: {b}"
    hit = pg.evaluate(
        """([sel, x, y]) => { const e = document.querySelector(sel);
            const h = document.elementFromPoint(x, y); return !!h && e.contains(h); }""",
        [selector, b["x"] + b["w"] / 2, b["y"] + min(b["h"] / 2, 10)])
    assert hit, f"{what} is covered by something else"
    return b


def _panel_scroll(pg) -> float:
    """How far any scrollable part of the panel is scrolled (0: as the page opens)."""
    return float(pg.evaluate(
        """() => { let m = 0; for (const e of document.querySelectorAll('*')) {
            if (e.scrollHeight > e.clientHeight && e.scrollTop > m) m = e.scrollTop; }
            return m; }"""))


def _reset_scroll(pg) -> None:
    # Playwright scrolls a button into view to click it; a user at 1280 x 800 does not
    # need to: put the panel back as it opens, then look.
    pg.evaluate("() => { for (const e of document.querySelectorAll('*')) e.scrollTop = 0; }")


def _roles(pg) -> list[str]:
    return pg.evaluate("() => Array.from(document.querySelectorAll('.sfc-legend-row'))"
                       ".map(e => e.dataset.role)")


def _wait(pg, predicate_js: str, arg=None, timeout_ms: int = 30_000) -> None:
    pg.wait_for_function(predicate_js, arg=arg, timeout=timeout_ms)


def _metric(pg, name: str) -> str:
    return pg.evaluate(
        """(name) => { for (const d of document.querySelectorAll('.sfc-metrics div')) {
            const s = d.querySelector('span'); if (s && s.innerText === name)
            return d.querySelector('b').innerText; } return null; }""", name)


def _check_in_view(pg, *, narration: str) -> None:
    _reset_scroll(pg)
    assert _panel_scroll(pg) == 0
    _in_view(pg, ".sfc-metrics", "the metrics")
    legend = _in_view(pg, ".sfc-legend", "the legend")
    assert not HEX.search(legend["text"]), legend["text"]
    _in_view(pg, narration, "the narration")
    canvas = pg.locator("canvas").first.bounding_box()
    assert legend["x"] >= canvas["x"] + canvas["width"] - 1, "the legend is not beside the grid"


def test_opening_view_explains_its_colours(class_page, docs_shot):
    page = class_page
    page.load_example1("Run")
    pg = page.page
    _wait(pg, "() => document.querySelector('.sfc-narration') && document.querySelector("
          "'.sfc-narration').innerText.includes('knows nothing of the map')")
    _check_in_view(pg, narration=".sfc-narration")
    roles = _roles(pg)
    # Example 1 at t = 0: the unknown cells, the ground truth's obstacles, the frontier
    # {1, 3}, the start cell visited, the curve, the agent, p and the start; nothing else.
    assert roles == ["free", "truth", "frontier", "visited", "curve", "agent", "target",
                     "start"], roles
    for h in ("Step", "Play"):  # the transport too
        b = pg.get_by_role("button", name=h, exact=True).bounding_box()
        assert b is not None and b["y"] + b["height"] <= H, h
    body = pg.inner_text("body")
    assert not HEX.search(body), HEX.findall(body)
    assert _metric(pg, "step") == "0" and _metric(pg, "moves") == "0"
    docs_shot(pg, "opening")


def test_after_steps_the_legend_gains_only_what_is_drawn(class_page):
    page = class_page
    page.load_example1("Run")
    pg = page.page
    step = pg.get_by_role("button", name="Step", exact=True)
    for _ in range(22):  # 22 is sensed blocked from 21: O is no longer empty
        step.click()
    page.wait_server(lambda s: s.t == 22, what="22 steps")
    _wait(pg, "() => Array.from(document.querySelectorAll('.sfc-legend-row'))"
          ".some(e => e.dataset.role === 'detected')")
    _wait(pg, "(t) => { const n = document.querySelector('.sfc-narration');"
          " return n && n.dataset.t === String(t); }", arg=22)
    _check_in_view(pg, narration=".sfc-narration")
    narration = pg.inner_text(".sfc-narration")
    assert narration == page.snapshot().log[-1]  # the event log's newest line
    assert "22 is blocked" in narration
    roles = _roles(pg)
    assert "detected" in roles and "path" in roles and "compare" not in roles
    assert _metric(pg, "step") == "22" and _metric(pg, "moves") == "21"
    # Ground truth off: its grey cells go from the grid, and from the legend.
    pg.get_by_role("tab", name="View").click()
    pg.get_by_label("Show ground truth").uncheck()
    _wait(pg, "() => !Array.from(document.querySelectorAll('.sfc-legend-row'))"
          ".some(e => e.dataset.role === 'truth')")
    pg.get_by_label("Show ground truth").check()
    _wait(pg, "() => Array.from(document.querySelectorAll('.sfc-legend-row'))"
          ".some(e => e.dataset.role === 'truth')")
    pg.get_by_role("tab", name="Run").click()


def test_each_next_of_the_lesson_keeps_narration_metrics_and_legend_in_view(
        class_page, docs_shot):
    page = class_page
    page.load_example1("Run")
    pg = page.page
    pg.get_by_role("button", name="Lesson: Example 1").click()
    _wait(pg, "() => document.body.innerText.includes('Press Next for the first')")
    lesson = page.app.panel.run.lesson
    n = len(lesson.steps)
    assert n > 10
    nxt = pg.get_by_role("button", name="Next", exact=True)
    seen = 0
    for i in range(1, n):
        nxt.click()
        title = lesson.steps[i].title
        _wait(pg, "(t) => document.body.innerText.includes(t)", arg=title)
        step = lesson.steps[i]
        page.wait_server(lambda s, t=step.t: s.clock == t, what=f"cursor at {step.t}")
        _wait(pg, "(t) => { const m = Array.from(document.querySelectorAll("
              "'.sfc-metrics div')).find(d => d.querySelector('span').innerText === 'step');"
              " return m && m.querySelector('b').innerText === t; }",
              arg=f"{page.snapshot().clock:,}")
        # The lesson's text is the narration: its title and its last line are in view.
        _reset_scroll(pg)
        text = pg.get_by_text(title, exact=True).first.bounding_box()
        assert text is not None and 0 <= text["y"] and text["y"] + text["height"] <= H, \
            (title, text)
        # End lesson sits just below the text: in view, so is the whole text.
        end = pg.get_by_role("button", name="End lesson").bounding_box()
        assert end is not None and end["y"] + end["height"] <= H, (title, end)
        _check_in_view(pg, narration=".sfc-metrics")
        nb = pg.get_by_role("button", name="Next", exact=True).bounding_box()
        assert nb is not None and nb["y"] + nb["height"] <= H
        if i == 3:
            docs_shot(pg, "lesson_in_view")
        seen += 1
    assert seen == n - 1
    pg.get_by_role("button", name="End lesson").click()
    page.wait_server(lambda s: not lesson.active, what="lesson ended")
    time.sleep(0.2)


_CONTROLS_JS = """() => {
  const out = [];
  for (const e of document.querySelectorAll(
      'button, input:not([type=hidden]), select, textarea, [role=slider], [role=tab]')) {
    if (e.closest('.mantine-Notifications-root')) continue;
    const r = e.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    if (r.bottom <= 0 || r.top >= window.innerHeight) continue;
    out.push({x: r.x, y: r.y, w: r.width, h: r.height,
              name: (e.innerText || e.getAttribute('aria-label') || e.id || e.tagName)
                    .trim().slice(0, 40)});
  }
  return out; }"""
_NOTICES_JS = """() => Array.from(document.querySelectorAll('.mantine-Notification-root'))
  .filter(e => getComputedStyle(e).display !== 'none').map(e => {
    // What of the notice is really on screen: clipped by its scrolling band.
    const r = e.getBoundingClientRect();
    const band = e.closest('.mantine-Notifications-root').getBoundingClientRect();
    const top = Math.max(r.top, band.top), bottom = Math.min(r.bottom, band.bottom);
    return {x: r.x, y: top, w: r.width, h: Math.max(0, bottom - top),
            full: bottom - top >= r.height - 1, text: e.innerText.slice(0, 60)}; })"""


def _overlap(a: dict, b: dict) -> bool:
    return (a["x"] < b["x"] + b["w"] - 1 and b["x"] < a["x"] + a["w"] - 1
            and a["y"] < b["y"] + b["h"] - 1 and b["y"] < a["y"] + a["h"] - 1)


def test_three_notifications_cover_no_control(class_page):
    # Iteration 8 with random clutter: three notices at once hid Seed and Generate.
    page = class_page
    page.load_example1("Edit")
    pg = page.page
    # The conftest hides every notification (the software-WebGL one covers the canvas);
    # here they must show.
    pg.add_style_tag(content=".mantine-Notification-root{display:flex!important}")
    # Generate at the panel's foot, Seed above it, as a user scrolls to them
    pg.get_by_role("button", name="Generate", exact=True).scroll_into_view_if_needed()
    client = page.client()
    titles = [f"Notice {i}" for i in range(3)]
    for i, t in enumerate(titles):
        page.app.panel.notify(client, t, f"the {i}th of three notices at once: long enough "
                              "to take two lines in the panel's width", color="yellow",
                              error=False)
    _wait(pg, "(ts) => ts.every(t => document.body.innerText.includes(t))", arg=titles)
    time.sleep(0.6)  # the notices' slide-in
    notices = [n for n in pg.evaluate(_NOTICES_JS) if n["h"] > 0]
    assert notices, "no notification on screen"
    newest = [n for n in notices if n["text"].startswith(titles[-1])]
    assert newest and newest[0]["full"], ("the newest notice is not wholly shown", notices)
    controls = pg.evaluate(_CONTROLS_JS)
    names = {c["name"] for c in controls}
    assert "Apply random obstacles" in names and "Generate" in names, names
    covered = [(c["name"], n["text"]) for c in controls for n in notices if _overlap(c, n)]
    assert not covered, covered
    # ... nor the panel at all: they sit beside it, over the canvas.
    canvas = pg.locator("canvas").first.bounding_box()
    assert all(n["x"] + n["w"] <= canvas["x"] + canvas["width"] + 1 for n in notices), notices
    # A click on a notice's body reaches the grid beneath (it toggles a cell there).
    top = notices[-1] if notices[-1]["y"] <= notices[0]["y"] else notices[0]
    hit = pg.evaluate("([x, y]) => document.elementFromPoint(x, y).tagName",
                      [top["x"] + top["w"] / 3, top["y"] + top["h"] / 2])
    assert hit == "CANVAS", hit
    # All three are kept (the band scrolls): none is lost.
    texts = pg.evaluate("() => Array.from(document.querySelectorAll("
                        "'.mantine-Notification-root')).map(e => e.innerText)")
    assert all(any(t in x for x in texts) for t in titles), texts
    pg.get_by_role("tab", name="Run").click()


def test_panel_width_is_the_same_on_every_load(browser, viewer):
    # viser docked the panel at its default 20em when the dock reached the browser before
    # the theme's width: 323 px instead of 387 px, in about 3 loads of 25.
    from conftest import Page

    widths = []
    for _ in range(4):
        ctx = browser.new_context(viewport={"width": W, "height": H})
        p = Page(ctx.new_page(), viewer)
        p.open()
        widths.append(round(p.page.evaluate(
            "() => { let e = document.querySelector('[role=tablist]'), w = 0;"
            " while (e) { const r = e.getBoundingClientRect();"
            " if (r.width > w && r.width < 0.6 * window.innerWidth) w = r.width;"
            " e = e.parentElement; } return w; }")))
        ctx.close()
    assert len(set(widths)) == 1 and widths[0] >= 24 * 16, widths


def test_presentation_mode_in_the_browser(class_page, docs_shot):
    page = class_page
    page.load_example1("View")
    pg = page.page
    size0 = float(pg.evaluate(
        "() => parseFloat(getComputedStyle(document.querySelector('.sfc-metrics b')).fontSize)"))
    before = page.canvas_pixels()
    pg.get_by_label("Presentation mode").check()
    page.wait_server(lambda s: page.app.view.presentation, what="presentation mode on")
    _wait(pg, "() => document.querySelector('.sfc-now.sfc-big')")
    size1 = float(pg.evaluate(
        "() => parseFloat(getComputedStyle(document.querySelector('.sfc-metrics b')).fontSize)"))
    assert size1 >= 1.5 * size0, (size0, size1)
    # the grid is drawn again, in high contrast: the free cells turn white
    after = page.wait_pixels_change(before, min_changed=5000)
    white = (after >= 250).all(axis=2).sum()
    assert white > 2 * max(1, (before >= 250).all(axis=2).sum()), white
    pg.get_by_role("tab", name="Run").click()
    _check_in_view(pg, narration=".sfc-narration")
    docs_shot(pg, "presentation")
    pg.get_by_role("tab", name="View").click()
    pg.get_by_label("Presentation mode").uncheck()
    page.wait_server(lambda s: not page.app.view.presentation, what="presentation mode off")
    pg.get_by_role("tab", name="Run").click()


def test_the_timeline_box_shows_seven_digits(class_page):
    # At iteration 10 the box read "169420" for step 1,694,204: viser's 3rem box cut it.
    page = class_page
    page.load_example1("Run")
    pg = page.page
    tl = page.app.panel.run.timeline
    try:
        tl.max = 1_694_204
        tl.value = 1_694_204  # type: ignore[misc]
        lab = pg.locator("label", has_text="Timeline").first
        slider_id = lab.get_attribute("for")
        box = pg.locator(f'[id="{slider_id}"]').locator("xpath=..").locator(
            "input.mantine-NumberInput-input")
        pg.wait_for_function("(e) => e.value === '1694204'", arg=box.element_handle())
        fits = box.evaluate("e => [e.scrollWidth, e.clientWidth]")
        assert fits[0] <= fits[1], f"the box cuts its digits: {fits}"
    finally:
        page.app.controller.reset()
        page.app.refresh()


def test_one_speed_control_in_steps_per_second(class_page):
    # There were three: a log10 slider showing "1.48", a steps/s box, and presets where
    # "3×" meant 5 steps/s.
    page = class_page
    page.load_example1("Run")
    pg = page.page
    body = pg.inner_text("body")
    assert "log10" not in body and "3×" not in body
    labels = pg.evaluate("() => Array.from(document.querySelectorAll('button'))"
                         ".map(b => b.innerText.trim()).filter(t => t.endsWith('/s'))")
    assert labels == ["1/s", "2/s", "5/s", "10/s", "20/s", "50/s", "100/s", "1k/s", "10k/s"]
    pg.get_by_role("button", name="5/s", exact=True).click()
    page.wait_server(lambda s: s.speed == 5, what="5/s: 5 steps/s")
    box = pg.get_by_label("Speed, steps/s", exact=True)
    pg.wait_for_function("(e) => e.value === '5'", arg=box.element_handle())
    box.fill("250")
    box.press("Enter")
    page.wait_server(lambda s: s.speed == 250, what="the box: 250 steps/s")
    # A rate the presets do not hold is still shown, in steps per second, in the status.
    pg.wait_for_function("() => document.body.innerText.includes('250 steps/s')")


def _legend_bottom(pg) -> float:
    return float(pg.evaluate(
        "() => document.querySelector('.sfc-legend').getBoundingClientRect().bottom"))


def _scene_legend_seen(page, img) -> list[str]:
    """The scene legend's entries whose swatch shows in its colour in the canvas picture
    ``img``, with letters (dark pixels) just right of it: read from the screenshot."""
    lg = page.app.view.scene_legend
    nodes = {n.name: n for n in lg.nodes}
    sw = nodes["/legend/swatches"]
    pts, cols = np.asarray(sw.points, float), np.asarray(sw.colors, int).reshape(-1, 3)
    cam = page.client().camera
    h, w = img.shape[:2]
    u, v, _ = page.app.view.project(cam, pts)
    shown = set()
    for (x, y), c in zip(zip(u * w, v * h), cols):
        if not (0 <= x < w and 0 <= y < h):
            continue
        patch = img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].reshape(-1, 3)
        if (np.abs(patch - c).sum(axis=1) < 40).any():
            shown.add((round(float(y)), tuple(c)))
    seen = []
    for i, text in enumerate(lg.texts):
        node = nodes[f"/legend/{i}"]
        (lx,), (ly,), _ = page.app.view.project(cam, np.asarray([node.position], float))
        x0, y0 = int(lx * w), int(ly * h)
        words = img[max(y0 - 4, 0):y0 + 4, x0:min(x0 + 60, w)]
        if words.size and (words.sum(axis=2) < 300).sum() >= 5 and any(
                abs(y - y0) <= 4 for y, _ in shown):
            seen.append(text)
    return seen


def test_the_legend_is_drawn_in_the_scene_when_the_panel_cannot_show_it(class_page,
                                                                        shots_dir, docs_shot):
    page = class_page
    page.load_example1("Run")
    pg, view = page.page, page.app.view
    try:
        # 1280 x 800: the panel shows the legend, so the scene does not (the panel's own
        # estimate of where its legend ends is the page's, within a few px)
        _wait(pg, "() => document.querySelector('.sfc-legend')")
        page.wait_server(lambda s: view.panel_legend_px is not None, what="the estimate")
        # The estimate is compared with the page's box only once the page shows the
        # legend the server estimated for: under load the page's panel lags the server's
        # by seconds (a clean CI at load 10 read 306 px estimated against 237 on the page
        # while the page still showed another state's legend).
        deadline = time.time() + 30
        while True:
            texts = page.app.panel.now.legend_texts
            shown = pg.evaluate("() => [...document.querySelectorAll('.sfc-legend-row')]"
                                ".map(r => r.innerText.replace(/\\s+/g, ' ').trim())")
            same = len(shown) == len(texts) and all(
                " ".join(t.split()) in r for t, r in zip(texts, shown))
            near = abs(view.panel_legend_px - _legend_bottom(pg)) < 20
            if (same and near) or time.time() > deadline:
                break
            time.sleep(0.2)
        assert same, ("the page never showed the server's legend", texts, shown)
        assert near, (view.panel_legend_px, _legend_bottom(pg),
                      page.app.panel.status.content, texts)
        assert not view.scene_legend.enabled and not view.scene_legend.nodes
        # a short window (a projector's, a browser zoomed in): the panel's legend ends
        # below the window, so the scene draws it beside the grid, whole in the canvas
        pg.set_viewport_size({"width": W, "height": 300})
        page.wait_server(lambda s: view.scene_legend.enabled and view.scene_legend.nodes,
                         what="the legend in the scene")
        _reset_scroll(pg)
        # the panel leaves its own out (the transport under it moves up)
        pg.wait_for_function("() => !document.querySelector('.sfc-legend')")
        want = list(view.scene_legend.texts)
        assert want == [e.text for e in legend_entries(page.snapshot(), view)]
        deadline = time.time() + 30
        while True:
            page.wait_frames(3)
            img = page.canvas_pixels()
            seen = _scene_legend_seen(page, img)
            if seen == want or time.time() > deadline:
                break
            time.sleep(0.3)
        pg.screenshot(path=str(shots_dir / "legend_in_scene.png"))
        docs_shot(pg, "legend_in_scene")
        assert seen == want, (seen, want)
        # the View tab's override: never (and back to the default)
        pg.get_by_role("tab", name="View").click()
        pg.get_by_label("Legend in the scene").click()
        pg.get_by_role("option", name="never").click()
        page.wait_server(lambda s: not view.scene_legend.nodes, what="the legend removed")
        view.set_legend_mode("auto")
        page.app.panel.view_tab.scene_legend.value = "when the panel cannot show it"
        page.wait_server(lambda s: view.scene_legend.nodes, what="the legend back")
    finally:
        view.set_legend_mode("auto")
        page.app.panel.view_tab.scene_legend.value = "when the panel cannot show it"
        pg.set_viewport_size({"width": W, "height": H})
        page.wait_server(lambda s: not view.scene_legend.enabled, what="no legend at 800")
        pg.get_by_role("tab", name="Run").click()


def test_the_legend_is_drawn_in_the_scene_while_the_panel_is_folded_away(class_page):
    # The panel's fold button (its top right corner): viser unmounts the panel's content at
    # the click, and the page says so in each frame's answer (viewer.SfcFrameAck.panel); the
    # canvas growing brings a frame.  Unfolded, the legend is the panel's again.
    page = class_page
    view = page.app.view
    pg = page.page
    page.load_example1("Run")
    page.wait_server(lambda s: view.panel_legend_px is not None and not view.scene_legend.enabled,
                     what="the panel's legend")
    fold = (W - 13, 7)
    try:
        pg.mouse.click(*fold)
        pg.wait_for_function("() => !document.querySelector('.sfc-now')")
        page.wait_server(lambda s: view.scene_legend.enabled and view.scene_legend.nodes,
                         what="the legend in the scene, the panel folded")
        pg.mouse.click(*fold)
        pg.wait_for_function("() => !!document.querySelector('.sfc-legend')")
        page.wait_server(lambda s: not view.scene_legend.enabled, what="the legend back")
    finally:
        if not pg.evaluate("() => !!document.querySelector('.sfc-now')"):
            pg.mouse.click(*fold)
        page.wait_server(lambda s: not view.scene_legend.enabled, what="no legend at 800")


def test_compare_side_by_side_keeps_bs_right_column_in_view_as_the_canvas_narrows(
        class_page, shots_dir):
    # B's right columns went under the panel when the tab's camera had been framed for a
    # canvas wider than the one it got (the panel docked after the first camera message).
    from app.scene.compare_grid import OFFSET
    from app.scene.geometry import WORLD

    page = class_page
    app = page.app
    page.load_example1("Run")
    app.controller.set_agents(3)
    app.controller.set_compare("moore", None)
    pg = page.page
    try:
        page.wait_server(lambda s: s.compare is not None, what="compare on")
        # Three agents a side at 1280 x 800: two rows of numbers and four lines of
        # narration push the Timeline below the window, so the legend goes into the scene
        # (under both grids) and the panel leaves its own out: the transport, down to the
        # Timeline, the narration and the metrics are in view (the Timeline ended at 881).
        app.controller.step(12)
        page.wait_server(lambda s: app.view.scene_legend.enabled, what="the legend in the scene")
        pg.wait_for_function("() => !document.querySelector('.sfc-legend')")
        _reset_scroll(pg)
        timeline = pg.evaluate("""() => { const l = [...document.querySelectorAll('label')]
            .find((e) => e.textContent.trim() === 'Timeline');
            const i = document.getElementById(l.getAttribute('for'));
            return (i || l).getBoundingClientRect().bottom; }""")
        assert timeline <= H, f"the Timeline ends at {timeline} px, below the window"
        _in_view(pg, ".sfc-narration", "the narration")
        _in_view(pg, ".sfc-metrics", "the metrics")
        pg.set_viewport_size({"width": 1100, "height": H})  # the canvas 892 -> 712 px
        deadline = time.time() + 30
        while True:
            time.sleep(0.3)
            page.wait_frames(3)
            cam = page.client().camera
            # B's right column: its cells' centres and the grid's right edge, as seen
            side = page.snapshot().compare.side
            c = WORLD / side
            col = np.array([[OFFSET + WORLD - c / 2, (y + 0.5) * c, 0.0] for y in range(side)]
                           + [[OFFSET + WORLD, WORLD / 2, 0.0], [0.0, WORLD / 2, 0.0]])
            u, v, _ = app.view.project(cam, col)
            if ((u > 0) & (u < 1)).all() or time.time() > deadline:
                break
        img = page.canvas_pixels()
        pg.screenshot(path=str(shots_dir / "compare_narrow.png"))
        assert ((u > 0) & (u < 1)).all(), f"B's right column or A's left edge out of view: {u}"
        box = page.canvas_box()
        panel_x = pg.evaluate("() => document.querySelector('.sfc-now')"
                              ".getBoundingClientRect().left")
        assert box["x"] + u.max() * box["width"] < panel_x, "under the panel"
        # ... and drawn there: B's right column's cells are not the page's background
        h, w = img.shape[:2]
        px = img[(v[:side] * h).astype(int), (u[:side] * w).astype(int) - 6]
        assert (np.abs(px - 255).sum(axis=1) > 10).all(), px  # the canvas is white
    finally:
        app.controller.set_compare("off")
        app.controller.set_agents(1)
        pg.set_viewport_size({"width": W, "height": H})
        page.wait_server(lambda s: s.compare is None, what="compare off")

"""Issue 30 in real headless Chromium: the Files tab's "Save as test case" writes the map on
screen with an ``expect`` from its run, the page is reloaded, "Check all" runs the gallery's
cases and the card says pass; a case with a bound its run breaks says fail; "Open" loads a
case."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from conftest import Page

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def cases_viewer(tmp_path_factory):
    from app.viewer import build_app

    folder = tmp_path_factory.mktemp("cases")
    old = os.environ.get("SFC_VIEWER_CASES")
    os.environ["SFC_VIEWER_CASES"] = str(folder)
    try:
        app = build_app("127.0.0.1", 0, None, tmp_path_factory.mktemp("autosave") / "last.json")
    finally:
        if old is None:
            os.environ.pop("SFC_VIEWER_CASES", None)
        else:
            os.environ["SFC_VIEWER_CASES"] = old
    app.cases_folder = folder
    yield app
    app.stop()


@pytest.fixture(scope="module")
def cpage(browser, cases_viewer):
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    p = Page(ctx.new_page(), cases_viewer)
    p.open()
    yield p
    ctx.close()


def _cards_text(page) -> str:
    return page.evaluate("() => Array.from(document.querySelectorAll('.sfc-case'))"
                         ".map(e => e.innerText).join('\\n')")


def _wait_file(folder, pattern: str, timeout: float = 30.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        found = sorted(folder.glob(pattern))
        if found:
            return found
        time.sleep(0.1)
    raise AssertionError(f"no {pattern} in {folder}")


@pytest.mark.screenshots
def test_save_as_test_case_reload_check_all_pass(cpage: Page, docs_shot) -> None:
    page, app = cpage.page, cpage.app
    folder = app.cases_folder
    cpage.load_example1("Files")
    # viser's text input has a label whose "for" names no element: reach it from its row
    name = page.locator("label", has_text="Case name").locator("xpath=ancestor::div[2]")
    name.locator("input").fill("Browser case")
    name.locator("input").press("Tab")
    margin = page.get_by_label("Margin %")
    margin.fill("10")
    margin.press("Tab")
    # before saving, the panel shows what a save would write beside this run's values
    page.wait_for_function("() => document.body.innerText.includes('moves ≤ 62 (56)')")
    assert "reachable = 51 (51)" in page.inner_text("body")
    page.get_by_role("button", name="Save as test case").click()
    (path,) = _wait_file(folder, "Browser_case*.json")
    doc = json.loads(path.read_text())
    assert doc["name"] == "Browser case"
    # Example 1 runs 56 moves; 10 % of slack over it, and the map's reachable cells exact
    assert doc["expect"]["moves"] == {"max": 62}
    assert doc["expect"]["reachable"] == {"equals": 51}
    assert doc["expect"]["coverage"] == {"min": 90.0}
    # a second case from the same map, pinned to fewer moves than the run makes: it must fail
    bad = dict(doc, name="Too few moves", expect={"moves": {"max": 40}})
    (folder / "too_few.json").write_text(json.dumps(bad))

    page.reload()
    cpage.open()
    page.get_by_role("tab", name="Files").click()
    page.wait_for_function("() => Array.from(document.querySelectorAll('.sfc-case'))"
                           ".some(e => e.innerText.includes('Browser case'))")
    # the card's thumbnail is the map and its path: dark obstacles and blue path pixels
    thumb = page.locator(".sfc-case img").first
    import io

    import imageio.v3 as iio

    rgb = iio.imread(io.BytesIO(thumb.screenshot()))[..., :3].astype(int)
    assert ((rgb.sum(axis=2) < 200).sum()) > 50  # obstacles
    assert ((rgb[..., 2] - rgb[..., 0] > 80).sum()) > 50  # the path in blue
    assert "not checked" in _cards_text(page)

    page.get_by_role("button", name="Check all").click()
    page.wait_for_function("() => Array.from(document.querySelectorAll('.sfc-case'))"
                           ".every(e => !e.innerText.includes('not checked'))",
                           timeout=120_000)
    text = _cards_text(page)
    by_case = page.evaluate(
        "() => Object.fromEntries(Array.from(document.querySelectorAll('.sfc-case'))"
        ".map(e => [e.querySelector('b').innerText,"
        " e.querySelector('.sfc-case-status').innerText]))")
    assert by_case == {"Browser case": "✓ pass", "Too few moves": "✗ fail"}, by_case
    assert "moves 56 (expected <= 40)" in text
    page.wait_for_function("() => document.body.innerText.includes('1 passed, 1 failed')")
    page.locator(".sfc-case").last.scroll_into_view_if_needed()
    docs_shot(page, "cases_gallery")

    # a click on a case loads it
    app.controller.load_static("annulus")
    cpage.wait_server(lambda s: s.iteration == 4, what="annulus loaded")
    page.get_by_role("button", name="Open Browser case").click()
    snap = cpage.wait_server(lambda s: s.iteration == 3 and s.scenario_name == "Browser case",
                             what="the case loaded")
    assert np.asarray(snap.cells).shape[0] == 64

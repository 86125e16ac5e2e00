"""Compare mode in real headless Chromium: the Compare folder's checkbox and B-strategy
dropdown turn on a second run, Run to end finishes both, the metrics table shows A's and B's
columns side by side, and B's path shows in its own colour on the canvas."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from app.scene.palette import COMPARE_RGB

pytestmark = pytest.mark.browser


def _colour_pixels(img: np.ndarray, rgb) -> int:
    return int((np.abs(img - np.array(rgb, np.int16)).sum(axis=2) < 60).sum())


def _choose(page, label: str, option: str) -> None:
    """Pick an option of a viser dropdown (a Mantine Select) by its label."""
    box = page.page.get_by_label(label, exact=True)
    box.click()
    page.page.get_by_role("option", name=option, exact=True).click()


def test_compare_two_strategies_side_by_side(page, shots_dir):
    c = page.app.controller
    c.load_static("example1")
    c.set_compare(None, None)
    page.wait_server(lambda s: s.iteration == 3 and s.t == 0 and s.compare is None,
                     what="Example 1 loaded, compare off")
    page.page.get_by_role("tab", name="Run").click()
    page.wait_frames(3)
    before = page.canvas_pixels()
    assert _colour_pixels(before, COMPARE_RGB) < 20  # no run B drawn yet

    # B's strategy first (compare still off: nothing runs), then the checkbox turns it on,
    # then another strategy for B from the dropdown restarts B with it.
    _choose(page, "B strategy", "nearest")
    page.page.get_by_label("Compare with run B").check()
    page.wait_server(lambda s: s.compare is not None and s.compare.strategy == "nearest",
                     what="compare on with nearest")
    _choose(page, "B strategy", "ba-star")
    page.wait_server(lambda s: s.compare is not None and s.compare.strategy == "ba-star",
                     what="B's strategy ba-star")
    assert c.compare == (None, "ba-star")

    page.page.get_by_role("button", name="Run to end").click()
    snap = page.wait_server(lambda s: getattr(s.mode, "value", s.mode) == "finished",
                            what="both runs to finish")
    assert snap.metrics["moves"] == 56 and snap.compare.metrics["moves"] == 69

    # Both metric columns in the panel's text.
    deadline = time.time() + 30
    body = ""
    while time.time() < deadline:
        body = page.page.inner_text("body")
        if re.search(r"moves\s+56\s+69", body):
            break
        time.sleep(0.2)
    assert re.search(r"moves\s+56\s+69", body), "the metrics table has no B column"
    assert re.search(r"A: hilbert, paper\s+·\s+B: hilbert, ba-star", body)
    assert re.search(r"revisits\s+6\s+19", body)

    # B's path in its own colour on the canvas (and A's red path still there).
    deadline = time.time() + 30
    img = page.canvas_pixels()
    while _colour_pixels(img, COMPARE_RGB) < 400 and time.time() < deadline:
        time.sleep(0.25)
        img = page.canvas_pixels()
    page.page.screenshot(path=str(shots_dir / "10_compare.png"))
    assert _colour_pixels(img, COMPARE_RGB) >= 400, "run B's colour is not on the canvas"
    from app.scene.palette import PATH_RGB

    assert _colour_pixels(img, PATH_RGB) >= 400, "run A's path is not on the canvas"

    # Off again: B's colour leaves the canvas, the table has one column.
    page.page.get_by_label("Compare with run B").uncheck()
    page.wait_server(lambda s: s.compare is None, what="compare off")
    deadline = time.time() + 30
    while _colour_pixels(img, COMPARE_RGB) >= 20 and time.time() < deadline:
        time.sleep(0.25)
        img = page.canvas_pixels()
    assert _colour_pixels(img, COMPARE_RGB) < 20
    assert "B: hilbert" not in page.page.inner_text("body")

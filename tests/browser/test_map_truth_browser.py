"""The drawn map in real Chromium (issue 9, item 1): a curve switch shows the carried-over
view with a note and a "Keep this view" button, switching back shows the drawn map's pixels
exactly, and Undo in the panel takes a click back, on screen and on the server."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.browser


def _choose(page, label: str, option: str) -> None:
    """Pick an option of a viser dropdown (a Mantine Select) by its label."""
    page.page.get_by_label(label, exact=True).first.click()
    page.page.get_by_role("option", name=option, exact=True).click()


def _cell_colours(page) -> np.ndarray:
    """The colour of every cell (a 5 x 5 patch's median), read off a screenshot
    once two in a row agree: the camera may move a pixel on a new grid, the cells may not."""
    view = page.app.view
    side = view.side
    box = page.canvas_box()
    # a quarter cell off the centre, down and right: clear of the curve (through the
    # centres), the waypoint labels (top left) and the agent's disc
    cells = [(x + 0.3, y - 0.3) for y in range(side) for x in range(side)]
    u, v, _ = view.project(page.client().camera, view.cell_centres_world(cells))
    uv = [(int(a * box["width"]), int(b * box["height"])) for a, b in zip(u, v)]
    prev = None
    for _ in range(40):
        page.wait_frames(2)
        img = page.canvas_pixels()
        now = np.array([np.median(img[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3), axis=0)
                        for u, v in uv])
        if prev is not None and np.abs(now - prev).max() <= 8:
            return now
        prev = now
    return prev


def test_switching_curve_and_back_restores_the_pixels_and_undo_takes_a_click_back(page):
    page.load_example1("Edit")
    x, y = 4, 4
    v = page.app.view._order[y, x]
    px, py = page.cell_xy(x, y)
    page.page.mouse.click(px, py)
    page.wait_server(lambda s: bool(s.blocked[v]), what="cell (4, 4) blocked")
    drawn = _cell_colours(page)
    before_switch = page.canvas_pixels()
    body = page.page.inner_text("body")
    assert "Example 1: normal obstacles (edited)" in body
    assert "Undo toggle (4, 4)" in body

    _choose(page, "Curve", "peano")
    page.wait_server(lambda s: s.curve == "peano", what="peano")
    page.page.get_by_text("a view carried over by area from the map drawn on hilbert 8×8",
                          exact=False).first.wait_for()
    assert page.page.get_by_role("button", name="Keep this view as the map").is_visible()
    page.wait_pixels_change(before_switch, min_changed=500)

    _choose(page, "Curve", "hilbert")
    page.wait_server(lambda s: s.curve == "hilbert", what="hilbert again")
    back = _cell_colours(page)
    differ = np.flatnonzero(np.abs(back - drawn).max(axis=1) > 24)
    assert differ.size == 0, f"cells {differ.tolist()} look other than on the drawn map"
    assert not page.page.get_by_role("button", name="Keep this view as the map").is_visible()

    # Undo three times in the panel: the two curve changes, then the click.
    for label in ("Undo curve hilbert", "Undo curve peano", "Undo toggle (4, 4)"):
        page.page.get_by_role("button", name=label).click()
        page.wait_server(lambda s, lab=label: s.undo_label != lab[5:], what=label)
    s = page.wait_server(lambda s: not s.blocked[v], what="the click undone")
    assert s.curve == "hilbert" and s.redo_label == "toggle (4, 4)"
    page.page.get_by_role("button", name="Redo toggle (4, 4)").wait_for()

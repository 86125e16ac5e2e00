"""Mosaics in real headless Chromium: a 4-region mosaic loads, the Edit tab's Regions folder
picks a region and "Split into four" splits it, and the finer grid appears in that quadrant
of the canvas while the server's mosaic has seven regions."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.palette import HANDOVER_RGB

pytestmark = pytest.mark.browser


def _choose(page, label: str, option: str) -> None:
    """Pick an option of a viser dropdown (a Mantine Select) by its label."""
    box = page.page.get_by_label(label, exact=True)
    box.scroll_into_view_if_needed()
    box.click()
    page.page.get_by_role("option", name=option, exact=True).click()


def test_split_a_region_shows_its_finer_grid(page, shots_dir):
    c = page.app.controller
    c.load_static("nonuniform_mosaic")
    page.wait_server(lambda s: s.regions is not None and len(s.regions) == 4 and s.t == 0,
                     what="the 4-region mosaic loaded")
    page.page.get_by_role("tab", name="Edit").click()
    page.wait_frames(3)
    # The top-right quadrant (region 2, iteration 1: 2 x 2 cells of 8 x 8 finest cells).
    (x0, y0), (x1, y1) = page.cell_xy(17, 17), page.cell_xy(30, 30)
    box = page.canvas_box()
    region = (min(x0, x1) - box["x"], min(y0, y1) - box["y"],
              max(x0, x1) - box["x"], max(y0, y1) - box["y"])
    before = page.canvas_pixels()

    _choose(page, "Region", "2: (0.5, 0.5) side 0.5, iteration 1")
    button = page.page.get_by_role("button", name="Split into four")
    button.scroll_into_view_if_needed()
    button.click()
    snap = page.wait_server(lambda s: s.regions is not None and len(s.regions) == 7,
                            what="region 2 split into four")
    assert [r.iteration for r in snap.regions] == [4, 2, 1, 1, 1, 1, 3]
    assert len(snap.cells) == 340 + 12
    after = page.wait_pixels_change(before, region=region, min_changed=50)
    page.page.screenshot(path=str(shots_dir / "30_mosaic_split.png"))
    # the change is the new grid lines inside that quadrant
    rx0, ry0, rx1, ry1 = (int(round(v)) for v in region)
    diff = np.abs(after - before).sum(axis=2) > 30
    assert diff[ry0:ry1, rx0:rx1].sum() >= 50
    assert not any(e.startswith(("Split", "Region")) for e in page.app.panel.errors)


def test_handover_crossing_marks_a_b_c_as_the_agent_reaches_them(page, shots_dir):
    """The labels are drawn in WebGL (viser's label renderer), so the check is on pixels:
    stepping from B onto C draws the B -> C step in the handover colour there, which no
    other layer uses."""
    c = page.app.controller
    c.load_static("nonuniform_mosaic")
    page.wait_server(lambda s: s.regions is not None and len(s.regions) == 4,
                     what="the 4-region mosaic loaded")
    page.page.get_by_role("tab", name="Edit").click()
    _choose(page, "Crossing", "handover")
    snap = page.wait_server(lambda s: s.crossing == "handover", what="the handover crossing")
    assert snap.t == 0 and snap.handovers == ()
    c.run_to_end()
    first = c.snapshot().handovers[0]
    cc, t_b = first.c, first.t_b
    c.scrub(t_b)  # the agent stands on B, C not yet sensed
    s = page.wait_server(lambda s: s.t == t_b, what="scrubbed to B")
    page.wait_frames(5)
    view = page.app.view
    assert set(view.handover_nodes) == {(0, "A"), (0, "B")}
    cx, cy = (int(v) for v in s.cells[cc])
    k = int(s.cell_block[cc])
    (x0, y0), (x1, y1) = page.cell_xy(cx, cy), page.cell_xy(cx + k - 1, cy + k - 1)
    box = page.canvas_box()
    pad = 12
    region = (min(x0, x1) - box["x"] - pad, min(y0, y1) - box["y"] - pad,
              max(x0, x1) - box["x"] + pad, max(y0, y1) - box["y"] + pad)
    before = page.canvas_pixels()
    c.step()  # onto C
    page.wait_server(lambda s: s.current == cc, what="the agent on C")
    page.wait_pixels_change(before, region=region, min_changed=20)
    assert {(0, "C"), (0, "BC")} <= set(view.handover_nodes)
    rx0, ry0, rx1, ry1 = (max(0, int(round(v))) for v in region)

    def teal(px) -> int:
        near = np.abs(px[ry0:ry1, rx0:rx1, :3].astype(int) - np.array(HANDOVER_RGB)) < 25
        return int(near.all(axis=2).sum())

    assert teal(before) < 5
    # the new node may land a frame or two after the agent's move
    deadline = time.monotonic() + 30
    while teal(after := page.canvas_pixels()) < 10 and time.monotonic() < deadline:
        page.wait_frames(2)
    assert teal(after) >= 10
    page.page.screenshot(path=str(shots_dir / "31_mosaic_handover.png"))
    assert not any(e.startswith("Crossing") for e in page.app.panel.errors)

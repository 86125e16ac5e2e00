"""Mosaics in real headless Chromium: a 4-region mosaic loads, the Edit tab's Regions folder
picks a region and "Split into four" splits it, and the finer grid appears in that quadrant
of the canvas while the server's mosaic has seven regions."""

from __future__ import annotations

import numpy as np
import pytest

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
    assert [r[4] for r in snap.regions] == [4, 2, 1, 1, 1, 1, 3]
    assert len(snap.cells) == 340 + 12
    after = page.wait_pixels_change(before, region=region, min_changed=50)
    page.page.screenshot(path=str(shots_dir / "30_mosaic_split.png"))
    # the change is the new grid lines inside that quadrant
    rx0, ry0, rx1, ry1 = (int(round(v)) for v in region)
    diff = np.abs(after - before).sum(axis=2) > 30
    assert diff[ry0:ry1, rx0:rx1].sum() >= 50
    assert not any(e.startswith(("Split", "Region")) for e in page.app.panel.errors)

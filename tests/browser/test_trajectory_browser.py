"""The trajectory in real headless Chromium (issue 14): finish Example 1, turn Trajectory on
in the Run tab, see the curve and the footprint drawn on the canvas, change R and see the
certificate change, download the trajectory CSV from the Files tab."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.scene.palette import TRAJECTORY_RGB

pytestmark = pytest.mark.browser


def _near(img: np.ndarray, rgb, tol: int = 40) -> int:
    return int((np.abs(img - np.array(rgb, np.int16)).sum(axis=2) < tol).sum())


def _navy(img: np.ndarray) -> int:
    """Pixels of the curve's near-black navy (TRAJECTORY_RGB, which the renderer draws
    darker still, about (3, 15, 44)); the detected obstacles' grey-black is not."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    assert TRAJECTORY_RGB[2] > TRAJECTORY_RGB[0] + 30
    return int(((r < 25) & (g < 40) & (b > 30) & (b < 75) & (b > r + 25)).sum())


def test_trajectory_on_a_finished_run_change_r_download_csv(page, shots_dir):
    app = page.app
    page.load_example1("Run")
    page.page.get_by_role("button", name="Run to end").click()
    page.wait_server(lambda s: s.mode.value == "finished", what="the run to finish")
    page.wait_frames(3)
    before = page.canvas_pixels()
    dark_before = _navy(before)

    page.page.get_by_label("Show trajectory", exact=True).check()
    page.page.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/trajectory/curve/0']"
        " && window.__viserMutable.nodeRefFromName['/trajectory/footprint']")
    page.wait_text("max curvature")
    assert "R = 0.5, a = 0.25" in page.page.inner_text("body")
    # The curve (near-black) and the footprint's green shade over the grid.
    deadline = time.time() + 30
    while True:
        img = page.canvas_pixels()
        dark, green = _navy(img), _near(img, (0x9C, 0xC9, 0xA0), 60)
        if dark > dark_before + 300 and green > 500 or time.time() > deadline:
            break
        time.sleep(0.25)
    page.page.screenshot(path=str(shots_dir / "30_trajectory_on.png"))
    assert dark > dark_before + 300, (dark_before, dark)
    assert green > 500, green
    res = app.view.trajectory.drawn
    assert res is not None and res.settings.turning_radius == 0.5
    cert_before = app.panel.trajectory_md.content

    box = page.page.get_by_label("R (turning radius)", exact=True)
    box.fill("0.3")
    box.press("Enter")
    page.wait_text("R = 0.3, a = 0.25")
    page.wait_server(lambda s: app.view.trajectory.drawn is not None
                     and app.view.trajectory.drawn.settings.turning_radius == 0.3,
                     what="the trajectory redrawn with R = 0.3")
    assert app.panel.trajectory_md.content != cert_before
    assert "1/R = 3.333" in page.page.inner_text("body")
    page.wait_frames(3)
    page.page.screenshot(path=str(shots_dir / "31_trajectory_r03.png"))
    page.page.get_by_text("min clearance to detected O").scroll_into_view_if_needed()
    page.page.screenshot(path=str(shots_dir / "32_trajectory_certificate.png"))

    # A bad R: one message naming the field, the control back on 0.3.
    box.fill("-2")
    box.press("Enter")
    deadline = time.time() + 20
    while not any(e.startswith("Trajectory: R (turning radius): -2") for e in app.panel.errors):
        assert time.time() < deadline, app.panel.errors
        time.sleep(0.1)
    deadline = time.time() + 20
    while box.input_value() != "0.3":
        assert time.time() < deadline, box.input_value()
        time.sleep(0.1)

    page.page.get_by_role("tab", name="Files").click()
    with page.page.expect_download() as dl:
        page.page.get_by_role("button", name="Download trajectory CSV").click()
    path = dl.value.path()
    assert dl.value.suggested_filename == "trajectory.csv"
    rows = open(path).read().splitlines()
    assert rows[0] == "x,y,heading,curvature,s,gear"
    samples = app.view.trajectory.drawn.agents[0].trajectory.samples
    assert len(rows) - 1 == len(samples)
    table = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    np.testing.assert_allclose(table[:, :5], samples, rtol=1e-8, atol=1e-8)  # %.9g
    assert set(table[:, 5]) <= {1.0, -1.0}
    assert np.abs(table[:, 3]).max() == pytest.approx(1 / 0.3)
    assert all(u.startswith("http://127.0.0.1") or u.startswith("ws://127.0.0.1")
               or u.startswith("data:") or u.startswith("blob:") for u in page.requests)

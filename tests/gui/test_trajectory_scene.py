"""The trajectory in the scene (issue 14): the Run tab's toggle draws the curve over the grid
path (its vertices on the core's samples), the footprint image shades the robot's disc
along it and nothing else, fallbacks and violations are marked, the certificate shows under
the metrics; the drawing follows R, a step and a new grid, and goes with the toggle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.scene.geometry import WORLD
from app.scene.palette import AGENT_COLOURS
from app.scene.trajectory import (
    CHORD_PX,
    MAX_LINE_SEGMENTS,
    SCREEN_PX,
    SCREEN_PX_3D,
    agent_rgb,
    drawn_indices,
    stamp_discs,
)


def _show(app, on: bool = True):
    app.panel.trajectory.set_enabled(on)
    app.refresh()
    app.panel.sync(app.controller.snapshot(), force=True)
    return app.view.trajectory


def _seg_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point p (k, 2) to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.hypot(*(p - (a + t[:, None] * ab)).T)


def test_the_drawn_line_keeps_within_a_third_of_a_pixel_of_every_sample(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.run_to_end()
    res = app.view.trajectory.overlay.current(c.snapshot())
    samples = res.agents[0].trajectory.samples
    px = SCREEN_PX / 8
    keep = drawn_indices(samples, px)
    assert keep[0] == 0 and keep[-1] == len(samples) - 1
    assert len(keep) < len(samples) / 2
    # A straight stretch is one segment: none of its inner samples is kept.
    straight = np.abs(samples[:, 3]) < 1e-9
    inner = straight[1:-1] & straight[:-2] & straight[2:]
    moved = np.abs(np.diff(samples[:, :2], axis=0)).sum(axis=1) > 1e-12
    inner &= moved[:-1] & moved[1:]  # not a pivot's ends (a turn in place)
    assert not np.isin(np.flatnonzero(inner) + 1, keep).any()
    xy = samples[:, :2]
    worst = 0.0
    for i, j in zip(keep[:-1], keep[1:]):
        worst = max(worst, float(_seg_distance(xy[i:j + 1], xy[i], xy[j]).max()))
    assert worst * px <= CHORD_PX + 1e-6


def test_stamped_discs_are_the_texels_within_the_radius() -> None:
    rng = np.random.default_rng(3)
    uv = rng.uniform(0, 40, size=(30, 2))
    for r in (0.4, 0.5, 1.0, 3.7, 16.0):
        got = np.zeros((40, 40), np.uint8)
        stamp_discs(got, uv, r, 5)
        jj, ii = np.mgrid[0:40, 0:40]
        centres = np.stack([ii + 0.5, jj + 0.5], axis=-1).reshape(-1, 2)
        d = np.min(np.hypot(*(centres[:, None, :] - uv[None]).transpose(2, 0, 1)), axis=1)
        want = (d <= r).reshape(40, 40)
        np.testing.assert_array_equal(got == 5, want)


def test_the_toggle_draws_curve_footprint_and_marks_over_a_finished_run(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.run_to_end()
    layer = app.view.trajectory
    assert layer.drawn is None and not layer.lines  # off by default
    layer = _show(app)
    res = layer.drawn
    assert res is not None and len(res.agents) == 1
    traj = res.agents[0].trajectory
    cell = WORLD / 8
    # The curve: one line node, on the samples, in the trajectory's colour.
    node = layer.lines[0]
    pts = np.asarray(node.points)
    assert pts.shape[1:] == (2, 3)
    np.testing.assert_allclose(pts[0, 0, :2], traj.samples[0, :2] * cell, atol=1e-5)
    np.testing.assert_allclose(pts[-1, 1, :2], traj.samples[-1, :2] * cell, atol=1e-5)
    on_samples = np.hypot(*(pts[:, 0, None, :2] / cell - traj.samples[None, :, :2]
                            ).transpose(2, 0, 1)).min(axis=1)
    assert on_samples.max() < 1e-5
    assert tuple(np.asarray(node.colors).reshape(-1, 3)[0]) == agent_rgb(None)[0]
    # The footprint: every sample's texel shaded, no blocked cell's centre (the trajectory
    # keeps 0.5 from every blocked cell, so with a = 0.25 their centres are never reached).
    raster = layer.raster
    per = raster.shape[0] // 8
    uv = np.floor(traj.samples[:, :2] * per).astype(int)
    assert (raster[uv[:, 1], uv[:, 0]] > 0).all()
    snap = c.snapshot()
    for x, y in np.asarray(snap.cells)[np.asarray(snap.blocked)]:
        cx, cy = int((x + 0.5) * per), int((y + 0.5) * per)
        assert raster[cy, cx] == 0
    shaded = (raster > 0).sum() / per ** 2  # cells' worth of area
    length = res.agents[0].certificate.length
    assert 0.5 * length * 0.5 < shaded < 0.5 * length + math.pi * 0.25 ** 2 * 4 + 1
    # Example 1's reversals are pivots: one diamond each, where the core says.
    fb = traj.fallbacks
    assert fb and layer.fallbacks["pivot"] is not None
    np.testing.assert_allclose(np.asarray(layer.fallbacks["pivot"].points)[:, :2],
                               [(f.x * cell, f.y * cell) for f in fb if f.kind == "pivot"],
                               atol=1e-5)
    assert res.violations == 0 and layer.violations is None
    text = app.panel.trajectory_md.content
    assert "max curvature" in text and "2.000" in text and f"{len(fb)} pivot" in text
    # Off: every node goes, the certificate too.
    layer = _show(app, False)
    assert layer.drawn is None and not layer.lines and layer.footprint is None
    assert app.panel.trajectory_md.content == ""


def test_violations_are_marked_in_red_where_the_certificate_says(app) -> None:
    """A robot wider than the corridors (a = 0.6): clearance violations, each a red point
    on its sample, and the certificate's rows say which limit failed."""
    c = app.controller
    c.load_static("example1")
    c.run_to_end()
    app.panel.trajectory.apply(robot_radius=0.6)
    layer = _show(app)
    res = layer.drawn
    viol = res.agents[0].certificate.violations
    assert viol and layer.violations is not None
    cell = WORLD / 8
    samples = res.agents[0].trajectory.samples
    want = np.unique(np.round(samples[sorted({v.sample for v in viol}), :2] * cell, 4), axis=0)
    got = np.unique(np.round(np.asarray(layer.violations.points, np.float64)[:, :2], 4), axis=0)
    np.testing.assert_allclose(got, want, atol=1e-5)
    assert tuple(np.asarray(layer.violations.colors).reshape(-1, 3)[0]) == (255, 0, 0)
    text = app.panel.trajectory_md.content
    assert "**✗**" in text and f"| violations | {len(viol)} |" in text


def test_the_drawing_follows_r_a_step_and_a_new_grid(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.step(12)
    layer = _show(app)
    first = layer.drawn
    n0 = len(layer.lines[0].points)
    app.refresh()  # nothing changed: nothing redrawn
    assert layer.drawn is first
    app.panel.trajectory.apply(turning_radius=0.3)
    app.refresh()
    assert layer.drawn is not first and layer.drawn.settings.turning_radius == 0.3
    assert app.panel.trajectory.turning_radius.value == 0.3
    c.step(5)
    app.refresh()
    assert layer.drawn.t == c.snapshot().t
    assert len(layer.lines[0].points) > n0
    c.set_iteration(4)
    app.refresh()
    assert layer.drawn is not None and layer.drawn.t == 0 and not layer.lines  # one waypoint
    c.step(4)
    app.refresh()
    assert len(layer.drawn.agents[0].trajectory.path) == 5 and layer.lines


def test_a_refused_value_is_one_message_and_the_control_goes_back(app) -> None:
    panel = app.panel
    ctl = panel.trajectory
    ctl.robot_radius.value = -1.0
    panel.guard("Trajectory", lambda: ctl.apply(robot_radius=-1.0), None)
    assert panel.errors[-1].startswith("Trajectory: a (robot radius): -1 must be")
    assert ctl.robot_radius.value == 0.25 and ctl.overlay.settings.robot_radius == 0.25
    panel.guard("Trajectory", lambda: ctl.apply(turning_radius="x"), None)
    assert panel.errors[-1] == "Trajectory: R (turning radius): 'x' is not a number"
    assert len(panel.errors) == 2  # one message each, nothing else


def test_several_agents_draw_one_curve_each_in_its_colour(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.set_agents(3)
    c.run_to_end()
    layer = _show(app)
    assert sorted(layer.lines) == [0, 1, 2]
    for i in range(3):
        rgb = tuple(np.asarray(layer.lines[i].colors).reshape(-1, 3)[0])
        assert rgb == agent_rgb(i)[0]
        assert agent_rgb(i)[1] == AGENT_COLOURS[i]
    assert "3 agents" in app.panel.trajectory_md.content


def test_each_method_draws_and_a_switch_to_dubins_takes_its_r(app) -> None:
    """Dubins needs R > d/2: switching to it with R = 0.5 takes the demo's R = 0.6 (just
    above d/2, issue 22), and says so; each method's curve is drawn with the certificate's
    curvature limit."""
    c = app.controller
    c.load_static("example1")
    c.run_to_end()
    layer = _show(app)
    panel = app.panel
    panel.guard("Trajectory", lambda: panel.trajectory.apply(method="dubins"), None)
    assert panel.notices[-1].startswith("Trajectory: R (turning radius) set to 0.6:")
    assert panel.trajectory.turning_radius.value == 0.6
    for method in ("dubins", "spline", "arc"):
        if method != "dubins":
            panel.guard("Trajectory", lambda m=method: panel.trajectory.apply(method=m), None)
        app.refresh()
        res = layer.drawn
        assert res.settings.method == method and not res.error, res.error
        cert = res.agents[0].certificate
        assert cert.curvature_limit == pytest.approx(1 / res.settings.turning_radius)
        assert layer.lines[0] is not None
    assert res.settings.turning_radius == 0.5  # back on arc: its default again


def test_a_drones_trajectory_on_voxels_is_drawn_in_3d_on_smooths_samples(app) -> None:
    """On voxels (issue 26) the curve is a 3D line whose every vertex is one of the samples
    ``smooth --json`` gives for the same run (in the voxels' own space), both ends and
    every pivot included; the certificate in the panel is the CLI's; no footprint."""
    import json

    from helpers import STATIC, run_cli

    c = app.controller
    c.load_static("warehouse_3d")
    c.run_to_end()
    layer = _show(app)
    doc = json.loads(run_cli("smooth", str(STATIC / "warehouse_3d.json"), "--json").stdout)
    assert doc["dim"] == 3 and layer.drawn is not None and len(layer.drawn.agents) == 1
    samples = np.asarray(doc["samples"], np.float64)
    cell = WORLD / 16
    segs = np.asarray(layer.lines[0].points, np.float64)
    pts = np.concatenate([segs[:1, 0], segs[:, 1]]) / cell  # the line's vertices, in voxels
    assert np.array_equal(segs[1:, 0], segs[:-1, 1])  # one unbroken polyline
    keep = drawn_indices(samples, SCREEN_PX_3D / 16)
    assert len(keep) <= MAX_LINE_SEGMENTS  # else thinned evenly: not what is read here
    np.testing.assert_allclose(pts, samples[keep, :3], atol=1e-5)
    assert len(keep) > 100 and keep[0] == 0 and keep[-1] == len(samples) - 1
    # the line leaves the plane: it climbs through the warehouse's floors
    assert np.ptp(pts[:, 2]) > 5
    # every vertex between two kept samples is within a third of a pixel of the arc
    worst = 0.0
    for i, j in zip(keep[:-1], keep[1:]):
        seg = samples[i:j + 1, :3]
        ab = seg[-1] - seg[0]
        t = np.clip(((seg - seg[0]) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        worst = max(worst, float(np.linalg.norm(seg - (seg[0] + t[:, None] * ab),
                                                axis=1).max()))
    assert worst * SCREEN_PX_3D / 16 <= CHORD_PX + 1e-6
    pivots = [f for f in doc["fallbacks"] if f["kind"] == "pivot"]
    if pivots:
        drawn = np.asarray(layer.fallbacks["pivot"].points, np.float64) / cell
        np.testing.assert_allclose(drawn, [[f["x"], f["y"], f["z"]] for f in pivots],
                                   atol=1e-5)
    assert layer.footprint is None and layer.violations is None
    cert = doc["certificate"]
    mine = layer.drawn.agents[0].certificate
    assert mine.coverage_loss == cert["coverage_loss"] == 0 and cert["violations"] == []
    assert mine.length == pytest.approx(cert["length"])
    assert mine.min_clearance_truth == pytest.approx(cert["min_clearance_truth"])
    text = app.panel.run.trajectory_md.content
    assert "**Trajectory** (arc, R = 0.5, a = 0.25)" in text and "⚠" not in text
    assert f"{cert['length']:,.2f}" in text and f"{len(pivots)} pivot" in text

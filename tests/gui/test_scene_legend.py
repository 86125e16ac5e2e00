"""The legend drawn in the scene beside the grid (issue 22 §2): the panel's entries (only
what is drawn now), swatches in their colours, the visit counts' scale with its numbers;
the 2D camera frames the grid and the legend; off, nothing of it is left in the scene."""

from __future__ import annotations

import numpy as np

from app.scene.geometry import WORLD, project
from app.scene.legend import entries
from app.scene.palette import HEAT, PALETTE, VISIT0
from app.scene.scene_legend import ROOT, WIDTH, X


def _nodes(view) -> dict:
    return {n.name: n for n in view.scene_legend.nodes}


def test_the_scene_legend_is_the_panels_and_follows_what_is_drawn(app) -> None:
    c, view = app.controller, app.view
    c.set_iteration(6)
    c.set_random(0.2, 0.0, 1)
    c.step(300)
    app.refresh()
    assert not view.scene_legend.nodes  # off by default
    view.set_scene_legend(True)
    app.refresh()
    want = entries(c.snapshot(), view)
    assert view.scene_legend.texts == [e.text for e in want]
    nodes = _nodes(view)
    swatches = nodes[f"{ROOT}/swatches"]
    cols = {tuple(int(v) for v in col) for col in np.asarray(swatches.colors).reshape(-1, 3)}
    for e in want:
        assert tuple(e.colours[0]) in cols, e.role
    # the visit scale: the counts under their swatches, up to the most a cell has now
    top = min(int(np.asarray(c.snapshot().visit_count).max()), HEAT)
    scale = sorted(n.text for name, n in nodes.items() if "/scale/" in name)
    assert top > 2 and len(scale) == top and (f"{top}+" in scale or str(top) in scale)
    assert {tuple(int(v) for v in PALETTE[VISIT0 + i]) for i in range(top)} <= cols
    # beside the grid, and the new tabs' camera sees it and the whole grid
    pts = np.asarray(swatches.points)
    assert (pts[:, 0] > WORLD).all()

    class Cam:
        fov = app.server.initial_camera.fov
        aspect = 1.15
        position = app.server.initial_camera.position
        look_at = app.server.initial_camera.look_at

    import viser.transforms as tf

    cam = Cam()
    # the initial camera looks straight down (a hair off): its orientation from look_at
    fwd = np.asarray(cam.look_at, float) - np.asarray(cam.position, float)
    fwd /= np.linalg.norm(fwd)
    up = np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    cam.wxyz = tf.SO3.from_matrix(np.stack([right, down, fwd], axis=1)).wxyz
    # the grid's corners, and where the legend's longest words end (most of WIDTH)
    corners = np.array([[0, 0, 0], [WORLD, WORLD, 0], [X + 0.8 * WIDTH, pts[:, 1].min(), 0]])
    u, v, depth = project(cam, corners)
    assert (depth > 0).all() and (u > 0).all() and (u < 1).all() and (v > 0).all() \
        and (v < 1).all(), (u, v)
    # a role that goes leaves the legend: the curve hidden
    assert any("curve" in t for t in view.scene_legend.texts)
    view.set_show_curve(False)
    app.refresh()
    assert not any("curve" in t for t in view.scene_legend.texts)
    view.set_scene_legend(False)
    assert not view.scene_legend.nodes
    assert X > WORLD

"""The voxel boxes' nodes (issue 13): a step that visits a new voxel updates the arrays of
the visited layer's last chunk in place; it never makes a new node, which cost viser 2 ms of
type checks on two steps in three (benchmarks/bench_voxels.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.scene.voxels import CHUNK


def test_a_growing_visited_chunk_keeps_its_node_and_hides_its_spare_boxes(app) -> None:
    c = app.controller
    c.set_curve("hilbert3d")
    c.set_iteration(4)
    app.refresh()
    layer = app.view.voxels.visited
    c.step(1)
    app.refresh()
    first = list(layer.nodes)
    assert len(first) == 1
    made = []
    orig = app.server.scene.add_batched_meshes_simple

    def counting(name, *a, **k):
        made.append(name)
        return orig(name, *a, **k)

    app.server.scene.add_batched_meshes_simple = counting
    try:
        for _ in range(60):
            c.step(1)
            app.refresh()
    finally:
        app.server.scene.add_batched_meshes_simple = orig
    s = c.snapshot()
    n = len(np.unique(s.path))
    assert n > 30 and layer.count == n
    assert not [m for m in made if m.startswith("/voxels/visited")]
    assert layer.nodes == first
    # the chunk is full length: the visited voxels at scale 1, the spare ones at 0 (hidden)
    h = layer.nodes[0]
    scales = np.asarray(h.batched_scales)
    assert len(scales) == CHUNK and (scales[:n] == 1).all() and (scales[n:] == 0).all()
    np.testing.assert_allclose(np.asarray(h.batched_positions)[:n],
                               app.view.voxels.centres[layer_order(s)], rtol=1e-6)


def layer_order(s) -> np.ndarray:
    path = np.asarray(s.path)
    _, first = np.unique(path, return_index=True)
    return path[np.sort(first)]


def test_compare_on_voxels_draws_run_b_as_a_second_cube(app) -> None:
    """Compare on voxels (issue 26): B's cube right of A's holds B's voxels (by B's
    waypoints), B's visited voxels, path and agent at the step A's cube shows, a title and
    numbers over each cube, and the camera frames both; compare off takes it away."""
    from app.scene.compare_voxels import ROOT
    from app.scene.geometry import WORLD, Z_MARK
    from app.scene.voxels import COMPARE_RIGHT, voxel_camera_pose

    c = app.controller
    c.load_static("warehouse_3d")
    c.set_compare(curve="gilbert3d")
    c.step(30)
    app.refresh()
    view, s = app.view, c.snapshot()
    cmp, b = s.compare, app.view.compare_vox
    assert cmp is not None and cmp.t == s.t == 30 and b.shown and b.root.visible
    assert tuple(b.root.position) == (COMPARE_RIGHT, 0.0, 0.0)
    cell = WORLD / cmp.side
    cen = (np.asarray(cmp.cells, np.float64) + 0.5) * cell
    ob = np.flatnonzero(np.asarray(cmp.blocked) | np.asarray(cmp.detected))
    assert b.voxels.obstacles.count == len(ob) > 0
    drawn = np.concatenate([np.asarray(h.batched_positions) for h in b.voxels.obstacles.nodes])
    np.testing.assert_allclose(drawn[:len(ob)], cen[ob], rtol=1e-6)
    assert all(n.name.startswith(f"{ROOT}/voxels/") for n in b.voxels.obstacles.nodes)
    assert b.voxels.visited.count == len(np.unique(cmp.path))
    assert b.path.count == len(cmp.path) - 1 > 0
    agent = np.asarray(b.markers.agent.points)[0]
    np.testing.assert_allclose(agent, cen[cmp.current] + (0, 0, (Z_MARK + 0.002) * WORLD),
                               atol=1e-4)
    assert b.title_b.text.startswith("B (gilbert3d numbering, paper)")
    assert f"moves {cmp.metrics.moves:,}" in b.numbers_b.text
    assert b.title_a.text.startswith("A (hilbert3d numbering, paper)") and b.title_a.visible
    assert view.camera_pose() == voxel_camera_pose(wide=True)
    # the panel's metrics table has a column for each run
    md = app.panel.run.metrics_md.content
    assert "| metric | A | B |" in md and "gilbert3d" in md
    # Compare layout "overlay": no cube of B's; B's path and agent over A's cube, a fifth
    # of a voxel aside on every axis, one cube framed
    view.set_compare_layout("overlay")
    app.refresh()
    o = 0.2 * cell
    assert b.shown and not b.wide and tuple(b.root.position) == pytest.approx((o, o, o))
    assert not b.voxels.obstacles.nodes and not b.voxels.visited.nodes
    assert not b.title_a.visible and b.path.count == len(cmp.path) - 1
    assert view.camera_pose() == voxel_camera_pose()
    c.step(1)
    app.refresh()
    cmp = c.snapshot().compare
    agent = np.asarray(b.markers.agent.points)[0]  # in B's frame, which stands at o
    np.testing.assert_allclose(agent, cen[cmp.current] + (0, 0, (Z_MARK + 0.002) * WORLD),
                               atol=1e-4)
    view.set_compare_layout("side by side")
    app.refresh()
    assert b.wide and b.voxels.obstacles.count == len(ob) and b.title_a.visible
    assert view.camera_pose() == voxel_camera_pose(wide=True)
    c.set_compare(None, None)
    app.refresh()
    assert not b.shown and not b.root.visible and not b.voxels.obstacles.nodes
    assert view.camera_pose() == voxel_camera_pose()

"""The voxel boxes' nodes (issue 13): a step that visits a new voxel updates the arrays of
the visited layer's last chunk in place; it never makes a new node, which cost viser 2 ms of
type checks on two steps in three (benchmarks/bench_voxels.py)."""

from __future__ import annotations

import numpy as np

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

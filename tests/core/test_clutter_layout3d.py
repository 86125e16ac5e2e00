"""Clustered clutter on voxels grows over the 6 faces (issue 13): one seed's blob is one
face-connected piece that spreads over several layers, never a flat blob that reaches the
next layer only through the end of a row (a 2D row-major grid's wrap-around)."""

from __future__ import annotations

import igraph as ig
import numpy as np
import pytest

from sfc_core.curves import curve_cells
from sfc_core.grid import lattice_graph
from sfc_core.map import random_mask


def _pieces(cells: np.ndarray, blocked: np.ndarray) -> int:
    e = lattice_graph(cells).edges
    e = e[blocked[e[:, 0]] & blocked[e[:, 1]]]
    g = ig.Graph(n=len(cells), edges=e)
    return sum(1 for c in g.connected_components() if blocked[c[0]])


@pytest.mark.parametrize("curve", ["hilbert3d", "boustrophedon3d"])
def test_one_seed_grows_one_blob_over_faces_and_layers(curve):
    cells = curve_cells(curve, 4)  # 16 x 16 x 16
    layers = []
    for seed in range(30):
        # 60 voxels at clustering 0.99: round(0.6) -> a single seed, 59 grown onto it
        blocked = random_mask(len(cells), count=60, clustering=0.99, seed=seed, cells=cells)
        assert blocked.sum() == 60
        assert _pieces(cells, blocked) == 1, seed
        z = cells[blocked, 2]
        layers.append(int(z.max() - z.min()) + 1)
        # a face blob is compact: a flat one wrapping rows would span the whole width
        span = cells[blocked].max(axis=0) - cells[blocked].min(axis=0) + 1
        assert (span <= 12).all(), (seed, span)
    # an Eden blob of 60 voxels is round in 3D: it covers several layers, not one
    assert np.median(layers) >= 3


@pytest.mark.parametrize("curve,iteration", [("hilbert", 3), ("peano", 2), ("hilbert3d", 3),
                                             ("gilbert3d", 2)])
def test_a_layouts_flat_index_is_its_cells_row_major_place(curve, iteration):
    # lattice_layout's ``flat`` once was y * side + x whatever the dimension: on voxels every
    # layer fell on the first one.
    from sfc_core.layout import lattice_layout

    lay = lattice_layout(curve, iteration)
    np.testing.assert_array_equal(lay.order.ravel()[lay.flat], np.arange(lay.n))
    assert len(np.unique(lay.flat)) == lay.n

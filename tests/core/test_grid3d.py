"""G on voxels: the 6-neighbour face graph, in the same two forms as in 2D."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import graph_for

from sfc_core.curves import CURVES, curve_cells
from sfc_core.grid import index_grid, lattice_graph

THREE_D = sorted(name for name, c in CURVES.items() if c.dim == 3)


@pytest.mark.parametrize("curve", THREE_D)
@pytest.mark.parametrize("k", [1, 2, 3])
def test_neighbours_share_a_face_and_agree_with_igraph(curve: str, k: int) -> None:
    g = graph_for(curve, k)
    side = 1 << k
    assert g.dim == 3 and g.n == side**3
    for v in range(g.n):
        nb = g.neighbours(v)
        assert list(nb) == sorted(nb)
        assert (np.abs(g.cells[nb] - g.cells[v]).sum(axis=1) == 1).all()
        # every face neighbour inside the cube is there: 6 minus the faces on the boundary
        c = g.cells[v]
        assert len(nb) == 6 - int((c == 0).sum() + (c == side - 1).sum())
        assert sorted(g.igraph.neighbors(v)) == list(nb)
    assert len(g.edges) == 3 * side * side * (side - 1)


def test_centres_are_in_the_unit_cube_and_cells_kept() -> None:
    cells = curve_cells("hilbert3d", 2)
    g = lattice_graph(cells)
    np.testing.assert_array_equal(g.cells, cells)
    np.testing.assert_allclose(g.centres, (cells + 0.5) / 4)
    assert g.centres.shape == (64, 3)


def test_lattice_graph_of_a_non_cube_box() -> None:
    from sfc_core.curves.gilbert3d import gilbert3d_cells

    g = lattice_graph(gilbert3d_cells(4, 3, 2))
    assert g.n == 24
    assert len(g.edges) == 3 * 3 * 2 + 4 * 2 * 2 + 4 * 3 * 1
    with pytest.raises(ValueError, match="voxels"):
        lattice_graph(gilbert3d_cells(4, 3, 2)[:-1])


def test_index_grid_is_z_y_x() -> None:
    cells = curve_cells("hilbert3d", 2)
    grid = index_grid(cells)
    assert grid.shape == (4, 4, 4)
    for i, (x, y, z) in enumerate(cells):
        assert grid[z, y, x] == i
    # 2D unchanged: [y, x]
    c2 = curve_cells("hilbert", 2)
    assert index_grid(c2)[c2[5, 1], c2[5, 0]] == 5


def test_motion_order_is_north_south_east_west_up_down() -> None:
    g = graph_for("hilbert3d", 2)
    v = int(np.flatnonzero((g.cells == [1, 1, 1]).all(axis=1))[0])
    ordered = g.nbr_idx_by_direction[g.nbr_ptr[v]:g.nbr_ptr[v + 1]]
    assert g.cells[ordered].tolist() == [[1, 2, 1], [1, 0, 1], [2, 1, 1], [0, 1, 1],
                                         [1, 1, 2], [1, 1, 0]]
    # on the floor there is no "down"; the order keeps the rest
    v = int(np.flatnonzero((g.cells == [0, 0, 0]).all(axis=1))[0])
    ordered = g.nbr_idx_by_direction[g.nbr_ptr[v]:g.nbr_ptr[v + 1]]
    assert g.cells[ordered].tolist() == [[0, 1, 0], [1, 0, 0], [0, 0, 1]]


def test_reachable_mask_matches_igraph_in_3d() -> None:
    from sfc_core.map import random_mask

    g = graph_for("hilbert3d", 3)
    for seed in range(5):
        mask = random_mask(g.n, fraction=0.4, seed=seed, clustering=0.3, cells=g.cells)
        start = int(np.flatnonzero(~mask)[0])
        np.testing.assert_array_equal(g.reachable_mask(start, mask), g.reachable(start, mask))

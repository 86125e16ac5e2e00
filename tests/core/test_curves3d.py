"""The 3D curves: bijections onto the voxel cube, face-continuous where claimed, and the
Hilbert curve equal to the ``hilbertcurve`` package's."""

from __future__ import annotations

import numpy as np
import pytest
from hilbertcurve.hilbertcurve import HilbertCurve

from sfc_core.curves import CURVES, curve_cells, get_curve
from sfc_core.curves.boustrophedon3d import boustrophedon3d_cells
from sfc_core.curves.gilbert import gilbert_cells
from sfc_core.curves.gilbert3d import gilbert3d_cells
from sfc_core.curves.hilbert3d import hilbert3d_cells

THREE_D = [name for name, c in CURVES.items() if c.dim == 3]
CASES = [(name, k) for name in THREE_D for k in range(1, 5)]


def steps(cells: np.ndarray) -> np.ndarray:
    return np.abs(np.diff(cells.astype(np.int64), axis=0))


def is_bijection(cells: np.ndarray, w: int, h: int, d: int) -> bool:
    if cells.shape != (w * h * d, 3):
        return False
    x, y, z = (cells[:, j].astype(np.int64) for j in range(3))
    if min(x.min(), y.min(), z.min()) < 0 or x.max() >= w or y.max() >= h or z.max() >= d:
        return False
    return len(np.unique((z * h + y) * w + x)) == w * h * d


def test_the_3d_curves_are_registered_as_3d_and_the_2d_ones_are_unchanged() -> None:
    assert sorted(THREE_D) == ["boustrophedon3d", "gilbert3d", "hilbert3d"]
    for name in THREE_D:
        c = get_curve(name)
        assert (c.base, c.min_iteration, c.max_iteration, c.continuous) == (2, 1, 7, True)
    assert all(c.dim == 2 for name, c in CURVES.items() if name not in THREE_D)


@pytest.mark.parametrize("k", range(1, 6))
def test_hilbert3d_matches_hilbertcurve(k: int) -> None:
    expected = np.array(HilbertCurve(k, 3).points_from_distances(range(8**k)))
    np.testing.assert_array_equal(hilbert3d_cells(k), expected)


@pytest.mark.parametrize("name,k", CASES)
def test_3d_curve_is_a_face_continuous_bijection(name: str, k: int) -> None:
    cells = curve_cells(name, k)
    side = 1 << k
    assert cells.dtype == np.int32
    assert is_bijection(cells, side, side, side)
    bad = np.flatnonzero(steps(cells).sum(axis=1) != 1)
    assert len(bad) == 0, f"{name} leaves the face neighbours at index {bad[:5]}"


@pytest.mark.parametrize("k", range(1, 6))
def test_hilbert3d_endpoints_and_octants(k: int) -> None:
    cells = hilbert3d_cells(k)
    assert tuple(cells[0]) == (0, 0, 0)
    assert tuple(cells[-1]) == ((1 << k) - 1, 0, 0)
    # Self-similar: each eighth of the curve fills one octant.
    q, half = 8 ** (k - 1), 1 << (k - 1)
    for j in range(8):
        octant = cells[j * q:(j + 1) * q] // half
        assert (octant == octant[0]).all()


@pytest.mark.parametrize("k", range(1, 5))
def test_boustrophedon3d_is_the_2d_lawnmower_layer_by_layer(k: int) -> None:
    cells = boustrophedon3d_cells(k)
    side = 1 << k
    layers = cells.reshape(side, side * side, 3)
    assert (layers[:, :, 2] == np.arange(side)[:, None]).all()
    layer0 = curve_cells("boustrophedon", k)
    for z in range(side):
        expected = layer0 if z % 2 == 0 else layer0[::-1]
        np.testing.assert_array_equal(layers[z, :, :2], expected)


def test_gilbert3d_is_a_bijection_for_every_box_up_to_8() -> None:
    for w in range(1, 9):
        for h in range(1, 9):
            for d in range(1, 9):
                cells = gilbert3d_cells(w, h, d)
                assert is_bijection(cells, w, h, d), (w, h, d)
                assert tuple(cells[0]) == (0, 0, 0)


def test_gilbert3d_is_face_continuous_when_every_side_is_even_or_one() -> None:
    sizes = [1, 2, 4, 6, 8, 10, 12]
    for w in sizes:
        for h in sizes:
            for d in sizes:
                bad = np.flatnonzero(steps(gilbert3d_cells(w, h, d)).sum(axis=1) != 1)
                assert len(bad) == 0, (w, h, d, bad[:5])


@pytest.mark.parametrize("w,h,d", [(7, 6, 4), (4, 5, 5), (5, 5, 5), (3, 3, 3)])
def test_gilbert3d_odd_sides_are_the_documented_exceptions(w: int, h: int, d: int) -> None:
    # The reference's warning, pinned: still a bijection, but not face-continuous.
    cells = gilbert3d_cells(w, h, d)
    assert is_bijection(cells, w, h, d)
    s = steps(cells)
    assert (s.sum(axis=1) > 1).any()
    if (w, h, d) == (7, 6, 4):  # the reference's picture: edge/corner steps, no jump
        assert s.max() == 1
    if (w, h, d) in ((4, 5, 5), (5, 5, 5)):
        assert s.max() >= 2


@pytest.mark.parametrize("w,h,d", [(20, 12, 2), (40, 30, 20), (2, 2, 64), (8, 6, 4)])
def test_gilbert3d_reference_examples_are_face_continuous(w: int, h: int, d: int) -> None:
    cells = gilbert3d_cells(w, h, d)
    assert is_bijection(cells, w, h, d)
    assert (steps(cells).sum(axis=1) == 1).all()


@pytest.mark.parametrize("w,h", [(8, 6), (16, 16), (6, 8), (2, 10)])
def test_gilbert3d_one_voxel_thick_with_even_sides_is_the_2d_gilbert(w: int, h: int) -> None:
    # A single layer never splits its size-1 axis, so the 3D recursion is the 2D one.
    cells = gilbert3d_cells(w, h, 1)
    assert (cells[:, 2] == 0).all()
    np.testing.assert_array_equal(cells[:, :2], gilbert_cells(w, h))


def test_gilbert3d_rejects_an_empty_box() -> None:
    with pytest.raises(ValueError, match="width, height, depth"):
        gilbert3d_cells(4, 0, 4)

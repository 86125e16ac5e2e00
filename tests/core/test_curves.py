"""The curve registry: every curve is a bijection onto its grid, and continuous where claimed."""

from __future__ import annotations

import numpy as np
import pytest
from hilbertcurve.hilbertcurve import HilbertCurve

from sfc_core.curves import CURVES, curve_cells
from sfc_core.curves.gilbert import gilbert_cells
from sfc_core.curves.hilbert import hilbert_cells

# Small iterations only: the properties are structural, and speed is measured, not asserted.
MAX_TESTED = {2: 5, 3: 3}

CASES = [
    (name, k)
    for name, c in CURVES.items()
    if c.dim == 2  # the 3D curves: test_curves3d.py
    for k in range(c.min_iteration, min(c.max_iteration, MAX_TESTED[c.base]) + 1)
]


def steps(cells: np.ndarray) -> np.ndarray:
    """(N - 1, 2) absolute step |dx|, |dy| between consecutive cells."""
    return np.abs(np.diff(cells.astype(np.int64), axis=0))


def is_bijection(cells: np.ndarray, width: int, height: int) -> bool:
    if cells.shape != (width * height, 2):
        return False
    x, y = cells[:, 0].astype(np.int64), cells[:, 1].astype(np.int64)
    if x.min() < 0 or y.min() < 0 or x.max() >= width or y.max() >= height:
        return False
    return len(np.unique(y * width + x)) == width * height


@pytest.mark.parametrize("k", range(1, 8))
def test_hilbert_matches_hilbertcurve(k: int) -> None:
    expected = np.array(HilbertCurve(k, 2).points_from_distances(range(4**k)))
    np.testing.assert_array_equal(hilbert_cells(k), expected)


@pytest.mark.parametrize("name,k", CASES)
def test_curve_is_bijection_onto_grid(name: str, k: int) -> None:
    cells = curve_cells(name, k)
    side = CURVES[name].side(k)
    assert cells.dtype == np.int32
    assert is_bijection(cells, side, side)


@pytest.mark.parametrize("name,k", CASES)
def test_continuity_flag(name: str, k: int) -> None:
    unit = steps(curve_cells(name, k)).sum(axis=1) == 1
    if CURVES[name].continuous:
        assert unit.all(), f"{name} jumps at index {np.flatnonzero(~unit)[:5]}"
    else:  # z-order: even order 1, the 2x2 "Z", has a diagonal jump
        assert not unit.all()


def test_zorder_is_registered_as_discontinuous() -> None:
    assert not CURVES["zorder"].continuous


@pytest.mark.parametrize("k", range(1, 6))
def test_moore_is_closed(k: int) -> None:
    cells = curve_cells("moore", k)
    s = 1 << (k - 1)
    assert tuple(cells[0]) == (s - 1, 0)
    assert tuple(cells[-1]) == (s, 0)
    assert np.abs(cells[-1].astype(int) - cells[0]).sum() == 1


@pytest.mark.parametrize("k", range(1, 8))
def test_hilbert_endpoints(k: int) -> None:
    cells = curve_cells("hilbert", k)
    assert tuple(cells[0]) == (0, 0)
    assert tuple(cells[-1]) == ((1 << k) - 1, 0)


@pytest.mark.parametrize("k", range(1, 5))
def test_peano_endpoints(k: int) -> None:
    cells = curve_cells("peano", k)
    assert tuple(cells[0]) == (0, 0)
    assert tuple(cells[-1]) == (3**k - 1, 3**k - 1)


@pytest.mark.parametrize("k", range(2, 5))
def test_peano_is_self_similar(k: int) -> None:
    # The first 9**j cells fill the bottom-left 3**j block: nine copies, not rows.
    cells = curve_cells("peano", k)
    for j in range(1, k):
        assert is_bijection(cells[: 9**j], 3**j, 3**j)


@pytest.mark.parametrize("width", range(1, 21))
def test_gilbert_rectangles(width: int) -> None:
    for height in range(1, 21):
        cells = gilbert_cells(width, height)
        assert is_bijection(cells, width, height), (width, height)
        assert tuple(cells[0]) == (0, 0)
        d = steps(cells)
        assert (d.max(axis=1, initial=0) <= 1).all(), (width, height)  # no jump beyond 1 cell
        diagonals = int((d.sum(axis=1) == 2).sum())
        assert diagonals <= 1, (width, height)
        if max(width, height) % 2 == 0:  # only an odd larger side forces the diagonal
            assert diagonals == 0, (width, height)


@pytest.mark.parametrize("width,height", [(100, 63), (63, 100), (15, 12), (257, 3), (1, 50)])
def test_gilbert_larger_rectangles(width: int, height: int) -> None:
    cells = gilbert_cells(width, height)
    assert is_bijection(cells, width, height)
    d = steps(cells)
    assert (d.max(axis=1) <= 1).all()
    assert int((d.sum(axis=1) == 2).sum()) == (1 if (width, height) == (15, 12) else 0)


def test_gilbert_odd_larger_side_takes_the_diagonal() -> None:
    # The reference README's example: 15 x 12 has exactly one diagonal step.
    assert int((steps(gilbert_cells(15, 12)).sum(axis=1) == 2).sum()) == 1


@pytest.mark.parametrize("k", range(1, 7))
def test_gilbert_on_power_of_two_square_is_hilbert(k: int) -> None:
    np.testing.assert_array_equal(gilbert_cells(1 << k, 1 << k), hilbert_cells(k))


def test_gilbert_rejects_empty_rectangle() -> None:
    with pytest.raises(ValueError):
        gilbert_cells(0, 5)


def test_curve_cells_is_cached_and_read_only() -> None:
    a = curve_cells("hilbert", 3)
    assert a is curve_cells("hilbert", 3)
    with pytest.raises(ValueError):
        a[0, 0] = 1


@pytest.mark.parametrize("name", list(CURVES))
def test_out_of_range_iteration_is_rejected(name: str) -> None:
    c = CURVES[name]
    for bad in (c.min_iteration - 1, c.max_iteration + 1):
        with pytest.raises(ValueError, match=r"^iteration"):
            curve_cells(name, bad)


def test_unknown_curve_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"^curve"):
        curve_cells("sierpinski", 3)

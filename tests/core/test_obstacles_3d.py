"""Obstacles over voxels: the unit cube's shapes rasterised exactly (a voxel is blocked iff
its centre lies in the closed shape), checked against a per-voxel brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sfc_core.map import check_shape
from sfc_core.map.raster import (
    rasterize_box,
    rasterize_cylinder,
    rasterize_shape,
    rasterize_sphere,
)
from sfc_core.map.shapes import Box, Circle, Cylinder, Rect, Sphere

TOL = 1e-9  # the rasterisers' tolerance, in voxel widths


def brute(shape_shape: tuple[int, int, int], inside) -> np.ndarray:
    """``[z, y, x]`` mask by asking ``inside(x, y, z)`` of every voxel centre in turn."""
    d, h, w = shape_shape
    out = np.zeros(shape_shape, dtype=bool)
    for z, y, x in itertools.product(range(d), range(h), range(w)):
        out[z, y, x] = inside((x + 0.5) / w, (y + 0.5) / h, (z + 0.5) / d)
    return out


def tol(grid: tuple[int, int, int]) -> float:
    return TOL / max(grid)


@pytest.mark.parametrize("grid", [(8, 8, 8), (4, 6, 5)])
def test_box_matches_brute_force(grid: tuple[int, int, int]) -> None:
    rng = np.random.default_rng(1)
    for _ in range(40):
        a, b = rng.uniform(-0.2, 1.2, 3), rng.uniform(-0.2, 1.2, 3)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        e = tol(grid)
        want = brute(grid, lambda x, y, z, lo=lo, hi=hi, e=e: all(
            lo[i] - e <= v <= hi[i] + e for i, v in enumerate((x, y, z))))
        np.testing.assert_array_equal(rasterize_box(lo, hi, grid), want)


@pytest.mark.parametrize("grid", [(8, 8, 8), (5, 7, 6)])
def test_sphere_matches_brute_force(grid: tuple[int, int, int]) -> None:
    rng = np.random.default_rng(2)
    for _ in range(40):
        c, r = rng.uniform(-0.1, 1.1, 3), rng.uniform(0.01, 0.6)
        e = tol(grid)
        want = brute(grid, lambda x, y, z, c=c, r=r, e=e: math.dist((x, y, z), c) <= r + e)
        np.testing.assert_array_equal(rasterize_sphere(c, r, grid), want)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_cylinder_matches_brute_force(axis: str) -> None:
    rng = np.random.default_rng(3 + ord(axis))
    grid = (6, 8, 7)
    a = "xyz".index(axis)
    for _ in range(40):
        c, r, h = rng.uniform(-0.1, 1.1, 3), rng.uniform(0.01, 0.5), rng.uniform(0.01, 1.2)
        e = tol(grid)

        def inside(*p: float, c: np.ndarray = c, r: float = r, h: float = h,
                   e: float = e) -> bool:
            across = [p[i] - c[i] for i in range(3) if i != a]
            return abs(p[a] - c[a]) <= h / 2 + e and math.hypot(*across) <= r + e

        want = brute(grid, inside)
        np.testing.assert_array_equal(rasterize_cylinder(c, r, h, axis, grid), want)


def test_closed_set_takes_a_centre_on_the_surface() -> None:
    """Ties are in: dyadic numbers put the surface exactly on voxel centres."""
    g = (4, 4, 4)  # centres at 0.125, 0.375, 0.625, 0.875
    box = rasterize_box([0.125, 0.375, 0.625], [0.375, 0.375, 0.875], g)
    assert box.sum() == 2 * 1 * 2
    assert box[2, 1, 0] and box[3, 1, 1] and not box[1, 1, 0]
    ball = rasterize_sphere([0.375, 0.375, 0.375], 0.25, g)  # the centre voxel + 6 faces
    assert ball.sum() == 7
    rod = rasterize_cylinder([0.375, 0.375, 0.5], 0.0001, 0.75, "z", g)
    assert rod.sum() == 4 and rod[:, 1, 1].all()  # 0.125..0.875 inclusive along z


def test_a_decimal_on_a_centre_plane_is_snapped_onto_it() -> None:
    """0.55 * 10 is 5.500000000000001: still the plane through the centres x = 5.5."""
    g = (10, 10, 10)
    box = rasterize_box([0.0, 0.0, 0.0], [0.55, 1.0, 1.0], g)
    assert box[0, 0, 5] and not box[0, 0, 6]
    ball = rasterize_sphere([0.05, 0.05, 0.05], 0.3, g)  # a centre; 3 voxels away
    assert ball[0, 0, 3] and ball[3, 0, 0] and not ball[0, 0, 4]


def test_a_voxel_merely_overlapped_is_free() -> None:
    """Unlike 2D cells (any overlap blocks), a voxel whose centre is outside stays free."""
    box = rasterize_box([0.0, 0.0, 0.0], [0.1, 0.2, 0.9], (4, 4, 4))  # x ends before 0.125
    assert not box.any()


def test_shapes_of_the_other_dimension_are_refused() -> None:
    with pytest.raises(ValueError, match="a box is 3D but the grid is 2D"):
        rasterize_shape(Box((0, 0, 0), (1, 1, 1)), (8, 8))
    with pytest.raises(ValueError, match="a rect is 2D but the grid is 3D"):
        rasterize_shape(Rect((0, 0, 1, 1)), (8, 8, 8))
    with pytest.raises(ValueError, match="a circle is 2D"):
        rasterize_shape(Circle((0.5, 0.5), 0.2), (8, 8, 8))


@pytest.mark.parametrize("shape, message", [
    (Box((0, 0, 0), (1, 0, 1)), r"s: min \[0, 0, 0\] must be below max \[1, 0, 1\]"),
    (Box((0, 0, float("nan")), (1, 1, 1)), r"s.min: \[0, 0, nan\] must be finite"),
    (Box((0, 0, 0), (1, 1, 2e6)), r"s.max: coordinates must be within"),
    (Sphere((0.5, 0.5, 0.5), 0), r"s.radius: 0 must be > 0"),
    (Sphere((0.5, float("inf"), 0.5), 0.1), r"s.center: \[0.5, inf, 0.5\] must be finite"),
    (Cylinder((0.5, 0.5, 0.5), 0.1, -1), r"s.height: -1 must be > 0"),
    (Cylinder((0.5, 0.5, 0.5), -0.1, 1), r"s.radius: -0.1 must be > 0"),
    (Cylinder((0.5, 0.5, 0.5), 0.1, 1, "w"), r"s.axis: 'w' must be one of x, y, z"),
])
def test_bad_3d_shapes_name_the_field(shape, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_shape(shape, field="s")

"""Eq. (1): the least iteration at which the agent sees a whole cell from its centre."""

from __future__ import annotations

import math

import pytest

from sfc_core.sensing import half_diagonal, min_iteration, naive_iteration, paper_iteration


@pytest.mark.parametrize("k", range(0, 12))
def test_boundary_half_diagonal_equal_to_radius(k):
    side = 10.0
    s = half_diagonal(side, k)  # exactly the half-diagonal at k: k suffices, k - 1 does not
    assert min_iteration(side, s) == k
    assert min_iteration(side, s * (1 - 1e-12)) == k + 1
    assert min_iteration(side, s * (1 + 1e-9)) == k


def test_definition_holds_over_a_range_of_ratios():
    for ratio in [0.01, 0.5, 0.707, 1.0, 1.5, 3.0, 100.0, 1e6, 1e12]:
        k = min_iteration(ratio, 1.0)
        assert half_diagonal(ratio, k) <= 1.0
        assert k == 0 or half_diagonal(ratio, k - 1) > 1.0


def test_huge_and_tiny_ratios():
    assert min_iteration(1.0, 1e9) == 0  # a radius far beyond the region: one cell
    assert min_iteration(1e9, 1e-9) == math.ceil(math.log2(1e18 / math.sqrt(2)))
    assert min_iteration(1.0, 0.5, base=3) == 1  # Peano: 1/(3 sqrt 2) = 0.236 <= 0.5


@pytest.mark.parametrize("side,radius,field", [(0, 1, "side"), (-1, 1, "side"),
                                               (1, 0, "radius"), (1, -2, "radius"),
                                               (float("nan"), 1, "side"), ("x", 1, "side"),
                                               (1, float("inf"), "radius")])
def test_non_positive_values_are_refused_by_name(side, radius, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        min_iteration(side, radius)


def test_the_printed_form_undershoots():
    # L / (s sqrt 2) = 5: the cell at k = 2 has half-diagonal 5s/4 > s, so k = 3 is needed;
    # the printed form's "- 1" gives ceil(log2 4) = 2.
    side, radius = 5 * math.sqrt(2), 1.0
    assert min_iteration(side, radius) == 3
    assert paper_iteration(side, radius) == 2
    assert half_diagonal(side, 2) > radius
    assert paper_iteration(1.0, 1.0) is None


@pytest.mark.parametrize("k", range(0, 12))
def test_3d_boundary_is_the_voxels_half_space_diagonal(k):
    side = 10.0
    s = half_diagonal(side, k, dim=3)
    assert s == pytest.approx(side / 2**k * math.sqrt(3) / 2)
    assert min_iteration(side, s, dim=3) == k
    assert min_iteration(side, s * (1 - 1e-12), dim=3) == k + 1


def test_3d_definition_over_a_range_of_ratios():
    for ratio in [0.01, 0.5, 0.866, 1.0, 1.5, 3.0, 100.0, 1e6, 1e12, 1e300]:
        k = min_iteration(ratio, 1.0, dim=3)
        assert half_diagonal(ratio, k, dim=3) <= 1.0
        assert k == 0 or half_diagonal(ratio, k - 1, dim=3) > 1.0
        # a voxel's corner is further than a square's: never a coarser grid than 2D
        assert k >= min_iteration(ratio, 1.0)


def test_the_issues_sqrt3_form_can_leave_a_voxel_corner_unseen():
    # L = 12, s = 1: the sqrt 3 form is met at k = 3 (1.5 / sqrt 3 = 0.866), but the voxel
    # of side 1.5 has its corner at 1.5 * sqrt(3) / 2 = 1.299 > 1 from its centre: k = 4.
    assert naive_iteration(12.0, 1.0) == 3
    assert min_iteration(12.0, 1.0, dim=3) == 4
    assert half_diagonal(12.0, 3, dim=3) > 1.0
    assert naive_iteration(12.0, 1.0, dim=2) == min_iteration(12.0, 1.0)
    assert naive_iteration(1e300, 1e-300) >= 1990


def test_dim_must_be_2_or_3():
    with pytest.raises(ValueError, match="^dim: "):
        min_iteration(1.0, 1.0, dim=4)

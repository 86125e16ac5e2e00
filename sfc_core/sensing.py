"""The sensing radius and the iteration: Eq. (1) of Wakode & Sinha (Sec. IV).

The agent must see a whole cell from its centre, so a cell's half-diagonal may be at most the
sensing radius s.  A square region of side L split into base^k cells per side (base 2 for
Hilbert, 3 for Peano) has cells of side L / base^k and half-diagonal L / (base^k * sqrt 2).
The least iteration is therefore the smallest k >= 0 with

    L / (base^k * sqrt(2)) <= s,   i.e.   k = ceil(log_base(L / (s * sqrt(2)))).

The paper prints k >= ceil(log2(A / (s * sqrt(2)) - 1)), with A the region's area; see the
docs (The algorithm) for why the two differ.

In 3D (``dim=3``, voxels) the region is a cube of side L and the agent must see a whole voxel
of side a = L / base^k: its half space-diagonal is a * sqrt(3) / 2, so k is the least with
L * sqrt(3) / (2 * base^k) <= s.  (In 2D a * sqrt(2) / 2 = a / sqrt(2), which is the paper's
form; the 3D form the issue writes, L / (2^k * sqrt 3) <= s, carries the 1 / sqrt(d) over
and is a / sqrt(3) = 0.577 a, short of the corner at 0.866 a, so ``naive_iteration`` keeps
it only to show how coarse it is.)
"""

from __future__ import annotations

import math


def positive(name: str, value: float) -> float:
    """``value`` as a positive, finite float, or a ValueError naming ``name``."""
    if isinstance(value, bool):
        raise ValueError(f"{name}: {value!r} is not a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {value!r} is not a number") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: {value!r} must be a positive, finite number")
    return v


def _dim(dim: int) -> int:
    if dim not in (2, 3):
        raise ValueError(f"dim: {dim!r} must be 2 or 3")
    return dim


def half_diagonal(side: float, iteration: int, base: int = 2, dim: int = 2) -> float:
    """Half the diagonal of a cell (``dim`` 3: of a voxel) at this iteration: the radius that
    sees all of it."""
    side = positive("side", side)
    _dim(dim)
    try:
        if dim == 2:
            return side / (base**iteration * math.sqrt(2))
        return side * math.sqrt(dim) / (2 * base**iteration)
    except OverflowError:  # base**iteration past a float: the same quotient in logs
        return math.exp(math.log(side) - iteration * math.log(base)
                        + 0.5 * math.log(dim) - math.log(2))


def min_iteration(side: float, radius: float, base: int = 2, dim: int = 2) -> int:
    """The least k with half_diagonal(side, k, base, dim) <= radius (exact at the
    boundary)."""
    side, radius = positive("side", side), positive("radius", radius)
    _dim(dim)
    # In logs: side / (radius * sqrt 2) overflows (or underflows to 0) for extreme inputs.
    k = max(0, math.ceil((math.log(side) - math.log(radius) + 0.5 * math.log(dim) - math.log(2))
                         / math.log(base)))
    # log and ceil can land one off at exact powers; settle it on the inequality itself.
    while k > 0 and half_diagonal(side, k - 1, base, dim) <= radius:
        k -= 1
    while half_diagonal(side, k, base, dim) > radius:
        k += 1
    return k


def naive_iteration(side: float, radius: float, dim: int = 3) -> int:
    """The least k with L / (2^k * sqrt(dim)) <= s: Eq. (1) with sqrt 2 swapped for sqrt 3,
    as issue 13 writes it for 3D.  Equal to ``min_iteration`` in 2D; in 3D it can be one
    short (a voxel's corner lies at L * sqrt(3) / 2^(k+1), past s)."""
    side, radius = positive("side", side), positive("radius", radius)
    _dim(dim)
    def cell(k: int) -> float:  # ldexp: no overflow however fine the grid
        return math.ldexp(side / math.sqrt(dim), -k)

    k = max(0, math.ceil(math.log2(side) - math.log2(radius) - 0.5 * math.log2(dim)))
    while k > 0 and cell(k - 1) <= radius:
        k -= 1
    while cell(k) > radius:
        k += 1
    return k


def paper_iteration(area: float, radius: float) -> int | None:
    """Eq. (1) as printed: ceil(log2(A / (s * sqrt 2) - 1)); None where the log is undefined
    (A / (s * sqrt 2) <= 1), i.e. where one cell already suffices."""
    area, radius = positive("area", area), positive("radius", radius)
    x = area / (radius * math.sqrt(2)) - 1
    if math.isinf(x):  # the ratio is past a float, where the "- 1" no longer counts
        return math.ceil(math.log2(area) - math.log2(radius) - 0.5)
    return None if x <= 0 else max(0, math.ceil(math.log2(x)))

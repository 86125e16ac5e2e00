"""The sensing radius and the iteration: Eq. (1) of Wakode & Sinha (Sec. IV).

The agent must see a whole cell from its centre, so a cell's half-diagonal may be at most the
sensing radius s.  A square region of side L split into base^k cells per side (base 2 for
Hilbert, 3 for Peano) has cells of side L / base^k and half-diagonal L / (base^k * sqrt 2).
The least iteration is therefore the smallest k >= 0 with

    L / (base^k * sqrt(2)) <= s,   i.e.   k = ceil(log_base(L / (s * sqrt(2)))).

The paper prints k >= ceil(log2(A / (s * sqrt(2)) - 1)), with A the region's area; see the
README for why the two differ.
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


def half_diagonal(side: float, iteration: int, base: int = 2) -> float:
    """Half the diagonal of a cell at this iteration: the radius that sees all of it."""
    side = positive("side", side)
    try:
        return side / (base**iteration * math.sqrt(2))
    except OverflowError:  # base**iteration past a float: the same quotient in logs
        return math.exp(math.log(side) - iteration * math.log(base) - 0.5 * math.log(2))


def min_iteration(side: float, radius: float, base: int = 2) -> int:
    """The least k with half_diagonal(side, k) <= radius (exact at the boundary)."""
    side, radius = positive("side", side), positive("radius", radius)
    # In logs: side / (radius * sqrt 2) overflows (or underflows to 0) for extreme inputs.
    k = max(0, math.ceil((math.log(side) - math.log(radius) - 0.5 * math.log(2))
                         / math.log(base)))
    # log and ceil can land one off at exact powers; settle it on the inequality itself.
    while k > 0 and half_diagonal(side, k - 1, base) <= radius:
        k -= 1
    while half_diagonal(side, k, base) > radius:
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

"""The next-waypoint rules by name: Algorithm 1's own (Wakode & Sinha, Sec. IV-A, line 5)
and two others that share everything else.  Their compiled bodies are in
``sfc_core.kernels.strategies``; this module loads no numba, so a command line can list the
names cheaply."""

from __future__ import annotations

from .kernels.codes import Strategy

STRATEGIES: dict[str, Strategy] = {"paper": Strategy.PAPER, "nearest": Strategy.NEAREST,
                                   "ba-star": Strategy.BA_STAR}

DESCRIPTIONS = {
    "paper": "Algorithm 1: the lowest-numbered frontier waypoint (the paper)",
    "nearest": "the nearest frontier waypoint by route length (fewer revisits)",
    "ba-star": "BA*: boustrophedon motion with backtracking (Viet et al. 2013)",
}


def strategy_code(name: str) -> Strategy:
    """The code of the rule named ``name``, or a ValueError naming the field."""
    try:
        return STRATEGIES[name]
    except KeyError:
        raise ValueError(f"strategy: {name!r} is not one of {', '.join(STRATEGIES)}") from None

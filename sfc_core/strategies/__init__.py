"""Next-waypoint rules, selectable by name.  Each shares the grid, the sensing model (sense p
from the cell before it), the event log and the metrics; only the choice of p differs.

The other rules' ``select`` has the signature
``select(ptr, idx, dptr, didx, visits, detected, heap, size, c, route, seen, stamp, parent,
dist, queue) -> (p, route length, heap size)``, with p = -1 when A(V, G) - O is empty; the
paper's rule runs inline in the planner's loop (see ``paper.py``)."""

from __future__ import annotations

STRATEGIES: dict[str, int] = {"paper": 0, "nearest": 1, "ba-star": 2}

DESCRIPTIONS = {
    "paper": "Algorithm 1: the lowest-numbered frontier waypoint (the paper)",
    "nearest": "the nearest frontier waypoint by route length (fewer revisits)",
    "ba-star": "BA*: boustrophedon motion with backtracking (Viet et al. 2013)",
}


def strategy_code(name: str) -> int:
    try:
        return STRATEGIES[name]
    except KeyError:
        raise ValueError(f"strategy: {name!r} is not one of {', '.join(STRATEGIES)}") from None

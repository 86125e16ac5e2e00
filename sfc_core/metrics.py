"""Metrics of a run: how much of the reachable region was covered, at what cost.

Revisits follow the paper's closing remark that the strategy "can be optimised to reduce the
total number of visits": moves - distinct + 1 counts every move that did not find a new cell.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .planner import OnlineEvasionPlanner


@dataclass(frozen=True)
class Metrics:
    moves: int
    unique: int  # distinct cells visited
    revisits: int
    reachable: int  # free cells connected to the start (ground truth, igraph)
    coverage: float  # unique / reachable, in %
    blocked: int
    detected: int
    undetected: int  # blocked cells never sensed
    length: float  # path length in world units (the region is the unit square)
    turns: int
    seconds: float  # planner wall time
    sealed_area: float = 0.0  # free area (unit square) in free cells no route reaches

    def as_dict(self) -> dict:
        return asdict(self)


def step_lengths(centres: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The length of each of the path's len(path) - 1 steps."""
    if len(path) < 2:
        return np.zeros(0)
    steps = np.diff(centres[path], axis=0)
    return np.hypot(steps[:, 0], steps[:, 1])


def turn_flags(centres: np.ndarray, path: np.ndarray) -> np.ndarray:
    """For each inner point of the path (len(path) - 2 of them), whether the direction
    changes there; a reversal is one turn."""
    if len(path) < 3:
        return np.zeros(0, bool)
    steps = np.diff(centres[path], axis=0)
    unit = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    return np.abs(unit[1:] - unit[:-1]).sum(axis=1) > 1e-9


def path_length(centres: np.ndarray, path: np.ndarray) -> float:
    return float(step_lengths(centres, path).sum())


def count_turns(centres: np.ndarray, path: np.ndarray) -> int:
    """Direction changes along the path; a reversal counts as one turn."""
    return int(turn_flags(centres, path).sum())


def compute_metrics(planner: OnlineEvasionPlanner, reachable: int | None = None,
                    sealed: float | None = None) -> Metrics:
    """Metrics of the planner's run so far; ``reachable`` (and ``sealed``, the sealed area)
    may be passed when the caller has them, to skip the searches."""
    graph = planner.graph
    blocked = planner.blocked
    if reachable is None:
        reachable = int(graph.reachable(planner.start, blocked).sum())
    path = planner.path
    unique = int(planner.visited.sum())
    detected = int(planner.detected.sum())
    n_blocked = int(blocked.sum())
    return Metrics(
        moves=planner.moves,
        unique=unique,
        revisits=planner.moves - unique + 1,
        reachable=reachable,
        coverage=100.0 * unique / reachable if reachable else 100.0,
        blocked=n_blocked,
        detected=detected,
        undetected=n_blocked - int((planner.detected & blocked).sum()),
        length=path_length(graph.centres, path),
        turns=count_turns(graph.centres, path),
        seconds=planner.seconds,
        sealed_area=(sealed_area(graph, blocked, planner.start, reachable) if sealed is None
                     else sealed),
    )


def sealed_area(graph, blocked: np.ndarray, start: int, reachable: int,
                reached: np.ndarray | None = None) -> float:
    """The free area, as a share of the unit square, in free cells that no route from the
    start reaches: a pocket sealed off by obstacles, or by a grid too coarse for a gap (the
    paper's tight spaces).  The free slivers inside blocked cells are left out: they are the
    rasterisation's cost at every iteration, shrink with each refinement, and are no pocket."""
    free = ~np.asarray(blocked, dtype=bool)
    if graph.areas is None:  # a lattice: every cell the same, so counting will do
        return (int(free.sum()) - reachable) / graph.n
    if reached is None:
        reached = graph.reachable_mask(start, blocked)
    return float(graph.areas[free & ~reached].sum())

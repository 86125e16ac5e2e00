"""A trajectory and its fallbacks, and the one way pieces become one (shared by the methods)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .arc import THREE_POINT, arc_pieces
from .primitives import Pieces, end_pose, sample


@dataclass(frozen=True)
class Fallback:
    index: int    # the path index of the corner (waypoint) it replaces
    kind: str     # "pivot" (turn in place) or "three_point"
    x: float
    y: float
    sample: int = -1  # its first sample
    stop: int = -1    # one past its last sample

    def as_dict(self) -> dict[str, Any]:
        return {"index": self.index, "kind": self.kind, "x": self.x, "y": self.y,
                "sample": self.sample, "stop": self.stop}


@dataclass(frozen=True)
class Trajectory:
    method: str
    samples: np.ndarray   # (S, 5) float64: x, y, heading (rad, unwrapped), curvature, s
    fallbacks: tuple[Fallback, ...]
    path: np.ndarray      # (P, 2) float64: the grid path's waypoint centres it smooths
    gear: np.ndarray | None = None  # (S,) int8: +1 forward, -1 reverse

    @property
    def gears(self) -> np.ndarray:
        return np.ones(len(self.samples), np.int8) if self.gear is None else self.gear

    def scaled(self, d: float) -> np.ndarray:
        """The samples in metres for a cell of side ``d`` (curvature in 1/m)."""
        out = self.samples.copy()
        out[:, [0, 1, 4]] *= d
        out[:, 3] /= d
        return out


def from_pieces(method: str, pieces: Pieces, pts: np.ndarray, corners: np.ndarray,
                 kinds: np.ndarray, spacing: float, end: tuple[float, float, float]
                 ) -> Trajectory:
    samples, gear, first = sample(pieces, spacing, end)
    # a fallback's pieces are consecutive and in corner order: its first and last piece
    owner = pieces.owner
    ids = np.arange(len(corners))
    lo = np.searchsorted(owner[owner >= 0], ids)  # rank among the fallback pieces
    at = np.flatnonzero(owner >= 0)
    hi = np.searchsorted(owner[owner >= 0], ids, side="right")
    ends = np.concatenate([first, [len(samples) - 1]])
    start = first[at[lo]] if len(corners) else np.zeros(0, np.int64)
    stop = ends[at[hi - 1] + 1] if len(corners) else np.zeros(0, np.int64)
    fallbacks = [Fallback(int(c), "three_point" if k == THREE_POINT else "pivot",
                          float(pts[c, 0]), float(pts[c, 1]), int(a), int(b))
                 for c, k, a, b in zip(corners, kinds, start, stop)]
    return Trajectory(method, samples, tuple(fallbacks), pts, gear)


def arc_trajectory(centres: np.ndarray, r: float, spacing: float, fallback: str
                   ) -> Trajectory:
    """``arc`` with fillets of radius ``r`` (checked by the caller)."""
    pieces, pts, corners, kinds = arc_pieces(centres, r, fallback)
    if not len(pieces.length):
        return Trajectory("arc", np.array([[pts[0, 0], pts[0, 1], 0.0, 0.0, 0.0]]), (), pts,
                          np.ones(1, np.int8))
    return from_pieces("arc", pieces, pts, corners, kinds, spacing, end_pose(pieces))

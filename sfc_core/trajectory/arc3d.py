"""``arc`` on voxels, for a drone: each corner of the 3D grid path becomes a circular fillet
of radius r in the plane of its turn (the plane of the two legs), tangent to both legs.  On
the lattice every turn is a right angle, so the fillet uses r of each leg and fits whenever
r <= d/2; a reversal (a dead end, the path turning back on itself) has no tangent arc and
becomes a turn in place (``pivot``: a drone stops, hovers and turns round).

Cell units: voxel (x, y, z) is the cube [x, x+1] x [y, y+1] x [z, z+1], a waypoint its centre.
A sample is x, y, z, the unit tangent (tx, ty, tz), the curvature and the arc length s."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

STRAIGHT_TOL = 1e-9  # a turn below this (rad) is no corner
REVERSAL_TOL = 1e-9  # a turn within this of pi is a reversal
COLUMNS = ("x", "y", "z", "tx", "ty", "tz", "curvature", "s")


@dataclass(frozen=True)
class Fallback3:
    index: int   # the corner's index in the deduplicated path
    kind: str    # "pivot"
    x: float
    y: float
    z: float
    sample: int = -1
    stop: int = -1

    def as_dict(self) -> dict[str, Any]:
        return {"index": self.index, "kind": self.kind, "x": self.x, "y": self.y, "z": self.z,
                "sample": self.sample, "stop": self.stop}


@dataclass(frozen=True)
class Trajectory3:
    """A 3D trajectory: ``samples`` (S, 8) with the columns of ``COLUMNS``."""

    method: str
    samples: np.ndarray
    fallbacks: tuple[Fallback3, ...]
    path: np.ndarray  # (P, 3) float64: the waypoint centres it smooths

    @property
    def gears(self) -> np.ndarray:
        return np.ones(len(self.samples), np.int8)  # a drone flies forwards

    def scaled(self, d: float) -> np.ndarray:
        """The samples in metres for a voxel of side ``d`` (curvature in 1/m)."""
        out = self.samples.copy()
        out[:, [0, 1, 2, 7]] *= d
        out[:, 6] /= d
        return out


def legs(centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The path's points without repeats, each leg's unit direction and length, and each
    interior point's turn angle (rad, in [0, pi]; pi is a reversal)."""
    pts = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    if len(pts) > 1:
        keep = np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0, axis=1)])
        pts = pts[keep]
    d = np.diff(pts, axis=0)
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None] if len(d) else d
    dot = np.clip(np.sum(u[:-1] * u[1:], axis=1), -1.0, 1.0)
    cross = np.linalg.norm(np.cross(u[:-1], u[1:]), axis=1) if len(u) > 1 else np.zeros(0)
    turn = np.arctan2(cross, dot)
    turn[np.abs(turn - np.pi) < REVERSAL_TOL] = np.pi
    turn[turn < STRAIGHT_TOL] = 0.0
    return pts, u, length, turn


def arc3d_trajectory(centres: np.ndarray, r: float, spacing: float) -> Trajectory3:
    """The fillet trajectory of ``centres`` (P, 3) with radius ``r`` (0 < r <= 1/2), sampled
    at most ``spacing`` apart.  Built as pieces, two per leg (its straight, then the corner
    at its end: a fillet, a pivot or nothing), sampled all at once."""
    pts, u, length, turn = legs(centres)
    if not len(u):
        p = pts[0] if len(pts) else np.zeros(3)
        one = np.array([[p[0], p[1], p[2], 1.0, 0.0, 0.0, 0.0, 0.0]])
        return Trajectory3("arc", one, (), pts)
    n_legs = len(u)
    t = r * np.tan(np.minimum(turn, np.pi / 2 + 1e-9) / 2)
    corner = turn != 0
    reversal = turn == np.pi
    fits = corner & ~reversal & (t <= np.minimum(length[:-1], length[1:]) / 2 + 1e-12)
    pivot = corner & ~fits
    trim = np.where(fits, t, 0.0)
    a = np.concatenate([[0.0], trim])  # leg i's start is trimmed by corner i - 1
    b = np.concatenate([trim, [0.0]])  # its end by corner i
    # the inward normal of each fillet's plane (the plane of its two legs)
    nrm = u[1:] - np.sum(u[1:] * u[:-1], axis=1)[:, None] * u[:-1]
    norm = np.linalg.norm(nrm, axis=1)
    nrm = np.where(norm[:, None] > 1e-12, nrm / np.maximum(norm, 1e-300)[:, None], 0.0)
    m = 2 * n_legs
    p0, tan, nor = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros((m, 3))
    ln, ang = np.zeros(m), np.zeros(m)
    line = np.arange(n_legs) * 2
    p0[line] = pts[:-1] + a[:, None] * u
    tan[line] = u
    ln[line] = length - a - b
    fil = line[:-1] + 1
    c = pts[1:-1]
    p0[fil] = c - t[:, None] * u[:-1]
    tan[fil] = u[:-1]
    nor[fil] = nrm
    ln[fil] = np.where(fits, r * turn, 0.0)
    ang[fil] = np.where(fits, turn, 0.0)
    keep = ln > 1e-12
    keep[fil[pivot]] = True  # a pivot: one sample at the corner, facing the way in
    p0[fil[pivot]] = c[pivot]
    idx = np.flatnonzero(keep)
    counts = np.where(ln[idx] > 1e-12, np.ceil(ln[idx] / spacing - 1e-9), 1).astype(np.int64)
    counts = np.maximum(counts, 1)
    first = np.concatenate([[0], np.cumsum(counts)])
    total = int(first[-1])
    piece = np.repeat(idx, counts)
    j = np.arange(total) - np.repeat(first[:-1], counts)
    frac = j / np.repeat(counts, counts)
    arc = ang[piece] > 0
    phi = frac * ang[piece]
    sig = frac * ln[piece]
    out = np.empty((total + 1, 8))
    cosp, sinp = np.cos(phi)[:, None], np.sin(phi)[:, None]
    # on a fillet: centre o = p0 + r n, position o + r (sin phi u - cos phi n)
    out[:total, :3] = np.where(arc[:, None],
                               p0[piece] + r * (sinp * tan[piece] + (1 - cosp) * nor[piece]),
                               p0[piece] + sig[:, None] * tan[piece])
    out[:total, 3:6] = np.where(arc[:, None], cosp * tan[piece] + sinp * nor[piece],
                                tan[piece])
    out[:total, 6] = np.where(arc, 1.0 / r, 0.0)
    s0 = np.concatenate([[0.0], np.cumsum(ln[idx])])
    out[:total, 7] = np.repeat(s0[:-1], counts) + sig
    out[total] = (*pts[-1], *u[-1], 0.0, s0[-1])
    rank = np.searchsorted(idx, fil[pivot])  # a pivot's piece among those kept
    fallbacks = tuple(Fallback3(int(k) + 1, "pivot", float(q[0]), float(q[1]), float(q[2]),
                                int(first[i]), int(first[i]) + 1)
                      for k, q, i in zip(np.flatnonzero(pivot), c[pivot], rank))
    return Trajectory3("arc", out, fallbacks, pts)

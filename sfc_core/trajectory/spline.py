"""``spline``: each stretch of the path between reversals becomes a cubic smoothing spline
(scipy's ``make_smoothing_spline`` of x and y against the chord length), its smoothing raised
until the curvature, evaluated at every sample, is at most 1/R; at a reversal the robot turns
in place (a ``pivot`` fallback), since no smooth curve turns back on itself."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .arc import legs

if TYPE_CHECKING:
    from . import Trajectory

LAMBDAS = 4.0 ** np.arange(-6, 9)  # the smoothing tried, lightest first
END_WEIGHT = 1e6  # a stretch's ends stay on their waypoints, where the pivots join them


def _stretch(pts: np.ndarray, big_r: float, spacing: float) -> np.ndarray:
    """Samples (x, y, heading, curvature, s from 0) of one stretch without reversals."""
    if len(pts) < 5:  # too few points for a spline: the polyline, corners and all
        return _polyline(pts, spacing)
    from scipy.interpolate import make_smoothing_spline

    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    w = np.ones(len(u))
    w[0] = w[-1] = END_WEIGHT
    out = None
    for lam in LAMBDAS:
        sx = make_smoothing_spline(u, pts[:, 0], w=w, lam=lam)
        sy = make_smoothing_spline(u, pts[:, 1], w=w, lam=lam)
        out = _evaluate(sx, sy, u[-1], spacing)
        if np.abs(out[:, 3]).max() <= 1.0 / big_r:
            break
    assert out is not None
    return out


def _evaluate(sx, sy, end: float, spacing: float) -> np.ndarray:
    h = spacing / 2
    while True:
        n = int(np.ceil(end / h)) + 1
        u = np.linspace(0.0, end, n)
        x, y = sx(u), sy(u)
        ds = np.hypot(np.diff(x), np.diff(y))
        if ds.max(initial=0.0) <= spacing:
            break
        h /= 2
    dx, dy = sx(u, 1), sy(u, 1)
    ddx, ddy = sx(u, 2), sy(u, 2)
    speed = np.maximum(np.hypot(dx, dy), 1e-12)
    kappa = (dx * ddy - dy * ddx) / speed ** 3
    heading = np.unwrap(np.arctan2(dy, dx))
    s = np.concatenate([[0.0], np.cumsum(ds)])
    return np.column_stack([x, y, heading, kappa, s])


def _polyline(pts: np.ndarray, spacing: float) -> np.ndarray:
    d = np.diff(pts, axis=0)
    if not len(d):
        return np.array([[pts[0, 0], pts[0, 1], 0.0, 0.0, 0.0]])
    ln = np.hypot(d[:, 0], d[:, 1])
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    rows = []
    s0 = 0.0
    for i in range(len(d)):
        k = max(1, int(np.ceil(ln[i] / spacing - 1e-9)))
        t = np.arange(k) / k
        rows.append(np.column_stack([pts[i, 0] + t * d[i, 0], pts[i, 1] + t * d[i, 1],
                                     np.full(k, heading[i]), np.zeros(k), s0 + t * ln[i]]))
        s0 += ln[i]
    rows.append(np.array([[pts[-1, 0], pts[-1, 1], heading[-1], 0.0, s0]]))
    return np.concatenate(rows)


def spline_trajectory(centres: np.ndarray, big_r: float, spacing: float) -> Trajectory:
    from . import Fallback, Trajectory

    pts, _, _, turn = legs(centres)
    cuts = np.flatnonzero(turn == np.pi) + 1  # the reversal points
    bounds = np.concatenate([[0], cuts, [len(pts) - 1]])
    parts: list[np.ndarray] = []
    fallbacks = []
    at = 0
    for a, b in zip(bounds[:-1], bounds[1:]):
        part = _stretch(pts[a:b + 1], big_r, spacing)
        if parts:
            prev = parts[-1]
            # keep the heading unwrapped, turning by +pi at the pivot as ``arc`` does
            shift = part[0, 2] - prev[-1, 2]
            part[:, 2] -= 2 * np.pi * np.round((shift - np.pi) / (2 * np.pi))
            part[:, 4] += prev[-1, 4]
            fallbacks.append(Fallback(int(a), "pivot", float(pts[a, 0]), float(pts[a, 1]),
                                      at - 1, at))
        parts.append(part)
        at += len(part)
    samples = np.concatenate(parts)
    return Trajectory("spline", samples, tuple(fallbacks), pts, np.ones(len(samples), np.int8))

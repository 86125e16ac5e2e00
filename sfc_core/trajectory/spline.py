"""``spline``: a curvature-continuous trajectory.  The ``arc`` trajectory (r = min(R, d/2))
is cut at its reversals, and each stretch becomes a cubic smoothing spline (scipy's
``make_smoothing_spline`` of x and y against arc length, fitted to the arc's samples every
d/5), its smoothing raised until the curvature, evaluated at every sample, is at most 1/R; at
a reversal the robot turns in place (a ``pivot`` fallback), since no smooth curve turns back
on itself.  Fitting the waypoints themselves would cut every hairpin of a curve: a U-turn one
cell wide is a semicircle of curvature 2/d, which a smoothing spline of the corners only
approaches by flattening it into the next corridor."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np


if TYPE_CHECKING:
    from . import Trajectory

LAMBDAS = 4.0 ** np.arange(-6, 9)  # the smoothing tried, lightest first
END_WEIGHT = 1e6  # a stretch's ends stay on their waypoints, where the pivots join them


def _stretch(pts: np.ndarray, big_r: float, spacing: float, lightest: float = 0.0,
             u: np.ndarray | None = None) -> np.ndarray:
    """Samples (x, y, heading, curvature, s from 0) of one stretch without reversals; ``u``
    the points' parameter (default: chord length)."""
    if len(pts) < 5:  # too few points for a spline: the polyline, corners and all
        return _polyline(pts, spacing)
    if u is None:
        u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    w = np.ones(len(u))
    w[0] = w[-1] = END_WEIGHT
    out = None
    # the smoothing a corner needs does not grow with the path: find it on a window of the
    # stretch first, so a long stretch is fitted whole once or twice, not once per lambda
    lams = LAMBDAS[LAMBDAS >= lightest]
    if len(pts) > WINDOW:
        first = _lightest(pts[:WINDOW], u[:WINDOW], w[:WINDOW], big_r, spacing)
        lams = lams[lams >= first]
    for lam in lams:
        out = _fit(pts, u, w, lam, spacing)
        if np.abs(out[:, 3]).max() <= 1.0 / big_r:
            break
    assert out is not None
    return out


WINDOW = 256  # waypoints


def _fit(pts: np.ndarray, u: np.ndarray, w: np.ndarray, lam: float, spacing: float
         ) -> np.ndarray:
    from scipy.interpolate import make_smoothing_spline

    sx = make_smoothing_spline(u, pts[:, 0], w=w, lam=lam)
    sy = make_smoothing_spline(u, pts[:, 1], w=w, lam=lam)
    return _evaluate(sx, sy, u[-1], spacing)


def _lightest(pts: np.ndarray, u: np.ndarray, w: np.ndarray, big_r: float, spacing: float
              ) -> float:
    """The least smoothing of ``LAMBDAS`` that keeps this window within 1/R."""
    for lam in LAMBDAS:
        if np.abs(_fit(pts, u, w, lam, spacing)[:, 3]).max() <= 1.0 / big_r:
            return float(lam)
    return float(LAMBDAS[-1])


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


DATA_EVERY = 4  # arc samples per spline data point (d/5 at the default spacing)


def spline_trajectory(centres: np.ndarray, big_r: float, spacing: float) -> Trajectory:
    from . import Fallback, Trajectory, smooth

    arc = smooth(centres, method="arc", turning_radius=min(2 * big_r, 0.5), spacing=spacing,
                 fallback="pivot")
    smp = arc.samples
    # stretches between the pivots: [start, the pivot's sample] (a pivot's two samples share
    # their position, so each stretch ends and the next begins on the reversal's centre)
    starts = [0] + [f.stop for f in arc.fallbacks]
    stops = [f.sample for f in arc.fallbacks] + [len(smp) - 1]

    def data(a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        idx = np.unique(np.concatenate([np.arange(a, b + 1, DATA_EVERY), [b]]))
        u = smp[idx, 4] - smp[a, 4]
        keep = np.concatenate([[True], np.diff(u) > 1e-9])
        return smp[idx][keep, :2], u[keep]

    longest = int(np.argmax(np.subtract(stops, starts)))
    seg, u = data(starts[longest], stops[longest])
    lightest = 0.0
    if len(seg) >= 5:  # the corners are alike all along a run: start every stretch here
        w = np.ones(len(u))
        w[0] = w[-1] = END_WEIGHT
        lightest = _lightest(seg[:WINDOW], u[:WINDOW], w[:WINDOW], big_r, spacing)
    parts: list[np.ndarray] = []
    fallbacks = []
    at = 0
    for k, (a, b) in enumerate(zip(starts, stops)):
        seg, u = data(a, b)
        part = _stretch(seg, big_r, spacing, lightest, u)
        if parts:
            prev = parts[-1]
            # keep the heading unwrapped, turning by +pi at the pivot as ``arc`` does
            shift = part[0, 2] - prev[-1, 2]
            part[:, 2] -= 2 * np.pi * np.round((shift - np.pi) / (2 * np.pi))
            part[:, 4] += prev[-1, 4]
            f = arc.fallbacks[k - 1]
            fallbacks.append(Fallback(f.index, "pivot", f.x, f.y, at - 1, at))
        parts.append(part)
        at += len(part)
    samples = np.concatenate(parts)
    return Trajectory("spline", samples, tuple(fallbacks), arc.path,
                      np.ones(len(samples), np.int8))

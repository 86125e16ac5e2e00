"""``arc``: each corner of the grid path becomes a circular arc of radius r tangent to both
legs.  With unit legs and r = d/2 two corners one leg apart meet in a semicircle (a U-turn);
with r < d/2 they are two arcs joined by a straight.  A reversal (the path turning back on
itself, as at a dead end) has no tangent arc: it becomes a per-corner fallback, a turn in
place (``pivot``) or a three-point turn inside the corner's cell (``three_point``)."""

from __future__ import annotations

import numpy as np

from .primitives import Pieces

STRAIGHT_TOL = 1e-9  # a turn below this (rad) is no corner
REVERSAL_TOL = 1e-9  # a turn within this of pi is a reversal


def legs(centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The path's points without repeats, each leg's unit direction and length, and each
    interior point's turn (rad, in (-pi, pi]; a reversal is +pi)."""
    pts = np.asarray(centres, dtype=np.float64)
    if len(pts) > 1:
        keep = np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0, axis=1)])
        pts = pts[keep]
    d = np.diff(pts, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    u = d / length[:, None] if len(d) else d
    cross = u[:-1, 0] * u[1:, 1] - u[:-1, 1] * u[1:, 0]
    dot = np.sum(u[:-1] * u[1:], axis=1)
    turn = np.arctan2(cross, dot)
    turn[np.abs(np.abs(turn) - np.pi) < REVERSAL_TOL] = np.pi
    turn[np.abs(turn) < STRAIGHT_TOL] = 0.0
    return pts, u, length, turn


def headings(u: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """Each leg's heading, unwrapped along the path."""
    if not len(u):
        return np.zeros(0)
    return np.arctan2(u[0, 1], u[0, 0]) + np.concatenate([[0.0], np.cumsum(turn)])


PIVOT, THREE_POINT, FILLET, NONE = 0, 1, 2, 3


def arc_pieces(centres: np.ndarray, r: float, fallback: str
               ) -> tuple[Pieces, np.ndarray, np.ndarray, np.ndarray]:
    """The pieces of the ``arc`` trajectory, the path's points, the corners that fell back
    (their point index in the deduplicated path) and each one's kind code."""
    pts, u, length, turn = legs(centres)
    n_legs = len(u)
    phi = headings(u, turn)
    # Each corner's kind and how much of its two legs it uses (``t``; a three-point turn
    # starts r before the corner and its way out starts r beyond it, so -r on the way out).
    t = r * np.tan(np.abs(turn) / 2) if len(turn) else np.zeros(0)
    reversal = turn == np.pi
    corner = turn != 0
    fits = corner & ~reversal & (t <= np.minimum(length[:-1], length[1:]) / 2 + 1e-12)
    kind = np.full(len(turn), NONE)
    kind[fits] = FILLET
    fall = corner & ~fits
    three = fall & reversal & (fallback == "three_point") & (r <= length[:-1] / 2 + 1e-12)
    kind[fall] = PIVOT
    kind[three] = THREE_POINT
    trim_in = np.where(kind == FILLET, t, np.where(kind == THREE_POINT, r, 0.0))
    trim_out = np.where(kind == FILLET, t, np.where(kind == THREE_POINT, -r, 0.0))
    a = np.concatenate([[0.0], trim_out])  # leg i's start is trimmed by corner i
    b = np.concatenate([trim_in, [0.0]])   # its end by corner i + 1
    slots = 3  # per leg: its straight, then up to two pieces of the corner at its end
    m = n_legs * slots
    x0, y0, th0 = np.zeros(m), np.zeros(m), np.zeros(m)
    kappa, ln, trn = np.zeros(m), np.zeros(m), np.zeros(m)
    gear, owner = np.ones(m, np.int8), np.full(m, -1, np.int64)
    i = np.arange(n_legs)
    line = i * slots
    x0[line] = pts[:-1, 0] + a * u[:, 0]
    y0[line] = pts[:-1, 1] + a * u[:, 1]
    th0[line] = phi
    ln[line] = length - a - b
    c = np.arange(len(turn))  # corner c sits at point c + 1, between legs c and c + 1
    fallen = np.flatnonzero(kind <= THREE_POINT)
    fid = np.full(len(turn), -1, np.int64)
    fid[fallen] = np.arange(len(fallen))
    p1, p2 = c * slots + 1, c * slots + 2
    cx, cy = pts[1:-1, 0], pts[1:-1, 1]
    ux, uy = u[:-1, 0], u[:-1, 1]
    # a fillet: from t before the corner, curvature 1/r, turning by the corner's angle
    f = kind == FILLET
    x0[p1[f]] = cx[f] - t[f] * ux[f]
    y0[p1[f]] = cy[f] - t[f] * uy[f]
    th0[p1[f]] = phi[:-1][f]
    kappa[p1[f]] = np.sign(turn[f]) / r
    ln[p1[f]] = r * np.abs(turn[f])
    # a turn in place at the corner
    pv = kind == PIVOT
    x0[p1[pv]], y0[p1[pv]], th0[p1[pv]] = cx[pv], cy[pv], phi[:-1][pv]
    trn[p1[pv]] = turn[pv]
    owner[p1[pv]] = fid[pv]
    # a three-point turn: forward a quarter circle to the left from r before the corner,
    # then back a quarter circle steering right; it ends r beyond the corner, facing back
    tp = kind == THREE_POINT
    x0[p1[tp]], y0[p1[tp]] = cx[tp] - r * ux[tp], cy[tp] - r * uy[tp]
    th0[p1[tp]] = phi[:-1][tp]
    kappa[p1[tp]] = 1.0 / r
    ln[p1[tp]] = r * np.pi / 2
    x0[p2[tp]], y0[p2[tp]] = cx[tp] - r * uy[tp], cy[tp] + r * ux[tp]
    th0[p2[tp]] = phi[:-1][tp] + np.pi / 2
    kappa[p2[tp]] = -1.0 / r
    ln[p2[tp]] = r * np.pi / 2
    gear[p2[tp]] = -1
    owner[p1[tp]] = owner[p2[tp]] = fid[tp]
    pieces = Pieces(x0, y0, th0, kappa, ln, gear, trn, owner)
    keep = (ln > 1e-12) | (trn != 0)
    return pieces.select(keep), pts, fallen + 1, kind[fallen]

"""Generalised Hilbert ("gilbert") curve for any W x H rectangle.

Jakub Červený, "gilbert: Generalized Hilbert space-filling curve for rectangular domains of
arbitrary (non-power of two) sizes", https://github.com/jakubcerveny/gilbert, 2018 (BSD-2).
This is its ``gilbert2d`` / ``generate2d`` recursion, point for point, run breadth first:
each level splits every unfinished rectangle at once with numpy.  A rectangle is a corner
(x, y), a major axis a = (ax, ay) and a minor axis b = (bx, by) as in the reference, plus the
curve index of its first cell, so order need not be kept: a rectangle one cell thick is a
finished run of the curve and is written straight to its place.

The curve starts at (0, 0), and power-of-two squares give the ordinary Hilbert curve.  Every
step is to a 4-neighbour, except that when the larger side is odd (and the smaller even) the
curve may take a single diagonal step, as the reference README notes.
"""

from __future__ import annotations

import numpy as np

Rects = tuple[np.ndarray, ...]  # start, x, y, ax, ay, bx, by: one int64 array each


def _area(r: Rects) -> np.ndarray:
    return np.abs(r[3] + r[4]) * np.abs(r[5] + r[6])


def _split(r: Rects) -> Rects:
    """The parts of ``generate2d`` for rectangles that are at least 2 x 2."""
    start, x, y, ax, ay, bx, by = r
    w, h = np.abs(ax + ay), np.abs(bx + by)
    dax, day, dbx, dby = np.sign(ax), np.sign(ay), np.sign(bx), np.sign(by)
    ax2, ay2, bx2, by2 = ax // 2, ay // 2, bx // 2, by // 2  # floor, as Python's //
    long = 2 * w > 3 * h

    # Long case: split the major axis in two, preferring an even first half.
    bump = long & (np.abs(ax2 + ay2) % 2 == 1) & (w > 2)
    lax2, lay2 = ax2 + bump * dax, ay2 + bump * day
    l0 = (start, x, y, lax2, lay2, bx, by)
    l1 = (start + _area(l0), x + lax2, y + lay2, ax - lax2, ay - lay2, bx, by)

    # Standard case: one step up b, one long run along a, one step back down.
    bump = ~long & (np.abs(bx2 + by2) % 2 == 1) & (h > 2)
    bx2, by2 = bx2 + bump * dbx, by2 + bump * dby
    s0 = (start, x, y, bx2, by2, ax2, ay2)
    s1 = (start + _area(s0), x + bx2, y + by2, ax, ay, bx - bx2, by - by2)
    s2 = (
        s1[0] + _area(s1),
        x + (ax - dax) + (bx2 - dbx),
        y + (ay - day) + (by2 - dby),
        -bx2,
        -by2,
        -(ax - ax2),
        -(ay - ay2),
    )
    keep = ~long
    return tuple(
        np.concatenate([p[long] for p in (p0, p1)] + [p[keep] for p in (q0, q1, q2)])
        for p0, p1, q0, q1, q2 in zip(l0, l1, s0, s1, s2)
    )


def gilbert_cells(width: int, height: int) -> np.ndarray:
    """(width * height, 2) int32 array: the (x, y) cell of every waypoint index."""
    if width < 1 or height < 1:
        raise ValueError(f"width, height: {width} x {height} must both be >= 1")
    a, b = ((width, 0), (0, height)) if width >= height else ((0, height), (width, 0))
    r: Rects = tuple(np.array([v], dtype=np.int64) for v in (0, 0, 0, *a, *b))
    cells = np.empty((width * height, 2), dtype=np.int32)
    while len(r[0]):
        start, x, y, ax, ay, bx, by = r
        w, h = np.abs(ax + ay), np.abs(bx + by)
        run = (w == 1) | (h == 1)
        # A run is a row (h == 1: walk along a) or a column (walk along b).
        row = (h == 1)[run]
        length = np.where(row, w[run], h[run])
        dx = np.where(row, np.sign(ax[run]), np.sign(bx[run]))
        dy = np.where(row, np.sign(ay[run]), np.sign(by[run]))
        step = np.arange(length.sum()) - np.repeat(np.cumsum(length) - length, length)
        at = np.repeat(start[run], length) + step
        cells[at, 0] = np.repeat(x[run], length) + np.repeat(dx, length) * step
        cells[at, 1] = np.repeat(y[run], length) + np.repeat(dy, length) * step
        r = _split(tuple(p[~run] for p in r))
    return cells

"""Which cells a screen rectangle covers (Shift+drag paints them, Ctrl+drag erases them):
every cell whose square, as the client's camera shows it, overlaps the rectangle, not only
those whose centre falls inside it (a box dragged from the centre of (4, 5) to the centre of
(5, 7) covers six cells and painted two).

Each cell's square is projected to the screen (a convex quadrilateral under any camera) and
tested against the rectangle by separating axes: the rectangle's two and the quad's four
edge normals.  Vectorised over the grid: 1,048,576 cells take about a third of a second."""

from __future__ import annotations

import numpy as np

from .geometry import project


def cells_covered(camera, side: int, cell: float, smin, smax, z: float = 0.0) -> np.ndarray:
    """(k, 2) lattice cells (x, y) of a ``side`` x ``side`` grid of squares ``cell`` wide at
    height ``z`` whose projection overlaps the screen rectangle ``smin``-``smax`` (OpenCV
    image coordinates, 0..1), in row-major order; cells behind the camera are left out."""
    u0, v0 = min(smin[0], smax[0]), min(smin[1], smax[1])
    u1, v1 = max(smin[0], smax[0]), max(smin[1], smax[1])
    # Corners of the lattice: (side + 1)^2 points, projected once.
    g = np.arange(side + 1, dtype=float) * cell
    gx, gy = np.meshgrid(g, g)  # [y, x]
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, float(z))])
    u, v, depth = project(camera, pts)
    u, v, depth = (a.reshape(side + 1, side + 1) for a in (u, v, depth))
    # The quad of cell (x, y): corners (x, y), (x+1, y), (x+1, y+1), (x, y+1), in that order.
    qu = np.stack([u[:-1, :-1], u[:-1, 1:], u[1:, 1:], u[1:, :-1]], axis=-1)  # [y, x, 4]
    qv = np.stack([v[:-1, :-1], v[:-1, 1:], v[1:, 1:], v[1:, :-1]], axis=-1)
    qd = np.stack([depth[:-1, :-1], depth[:-1, 1:], depth[1:, 1:], depth[1:, :-1]], axis=-1)
    ok = (qd > 0).all(axis=-1)
    # The rectangle's axes.
    ok &= (qu.max(axis=-1) >= u0) & (qu.min(axis=-1) <= u1)
    ok &= (qv.max(axis=-1) >= v0) & (qv.min(axis=-1) <= v1)
    # The quad's edges: the rectangle is apart when all its corners lie outside one edge.
    eu = np.roll(qu, -1, axis=-1) - qu
    ev = np.roll(qv, -1, axis=-1) - qv
    area = (qu * np.roll(qv, -1, axis=-1) - np.roll(qu, -1, axis=-1) * qv).sum(axis=-1)
    orient = np.sign(area)[..., None]  # +1 or -1: which side of an edge is inside
    outside = np.logical_and.reduce([(eu * (rv - qv) - ev * (ru - qu)) * orient < 0
                                     for ru, rv in ((u0, v0), (u1, v0), (u1, v1), (u0, v1))])
    ok &= ~outside.any(axis=-1)
    ys, xs = np.nonzero(ok)
    return np.column_stack([xs, ys]).astype(np.int64)

"""Which cells a screen rectangle covers (Shift+drag paints them, Ctrl+drag erases them):
every cell whose square, as the client's camera shows it, overlaps the rectangle, not only
those whose centre falls inside it (a box dragged from the centre of (4, 5) to the centre of
(5, 7) covers six cells and painted two).

Each cell's square is projected to the screen (a convex quadrilateral under any camera) and
tested against the rectangle by separating axes: the rectangle's two and the quad's four
edge normals.  Only cells overlapping the bounding box of the rectangle's footprint on the
grid (its corners' rays met with the plane) can be covered; those well inside the footprint
are, and only the ring between is tested (under the 2D camera, which looks straight down,
the ring is one cell wide).  Measured on the 2-core Xeon at a load of 9 to 13, a box over a
sixth of a 1024 x 1024 grid: 2.6 s testing every cell; 13 ms so under the 2D camera, 0.84 s
under the 3D one (its footprint is a trapezoid: a wider ring)."""

from __future__ import annotations

import numpy as np

from .geometry import project


def _footprint(camera, corners, z: float) -> np.ndarray | None:
    """(4, 2) points where the rays through the screen points ``corners`` meet the plane at
    height z (None if one misses it, looking above the horizon)."""
    w, x, y, zq = np.asarray(camera.wxyz, float)
    rot = np.array([  # camera (OpenCV: +z forward, +y down) to world, as geometry.project
        [1 - 2 * (y * y + zq * zq), 2 * (x * y - zq * w), 2 * (x * zq + y * w)],
        [2 * (x * y + zq * w), 1 - 2 * (x * x + zq * zq), 2 * (y * zq - x * w)],
        [2 * (x * zq - y * w), 2 * (y * zq + x * w), 1 - 2 * (x * x + y * y)],
    ])
    th = np.tan(float(camera.fov) / 2)
    aspect = float(camera.aspect) if camera.aspect else 1.0
    uv = np.asarray(corners, float)
    dirs = np.column_stack([(uv[:, 0] - 0.5) * 2 * th * aspect, (uv[:, 1] - 0.5) * 2 * th,
                            np.ones(len(uv))]) @ rot.T
    pos = np.asarray(camera.position, float)
    if (np.abs(dirs[:, 2]) < 1e-12).any():
        return None
    s = (z - pos[2]) / dirs[:, 2]
    if (s <= 0).any():
        return None
    return (pos + s[:, None] * dirs)[:, :2]


def _overlaps(camera, cells: np.ndarray, cell: float, z: float, rect) -> np.ndarray:
    """(k,) bool: whether each cell's square, projected, overlaps the screen rectangle
    (u0, v0, u1, v1); separating axes (the rectangle's two, the quad's four edges)."""
    u0, v0, u1, v1 = rect
    corners = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)
    xy = (cells[:, None, :].astype(float) + corners[None]) * cell  # (k, 4, 2)
    pts = np.concatenate([xy.reshape(-1, 2), np.full((xy.shape[0] * 4, 1), float(z))], 1)
    u, v, depth = project(camera, pts)
    qu, qv, qd = (a.reshape(-1, 4) for a in (u, v, depth))
    ok = (qd > 0).all(axis=-1)
    ok &= (qu.max(axis=-1) >= u0) & (qu.min(axis=-1) <= u1)
    ok &= (qv.max(axis=-1) >= v0) & (qv.min(axis=-1) <= v1)
    eu = np.roll(qu, -1, axis=-1) - qu
    ev = np.roll(qv, -1, axis=-1) - qv
    area = (qu * np.roll(qv, -1, axis=-1) - np.roll(qu, -1, axis=-1) * qv).sum(axis=-1)
    orient = np.sign(area)[:, None]  # +1 or -1: which side of an edge is inside
    outside = np.logical_and.reduce([(eu * (rv - qv) - ev * (ru - qu)) * orient < 0
                                     for ru, rv in ((u0, v0), (u1, v0), (u1, v1), (u0, v1))])
    return ok & ~outside.any(axis=-1)


def _grid(x0: int, x1: int, y0: int, y1: int) -> np.ndarray:
    """(k, 2) cells x0 <= x < x1, y0 <= y < y1, row-major."""
    gx, gy = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
    return np.column_stack([gx.ravel(), gy.ravel()]).astype(np.int64)


def cells_covered(camera, side: int, cell: float, smin, smax, z: float = 0.0) -> np.ndarray:
    """(k, 2) lattice cells (x, y) of a ``side`` x ``side`` grid of squares ``cell`` wide at
    height ``z`` whose projection overlaps the screen rectangle ``smin``-``smax`` (OpenCV
    image coordinates, 0..1); cells behind the camera are left out."""
    u0, v0 = min(smin[0], smax[0]), min(smin[1], smax[1])
    u1, v1 = max(smin[0], smax[0]), max(smin[1], smax[1])
    rect = (u0, v0, u1, v1)
    foot = _footprint(camera, [(u0, v0), (u1, v0), (u1, v1), (u0, v1)], z)
    if foot is None:  # a corner above the horizon: test every cell
        cells = _grid(0, side, 0, side)
        return cells[_overlaps(camera, cells, cell, z, rect)]
    f = foot / cell
    lo, hi = f.min(axis=0), f.max(axis=0)
    # Only cells overlapping the footprint's bounding box can be covered.
    x0, y0 = (max(0, int(np.floor(v))) for v in lo)
    x1, y1 = (min(side, int(np.floor(v)) + 1) for v in hi)
    if x0 >= x1 or y0 >= y1:
        return np.zeros((0, 2), np.int64)
    # The footprint (convex) holds the box shrunk by how far its corners stray from the
    # box's (none under the 2D camera, which looks straight down, a thousandth off): the
    # cells overlapping that inner box are covered; only the ring round it is tested.
    # d: the corners' distance (L-inf) from the box's, over the 8 matchings that keep both
    # cyclic orders (within d of the sides pairwise, the footprint holds the box shrunk by d).
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    d = min(float(np.abs(f - np.roll(order, k, axis=0)).max())
            for order in (box, box[::-1]) for k in range(4))
    ix0, iy0 = (int(np.floor(v + d)) for v in lo)
    ix1, iy1 = (int(np.floor(v - d)) + 1 for v in hi)
    ix0, iy0, ix1, iy1 = max(ix0, x0), max(iy0, y0), min(ix1, x1), min(iy1, y1)
    window = _grid(x0, x1, y0, y1)
    if ix0 + 1 >= ix1 or iy0 + 1 >= iy1:  # no sure interior: test the window
        return window[_overlaps(camera, window, cell, z, rect)]
    # The sure interior, strictly inside the inner box's overlapping cells but its edge ones.
    sx, sy = window[:, 0], window[:, 1]
    sure = (sx > ix0) & (sx < ix1 - 1) & (sy > iy0) & (sy < iy1 - 1)
    ring = ~sure
    keep = sure.copy()
    keep[ring] = _overlaps(camera, window[ring], cell, z, rect)
    return window[keep]

"""Which voxel a click ray meets: Amanatides and Woo's grid traversal ("A fast voxel
traversal algorithm for ray tracing", 1987).  viser reports a click as a ray (origin and
direction in world units); the voxel boxes are one batched mesh per chunk, so the voxel
under the pointer is found here, on the server, from the same grid the boxes are drawn from.

Pure geometry on numpy arrays: the grid spans ``[0, cell * W] x [0, cell * H] x [0, cell * D]``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

_EPS = 1e-9


def _box_entry(o: np.ndarray, d: np.ndarray, size: np.ndarray) -> tuple[float, float] | None:
    """(t_in, t_out) where the ray o + t d (t >= 0) is inside the box [0, size], or None."""
    t0, t1 = 0.0, math.inf
    for a in range(3):
        if abs(d[a]) < _EPS:
            if o[a] < 0.0 or o[a] > size[a]:
                return None
            continue
        ta, tb = (0.0 - o[a]) / d[a], (size[a] - o[a]) / d[a]
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return None
    return t0, t1


def traverse(origin, direction, shape: tuple[int, int, int],
             cell: float = 1.0) -> Iterator[tuple[int, int, int]]:
    """Every voxel (x, y, z) the ray passes through, nearest first, in a grid of
    ``shape`` = (W, H, D) voxels of side ``cell``.  Nothing for a ray that misses the grid
    (or a non-finite one)."""
    o = np.asarray(origin, float) / cell
    d = np.asarray(direction, float)
    if o.shape != (3,) or d.shape != (3,) or not (np.all(np.isfinite(o))
                                                   and np.all(np.isfinite(d))):
        return
    norm = float(np.linalg.norm(d))
    if norm < _EPS:
        return
    d = d / norm
    size = np.asarray(shape, float)
    span = _box_entry(o, d, size)
    if span is None:
        return
    t_in, t_out = span
    p = o + t_in * d
    v = [min(max(int(math.floor(p[a])), 0), int(shape[a]) - 1) for a in range(3)]
    step = [0, 0, 0]
    t_max = [math.inf] * 3
    t_delta = [math.inf] * 3
    for a in range(3):
        if d[a] > _EPS:
            step[a] = 1
            t_max[a] = t_in + (v[a] + 1 - p[a]) / d[a]
            t_delta[a] = 1.0 / d[a]
        elif d[a] < -_EPS:
            step[a] = -1
            t_max[a] = t_in + (v[a] - p[a]) / d[a]
            t_delta[a] = -1.0 / d[a]
    while True:
        yield v[0], v[1], v[2]
        a = min(range(3), key=lambda i: t_max[i])
        if t_max[a] > t_out + _EPS:
            return
        v[a] += step[a]
        if not 0 <= v[a] < shape[a]:
            return
        t_max[a] += t_delta[a]


def first_solid(origin, direction, solid: np.ndarray,
                cell: float = 1.0) -> tuple[int, int, int] | None:
    """The first voxel (x, y, z) along the ray where ``solid[z, y, x]`` is true (the boxes
    drawn), or None when the ray meets none."""
    dd, hh, ww = solid.shape
    for x, y, z in traverse(origin, direction, (ww, hh, dd), cell):
        if solid[z, y, x]:
            return x, y, z
    return None


def plane_cell(origin, direction, z: float, cell: float = 1.0) -> tuple[int, int] | None:
    """The (x, y) cell where the ray crosses the horizontal plane at height ``z`` (world
    units; it may lie outside the grid), or None when it does not cross it ahead."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or abs(d[2]) < 1e-12:
        return None
    s = (z - o[2]) / d[2]
    if s <= 0:
        return None
    hx, hy = (o + s * d)[:2] / cell
    if not (abs(hx) < 1e9 and abs(hy) < 1e9):
        return None
    return math.floor(hx), math.floor(hy)

"""Generalised Hilbert ("gilbert") curve for any W x H x D box.

Jakub Červený, "gilbert: Generalized Hilbert space-filling curve for rectangular domains of
arbitrary (non-power of two) sizes", https://github.com/jakubcerveny/gilbert, 2018 (BSD-2).
This follows its ``gilbert3d`` / ``generate3d`` recursion, run breadth first like
``gilbert.py``: each level splits every unfinished box at once with numpy.  A box is a corner
p, a major axis a and two minor axes b and c (each a signed 3-vector along one lattice axis,
as in the reference), plus the curve index of its first voxel, so order need not be kept: a
box one voxel thick in two directions is a finished run and is written straight to its place.

The curve starts at (0, 0, 0) and is a bijection onto the box for every size.  Consecutive
voxels are face neighbours whenever every side is even or 1 (the tests check every such box
up to 12 x 12 x 12).  With an odd side above 1 the reference itself warns that "in 3D this is
much worse, so odd dimensions should not be used": of the boxes up to 12^3 with an odd side,
about a third are still face-continuous, about half take steps to an edge or corner
neighbour (7 x 6 x 4, the reference's example), and the rest jump two or three voxels
(4 x 5 x 5, 5 x 5 x 5).  The registry only uses cubes of side 2^k, where all is well.
"""

from __future__ import annotations

import numpy as np

Boxes = tuple[np.ndarray, ...]  # start (m,), p, a, b, c (m, 3) int64 each


def _size(v: np.ndarray) -> np.ndarray:
    return np.abs(v.sum(axis=1))


def _halve(v: np.ndarray) -> np.ndarray:
    """v // 2 (floor, as the reference's Python //), lengthened by one step where the half
    would be odd and the side is above 2: the reference's "prefer even steps"."""
    half = v // 2
    bump = (_size(half) % 2 == 1) & (_size(v) > 2)
    return half + bump[:, None] * np.sign(v)


def _split(r: Boxes) -> Boxes:
    """The parts of ``generate3d`` for boxes that are not a run."""
    start, p, a, b, c = r
    w, h, d = _size(a), _size(b), _size(c)
    da, db, dc = np.sign(a), np.sign(b), np.sign(c)
    a2, b2, c2 = _halve(a), _halve(b), _halve(c)

    wide = (2 * w > 3 * h) & (2 * w > 3 * d)
    no_d = ~wide & (3 * h > 4 * d)  # split w and h only
    no_h = ~wide & ~no_d & (3 * d > 4 * h)  # split w and d only
    regular = ~wide & ~no_d & ~no_h

    parts: list[tuple[np.ndarray, ...]] = []  # (mask, p, a, b, c) per child kind
    parts += [(wide, p, a2, b, c), (wide, p + a2, a - a2, b, c)]
    parts += [
        (no_d, p, b2, c, a2),
        (no_d, p + b2, a, b - b2, c),
        (no_d, p + (a - da) + (b2 - db), -b2, c, -(a - a2)),
    ]
    parts += [
        (no_h, p, c2, a2, b),
        (no_h, p + c2, a, b, c - c2),
        (no_h, p + (a - da) + (c2 - dc), -c2, -(a - a2), b),
    ]
    parts += [
        (regular, p, b2, c2, a2),
        (regular, p + b2, c, a2, b - b2),
        (regular, p + (b2 - db) + (c - dc), a, -b2, -(c - c2)),
        (regular, p + (a - da) + b2 + (c - dc), -c, -(a - a2), b - b2),
        (regular, p + (a - da) + (b2 - db), -b2, c2, -(a - a2)),
    ]
    # Each child starts where its earlier siblings (of the same parent) end.
    offset = np.zeros_like(start)
    out: list[Boxes] = []
    for mask, cp, ca, cb, cc in parts:
        vol = _size(ca) * _size(cb) * _size(cc)
        out.append((mask, start + offset, cp, ca, cb, cc, vol))
        offset = offset + np.where(mask, vol, 0)
    keep = [(m & (vol > 0)) for m, *_, vol in out]
    return tuple(
        np.concatenate([o[j][k] for o, k in zip(out, keep)]) for j in range(1, 6)
    )


def gilbert3d_cells(width: int, height: int, depth: int) -> np.ndarray:
    """(width * height * depth, 3) int32 array: the (x, y, z) voxel of every waypoint index."""
    if width < 1 or height < 1 or depth < 1:
        raise ValueError(f"width, height, depth: {width} x {height} x {depth} must all be >= 1")
    ex, ey, ez = np.eye(3, dtype=np.int64)
    if width >= height and width >= depth:
        axes = (width * ex, height * ey, depth * ez)
    elif height >= width and height >= depth:
        axes = (height * ey, width * ex, depth * ez)
    else:
        axes = (depth * ez, width * ex, height * ey)
    r: Boxes = (np.zeros(1, np.int64), np.zeros((1, 3), np.int64), *(v[None, :] for v in axes))
    cells = np.empty((width * height * depth, 3), dtype=np.int32)
    while len(r[0]):
        start, p, a, b, c = r
        w, h, d = _size(a), _size(b), _size(c)
        along_a, along_b = (h == 1) & (d == 1), (w == 1) & (d == 1)
        along_c = (w == 1) & (h == 1) & ~along_a & ~along_b
        run = along_a | along_b | along_c
        # The run's axis: a for rows, b or c for the other two kinds.
        axis = np.where(along_a[:, None], a, np.where(along_b[:, None], b, c))[run]
        length = _size(axis)
        step = np.arange(length.sum()) - np.repeat(np.cumsum(length) - length, length)
        at = np.repeat(start[run], length) + step
        cells[at] = np.repeat(p[run], length, axis=0) + np.repeat(np.sign(axis), length,
                                                                    axis=0) * step[:, None]
        r = _split(tuple(q[~run] for q in r))
    return cells

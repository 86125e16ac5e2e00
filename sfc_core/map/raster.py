"""Cells from geometry: waypoint masks from indices, lattice cells and shapes.

Algorithm 1 only ever asks "is waypoint v blocked?", so the ground truth is a length-N bool
array indexed by waypoint; these are the ways of writing it down from a list or a drawing.

Geometry follows the paper's tessellation: a cell is blocked when an obstacle covers part of
it, i.e. when the shape overlaps the cell's open interior with positive area.  Merely touching
an edge or a corner does not block.  Coordinates are snapped to the cell lattice when they are
within 1e-9 of a cell border, so ``0.3`` on a side-10 grid means the border at 3, not 3 + 4e-16.

In 3D (the unit cube, grids ``[z, y, x]``) a voxel is blocked iff its centre lies in the
closed shape: a voxel's worth of obstacle, not a sliver of one, decides, and a shape's voxels
are the ones a slice through the voxel centres shows.  A centre within 1e-9 of a voxel width
of the surface counts as on it, so ``0.55`` on a side-10 grid is the centre plane at 5.5.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from ..grid import index_grid
from .shapes import (
    AXES,
    SHAPES_3D,
    Box,
    Circle,
    Cylinder,
    Polygon,
    Rect,
    Shape,
    Sphere,
    check_shape,
)

_SNAP = 1e-9  # in cell widths


def mask_from_indices(n: int, indices: Iterable[int], *, field: str = "indices") -> np.ndarray:
    """Length-``n`` mask with the given waypoint indices blocked."""
    try:  # straight into int64: no second list, no object array (a big file has millions)
        if isinstance(indices, np.ndarray):
            idx = indices.astype(np.int64, copy=False)
        elif isinstance(indices, (list, tuple)):
            idx = np.fromiter(indices, dtype=np.int64, count=len(indices))
        else:
            idx = np.asarray(list(indices))
    except (OverflowError, TypeError, ValueError):  # a huge int: checked as Python ints
        idx = np.asarray(list(indices))
    mask = np.zeros(n, dtype=bool)
    if idx.size == 0:
        return mask
    bad = np.flatnonzero((idx < 0) | (idx >= n))  # works on object arrays of huge ints too
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{field}[{i}]: {idx[i]} is outside 0..{n - 1}")
    mask[idx.astype(np.int64, copy=False)] = True
    return mask


def grid_to_mask(cells: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Waypoint mask from a ``[y, x]`` cell mask (y up), or a ``[z, y, x]`` voxel mask, through
    the curve's ``index_grid``."""
    order = index_grid(cells)
    if order.shape != np.shape(grid):
        raise ValueError(f"grid: shape {np.shape(grid)} does not match the curve's {order.shape}")
    mask = np.zeros(len(cells), dtype=bool)
    mask[order[np.asarray(grid, dtype=bool)]] = True
    return mask


def _cells_array(xy_list: Iterable[Sequence[int]], dim: int, curve: str,
                 field: str) -> np.ndarray:
    """(M, dim) int64 array of the cells given, or ValueError naming the first one with the
    wrong number of coordinates (a 2D cell on a 3D curve, or the reverse)."""
    items = xy_list if isinstance(xy_list, (list, tuple, np.ndarray)) else list(xy_list)
    if len(items) == 0:
        return np.zeros((0, dim), dtype=np.int64)
    try:
        arr = np.asarray(items, dtype=np.int64)
    except (ValueError, TypeError, OverflowError):  # ragged rows; or a huge int
        arr = None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == dim:
        return arr
    for i, c in enumerate(items):
        if np.ndim(c) != 1 or len(c) != dim:
            got = len(c) if np.ndim(c) == 1 else 1
            what = f"curve {curve!r} is {dim}D" if curve else f"the grid is {dim}D"
            want = "(x, y, z)" if dim == 3 else "(x, y)"
            raise ValueError(f"{field}[{i}]: {tuple(c) if np.ndim(c) == 1 else c} has {got} "
                             f"coordinate{'s' * (got != 1)}; {what}, so a cell is {want}")
    return np.asarray([list(map(int, c)) for c in items], dtype=object)  # a huge int


def mask_from_cells(
    cells: np.ndarray, xy_list: Iterable[Sequence[int]], *, field: str = "cells",
    curve: str = "",
) -> np.ndarray:
    """Waypoint mask blocking the lattice cells ``(x, y)`` (``(x, y, z)`` on a 3D curve) of a
    curve whose cells are ``cells``; ``curve`` names it in a message."""
    order = index_grid(cells)
    dim = np.shape(cells)[1]
    xy = _cells_array(xy_list, dim, curve, field)
    mask = np.zeros(len(cells), dtype=bool)
    if xy.size == 0:
        return mask
    sizes = order.shape[::-1]  # (width, height[, depth])
    bad = np.flatnonzero(np.any((xy < 0) | (xy >= np.asarray(sizes)), axis=1))
    if bad.size:
        i = int(bad[0])
        names = "xyz"[:dim]
        box = " x ".join(map(str, sizes))
        ranges = ", ".join(f"{a} 0..{n - 1}" for a, n in zip(names, sizes))
        raise ValueError(
            f"{field}[{i}]: ({', '.join(str(v) for v in xy[i])}) is outside the {box} grid"
            f" ({ranges})"
        )
    xy = xy.astype(np.int64)
    mask[order[tuple(xy[:, j] for j in range(dim - 1, -1, -1))]] = True
    return mask


# --------------------------------------------------------------------------- shapes


def _snap(v: np.ndarray) -> np.ndarray:
    """Snap grid-unit coordinates that are within _SNAP of a cell border onto it."""
    r = np.round(v)
    return np.where(np.abs(v - r) < _SNAP, r, v)


Window = tuple[int, int, int, int]  # rows y0..y1 - 1, columns x0..x1 - 1 of a [y, x] grid


def rasterize_rect(rect: Sequence[float], grid_shape: tuple[int, int],
                   window: Window | None = None) -> np.ndarray:
    """``[y, x]`` mask of the cells whose open interior meets the box: interval overlap
    (of the ``window``'s cells only, when given)."""
    height, width = grid_shape
    y0, y1, x0, x1 = window or (0, height, 0, width)
    bx0, bx1 = _snap(np.array([rect[0], rect[2]]) * width)
    by0, by1 = _snap(np.array([rect[1], rect[3]]) * height)
    xs, ys = np.arange(x0, x1), np.arange(y0, y1)
    cols = np.maximum(xs, bx0) < np.minimum(xs + 1, bx1)
    rows = np.maximum(ys, by0) < np.minimum(ys + 1, by1)
    return rows[:, None] & cols[None, :]


def rasterize_circle(
    center: Sequence[float], radius: float, grid_shape: tuple[int, int],
    window: Window | None = None,
) -> np.ndarray:
    """``[y, x]`` mask of the cells whose closest point to the centre is nearer than radius
    (of the ``window``'s cells only, when given).

    The open disc meets the open square exactly then: the disc contains a neighbourhood of that
    closest point, and every neighbourhood of a point of the closed square reaches inside it.
    """
    height, width = grid_shape
    y0, y1, x0, x1 = window or (0, height, 0, width)
    cx, rx = _snap(np.array([center[0], radius]) * width)
    cy, ry = _snap(np.array([center[1], radius]) * height)
    xs, ys = np.arange(x0, x1), np.arange(y0, y1)
    dx = (np.clip(cx, xs, xs + 1) - cx) / rx
    dy = (np.clip(cy, ys, ys + 1) - cy) / ry
    return dy[:, None] ** 2 + dx[None, :] ** 2 < 1.0


def _axis_window(p: np.ndarray, d: np.ndarray, lo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Open range of t with ``lo < p + t*d < lo + 1``, element-wise (empty as (inf, -inf))."""
    flat = d == 0
    inside = (lo < p) & (p < lo + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - p) / d, (lo + 1 - p) / d
    t_lo = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_hi = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return t_lo, t_hi


def _ranges(start: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each i, the integers start[i] .. start[i] + count[i] - 1, flattened, with the
    index i of each."""
    count = np.maximum(count, 0)
    owner = np.repeat(np.arange(len(count)), count)
    first = np.cumsum(count) - count
    return owner, start[owner] + (np.arange(int(count.sum())) - first[owner])


def _edge_cells(a: np.ndarray, b: np.ndarray, width: int, height: int) -> tuple[np.ndarray,
                                                                                 np.ndarray]:
    """``(y, x)`` of the cells whose open interior one of the segments a[i]-b[i] enters.

    Candidates are walked along each segment's major axis: per step the minor coordinate
    moves at most one cell, so its two rows plus one either side (against rounding in the
    walk) cover it.  Each candidate is then tested exactly from the end points: the open
    t-windows of both axes (Liang-Barsky with strict bounds) must overlap inside [0, 1].
    That accepts a vertex strictly inside and rejects an edge along a border or via a
    corner.  All segments at once: O(cells along them), whatever their number.
    """
    d = b - a
    steep = np.abs(d[:, 1]) > np.abs(d[:, 0])
    major = np.where(steep, 1, 0)
    minor = 1 - major
    idx = np.arange(len(a))
    da = d[idx, major]
    keep = da != 0  # zero-length edges: their end points belong to the neighbouring edges
    a, b, d, steep, major, minor = a[keep], b[keep], d[keep], steep[keep], major[keep], minor[keep]
    idx = np.arange(len(a))
    ua, va, ub, vb = a[idx, major], a[idx, minor], b[idx, major], b[idx, minor]
    swap = ua > ub
    u0, u1 = np.where(swap, ub, ua), np.where(swap, ua, ub)
    v0, v1 = np.where(swap, vb, va), np.where(swap, va, vb)
    lim_major = np.where(steep, height, width)
    lim_minor = np.where(steep, width, height)
    c0 = np.maximum(np.floor(u0), 0).astype(np.int64)
    c1 = np.minimum(np.floor(u1), lim_major - 1).astype(np.int64)
    e, cols = _ranges(c0, c1 - c0 + 1)
    slope = (v1 - v0)[e] / (u1 - u0)[e]
    v_in = v0[e] + (np.clip(cols, u0[e], u1[e]) - u0[e]) * slope
    v_out = v0[e] + (np.clip(cols + 1, u0[e], u1[e]) - u0[e]) * slope
    rows = (np.floor(np.minimum(v_in, v_out)).astype(np.int64)[:, None] + np.arange(-1, 3)).ravel()
    cols = np.repeat(cols, 4)
    e = np.repeat(e, 4)
    ok = (rows >= 0) & (rows < lim_minor[e])
    rows, cols, e = rows[ok], cols[ok], e[ok]
    st = steep[e]
    x, y = np.where(st, rows, cols), np.where(st, cols, rows)
    x_lo, x_hi = _axis_window(a[e, 0], d[e, 0], x.astype(float))
    y_lo, y_hi = _axis_window(a[e, 1], d[e, 1], y.astype(float))
    t_lo, t_hi = np.maximum(x_lo, y_lo), np.minimum(x_hi, y_hi)
    enters = (t_lo < t_hi) & (t_lo < 1) & (t_hi > 0)
    return y[enters], x[enters]


def _centres_inside(pts: np.ndarray, width: int, height: int) -> np.ndarray:
    """``[y, x]`` mask of the cell centres inside the polygon (even-odd), by scanlines: on
    row y, the centres left of an edge crossing are counted with a difference array.  Each
    edge visits only the rows whose centre line it crosses (min(y) <= r + 0.5 < max(y))."""
    a, b = pts, np.roll(pts, -1, axis=0)
    lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    r0 = np.clip(np.ceil(lo - 0.5), 0, height).astype(np.int64)
    r1 = np.clip(np.ceil(hi - 0.5), 0, height).astype(np.int64)
    e, r = _ranges(r0, r1 - r0)
    cy = r + 0.5
    x_at = a[e, 0] + (cy - a[e, 1]) * (b[e, 0] - a[e, 0]) / (b[e, 1] - a[e, 1])
    left_of = np.clip(np.ceil(x_at - 0.5), 0, width).astype(int)  # centres x + 0.5 < x_at
    diff = np.zeros((height, width + 1), dtype=np.int32)
    np.add.at(diff[:, 0], r, 1)
    np.add.at(diff, (r, left_of), -1)
    return np.cumsum(diff[:, :width], axis=1) % 2 == 1


MAX_OUTLINE_CELLS = 8_000_000  # cells a polygon's edges may cross on one grid (a few s)
OUTLINE_CHUNK = 500_000  # edge cells walked per batch (about 100 MB of temporaries)


def rasterize_polygon(points: Sequence[Sequence[float]], grid_shape: tuple[int, int]) -> np.ndarray:
    """``[y, x]`` mask of the cells whose open interior meets the open polygon (exact).

    The open polygon meets an open cell iff its boundary enters the cell (interior lies right
    beside any boundary point), or else the whole cell is inside, which its centre decides.
    Both parts cost O(cells along the boundary + grid), not O(cells x edges), and run over
    all edges at once (a loop per edge took 29 s for 10^5 vertices).
    """
    height, width = grid_shape
    pts = _snap(np.asarray(points, dtype=float) * [width, height])
    nxt = np.roll(pts, -1, axis=0)
    # The cells each edge's walk visits, known before any of it is allocated.
    span = np.where(np.abs(nxt[:, 1] - pts[:, 1]) > np.abs(nxt[:, 0] - pts[:, 0]),
                    np.abs(nxt[:, 1] - pts[:, 1]), np.abs(nxt[:, 0] - pts[:, 0]))
    walk = np.minimum(span, max(width, height)) + 2
    total = float(walk.sum())
    if total > MAX_OUTLINE_CELLS:
        raise ValueError(f"the polygon's outline crosses about {int(total):,} cells on a "
                         f"{width}×{height} grid, over the limit of {MAX_OUTLINE_CELLS:,} "
                         "(fewer or shorter edges, or a lower iteration)")
    out = _centres_inside(pts, width, height)
    ends = np.searchsorted(np.cumsum(walk), np.arange(1, int(total // OUTLINE_CHUNK) + 2)
                           * OUTLINE_CHUNK)
    start = 0
    for end in [*np.unique(ends).tolist(), len(pts)]:  # bounded memory per chunk of edges
        end = min(max(end, start + 1), len(pts))
        if end > start:
            ys, xs = _edge_cells(pts[start:end], nxt[start:end], width, height)
            out[ys, xs] = True
        start = end
    return out


def _centres(n: int, axis: int) -> np.ndarray:
    """Voxel-centre coordinates along one axis of a [z, y, x] grid (axis 0 = x), unit cube,
    shaped to broadcast over the grid."""
    shape = [1, 1, 1]
    shape[2 - axis] = n
    return ((np.arange(n) + 0.5) / n).reshape(shape)


def _tolerance(grid_shape: Sequence[int]) -> float:
    return _SNAP / max(grid_shape)  # 1e-9 of the finest voxel width, in unit-cube terms


def rasterize_box(lo: Sequence[float], hi: Sequence[float],
                  grid_shape: tuple[int, int, int]) -> np.ndarray:
    """``[z, y, x]`` mask of the voxels whose centre lies in the closed box lo..hi."""
    tol = _tolerance(grid_shape)
    out = np.ones((1, 1, 1), dtype=bool)
    for a, n in enumerate(grid_shape[::-1]):
        c = _centres(n, a)
        out = out & ((c >= lo[a] - tol) & (c <= hi[a] + tol))
    return np.broadcast_to(out, tuple(grid_shape)).copy()


def _radial(center: Sequence[float], axes: Sequence[int],
            grid_shape: tuple[int, int, int]) -> np.ndarray:
    """Squared distance of every voxel centre from ``center`` over the given axes."""
    sizes = grid_shape[::-1]
    d2 = np.zeros((1, 1, 1))
    for a in axes:
        d2 = d2 + (_centres(sizes[a], a) - center[a]) ** 2
    return d2


def rasterize_sphere(center: Sequence[float], radius: float,
                     grid_shape: tuple[int, int, int]) -> np.ndarray:
    """``[z, y, x]`` mask of the voxels whose centre lies in the closed ball."""
    r = radius + _tolerance(grid_shape)
    return np.broadcast_to(_radial(center, (0, 1, 2), grid_shape) <= r * r,
                           tuple(grid_shape)).copy()


def rasterize_cylinder(center: Sequence[float], radius: float, height: float, axis: str,
                       grid_shape: tuple[int, int, int]) -> np.ndarray:
    """``[z, y, x]`` mask of the voxels whose centre lies in the closed cylinder: within
    ``height / 2`` of ``center`` along ``axis`` and within ``radius`` of the axis."""
    a = AXES.index(axis)
    tol = _tolerance(grid_shape)
    along = np.abs(_centres(grid_shape[::-1][a], a) - center[a]) <= height / 2 + tol
    r = radius + tol
    across = _radial(center, [b for b in range(3) if b != a], grid_shape) <= r * r
    return np.broadcast_to(along & across, tuple(grid_shape)).copy()


def rasterize_shape(shape: Shape, grid_shape: tuple[int, ...]) -> np.ndarray:
    """``[y, x]`` mask of the cells a 2D shape blocks, or ``[z, y, x]`` mask of the voxels a
    3D shape blocks; ValueError when the shape and the grid differ in dimension."""
    three = isinstance(shape, SHAPES_3D)
    if three != (len(grid_shape) == 3):
        kind = type(shape).__name__.lower()
        raise ValueError(f"a {kind} is {'3D' if three else '2D'} but the grid is "
                         f"{len(grid_shape)}D")
    if three:
        voxels = (grid_shape[0], grid_shape[1], grid_shape[2])
        if isinstance(shape, Box):
            return rasterize_box(shape.min, shape.max, voxels)
        if isinstance(shape, Sphere):
            return rasterize_sphere(shape.center, shape.radius, voxels)
        if isinstance(shape, Cylinder):
            return rasterize_cylinder(shape.center, shape.radius, shape.height, shape.axis,
                                      voxels)
    plane = (grid_shape[0], grid_shape[1])
    if isinstance(shape, Rect):
        return rasterize_rect(shape.rect, plane)
    if isinstance(shape, Circle):
        return rasterize_circle(shape.center, shape.radius, plane)
    if isinstance(shape, Polygon):
        return rasterize_polygon(shape.points, plane)
    raise ValueError(f"unknown shape {type(shape).__name__}")


def shape_mask(cells: np.ndarray, shape: Shape) -> np.ndarray:
    """Waypoint mask of the cells a shape blocks, for a curve whose cells are ``cells``."""
    check_shape(shape)
    return grid_to_mask(cells, rasterize_shape(shape, index_grid(cells).shape))


# --------------------------------------------------------------------------- many shapes

MAX_SHAPES = 10_000  # shapes in one scenario
MAX_SHAPE_CELLS = 1 << 27  # cells rasterised over all of them (their boxes; a polygon's
#                            grid): about 134 million, a few seconds (issue 25, item 3)


def _span(lo: float, hi: float, n: int) -> tuple[int, int]:
    """The cells ``a..b - 1`` of ``n`` an interval lo..hi (in cells) may meet, one spare
    each side against rounding; empty as (0, 0)."""
    a = int(max(0.0, min(float(n), np.floor(lo) - 1)))
    b = int(max(0.0, min(float(n), np.ceil(hi) + 1)))
    return (a, b) if b > a else (0, 0)


def shape_window(shape: Shape, grid_shape: tuple[int, ...]) -> Window | None:
    """The cells of a ``[y, x]`` grid a rect or a circle may block (its box), or None for a
    shape rasterised over the whole grid (a polygon, a 3D shape)."""
    if len(grid_shape) != 2:
        return None
    height, width = grid_shape
    if isinstance(shape, Rect):
        x0, y0, x1, y1 = shape.rect
    elif isinstance(shape, Circle):
        (cx, cy), r = shape.center, abs(shape.radius)
        x0, y0, x1, y1 = cx - r, cy - r, cx + r, cy + r
    else:
        return None
    ya, yb = _span(min(y0, y1) * height, max(y0, y1) * height, height)
    xa, xb = _span(min(x0, x1) * width, max(x0, x1) * width, width)
    return ya, yb, xa, xb


def check_shapes(shapes: Sequence[Shape], grid_shape: tuple[int, ...],
                 field: str = "shapes") -> None:
    """ValueError naming ``field`` when there are more than MAX_SHAPES shapes, or they
    would rasterise more than MAX_SHAPE_CELLS cells together: checked before any is.  An
    empty ``grid_shape`` checks the count alone."""
    if len(shapes) > MAX_SHAPES:
        raise ValueError(f"{field}: {len(shapes):,} shapes, over the limit of "
                         f"{MAX_SHAPES:,} (merge them, or draw the map as cells)")
    if not grid_shape:
        return  # the count only
    whole = int(np.prod(grid_shape))
    total = 0
    for s in shapes:
        w = shape_window(s, grid_shape)
        total += whole if w is None else (w[1] - w[0]) * (w[3] - w[2])
    if total > MAX_SHAPE_CELLS:
        raise ValueError(f"{field}: the {len(shapes):,} shapes cover about {total:,} cells "
                         f"of the {' x '.join(map(str, grid_shape[::-1]))} grid, over the "
                         f"limit of {MAX_SHAPE_CELLS:,} (fewer or smaller shapes, fewer "
                         "polygons, or a lower iteration)")


def paint_shape(grid: np.ndarray, shape: Shape) -> None:
    """``grid |= rasterize_shape(shape, grid.shape)``, computed over the shape's box only
    when it has one (a small circle on a big grid costs its box, not the grid)."""
    w = shape_window(shape, grid.shape)
    if w is None:
        grid |= rasterize_shape(shape, grid.shape)
        return
    y0, y1, x0, x1 = w
    if y1 <= y0 or x1 <= x0:
        return
    plane = (grid.shape[0], grid.shape[1])
    if isinstance(shape, Rect):
        grid[y0:y1, x0:x1] |= rasterize_rect(shape.rect, plane, w)
    else:
        assert isinstance(shape, Circle)
        grid[y0:y1, x0:x1] |= rasterize_circle(shape.center, shape.radius, plane, w)

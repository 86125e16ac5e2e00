"""Obstacles: every way of describing them, reduced to one boolean mask over waypoints.

Algorithm 1 only ever asks "is waypoint v blocked?", so the ground truth is a length-N bool
array indexed by waypoint.  Waypoint indices, lattice cells, shapes in the unit square, seeded
random clutter and MovingAI ``.map`` files are just ways of writing that mask down; a scenario
may use several at once and they combine as a union (``build_mask``).

Geometry follows the paper's tessellation: a cell is blocked when an obstacle covers part of
it, i.e. when the shape overlaps the cell's open interior with positive area.  Merely touching
an edge or a corner does not block.  Coordinates are snapped to the cell lattice when they are
within 1e-9 of a cell border, so ``0.3`` on a side-10 grid means the border at 3, not 3 + 4e-16.

Every check raises ``ValueError`` whose message starts with the field it is about (``field``
arguments name it), so ``scenario.py`` can hand it to the user unchanged.
"""

from __future__ import annotations

import os

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Union

import msgspec
import numpy as np

from .curves import curve_cells
from .grid import index_grid, lattice_graph

_SNAP = 1e-9  # in cell widths

# --------------------------------------------------------------------------- the spec


class Rect(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="rect"):
    """Axis-aligned box ``[x0, y0, x1, y1]`` in the unit square (x right, y up)."""

    rect: tuple[float, float, float, float]


class Circle(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="circle"
):
    """Disc with ``center`` ``[x, y]`` and ``radius``, unit-square coordinates."""

    center: tuple[float, float]
    radius: float


class Polygon(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="polygon"
):
    """Simple polygon through ``points`` (closed implicitly; even-odd rule if it crosses)."""

    points: list[tuple[float, float]]


Shape = Union[Rect, Circle, Polygon]


class RandomSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """Seeded clutter: exactly ``count`` cells, or ``round(fraction * N)``; see random_mask."""

    count: int | None = None
    fraction: float | None = None
    clustering: float = 0.0
    seed: int = 0


class Obstacles(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """The ``obstacles`` object of a scenario; every source is optional, the result a union."""

    indices: list[int] = []
    cells: list[tuple[int, int]] = []
    shapes: list[Shape] = []
    random: RandomSpec | None = None
    map: str | None = None


# --------------------------------------------------------------------------- plain sources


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
    """Waypoint mask from a ``[y, x]`` cell mask (y up), through the curve's ``index_grid``."""
    order = index_grid(cells)
    if order.shape != np.shape(grid):
        raise ValueError(f"grid: shape {np.shape(grid)} does not match the curve's {order.shape}")
    mask = np.zeros(len(cells), dtype=bool)
    mask[order[np.asarray(grid, dtype=bool)]] = True
    return mask


def mask_from_cells(
    cells: np.ndarray, xy_list: Iterable[Sequence[int]], *, field: str = "cells"
) -> np.ndarray:
    """Waypoint mask blocking the lattice cells ``(x, y)`` of a curve whose cells are ``cells``."""
    order = index_grid(cells)
    height, width = order.shape
    xy = np.asarray(list(xy_list)).reshape(-1, 2)
    mask = np.zeros(len(cells), dtype=bool)
    if xy.size == 0:
        return mask
    x, y = xy[:, 0], xy[:, 1]
    bad = np.flatnonzero((x < 0) | (x >= width) | (y < 0) | (y >= height))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{field}[{i}]: ({x[i]}, {y[i]}) is outside the {width} x {height} grid"
            f" (x 0..{width - 1}, y 0..{height - 1})"
        )
    mask[order[y.astype(np.int64), x.astype(np.int64)]] = True
    return mask


# --------------------------------------------------------------------------- shapes


def _snap(v: np.ndarray) -> np.ndarray:
    """Snap grid-unit coordinates that are within _SNAP of a cell border onto it."""
    r = np.round(v)
    return np.where(np.abs(v - r) < _SNAP, r, v)


def rasterize_rect(rect: Sequence[float], grid_shape: tuple[int, int]) -> np.ndarray:
    """``[y, x]`` mask of the cells whose open interior meets the box: interval overlap."""
    height, width = grid_shape
    x0, x1 = _snap(np.array([rect[0], rect[2]]) * width)
    y0, y1 = _snap(np.array([rect[1], rect[3]]) * height)
    xs, ys = np.arange(width), np.arange(height)
    cols = np.maximum(xs, x0) < np.minimum(xs + 1, x1)
    rows = np.maximum(ys, y0) < np.minimum(ys + 1, y1)
    return rows[:, None] & cols[None, :]


def rasterize_circle(
    center: Sequence[float], radius: float, grid_shape: tuple[int, int]
) -> np.ndarray:
    """``[y, x]`` mask of the cells whose closest point to the centre is nearer than radius.

    The open disc meets the open square exactly then: the disc contains a neighbourhood of that
    closest point, and every neighbourhood of a point of the closed square reaches inside it.
    """
    height, width = grid_shape
    cx, rx = _snap(np.array([center[0], radius]) * width)
    cy, ry = _snap(np.array([center[1], radius]) * height)
    xs, ys = np.arange(width), np.arange(height)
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
    np.add.at(diff, (r, 0), 1)
    np.add.at(diff, (r, left_of), -1)
    return np.cumsum(diff[:, :width], axis=1) % 2 == 1


MAX_POLYGON_VERTICES = 100_000  # a shape's points; rasterising is O(boundary cells + grid)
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


MAX_COORD = 1e6  # shape coordinates, in unit-square widths


def check_shape(shape: Shape, *, field: str = "shape") -> None:
    """Reject shapes that have no area or non-finite numbers, naming the offending field.
    Coordinates are kept within +-MAX_COORD (the unit square is [0, 1]): past that they
    would overflow when scaled to the grid."""
    numbers = (shape.rect if isinstance(shape, Rect) else
               (*shape.center, shape.radius) if isinstance(shape, Circle) else
               [v for p in shape.points for v in p] if isinstance(shape, Polygon) else ())
    if any(abs(v) > MAX_COORD for v in numbers if np.isfinite(v)):
        name = {Rect: "rect", Circle: "center", Polygon: "points"}[type(shape)]
        if isinstance(shape, Circle) and abs(shape.radius) > MAX_COORD:
            name = "radius"
        raise ValueError(f"{field}.{name}: coordinates must be within -{MAX_COORD:g}.."
                         f"{MAX_COORD:g} (the unit square is 0..1)")
    if isinstance(shape, Rect):
        x0, y0, x1, y1 = shape.rect
        if not np.all(np.isfinite(shape.rect)):
            raise ValueError(f"{field}.rect: {list(shape.rect)} must be finite numbers")
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"{field}.rect: {list(shape.rect)} needs x0 < x1 and y0 < y1")
    elif isinstance(shape, Circle):
        if not np.all(np.isfinite(shape.center)):
            raise ValueError(f"{field}.center: {list(shape.center)} must be finite numbers")
        if not (np.isfinite(shape.radius) and shape.radius > 0):
            raise ValueError(f"{field}.radius: {shape.radius:g} must be > 0")
    elif isinstance(shape, Polygon):
        if len(shape.points) > MAX_POLYGON_VERTICES:
            raise ValueError(f"{field}.points: {len(shape.points):,} vertices, over the limit "
                             f"of {MAX_POLYGON_VERTICES:,}")
        pts = np.asarray(shape.points, dtype=float).reshape(-1, 2)
        if len(pts) < 3:
            raise ValueError(f"{field}.points: a polygon needs at least 3 points, got {len(pts)}")
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"{field}.points: coordinates must be finite numbers")
        x, y = pts[:, 0], pts[:, 1]
        if abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 1e-12:
            raise ValueError(f"{field}.points: the polygon has zero area")
    else:
        raise ValueError(f"{field}: unknown shape {type(shape).__name__}")


def rasterize_shape(shape: Shape, grid_shape: tuple[int, int]) -> np.ndarray:
    """``[y, x]`` mask of the cells a shape blocks."""
    if isinstance(shape, Rect):
        return rasterize_rect(shape.rect, grid_shape)
    if isinstance(shape, Circle):
        return rasterize_circle(shape.center, shape.radius, grid_shape)
    return rasterize_polygon(shape.points, grid_shape)


def shape_mask(cells: np.ndarray, shape: Shape) -> np.ndarray:
    """Waypoint mask of the cells a shape blocks, for a curve whose cells are ``cells``."""
    check_shape(shape)
    return grid_to_mask(cells, rasterize_shape(shape, index_grid(cells).shape))


# --------------------------------------------------------------------------- random clutter


def _random_count(n: int, count: int | None, fraction: float | None, field: str,
                  kept: int = 1) -> int:
    if (count is None) == (fraction is None):
        raise ValueError(f"{field}: give exactly one of count or fraction")
    if fraction is not None:
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"{field}.fraction: {fraction:g} must be in [0, 1]")
        return min(round(fraction * n), n - kept)  # the start always stays free
    assert count is not None
    if not 0 <= count <= n - kept:
        raise ValueError(
            f"{field}.count: {count} must be in 0..{n - kept} (every waypoint but the start)"
        )
    return count


def _grow(blocked: np.ndarray, extra: int, rng: np.random.Generator, edges: np.ndarray,
          keep: np.ndarray) -> None:
    """Accrete ``extra`` cells onto the blobs in place: each round blocks a random quarter of
    the free 4-neighbour frontier, so blobs grow roughly round (an Eden process, batched so a
    large grid needs only logarithmically many rounds)."""
    u, v = edges[:, 0], edges[:, 1]
    while extra > 0:
        front = np.zeros_like(blocked)
        front[v[blocked[u] & ~blocked[v]]] = True
        front[u[blocked[v] & ~blocked[u]]] = True
        front[keep] = False
        cand = np.flatnonzero(front)
        if cand.size == 0:  # every blob is walled in (by the start): plant a new seed
            cand = np.setdiff1d(np.flatnonzero(~blocked), keep)
            take = 1
        else:
            take = min(extra, max(1, cand.size // 4))
        blocked[rng.choice(cand, size=take, replace=False)] = True
        extra -= take


def _draw(n: int, k: int, clustering: float, rng: np.random.Generator, keep: np.ndarray,
          edges: np.ndarray | None) -> np.ndarray:
    """``k`` blocked vertices of an n-vertex graph, none in ``keep``; blobs grow along
    ``edges``."""
    blocked = np.zeros(n, dtype=bool)
    n_seeds = k if clustering == 0 else min(k, max(1, round(k * (1 - clustering))))
    others = np.delete(np.arange(n), keep)
    blocked[rng.choice(others, size=n_seeds, replace=False)] = True
    if n_seeds < k:
        _grow(blocked, k - n_seeds, rng, edges, keep)
    return blocked


def random_mask(
    n: int,
    *,
    count: int | None = None,
    fraction: float | None = None,
    clustering: float = 0.0,
    seed: int = 0,
    start: int | Sequence[int] = 0,
    cells: np.ndarray | None = None,
    field: str = "random",
) -> np.ndarray:
    """Exactly ``count`` (or ``round(fraction * n)``) blocked waypoints, never ``start`` (one
    waypoint, or several: a sweep keeps every curve's start free to share one map; none, for
    a mosaic's regions without the start).

    ``clustering`` in [0, 1) sets how blobby the clutter is: ``count * (1 - clustering)``
    seeds are drawn uniformly and the remaining cells accrete onto them through 4-neighbour
    adjacency of ``cells`` (needed when clustering > 0), so the mean blob size is roughly
    ``1 / (1 - clustering)``.  0 is the paper's "sparse obstacles".  Same seed, same mask.

    With ``cells`` the draw is made in row-major cell order, not waypoint order, so one seed
    gives the same cells on every curve: comparisons between curves are paired.
    """
    keep = np.unique(np.atleast_1d(np.asarray(start, dtype=np.int64)))
    k = _random_count(n, count, fraction, field, len(keep))
    if not 0.0 <= clustering < 1.0:
        raise ValueError(f"{field}.clustering: {clustering:g} must be in [0, 1)")
    if seed < 0:
        raise ValueError(f"{field}.seed: {seed} must be >= 0")
    if keep.size and (keep.min() < 0 or keep.max() >= n):
        raise ValueError(f"start: {start} is outside 0..{n - 1}")
    rng = np.random.default_rng(seed)
    if cells is None:
        if clustering > 0:
            raise ValueError(f"{field}.clustering: needs the curve's cells to grow blobs")
        return _draw(n, k, clustering, rng, keep, None)
    grid = index_grid(cells)  # grid[y, x] = waypoint; its ravel() is row-major -> waypoint
    width = grid.shape[1]
    pos = np.arange(n)
    row_major = np.stack([pos % width, pos // width], axis=1).astype(np.int32)
    edges = lattice_graph(row_major).edges if clustering > 0 else None
    position = np.empty(n, dtype=np.int64)  # waypoint -> row-major position
    position[grid.ravel()] = np.arange(n)
    drawn = _draw(n, k, clustering, rng, np.sort(position[keep]), edges)
    blocked = np.zeros(n, dtype=bool)
    blocked[grid.ravel()[drawn]] = True
    return blocked


# --------------------------------------------------------------------------- MovingAI maps

MOVINGAI_BLOCKED = "@OTW"
MOVINGAI_FREE = ".GS"


def _movingai_header(lines: Sequence[str]) -> tuple[int, int, int]:
    """(height, width, the 'map' line's number) of a MovingAI header; ValueError as
    ``parse_movingai`` words it."""
    header: dict[str, str] = {}
    for lineno, line in enumerate(lines, 1):
        words = line.split()
        if words == ["map"]:
            break
        if not words:
            continue
        if len(words) != 2 or words[0] not in ("type", "height", "width"):
            # what was found is not echoed: the file may be one that is not the user's
            raise ValueError(
                f"line {lineno}: expected a 'type', 'height', 'width' or 'map' line;"
                " not a MovingAI map header"
            )
        header[words[0]] = words[1]
    else:
        raise ValueError("no 'map' line: not a MovingAI map header")
    dims = {}
    for key in ("height", "width"):
        value = header.get(key)
        if value is None:
            raise ValueError(f"header: no '{key}' line")
        if not value.isdigit() or int(value) == 0:
            raise ValueError(f"header: {key} must be a positive integer")
        dims[key] = int(value)
    height, width = dims["height"], dims["width"]
    if height * width > MAX_MAP_CELLS:  # refused from the header, before any allocation
        raise ValueError(f"header: {width} x {height} cells is over the limit of "
                         f"{MAX_MAP_CELLS:,} (4096 x 4096)")
    return height, width, lineno


def movingai_size(text: str) -> tuple[int, int]:
    """(height, width) of a ``.map`` from its header alone, without reading its rows."""
    head = text[:1 << 16]
    lines = head.splitlines()
    if len(head) < len(text):
        lines = lines[:-1]  # the last line of the prefix may be cut short
    try:
        height, width, _ = _movingai_header(lines)
    except ValueError:  # a header longer than the prefix: read it all
        height, width, _ = _movingai_header(text.splitlines())
    return height, width


def parse_movingai(text: str) -> np.ndarray:
    """``(H, W)`` bool array (True = blocked) of a MovingAI ``.map``; row 0 is the file's top.

    The header is ``type``, ``height H``, ``width W`` lines, then ``map`` and H rows of W
    characters.  ``@ O T W`` are blocked, ``. G S`` free; errors name the 1-based row and
    column (row 1 = the first map row in the file) and the file line.
    """
    lines = text.splitlines()
    height, width, lineno = _movingai_header(lines)

    body = [line.rstrip() for line in lines[lineno:]]
    while body and not body[-1]:
        body.pop()
    if len(body) != height:
        raise ValueError(f"map: {len(body)} rows but the header says height {height}")
    for r, row in enumerate(body):
        if len(row) != width:
            raise ValueError(
                f"row {r + 1} (line {lineno + r + 1}): {len(row)} columns"
                f" but the header says width {width}"
            )
    chars = np.array([list(row) for row in body]).reshape(height, width)
    blocked = np.isin(chars, list(MOVINGAI_BLOCKED))
    bad = np.argwhere(~blocked & ~np.isin(chars, list(MOVINGAI_FREE)))
    if len(bad):
        r, c = (int(v) for v in bad[0])
        raise ValueError(
            f"row {r + 1}, column {c + 1} (line {lineno + r + 1}): invalid character;"
            f" use {' '.join(MOVINGAI_FREE)} (free) or {' '.join(MOVINGAI_BLOCKED)} (blocked)"
        )
    return blocked


def place_map(blocked_rows: np.ndarray, side: int) -> tuple[np.ndarray, list[str]]:
    """Put a parsed map (row 0 = top) on a side x side grid: ``([y, x] mask, warnings)``.

    The map's bottom-left corner goes on cell (0, 0), where the curve starts.  What the map
    does not cover is blocked (the agent knows nothing there, so it must not plan through it);
    what sticks out on the right or at the top is cropped.  Either is reported in a warning.
    """
    rows = np.asarray(blocked_rows, dtype=bool)
    height, width = rows.shape
    out = np.ones((side, side), dtype=bool)
    h, w = min(height, side), min(width, side)
    out[:h, :w] = rows[::-1][:h, :w]  # the file's last row is y = 0
    if (height, width) == (side, side):
        return out, []
    what = []
    if width < side:
        what.append(f"{side - width} column(s) on the right padded as blocked")
    if height < side:
        what.append(f"{side - height} row(s) at the top padded as blocked")
    if width > side:
        what.append(f"{width - side} column(s) on the right cropped")
    if height > side:
        what.append(f"{height - side} row(s) at the top cropped")
    return out, [
        f"map is {width} wide x {height} tall but the grid is {side} x {side}:"
        f" placed at the bottom-left, {', '.join(what)}"
    ]


MAX_SCENARIO_BYTES = 64 << 20  # a scenario file (and an upload) is refused past this
MAX_MAP_BYTES = 32 << 20  # a MovingAI .map: 4096 x 4096 cells are 16.8 MB
MAX_MAP_CELLS = 4096 * 4096  # the largest map a header may announce


def read_file(path: Path, field: str, error: type[ValueError] = ValueError,
              max_bytes: int = MAX_SCENARIO_BYTES) -> bytes:
    """A regular file's bytes, at most ``max_bytes`` of them, or ``error`` with one line
    naming ``field`` and the file.  A FIFO, a device or a directory is refused before a
    byte is read (opened non-blocking, so a FIFO with no writer cannot hang the caller)."""
    import stat

    shown = repr(str(path))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{field}: {shown} does not exist") from None
    except (ValueError, TypeError):  # an embedded NUL, or no path at all
        raise error(f"{field}: {shown} is not a usable file name") from None
    except OSError as e:
        raise error(f"{field}: cannot read {shown}: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                    "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                    "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise error(f"{field}: {shown} is {kind}, not a regular file")
        if st.st_size > max_bytes:
            raise error(f"{field}: {shown} is {st.st_size:,} bytes, over the "
                        f"{max_bytes >> 20} MB limit")
        # One read of the whole file (no list of chunks joined into a second copy), then
        # small ones: the size may grow while we read; never take more than the cap.
        first = os.read(fd, min(st.st_size, max_bytes) + 1)
        chunks, total = [first], len(first)
        if total > max_bytes:
            raise error(f"{field}: {shown} is over the {max_bytes >> 20} MB limit")
        while first:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise error(f"{field}: {shown} is over the {max_bytes >> 20} MB limit")
        return chunks[0] if len(chunks) == 1 else b"".join(chunks)
    except OSError as e:
        raise error(f"{field}: cannot read {shown}: {e.strerror}") from None
    finally:
        os.close(fd)


def read_movingai(path: Path, *, field: str = "map") -> np.ndarray:
    """Parse a ``.map`` file; every failure is a ValueError naming ``field`` and the file."""
    raw = read_file(path, field, max_bytes=MAX_MAP_BYTES)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{field}: {path.name} is not UTF-8 text (byte {e.start})") from None
    try:
        return parse_movingai(text)
    except ValueError as e:
        raise ValueError(f"{field}: {path.name}: {e}") from None


# --------------------------------------------------------------------------- the union


def build_mask_report(
    curve: str,
    iteration: int,
    spec: Obstacles,
    base_dir: str | Path | None = None,
    *,
    start: int = 0,
    field: str = "obstacles",
) -> tuple[np.ndarray, list[str]]:
    """The union of every source in ``spec`` as a waypoint mask, plus placement warnings.

    ``base_dir`` resolves a relative ``map`` path (the scenario file's folder; default the
    working directory).  ``start`` is only used to keep random clutter off the start.
    """
    cells = curve_cells(curve, iteration)
    n = len(cells)
    mask = mask_from_indices(n, spec.indices, field=f"{field}.indices")
    mask |= mask_from_cells(cells, spec.cells, field=f"{field}.cells")
    warnings: list[str] = []
    if spec.shapes:
        grid = np.zeros(index_grid(cells).shape, dtype=bool)
        for i, shape in enumerate(spec.shapes):
            check_shape(shape, field=f"{field}.shapes[{i}]")
            try:
                grid |= rasterize_shape(shape, grid.shape)
            except ValueError as e:
                raise ValueError(f"{field}.shapes[{i}]: {e}") from None
        mask |= grid_to_mask(cells, grid)
    if spec.random is not None:
        r = spec.random
        mask |= random_mask(
            n, count=r.count, fraction=r.fraction, clustering=r.clustering, seed=r.seed,
            start=start, cells=cells, field=f"{field}.random",
        )
    if spec.map is not None:
        path = Path(spec.map)
        if not path.is_absolute():
            path = Path(base_dir if base_dir is not None else Path.cwd()) / path
        side = index_grid(cells).shape[0]
        grid, placed = place_map(read_movingai(path, field=f"{field}.map"), side)
        mask |= grid_to_mask(cells, grid)
        warnings += [f"{field}.map: {w}" for w in placed]
    return mask, warnings


def build_mask(
    curve: str,
    iteration: int,
    spec: Obstacles,
    base_dir: str | Path | None = None,
    *,
    start: int = 0,
) -> np.ndarray:
    """The union of every source in ``spec`` as a length-N waypoint mask (see the report form)."""
    return build_mask_report(curve, iteration, spec, base_dir, start=start)[0]


__all__ = [
    "Circle", "Obstacles", "Polygon", "RandomSpec", "Rect", "Shape",
    "MAX_MAP_BYTES", "MAX_SCENARIO_BYTES", "build_mask", "build_mask_report", "read_file", "check_shape", "grid_to_mask", "mask_from_cells",
    "mask_from_indices", "movingai_size", "parse_movingai", "place_map", "random_mask",
    "rasterize_circle",
    "rasterize_polygon", "rasterize_rect", "rasterize_shape", "read_movingai", "shape_mask",
]

"""Mosaics of regions with their own iterations: the paper's non-uniform coverage (Sec. V,
Fig. "non-uni"): "In certain cases user may want to search some parts more rigorously.  This
can be done using higher iteration SFC".

The unit square is tiled by square regions, each with its own curve and iteration, listed in
visiting order.  Waypoints are numbered region by region, each region following its own
curve.  Two cells, of any sizes, are neighbours when their squares share an edge segment of
positive length (corners alone do not count), so G is a general graph rather than a lattice;
the planner, the metrics and the oracle work on it unchanged.

It stays here, beside ``layout.py``, rather than in ``map/``: a mosaic is the geometry of G
(which cells there are and which touch), what ``layout.mosaic_layout`` places on a lattice;
the map is what blocks those cells.  Its obstacle helpers (``mosaic_mask``,
``mosaic_shapes``) only hand each region's sources to ``map``.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import msgspec
import numpy as np

from .curves import check_iteration, curve_cells, get_curve
from .grid import CellGraph, graph_for
from .map import (
    Circle,
    Polygon,
    Rect,
    build_mask_report,
    check_shape,
    mask_from_indices,
    random_mask,
)

EPS = 1e-9


@dataclass(frozen=True)
class Region:
    rect: tuple[float, float, float, float]  # x0, y0, x1, y1 in the unit square
    iteration: int
    curve: str = "hilbert"

    @property
    def size(self) -> float:
        return self.rect[2] - self.rect[0]


def check_regions(regions: Sequence[Region], field: str = "regions") -> None:
    """ValueError naming the region at fault unless the regions tile the square exactly."""
    if not regions:
        raise ValueError(f"{field}: give at least one region")
    for i, r in enumerate(regions):
        where = f"{field}[{i}]"
        x0, y0, x1, y1 = r.rect
        if not (0 - EPS <= x0 < x1 <= 1 + EPS and 0 - EPS <= y0 < y1 <= 1 + EPS):
            raise ValueError(f"{where}.rect: {list(r.rect)} is not inside the unit square "
                             "with x0 < x1 and y0 < y1")
        if abs((x1 - x0) - (y1 - y0)) > EPS:
            raise ValueError(f"{where}.rect: {list(r.rect)} is not a square")
        try:
            check_iteration(r.curve, r.iteration)
        except ValueError as e:
            raise ValueError(f"{where}.{e}") from None
    for i, a in enumerate(regions):
        for j in range(i):
            if rects_overlap(a.rect, regions[j].rect):
                raise ValueError(f"{field}[{i}].rect: overlaps {field}[{j}]")
    covered = sum(r.size**2 for r in regions)
    if abs(covered - 1) > 1e-6:
        raise ValueError(f"{field}: they cover {covered:.6g} of the unit square; the regions "
                         "must tile it exactly (a gap is left)")


@dataclass(eq=False)
class Mosaic:
    regions: tuple[Region, ...]
    graph: CellGraph  # centres in the unit square
    lo: np.ndarray  # (n, 2) lower-left corner of each cell
    size: np.ndarray  # (n,) side of each cell
    region: np.ndarray  # (n,) region of each waypoint
    offsets: np.ndarray  # (R + 1,) first waypoint of each region

    @property
    def areas(self) -> np.ndarray:
        return self.size**2

    @property
    def side(self) -> int:
        """The finest lattice's side: the smallest cell's side divides the unit square."""
        return int(round(1.0 / float(self.size.min())))

    @functools.cached_property
    def block(self) -> np.ndarray:
        """(n,) each cell's side in finest-lattice cells (read-only)."""
        block = np.rint(self.size * self.side).astype(np.int64)
        block.setflags(write=False)
        return block

    @functools.cached_property
    def order(self) -> np.ndarray:
        """(side, side) [y, x]: the waypoint whose (maybe coarser) cell covers each cell of
        the finest lattice (read-only)."""
        side = self.side
        cells = np.asarray(self.graph.cells, np.int64)
        block = self.block
        exact = (np.abs(self.size * side - block) < 1e-6).all() and (
            np.abs(self.lo * side - cells) < 1e-6).all()
        order = np.full((side, side), -1, np.int32)
        if exact:
            for k in np.unique(block).tolist():  # one vectorised fill per block size
                v = np.flatnonzero(block == k).astype(np.int32)
                d = np.arange(k)
                ys = cells[v, 1][:, None, None] + d[None, :, None]
                xs = cells[v, 0][:, None, None] + d[None, None, :]
                order[ys, xs] = v[:, None, None]
        if not exact or (order < 0).any():
            raise ValueError("regions: their cells do not tile one finest lattice (a peano "
                             "region's 3^k side mixed with 2^k ones)")
        order.setflags(write=False)
        return order

    @functools.cached_property
    def _lookup(self) -> np.ndarray | None:
        """``order`` when it is cheap and exists (at most 4096 x 4096, one lattice)."""
        if self.side > 4096:
            return None
        try:
            return self.order
        except ValueError:
            return None

    def cell_at(self, x: float, y: float) -> int:
        """The waypoint whose cell holds the point (x, y) of the unit square, or -1."""
        if not (0.0 <= x < 1.0 and 0.0 <= y < 1.0):
            return -1
        order = self._lookup
        if order is not None:
            side = self.side
            return int(order[min(int(y * side), side - 1), min(int(x * side), side - 1)])
        # No common lattice (2^k and 3^k sides mixed), or a huge one: scan.
        inside = ((self.lo[:, 0] <= x) & (x < self.lo[:, 0] + self.size)
                  & (self.lo[:, 1] <= y) & (y < self.lo[:, 1] + self.size))
        hit = np.flatnonzero(inside)
        return int(hit[0]) if len(hit) else -1

    def shape_mask(self, shapes: Sequence) -> np.ndarray:
        """The waypoints the shapes block, each region's cells rasterised at its own
        resolution.  An item is a shape in the unit square, or a (shape, clip) pair whose
        shape applies only to cells with their centre inside the clip rectangle (a region's
        own shapes, kept to that region when the mosaic is split or merged later)."""
        from .map.raster import MAX_SHAPE_CELLS, MAX_SHAPES, paint_shape

        if len(shapes) > MAX_SHAPES:
            raise ValueError(f"shapes: {len(shapes):,} shapes, over the limit of "
                             f"{MAX_SHAPES:,}")
        out = np.zeros(self.graph.n, dtype=bool)
        centres = self.graph.centres
        work: list[tuple[int, int, list]] = []
        total = 0
        for i, region in enumerate(self.regions):  # the cost of it all, before any of it
            side = get_curve(region.curve).side(region.iteration)
            local = []
            for item in shapes:
                shape, clip = item if isinstance(item, tuple) else (item, None)
                if clip is not None and not rects_overlap(clip, region.rect):
                    continue
                total += side * side  # each is read back over the region's cells
                local.append((to_local(shape, region.rect), clip))
            work.append((i, side, local))
        if total > MAX_SHAPE_CELLS:
            raise ValueError(f"shapes: the shapes cover about {total:,} cells of the "
                             f"mosaic's regions, over the limit of {MAX_SHAPE_CELLS:,}")
        for i, side, local in work:
            region = self.regions[i]
            a, b = self.offsets[i], self.offsets[i + 1]
            cells = curve_cells(region.curve, region.iteration)
            for shape, clip in local:
                grid = np.zeros((side, side), dtype=bool)
                paint_shape(grid, shape)
                hit = grid[cells[:, 1], cells[:, 0]]
                if clip is not None:
                    cx, cy = centres[a:b, 0], centres[a:b, 1]
                    hit &= ((clip[0] <= cx) & (cx < clip[2]) & (clip[1] <= cy) & (cy < clip[3]))
                out[a:b] |= hit
        return out


def rects_overlap(a, b) -> bool:
    """The rectangles' interiors overlap."""
    return min(a[2], b[2]) - max(a[0], b[0]) > EPS and min(a[3], b[3]) - max(a[1], b[1]) > EPS


def rect_within(inner, outer) -> bool:
    return (outer[0] - EPS <= inner[0] and inner[2] <= outer[2] + EPS
            and outer[1] - EPS <= inner[1] and inner[3] <= outer[3] + EPS)


def _touching(a_lo, a_size, b_lo, b_size) -> np.ndarray:
    """(i, j) pairs of cells of a and b whose squares share a side segment of positive
    length."""
    ax0, ay0 = a_lo[:, 0][:, None], a_lo[:, 1][:, None]
    ax1, ay1 = ax0 + a_size[:, None], ay0 + a_size[:, None]
    bx0, by0 = b_lo[:, 0][None, :], b_lo[:, 1][None, :]
    bx1, by1 = bx0 + b_size[None, :], by0 + b_size[None, :]
    x_touch = (np.abs(ax1 - bx0) < EPS) | (np.abs(bx1 - ax0) < EPS)
    y_touch = (np.abs(ay1 - by0) < EPS) | (np.abs(by1 - ay0) < EPS)
    x_overlap = np.minimum(ax1, bx1) - np.maximum(ax0, bx0) > EPS
    y_overlap = np.minimum(ay1, by1) - np.maximum(ay0, by0) > EPS
    return np.argwhere((x_touch & y_overlap) | (y_touch & x_overlap))


def build_mosaic(regions: Sequence[Region]) -> Mosaic:
    """G over every region's cells, numbered region by region along each region's curve."""
    regions = tuple(regions)
    check_regions(regions)
    los, sizes, owner, edges, offsets = [], [], [], [], [0]
    for r_i, r in enumerate(regions):
        cells = curve_cells(r.curve, r.iteration)
        side = get_curve(r.curve).side(r.iteration)
        s = r.size / side
        los.append(np.array(r.rect[:2]) + cells * s)
        sizes.append(np.full(len(cells), s))
        owner.append(np.full(len(cells), r_i, np.int32))
        offsets.append(offsets[-1] + len(cells))
    lo, size, region = np.concatenate(los), np.concatenate(sizes), np.concatenate(owner)
    n = offsets[-1]
    for r_i, r in enumerate(regions):
        inner = graph_for(r.curve, r.iteration).edges.astype(np.int64) + offsets[r_i]
        edges += [inner, inner[:, ::-1]]
        a = slice(offsets[r_i], offsets[r_i + 1])
        ra = r.rect
        for r_j in range(r_i):
            rb = regions[r_j].rect
            if not _rects_touch(ra, rb):
                continue
            b = slice(offsets[r_j], offsets[r_j + 1])
            # Only the cells along the shared side can touch: at most one row each.
            border_a = _touches_rect(lo[a], size[a], rb)
            border_b = _touches_rect(lo[b], size[b], ra)
            pairs = _touching(lo[a][border_a], size[a][border_a],
                              lo[b][border_b], size[b][border_b])
            ia = np.flatnonzero(border_a)[pairs[:, 0]] + offsets[r_i]
            ib = np.flatnonzero(border_b)[pairs[:, 1]] + offsets[r_j]
            edges.append(np.stack([ia, ib], axis=1))
            edges.append(np.stack([ib, ia], axis=1))
    e = np.concatenate(edges).astype(np.int64)
    e = e[np.lexsort((e[:, 1], e[:, 0]))]
    ptr = np.zeros(n + 1, dtype=np.int32)
    np.add.at(ptr, e[:, 0] + 1, 1)
    np.cumsum(ptr, out=ptr)
    finest = 1.0 / size.min()
    graph = CellGraph(nbr_ptr=ptr, nbr_idx=e[:, 1].astype(np.int32),
                      cells=np.floor(lo * finest + EPS).astype(np.int32),
                      centres=lo + size[:, None] / 2, areas=size**2)
    return Mosaic(regions, graph, lo, size, region, np.array(offsets))


def _touches_rect(lo, size, rect) -> np.ndarray:
    """Cells whose closed squares meet the closed rectangle."""
    x0, y0, x1, y1 = rect
    return ((lo[:, 0] <= x1 + EPS) & (lo[:, 0] + size >= x0 - EPS)
            & (lo[:, 1] <= y1 + EPS) & (lo[:, 1] + size >= y0 - EPS))


def _rects_touch(a, b) -> bool:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return (abs(w) < EPS and h > EPS) or (abs(h) < EPS and w > EPS)


# --------------------------------------------------------------------------- obstacles


def to_local(shape, rect):
    """A unit-square shape in the coordinates of a region (the region -> the unit square)."""
    x0, y0, x1, _ = rect
    size = x1 - x0

    def pt(p):
        return ((p[0] - x0) / size, (p[1] - y0) / size)

    if isinstance(shape, Rect):
        a, b = pt(shape.rect[:2]), pt(shape.rect[2:])
        return msgspec.structs.replace(shape, rect=(*a, *b))
    if isinstance(shape, Circle):
        return msgspec.structs.replace(shape, center=pt(shape.center),
                                       radius=shape.radius / size)
    assert isinstance(shape, Polygon)
    return msgspec.structs.replace(shape, points=[pt(p) for p in shape.points])


def mosaic_mask(mosaic: Mosaic, region_obstacles: Sequence, top, base_dir=None,
                start: int = 0) -> tuple[np.ndarray, list[str]]:
    """The blocked mask of a mosaic: each region's own obstacles (indices and cells in the
    region's own numbering and lattice, shapes and maps over the region, random clutter per
    region) and the top-level ones (indices in the mosaic's numbering, shapes in the unit
    square, random clutter over every waypoint)."""
    n = mosaic.graph.n
    mask = np.zeros(n, dtype=bool)
    warnings: list[str] = []
    for j, s in enumerate(top.shapes):
        check_shape(s, field=f"obstacles.shapes[{j}]")
    for i, (region, obs) in enumerate(zip(mosaic.regions, region_obstacles)):
        for j, s in enumerate(obs.shapes):
            check_shape(s, field=f"regions[{i}].obstacles.shapes[{j}]")
        a, b = mosaic.offsets[i], mosaic.offsets[i + 1]
        local_start = start - a if a <= start < b else -1
        shapes = [to_local(s, region.rect) for s in [*obs.shapes, *top.shapes]]
        spec = msgspec.structs.replace(obs, shapes=shapes)
        local, found = build_mask_report(region.curve, region.iteration, spec, base_dir,
                                         start=max(local_start, 0),
                                         field=f"regions[{i}].obstacles")
        mask[a:b] |= local
        warnings += found
    for bad in ("cells", "map", "ros_map", "generate"):
        if getattr(top, bad):
            raise ValueError(f"obstacles.{bad}: a mosaic has no single lattice; give them "
                             f"per region, as regions[i].obstacles.{bad}")
    if len(top.indices):  # a list, or an int64 array lifted from a big file
        mask |= mask_from_indices(n, top.indices, field="obstacles.indices")
    if top.random is not None:
        r = top.random
        if r.clustering:
            raise ValueError("obstacles.random.clustering: not over a whole mosaic; give "
                             "clustered clutter per region")
        mask |= random_mask(n, count=r.count, fraction=r.fraction, seed=r.seed, start=start,
                            field="obstacles.random")
    return mask, warnings


def mosaic_shapes(scenario) -> tuple:
    """A mosaic scenario's shapes for ``Mosaic.shape_mask``: the top-level ones as they
    are, each region's own as (shape, the region's rect), so they stay inside that region
    whatever later splits or merges do."""
    items: list = list(scenario.obstacles.shapes)
    for region, spec in zip(scenario.mosaic.regions, scenario.spec.regions):
        items += [(shape, tuple(region.rect)) for shape in spec.obstacles.shapes]
    return tuple(items)

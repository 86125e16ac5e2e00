"""Where each waypoint's cell lies: the geometry of a lattice or a mosaic, shared by the map
layers, the experiments and the viewer.

A ``Layout`` is G with the cells placed on a square lattice of ``side`` x ``side`` cells over
the unit square: ``order[y, x]`` is the waypoint of cell (x, y) and ``flat[v]`` is
``y * side + x`` of waypoint v's cell.  On voxels (a 3D curve) ``order`` is [z, y, x] and
``flat[v]`` is ``(z * side + y) * side + x``: in every case ``order.ravel()[flat]`` is
``0..n-1``.  A mosaic's layout lies on its finest lattice, each
(maybe coarser) cell a block of finest cells (``mosaic_layout``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .curves import curve_cells, get_curve
from .grid import CellGraph, graph_for, index_grid

if TYPE_CHECKING:
    from .mosaic import Mosaic


@dataclass(frozen=True, eq=False)
class Layout:
    """A curve's waypoints on their lattice (or a mosaic's on its finest one)."""

    curve: str
    iteration: int
    side: int
    cells: np.ndarray  # (n, 2), or (n, 3) on voxels; read-only
    graph: CellGraph
    order: np.ndarray  # (side, side) [y, x] -> waypoint, or (side,) * 3 [z, y, x]
    flat: np.ndarray  # (n,) y * side + x (or (z * side + y) * side + x) of each waypoint
    src: np.ndarray  # (2E,) CSR row of each nbr_idx entry
    # A mosaic of regions with their own iterations: ``side`` is the finest lattice,
    # ``cells`` each waypoint's lower-left corner on it, ``block`` each waypoint's side in
    # finest cells, and ``order`` maps every finest cell to the waypoint whose (maybe
    # coarser) cell covers it, so a texture of the finest lattice shows each coarse cell as
    # a block.  ``flat`` is the lower-left finest cell of each waypoint.
    mosaic: Mosaic | None = None
    block: np.ndarray | None = None  # (n,) int, 1 on a lattice

    @property
    def n(self) -> int:
        return len(self.cells)

    @property
    def is_mosaic(self) -> bool:
        return self.mosaic is not None

    def block_flat(self, v: int) -> np.ndarray:
        """y * side + x of every finest cell that waypoint v's cell covers."""
        x, y = (int(c) for c in self.cells[v])
        k = 1 if self.block is None else int(self.block[v])
        ys, xs = np.mgrid[y:y + k, x:x + k]
        return (ys * self.side + xs).ravel().astype(np.int64)


def mosaic_layout(mosaic: Mosaic) -> Layout:
    """The layout of a mosaic on its finest lattice (see ``Layout``)."""
    g = mosaic.graph
    side = mosaic.side
    cells = np.asarray(g.cells, np.int32)
    block, order = mosaic.block, mosaic.order
    flat = (cells[:, 1].astype(np.int64) * side + cells[:, 0]).astype(np.int64)
    src = np.repeat(np.arange(len(cells), dtype=np.int32), np.diff(g.nbr_ptr))
    for a in (flat, src):
        a.setflags(write=False)
    curve = mosaic.regions[0].curve
    iteration = max(0, int(round(math.log2(side)))) if side > 0 else 0
    return Layout(curve, iteration, side, cells, g, order, flat, src, mosaic, block)


@functools.lru_cache(maxsize=8)
def lattice_layout(curve: str, iteration: int) -> Layout:
    """The layout of ``curve`` at ``iteration`` (cached: its arrays are read-only)."""
    cells = curve_cells(curve, iteration)
    graph = graph_for(curve, iteration)
    order = index_grid(cells)
    side = order.shape[0]
    # row-major in ``order``: the columns reversed ((z,) y, x), so voxels get their layer
    flat = np.ravel_multi_index(tuple(cells[:, ::-1].T.astype(np.int64)), order.shape)
    src = np.repeat(np.arange(len(cells), dtype=np.int32), np.diff(graph.nbr_ptr))
    for a in (order, flat, src):
        a.setflags(write=False)
    return Layout(curve, iteration, side, cells, graph, order, flat, src)


def nearest_iteration(name: str, side: int) -> int:
    """The iteration of curve ``name`` whose grid side is nearest ``side`` (by ratio; ties
    to the finer one): where a run on another lattice (peano's 3^k against 2^k) goes."""
    curve = get_curve(name)
    ks = range(curve.min_iteration, curve.max_iteration + 1)
    return min(ks, key=lambda j: (abs(math.log(curve.side(j) / side)), -curve.side(j)))

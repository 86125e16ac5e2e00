"""The cell graph G of the paper (Sec. IV-A).

G has the waypoints as vertices and joins two waypoints when their cells share a side: the dual
graph of the decomposition, 4-neighbour adjacency, as in the paper and its authors' code.  On
a 3D curve the waypoints are voxels and G joins those sharing a face: 6-neighbour adjacency,
in the same two forms.
Vertices are waypoint indices, so "min" in Algorithm 1 is plain integer order.

Two forms are kept: flat CSR neighbour arrays (sorted ascending) for the planner's hot loop,
and a python-igraph Graph for analysis such as the reachable component.  Nothing below the
constructor assumes a square lattice, so a mosaic of mixed cell sizes can build a CellGraph
from its own edge list.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from .kernels.arrays import Adjacency
from .kernels.bfs import reach


@dataclass(eq=False)
class CellGraph:
    """G: ``nbr_idx[nbr_ptr[v]:nbr_ptr[v + 1]]`` are the neighbours of waypoint v, ascending."""

    nbr_ptr: np.ndarray  # (n + 1,) int32
    nbr_idx: np.ndarray  # (2 * edges,) int32
    cells: np.ndarray = field(repr=False)  # (n, 2) cell or (n, 3) voxel of each waypoint
    centres: np.ndarray = field(repr=False)  # (n, dim) float centres in the unit square/cube
    areas: np.ndarray | None = field(default=None, repr=False)  # cell areas; None: all 1/n

    @property
    def n(self) -> int:
        return len(self.nbr_ptr) - 1

    @property
    def dim(self) -> int:
        """2 for cells (x, y), 3 for voxels (x, y, z)."""
        return int(self.cells.shape[1])

    def neighbours(self, v: int) -> np.ndarray:
        return self.nbr_idx[self.nbr_ptr[v] : self.nbr_ptr[v + 1]]

    @cached_property
    def sources(self) -> np.ndarray:
        """(2E,) int32: the waypoint whose neighbour each ``nbr_idx`` entry is."""
        return np.repeat(np.arange(self.n, dtype=np.int32), np.diff(self.nbr_ptr))

    @cached_property
    def edges(self) -> np.ndarray:
        """(E, 2) int32 array of undirected edges (u < v)."""
        src = self.sources
        keep = src < self.nbr_idx
        return np.stack([src[keep], self.nbr_idx[keep]], axis=1)

    @cached_property
    def nbr_idx_by_direction(self) -> np.ndarray:
        """``nbr_idx`` with each cell's neighbours reordered north, south, east, west (by
        their centres; ties by index), for rules that move by compass direction (BA*).

        For voxels: north, south, east, west within the layer, then up (+z), then down (-z).
        BA*'s motion order in 3D is thus defined layer by layer: its boustrophedon motions
        cover a layer first and change layer only where none of them is left."""
        src = self.sources
        d = self.centres[self.nbr_idx] - self.centres[src]
        rank = np.select([d[:, 1] > 1e-12, d[:, 1] < -1e-12, d[:, 0] > 0], [0, 1, 2], 3)
        if d.shape[1] == 3:
            rank = np.select([d[:, 2] > 1e-12, d[:, 2] < -1e-12], [4, 5], rank)
        order = np.lexsort((self.nbr_idx, rank, src))
        return self.nbr_idx[order].astype(np.int32)

    @cached_property
    def lattice_codes(self):
        """The row-major view of a full 2D lattice for the paper's route search
        (``kernels.lattice.lattice_codes``), or None when G is not one (a mosaic, voxels)."""
        from .kernels.lattice import lattice_codes

        return lattice_codes(self.nbr_ptr, self.nbr_idx, self.cells)

    @cached_property
    def igraph(self):
        """G as an igraph Graph (imported here: igraph pulls in matplotlib when it is
        installed, seconds that a planner run need not pay)."""
        import igraph as ig

        return ig.Graph(n=self.n, edges=self.edges)

    def reachable(self, start: int, blocked: np.ndarray) -> np.ndarray:
        """Boolean mask of the free cells connected to ``start`` through free cells (Lemma 1's
        ground truth).  Uses igraph on the free subgraph."""
        blocked = np.asarray(blocked, dtype=bool)
        mask = np.zeros(self.n, dtype=bool)
        if blocked[start]:
            return mask
        import igraph as ig

        e = self.edges
        free_e = e[~blocked[e[:, 0]] & ~blocked[e[:, 1]]]
        g = ig.Graph(n=self.n, edges=free_e)
        mask[g.subcomponent(int(start))] = True
        return mask


    def reachable_count(self, start: int, blocked: np.ndarray) -> int:
        """``reachable(start, blocked).sum()`` without building a graph: the viewer needs it
        live at every edit, and igraph takes about a second at iteration 10.  The tests hold
        it to the igraph answer."""
        return int(self.reachable_mask(start, blocked).sum())

    def reachable_mask(self, start: int, blocked: np.ndarray) -> np.ndarray:
        """``reachable(start, blocked)`` by a numba BFS over the CSR arrays, for the live
        metrics (igraph's graph alone takes seconds to build at a million cells)."""
        seen = np.zeros(self.n, np.bool_)
        reach(Adjacency.of(self.nbr_ptr, self.nbr_idx), np.asarray(blocked, np.bool_), int(start),
              seen)
        return seen


def lattice_graph(cells: np.ndarray) -> CellGraph:
    """G for a curve's cells on a full W x H lattice (waypoints whose cells share a side), or
    its voxels on a full W x H x D box (voxels that share a face: 6-neighbour adjacency)."""
    cells = np.asarray(cells, dtype=np.int32)
    n, dim = cells.shape
    extent = cells.max(axis=0).astype(np.int64) + 1  # (W, H[, D])
    if int(np.prod(extent)) != n:
        raise ValueError("cells do not tile a full rectangle" if dim == 2 else
                         "voxels do not fill a full box")
    shape = tuple(int(e) for e in extent[::-1])  # (H, W) or (D, H, W): [z, y, x] indexing
    index_of = np.full(shape, -1, dtype=np.int32)
    index_of[tuple(cells[:, j] for j in range(dim - 1, -1, -1))] = np.arange(n, dtype=np.int32)
    none = np.iinfo(np.int32).max
    nb = np.full((n, 2 * dim), none, dtype=np.int32)
    for j in range(dim):
        for s, sign in enumerate((1, -1)):
            moved = cells[:, j] + sign
            ok = (moved >= 0) & (moved < extent[j])
            at = [cells[ok, i] for i in range(dim - 1, -1, -1)]
            at[dim - 1 - j] = moved[ok]
            nb[ok, 2 * j + s] = index_of[tuple(at)]
    nb.sort(axis=1)
    valid = nb != none
    ptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(valid.sum(axis=1), out=ptr[1:])
    side = int(extent.max())
    centres = (cells + 0.5) / side
    return CellGraph(nbr_ptr=ptr, nbr_idx=nb[valid].astype(np.int32), cells=cells,
                     centres=centres)


@lru_cache(maxsize=8)
def graph_for(curve: str, iteration: int) -> CellGraph:
    """G for a curve at an iteration; cached, since building it is the slow part at k=10:
    in this process, and for a big grid on disk (``sfc_core.diskcache``, keyed by the code
    that builds it)."""
    from .curves import curve_cells
    from .diskcache import cached_arrays

    cells = curve_cells(curve, iteration)

    def build() -> dict[str, np.ndarray]:
        g = lattice_graph(cells)
        out = {"nbr_ptr": g.nbr_ptr, "nbr_idx": g.nbr_idx, "centres": g.centres}
        return out if g.areas is None else {**out, "areas": g.areas}

    arrays = cached_arrays("graph", curve, iteration, len(cells), build)
    return CellGraph(cells=np.asarray(cells, dtype=np.int32), **arrays)


def index_grid(cells: np.ndarray) -> np.ndarray:
    """(H, W) array whose [y, x] is the waypoint index of cell (x, y); for voxels, the
    (D, H, W) array whose [z, y, x] is the index of voxel (x, y, z).  -1 where none is."""
    cells = np.asarray(cells)
    dim = cells.shape[1]
    shape = tuple(int(cells[:, j].max()) + 1 for j in range(dim - 1, -1, -1))
    out = np.full(shape, -1, dtype=np.int32)
    out[tuple(cells[:, j] for j in range(dim - 1, -1, -1))] = np.arange(len(cells),
                                                                        dtype=np.int32)
    return out

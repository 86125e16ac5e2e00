"""The cell graph G of the paper (Sec. IV-A).

G has the waypoints as vertices and joins two waypoints when their cells share a side: the dual
graph of the decomposition, 4-neighbour adjacency, as in the paper and its authors' code.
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
    cells: np.ndarray = field(repr=False)  # (n, 2) lattice cell of each waypoint, for drawing
    centres: np.ndarray = field(repr=False)  # (n, 2) float, cell centres in the unit square
    areas: np.ndarray | None = field(default=None, repr=False)  # cell areas; None: all 1/n

    @property
    def n(self) -> int:
        return len(self.nbr_ptr) - 1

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
        their centres; ties by index), for rules that move by compass direction (BA*)."""
        src = self.sources
        d = self.centres[self.nbr_idx] - self.centres[src]
        rank = np.select([d[:, 1] > 1e-12, d[:, 1] < -1e-12, d[:, 0] > 0], [0, 1, 2], 3)
        order = np.lexsort((self.nbr_idx, rank, src))
        return self.nbr_idx[order].astype(np.int32)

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
    """G for a curve's cells on a full W x H lattice: waypoints whose cells share a side."""
    cells = np.asarray(cells, dtype=np.int32)
    n = len(cells)
    width = int(cells[:, 0].max()) + 1
    height = int(cells[:, 1].max()) + 1
    if width * height != n:
        raise ValueError("cells do not tile a full rectangle")
    index_of = np.full((height, width), -1, dtype=np.int32)
    index_of[cells[:, 1], cells[:, 0]] = np.arange(n, dtype=np.int32)
    x, y = cells[:, 0], cells[:, 1]
    nb = np.full((n, 4), np.iinfo(np.int32).max, dtype=np.int32)
    for k, (dx, dy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        nx, ny = x + dx, y + dy
        ok = (nx >= 0) & (nx < width) & (ny >= 0) & (ny < height)
        nb[ok, k] = index_of[ny[ok], nx[ok]]
    nb.sort(axis=1)
    valid = nb != np.iinfo(np.int32).max
    ptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(valid.sum(axis=1), out=ptr[1:])
    side = max(width, height)
    centres = (cells + 0.5) / side
    return CellGraph(nbr_ptr=ptr, nbr_idx=nb[valid].astype(np.int32), cells=cells,
                     centres=centres)


@lru_cache(maxsize=8)
def graph_for(curve: str, iteration: int) -> CellGraph:
    """G for a curve at an iteration; cached, since building it is the slow part at k=10."""
    from .curves import curve_cells

    return lattice_graph(curve_cells(curve, iteration))


def index_grid(cells: np.ndarray) -> np.ndarray:
    """(H, W) array whose [y, x] is the waypoint index of cell (x, y)."""
    cells = np.asarray(cells)
    width = int(cells[:, 0].max()) + 1
    height = int(cells[:, 1].max()) + 1
    out = np.full((height, width), -1, dtype=np.int32)
    out[cells[:, 1], cells[:, 0]] = np.arange(len(cells), dtype=np.int32)
    return out

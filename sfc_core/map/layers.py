"""The obstacle map as layers that survive a change of resolution.

Shapes live in the unit square and are rasterised at whatever iteration is in use; cells
given by hand (clicks, rectangles, indices, cells, a map, random clutter) form a hand layer of
cells forced blocked (+1) or forced free (-1) over the shapes.  Changing the iteration
re-rasterises the shapes and carries the hand layer over by area: refining, each cell's
children inherit it; coarsening (or moving between 2^k and 3^k lattices), a new cell is forced
blocked when at least half of its area was forced blocked, else forced free when at least half
was forced free, else it follows the shapes.  So a higher iteration hugs a shape more tightly
(the paper's tight spaces) while a hand-drawn map keeps its place.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..layout import Layout
from .raster import check_shapes, paint_shape


def area_fraction(grid: np.ndarray, new_side: int) -> np.ndarray:
    """Fraction of each cell of a new_side lattice covered by True cells of ``grid``
    (both lattices cover the unit square)."""
    side = grid.shape[0]
    g = grid.astype(np.float64)
    if new_side == side:
        return g
    if new_side % side == 0:
        r = new_side // side
        return np.repeat(np.repeat(g, r, axis=0), r, axis=1)
    if side % new_side == 0:
        r = side // new_side
        return g.reshape(new_side, r, new_side, r).mean(axis=(1, 3))
    # General case (2^k <-> 3^j): separable overlap weights, rows summing to 1.
    lo_new = np.arange(new_side)[:, None] / new_side
    lo_old = np.arange(side)[None, :] / side
    overlap = np.clip(
        np.minimum(lo_new + 1 / new_side, lo_old + 1 / side) - np.maximum(lo_new, lo_old), 0, None
    ) * new_side
    return overlap @ g @ overlap.T


def block_mean(grid: np.ndarray, layout: Layout) -> np.ndarray:
    """The mean of a finest-lattice grid over each waypoint's block (an integral image, so
    one pass whatever the block sizes)."""
    side = layout.side
    integ = np.zeros((side + 1, side + 1))
    integ[1:, 1:] = np.asarray(grid, np.float64).cumsum(0).cumsum(1)
    x0, y0 = layout.cells[:, 0].astype(np.int64), layout.cells[:, 1].astype(np.int64)
    k = np.asarray(layout.block, np.int64)
    total = integ[y0 + k, x0 + k] - integ[y0, x0 + k] - integ[y0 + k, x0] + integ[y0, x0]
    return total / (k * k)


@dataclass(frozen=True, eq=False)
class MapLayers:
    """Shapes rasterised on the lattice, and a hand layer over them: +1 forced blocked,
    -1 forced free, 0 = whatever the shapes say.  Grids are [y, x] over the unit square."""

    shapes: tuple
    shape_grid: np.ndarray  # (side, side) bool, [y, x]
    hand: np.ndarray  # (side, side) int8

    @classmethod
    def from_blocked(cls, shapes: Sequence, blocked: np.ndarray) -> MapLayers:
        """Layers that render to ``blocked`` ((side, side) [y, x]): the shapes, and by hand
        whatever else is blocked."""
        shapes = tuple(shapes)
        shape_grid = cls.rasterise(shapes, blocked.shape[0])
        return cls(shapes, shape_grid, np.where(blocked & ~shape_grid, 1, 0).astype(np.int8))

    @staticmethod
    def rasterise(shapes: tuple, side: int) -> np.ndarray:
        grid = np.zeros((side, side), dtype=bool)
        check_shapes(shapes, (side, side))
        for s in shapes:
            paint_shape(grid, s)
        return grid

    def grid(self) -> np.ndarray:
        return np.where(self.hand == 0, self.shape_grid, self.hand > 0)

    def render(self, layout: Layout, start: int | None = None) -> np.ndarray:
        """The waypoint mask; the start is always free (a shape may cover it, the agent
        is there all the same), without writing that into the layers, so it does not
        travel with them to other iterations."""
        mask = self.grid().ravel()[layout.flat]
        if start is not None:
            mask[start] = False
        return mask

    def with_cells(self, flat_idx: np.ndarray, blocked: bool) -> MapLayers:
        hand = self.hand.copy()
        hv = hand.ravel()
        if blocked:
            hv[flat_idx] = 1
        else:
            hv[flat_idx] = np.where(self.shape_grid.ravel()[flat_idx], -1, 0)
        return dataclasses.replace(self, hand=hand)

    def matching(self, mask: np.ndarray, layout: Layout, start: int) -> MapLayers:
        """The same layers with the hand layer changed so they render to ``mask`` (on a
        mosaic, over each cell's whole block)."""
        cur = self.grid().ravel()
        want = np.asarray(mask, bool)[layout.order].ravel()
        at_start = (layout.order == start).ravel()
        want[at_start] = cur[at_start]  # render() frees it anyway
        on = np.flatnonzero(want & ~cur)
        off = np.flatnonzero(~want & cur)
        out = self.with_cells(on, True) if on.size else self
        return out.with_cells(off, False) if off.size else out

    def free_cells(self, layout: Layout, waypoints: np.ndarray) -> MapLayers:
        """Force the given waypoints free wherever the layers block them."""
        flat = layout.flat[waypoints]
        hit = flat[self.grid().ravel()[flat]]
        return self.with_cells(hit, False) if hit.size else self

    def on_blocks(self, layout: Layout, shape_mask: np.ndarray) -> MapLayers:
        """These layers on a mosaic's finest lattice, one value per (maybe coarser) cell:
        the hand layer carried there by area and then, per cell, forced blocked when at
        least half of its area was, else forced free when at least half was (the rule of
        ``carried``); the shapes as ``shape_mask`` gives them per waypoint, each rasterised
        at its own cell's resolution (``Mosaic.shape_mask``).  So ``render`` reads each
        cell off its lower-left finest cell, and a split re-rasterises the shapes finer."""
        eps = 1e-9
        side = layout.side
        f_on = block_mean(area_fraction(self.hand > 0, side), layout)
        f_off = block_mean(area_fraction(self.hand < 0, side), layout)
        hand = np.zeros(len(f_on), dtype=np.int8)
        hand[f_off >= 0.5 - eps] = -1
        hand[f_on >= 0.5 - eps] = 1
        shape_mask = np.asarray(shape_mask, bool)
        return MapLayers(self.shapes, shape_mask[layout.order], hand[layout.order])

    def carried(self, new_side: int) -> MapLayers:
        """Shapes re-rasterised and the hand layer carried over by area (module docstring)."""
        eps = 1e-9
        f_on = area_fraction(self.hand > 0, new_side)
        f_off = area_fraction(self.hand < 0, new_side)
        hand = np.zeros((new_side, new_side), dtype=np.int8)
        hand[f_off >= 0.5 - eps] = -1
        hand[f_on >= 0.5 - eps] = 1
        return MapLayers(self.shapes, self.rasterise(self.shapes, new_side), hand)

"""Mosaics (project issue 5): regions with their own iterations, the paper's non-uniform
coverage, as the session's ``Regions`` component.

A mosaic's layout (``app.timeline.mosaic_layout``) is its finest lattice, each (maybe
coarser) cell a block of it.  Its map is ``MapLayers`` on that lattice with one value per
block: the shapes rasterised at each cell's own resolution (``Mosaic.shape_mask``; a
region's own shapes stay clipped to that region), and hand cells over them.
``split_region``, ``merge_region`` and ``set_region_iteration`` rebuild the mosaic with
``MapLayers.on_blocks``: the shapes re-rasterised (a split can open a tight-space pocket)
and hand cells carried over by area (a new cell is blocked when at least half of it was).
``set_crossing`` chooses how the timeline's run crosses between regions: "unified"
(Algorithm 1 on the whole mosaic graph) or "handover" (``sfc_core.planner.handover``).  Curve,
iteration and B's own curve are lattice-only.

The component edits the map through the controller's ``MapEditor`` (``ctl.maps``), under
the controller's lock.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

from sfc_core.curves import check_iteration, curve_cells, get_curve
from sfc_core.layout import Layout, mosaic_layout
from sfc_core.map import MapLayers, random_mask
from sfc_core.mosaic import Region, build_mosaic, rect_within, rects_overlap

from .inputs import UserError, integer
from .mapstate import MapState

if TYPE_CHECKING:
    from .controller import Controller

CROSSINGS = ("unified", "handover")  # a mosaic's crossing between regions
# The viewer draws a mosaic on its finest lattice (a texture, and per-cell grids of it), so
# that lattice is capped: 2048 x 2048 is an iteration-10 quadrant.
MAX_MOSAIC_SIDE = 2048
MAX_MOSAIC_CELLS = 1_100_000  # about an iteration-10 lattice, the most the viewer runs


def check_mosaic_size(regions, action: str) -> None:
    """UserError unless the viewer can draw and run a mosaic of these regions: its finest
    lattice at most MAX_MOSAIC_SIDE a side, at most MAX_MOSAIC_CELLS cells (told from the
    regions alone, before anything is built)."""
    cells = sum(get_curve(r.curve).side(r.iteration) ** 2 for r in regions)
    side = max(round(get_curve(r.curve).side(r.iteration) / r.size) for r in regions)
    if side > MAX_MOSAIC_SIDE:
        raise UserError(
            f"{action}: regions: the smallest cell would be 1/{side} of the square; "
            f"the viewer draws mosaics up to a {MAX_MOSAIC_SIDE}x{MAX_MOSAIC_SIDE} finest "
            "lattice (lower that region's iteration)")
    if cells > MAX_MOSAIC_CELLS:
        raise UserError(
            f"{action}: regions: {cells:,} cells; the viewer runs mosaics of up to "
            f"{MAX_MOSAIC_CELLS:,} (lower some region's iteration)")


def region_iteration_cap(region: Region) -> int:
    """The highest iteration the viewer can draw ``region`` at: its curve's limit, or where
    its cells would get smaller than 1/MAX_MOSAIC_SIDE of the square."""
    curve = get_curve(region.curve)
    k = curve.min_iteration
    while k < curve.max_iteration and curve.side(k + 1) <= MAX_MOSAIC_SIDE * region.size + 1e-9:
        k += 1
    return k


def mosaic_layers(layout: Layout, mask: np.ndarray, shapes: tuple = ()) -> MapLayers:
    """Layers on the finest lattice rendering to ``mask``: the shapes rasterised at each
    cell's own resolution, and by hand whatever else is blocked, one value over each cell's
    block (``MapLayers.on_blocks``)."""
    assert layout.mosaic is not None  # called on a mosaic's layout only
    shape_wp = layout.mosaic.shape_mask(shapes)
    hand = np.where(np.asarray(mask, bool) & ~shape_wp, 1, 0).astype(np.int8)
    return MapLayers(tuple(shapes), shape_wp[layout.order], hand[layout.order])


def no_mosaic(layout: Layout, action: str) -> None:
    """UserError for lattice-only actions (curve, iteration) on a mosaic."""
    if layout.is_mosaic:
        raise UserError(f"{action}: not for a mosaic; each region has its own curve and "
                        "iteration (use the Regions controls)")


def no_lattice(layout: Layout, action: str) -> None:
    """UserError for mosaic-only actions on a single lattice."""
    if not layout.is_mosaic:
        raise UserError(f"{action}: the scenario is not a mosaic (split it first)")


class Regions:
    """Regions: split, merge, a region's iteration, the crossing, and a mosaic's scenario."""

    def __init__(self, ctl: Controller) -> None:
        self.ctl = ctl
        self.crossing = "unified"  # the user's choice; a lattice's run is unified anyway

    def set_crossing(self, name: str) -> None:
        """A mosaic's crossing between regions for the run on the timeline; a change starts
        a fresh run at READY, as a strategy change does."""
        if name not in CROSSINGS:
            raise UserError(f"crossing: {name!r} is not one of {', '.join(CROSSINGS)}")
        if name == "handover":
            no_lattice(self.ctl.maps.layout, "crossing")
        if name != self.crossing:
            self.ctl.pause_if_running()
            self.crossing = name
            self.ctl.new_run()
            self.ctl.changed()

    def regions(self) -> list[dict]:
        """The mosaic's regions (rect, iteration, curve, cells), [] on a single lattice."""
        layout = self.ctl.maps.layout
        m = layout.mosaic
        if m is None:
            return []
        return [{"rect": tuple(r.rect), "iteration": r.iteration, "curve": r.curve,
                 "cells": int(m.offsets[i + 1] - m.offsets[i])}
                for i, r in enumerate(m.regions)]

    def _region_index(self, i: Any, action: str) -> int:
        k = integer(i, f"{action}: region")
        n = len(self.current())
        if not 0 <= k < n:
            raise UserError(f"{action}: region {k} is outside 0..{n - 1}")
        return k

    def current(self) -> list[Region]:
        """The mosaic's regions; a single lattice as one region."""
        lay = self.ctl.maps.layout
        if lay.mosaic is not None:
            return list(lay.mosaic.regions)
        return [Region((0.0, 0.0, 1.0, 1.0), lay.iteration, lay.curve)]

    def set_regions(self, regions: list[Region], action: str) -> None:
        """Make ``regions`` the mosaic: the map carried over by area (a new cell is blocked
        when at least half of its area was), the start kept on its place."""
        check_mosaic_size(regions, action)
        try:
            mosaic = build_mosaic(regions)
        except ValueError as e:
            raise UserError(f"{action}: {e}") from None
        try:
            new = mosaic_layout(mosaic)
        except ValueError as e:
            raise UserError(f"{action}: {e}") from None
        ctl, maps = self.ctl, self.ctl.maps
        old = maps.layout
        before = maps.capture()
        ctl.pause_if_running()
        # Shapes re-rasterised at each new cell's resolution (a split can open a pocket),
        # hand cells carried by area.
        layers = maps.layers.on_blocks(new, mosaic.shape_mask(maps.layers.shapes))
        if maps.start == 0:
            start = 0
        else:
            lo = old.cells[maps.start] / old.side
            start = mosaic.cell_at(*(lo + 0.5 / old.side * (1 if old.block is None
                                                             else old.block[maps.start])))
            start = max(start, 0)
        ctl.comparison.fit(new)
        maps.layout, maps.layers, maps.start = new, layers, start
        maps.starts = ()  # a mosaic's agents start where the split puts them
        maps.note_view()  # a mosaic is its own drawn map
        ctl.new_run()
        ctl.changed(grid=True)
        maps.remember(before, action if action != "split" or old.is_mosaic else "split into 4")

    def set_iterations(self, iterations: list[int], action: str) -> None:
        """Every region at its given iteration (refine, the sensing radius), if any changes."""
        mosaic = self.ctl.maps.layout.mosaic
        assert mosaic is not None  # asked on a mosaic only
        regions = list(mosaic.regions)
        if iterations != [r.iteration for r in regions]:
            self.set_regions([Region(r.rect, k, r.curve)
                              for r, k in zip(regions, iterations)], action)

    def split(self, i: Any = 0) -> None:
        """Split region i into four quadrants at its iteration (twice its resolution); on a
        single lattice (i = 0) the whole square becomes a 4-region mosaic."""
        regions = self.current()
        k = self._region_index(i, "split")
        r = regions[k]
        x0, y0, x1, y1 = r.rect
        xm, ym = (x0 + x1) / 2, (y0 + y1) / 2
        # Hilbert-like visiting order of the quadrants: lower-left, upper-left, upper-right,
        # lower-right (as the static mosaic scenario).
        quads = [(x0, y0, xm, ym), (x0, ym, xm, y1), (xm, ym, x1, y1), (xm, y0, x1, ym)]
        parts = [Region(q, r.iteration, r.curve) for q in quads]
        self.set_regions(regions[:k] + parts + regions[k + 1:], "split")

    def merge(self, i: Any) -> None:
        """Merge region i with its three quadtree siblings into one region at the coarser
        of their iterations."""
        no_lattice(self.ctl.maps.layout, "merge")
        regions = self.current()
        k = self._region_index(i, "merge")
        r = regions[k]
        s = r.size
        # The parent square: aligned to twice the region's side.
        px0 = math.floor(r.rect[0] / (2 * s) + 1e-9) * 2 * s
        py0 = math.floor(r.rect[1] / (2 * s) + 1e-9) * 2 * s
        parent = (px0, py0, px0 + 2 * s, py0 + 2 * s)
        kids = [j for j, q in enumerate(regions)
                if abs(q.size - s) < 1e-9 and parent[0] - 1e-9 <= q.rect[0] < parent[2] - 1e-9
                and parent[1] - 1e-9 <= q.rect[1] < parent[3] - 1e-9]
        if len(kids) != 4:
            raise UserError(f"merge: region {k} has no three siblings of its size in the "
                            f"square {[round(v, 6) for v in parent]}")
        it = min(regions[j].iteration for j in kids)
        merged = Region(parent, it, r.curve)
        first = min(kids)
        out = [q for j, q in enumerate(regions) if j not in kids]
        out.insert(first, merged)
        self.set_regions(out, "merge")

    def set_region_iteration(self, i: Any, k: Any) -> None:
        no_lattice(self.ctl.maps.layout, "region iteration")
        regions = self.current()
        j = self._region_index(i, "region iteration")
        it = integer(k, "region iteration")
        r = regions[j]
        try:
            check_iteration(r.curve, it)
        except ValueError as e:
            raise UserError(f"region iteration: {e}") from None
        if it == r.iteration:
            return
        regions[j] = Region(r.rect, it, r.curve)
        self.set_regions(regions, "region iteration")

    def random_mask(self, fraction: float, clustering: float, seed: int) -> np.ndarray:
        """Random clutter region by region, each on its own lattice (so clustering grows
        blobs there) and with the same fraction of its own cells, so of its area too; the
        start stays free.  Region i draws with seed + i."""
        mosaic, start = self.ctl.maps.layout.mosaic, self.ctl.run.start
        assert mosaic is not None  # asked on a mosaic only
        out = np.zeros(mosaic.graph.n, dtype=bool)
        for i, r in enumerate(mosaic.regions):
            a, b = int(mosaic.offsets[i]), int(mosaic.offsets[i + 1])
            out[a:b] = random_mask(b - a, fraction=fraction, clustering=clustering,
                                   seed=seed + i, start=[start - a] if a <= start < b else [],
                                   cells=curve_cells(r.curve, r.iteration))
        return out


def mosaic_dict(state: MapState) -> dict:
    """A mosaic scenario: its regions, each with the waypoints blocked by hand as
    indices in the region's own numbering, and the shapes as shapes (top-level ones at
    the top, a region's own in each region inside its clip), so a later split or refine
    re-rasterises them.  When that cannot be said (a shape cell erased by hand, one
    covering the start, or a region's shape clipped inside a larger merged region),
    every blocked waypoint goes as an index and no shape is written."""
    layout, layers, start = state.layout, state.layers, state.start
    mosaic = layout.mosaic
    mask = layers.render(layout, start)
    shape_wp = layers.shape_grid.ravel()[layout.flat]
    erased = bool(((layers.hand < 0) & layers.shape_grid).any()) or bool(shape_wp[start])
    top = [s for s in layers.shapes if not isinstance(s, tuple)]
    clipped = [s for s in layers.shapes if isinstance(s, tuple)]
    own: list[list] = [[] for _ in mosaic.regions]
    for shape, clip in clipped:
        for i, r in enumerate(mosaic.regions):
            if rect_within(r.rect, clip):
                own[i].append(shape)
            elif rects_overlap(r.rect, clip):
                erased = True  # the clip cuts through this region: not expressible
    keep_shapes = bool(layers.shapes) and not erased
    hand_only = mask & ~shape_wp if keep_shapes else mask
    regions = []
    for i, r in enumerate(mosaic.regions):
        a, b = int(mosaic.offsets[i]), int(mosaic.offsets[i + 1])
        d: dict[str, Any] = {"rect": [float(v) for v in r.rect], "iteration": r.iteration}
        if r.curve != "hilbert":
            d["curve"] = r.curve
        obstacles: dict[str, Any] = {}
        if keep_shapes and own[i]:
            obstacles["shapes"] = [msgspec.to_builtins(s) for s in own[i]]
        idx = np.flatnonzero(hand_only[a:b])
        if len(idx):
            obstacles["indices"] = idx.tolist()
        if obstacles:
            d["obstacles"] = obstacles
        regions.append(d)
    out = {"name": state.name, "description": state.description, "start": start,
           "regions": regions}
    if keep_shapes and top:
        out["obstacles"] = {"shapes": [msgspec.to_builtins(s) for s in top]}
    return out

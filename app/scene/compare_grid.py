"""Compare side by side (issue 22 §4): run B drawn as a second grid beside A's, with B's own
cell shading (visit heat, the frontier A(V, G) - O, detected O), its own curve and waypoint
numbers (B's numbering, which may be another curve's), and a title over each grid with its
run's numbers (step, moves, revisits, coverage).  B's path and agent are ``path.ComparePath``'s,
drawn at ``offset`` to the right.

B's cells are drawn with the mechanism A's are (``cells.CellLayer``: a base texture under an
overlay of square points for the cells changed since, under ``/compare/cells``) in the same
frame as A's, so the two grids always show the same step of the shared clock.

The grid is a frame node ``/compare`` at (``offset``, 0, 0): its children are placed in the
same local coordinates as A's grid ([0, WORLD] squared), so B on another lattice (peano's 3^k)
fills the same square.  "Overlay" (``SceneView.compare_layout``) hides it: B's path and agent
are then drawn over A's grid a fifth of a cell aside, and the cells show A's state only.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from sfc_core.grid import index_grid

from .append import Traffic
from .curve import draw_curve
from .geometry import WORLD, Z_ROUTE, square
from .palette import PALETTE, REGION_RGB, tint_b
from .cells import CellLayer
from .texture import cell_states

SIDE_BY_SIDE, OVERLAY = "side by side", "overlay"
COMPARE_LAYOUTS = (SIDE_BY_SIDE, OVERLAY)
GAP = 0.12 * WORLD  # between A's grid and B's
OFFSET = WORLD + GAP  # B's grid's left edge in the scene
TITLE_Y = WORLD + 0.015 * WORLD  # the titles' baseline, just over the grids
NUMBERS_Y = -0.015 * WORLD  # the numbers' top line, just under the grids


def run_title(which: str, curve: str, strategy: str, t: int, total: int, metrics,
              finished: bool, crossing: str | None = None) -> tuple[str, str]:
    """The two lines of a grid: over it, which run with its numbering and rule; under it, its
    numbers now.  Two short lines, since one long one ran across the gap into B's grid at
    1280 x 800 (the grids are about 310 px wide there)."""
    how = f"{crossing} crossing, {strategy}" if crossing else f"{curve} numbering, {strategy}"
    m = metrics or {}
    end = " · finished" if finished and t >= total else ""
    return (f"{which} ({how}){end}",
            f"step {t:,} · moves {m.get('moves', 0):,} · revisits {m.get('revisits', 0):,} · "
            f"coverage {m.get('coverage', 0.0):.1f} %")


class CompareGrid:
    """Run B's own grid beside A's, and both runs' titles; hidden unless side by side."""

    def __init__(self, scene, traffic: Traffic) -> None:
        self.scene = scene
        self.traffic = traffic
        self.root = scene.add_frame("/compare", show_axes=False, position=(OFFSET, 0.0, 0.0),
                                    visible=False)
        self.cell_layer = CellLayer(scene, traffic, root="/compare/cells")
        self.border = scene.add_line_segments(
            "/compare/border", square(0, 0, WORLD, WORLD, 0.0), (0x55, 0x55, 0x5C),
            thickness=1.5, thickness_units="screen")
        self.title_b = scene.add_label("/compare/title", "", position=(0.0, TITLE_Y, 0.0),
                                       anchor="bottom-left", font_screen_scale=0.9)
        self.numbers_b = scene.add_label("/compare/numbers", "",
                                         position=(0.0, NUMBERS_Y, 0.0), anchor="top-left",
                                         font_screen_scale=0.9)
        # A's lines are not under /compare (which is moved by B's offset), so hidden apart.
        self.title_a = scene.add_label("/compare_title_a", "", position=(0.0, TITLE_Y, 0.0),
                                       anchor="bottom-left", font_screen_scale=0.9,
                                       visible=False)
        self.numbers_a = scene.add_label("/compare_numbers_a", "",
                                         position=(0.0, NUMBERS_Y, 0.0), anchor="top-left",
                                         font_screen_scale=0.9, visible=False)
        self.shown = False
        self.key: tuple | None = None  # (A's grid key, B's lattice) of B's grid nodes
        self.image_key: tuple | None = None  # (snapshot version, truth, palette) drawn
        self.order = np.zeros((0, 0), np.int64)  # B's [y, x] -> waypoint
        self.side = 0
        self.block: np.ndarray | None = None
        self.states = np.zeros(0, np.uint8)  # B's cells' palette indices, as drawn
        self.curve_nodes: list = []
        self.region_lines = None
        self._titles: tuple[tuple[str, str], ...] = ()

    def hide(self) -> None:
        if self.shown:
            self.shown = False
            self.root.visible = False
            self.title_a.visible = self.numbers_a.visible = False
            self.key = None
            self.image_key = None
            self._titles = ()  # shown again: its titles come up to date in that frame

    @property
    def last_png(self) -> bytes | None:
        """B's newest cell base sent (a palette PNG)."""
        return self.cell_layer.last_png

    def watch(self) -> tuple[str, int] | None:
        """B's hidden cell base a frame's probe may ask the tabs about."""
        return self.cell_layer.watch() if self.shown else None

    def update(self, snap, grid_key, *, show_truth: bool, show_curve: bool,
               image_due: bool = True, palette: np.ndarray = PALETTE,
               label_scale: float = 1.0, tabs_have=None, playing: bool = False,
               text: bool = True) -> None:
        """Draw run B (``snap.compare``) as its own grid, at the step A's is drawn at.
        ``tabs_have(token)``: whether every tab has decoded that cell base (None: no tabs);
        ``text``: bring the titles up to date (the viewer asks it in the frames the panel's
        metrics change, so both show one step); ``image_due`` is kept for callers of the
        texture era and ignored."""
        cmp = snap.compare
        if cmp is None:
            self.hide()
            return
        key = (grid_key, cmp.curve, cmp.iteration, cmp.side, cmp.cell_block is None,
               label_scale)
        if key != self.key:
            self._build(snap, cmp, key, show_curve, label_scale)
        if not self.shown:
            self.shown = True
            self.root.visible = True
            self.title_a.visible = self.numbers_a.visible = True
        for h in self.curve_nodes:
            if h.visible != show_curve:
                h.visible = show_curve
        ikey = (snap.version, show_truth, id(palette))  # a palette is a module constant
        if ikey != self.image_key:
            self.cell_layer.set_palette(palette)
            self.states = cell_states(cmp, show_truth, tint_b)
            if self.cell_layer.update(self.states, tabs_have or (lambda _t: True),
                                      playing=playing):
                self.image_key = ikey
        if not text and self._titles:
            return
        titles = (run_title("A", snap.curve, snap.strategy, snap.t, snap.total, snap.metrics,
                            snap.finished, snap.crossing if snap.regions else None),
                  run_title("B", cmp.curve, cmp.strategy, cmp.t, cmp.total, cmp.metrics,
                            cmp.finished, cmp.crossing if snap.regions else None))
        if titles != self._titles:
            self._titles = titles
            (self.title_a.text, self.numbers_a.text), (self.title_b.text,
                                                         self.numbers_b.text) = titles
            self.traffic.add("compare_titles", sum(len(s) for pair in titles for s in pair))

    def _build(self, snap, cmp, key: tuple, show_curve: bool, label_scale: float) -> None:
        self.key = key
        self.image_key = None
        self._titles = ()  # a new B: its titles in this frame
        self.side = side = int(cmp.side)
        c = WORLD / side
        block = cmp.cell_block
        self.block = None if block is None else np.asarray(block)
        self.order = index_grid(cmp.cells) if block is None else np.asarray(cmp.order)
        cen = np.zeros((len(cmp.cells), 3), np.float32)
        half = 0.5 if self.block is None else self.block[:, None] * 0.5
        cen[:, :2] = (np.asarray(cmp.cells) + half) * c
        self.cell_layer.build(side, self.order, self.block, cen, c, PALETTE)
        for h in self.curve_nodes:
            h.remove()
        grid = SimpleNamespace(side=side, iteration=cmp.iteration, cells=np.asarray(cmp.cells),
                               cell_region=snap.cell_region if block is not None else None)
        self.curve_nodes = draw_curve(self.scene, self.traffic, grid, cen, c, 900.0 / side,
                                      mosaic=block is not None, visible=show_curve,
                                      label_scale=label_scale, root="/compare/curve")
        if self.region_lines is not None:
            self.region_lines.remove()
            self.region_lines = None
        if snap.regions:  # B runs on A's mosaic: the same region borders
            segs = np.concatenate([square(r.x0 * WORLD, r.y0 * WORLD, r.x1 * WORLD,
                                          r.y1 * WORLD, Z_ROUTE * WORLD)
                                   for r in snap.regions]).astype(np.float32)
            self.region_lines = self.scene.add_line_segments(
                "/compare/regions", segs, REGION_RGB, thickness=3.0, thickness_units="screen")
            self.traffic.add("regions", segs.nbytes)

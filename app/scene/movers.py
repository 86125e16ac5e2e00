"""Obstacles that move (issue 12): each mover as a marker on the cell the planner recorded
at the cursor's step, and a faint trail of its next cells; the cells spans block at that
step; and the detected cells open at that step ("detected, open now", ``palette.OPENED``),
as a white square inside O's dark one.  The spans and the open cells are in the cell texture
too (``texture.cell_states``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .append import UPDATE_OVERHEAD
from .geometry import WORLD, Z_CURVE, Z_MARK
from .palette import MOVER_RGB, MOVER_TRAIL_RGB, OPENED_RGB, SPAN_RGB
from .texture import opened_cells

if TYPE_CHECKING:
    from .view import SceneView

MOVERS_NODE, TRAIL_NODE, SPANS_NODE = "/marks/movers", "/marks/mover_trail", "/marks/spans"
OPENED_NODE = "/marks/opened"


class MoverLayer:
    """Point clouds made when a run has movers, spans or open detected cells, and taken
    away when it has none."""

    def __init__(self, view: SceneView) -> None:
        self.view = view
        self.movers = None
        self.trail = None
        self.spans = None
        self.opened = None
        self.drawn_opened: tuple | None = None  # (grid key, the open cells) last sent
        self.drawn: tuple | None = None  # (grid key, movers, trail) last sent
        self.drawn_spans: tuple | None = None  # (grid key, the spans' cells) last sent
        self.size = WORLD / 160
        self.cell = WORLD / 8

    def build(self, marker_size: float, cell: float) -> None:
        """A new grid: the nodes go (the next update makes them again)."""
        self.clear()
        self.size, self.cell = marker_size, cell

    def clear(self) -> None:
        for h in (self.movers, self.trail, self.spans, self.opened):
            if h is not None:
                h.remove()
        self.movers = self.trail = self.spans = self.opened = None
        self.drawn = self.drawn_spans = self.drawn_opened = None

    def update_opened(self, snap, centres: np.ndarray, key: tuple | None,
                      show_truth: bool) -> None:
        """The detected cells open now: over the detections' dark squares (only with the
        ground truth shown, as it is what the agent does not know)."""
        cells = (np.flatnonzero(opened_cells(snap)) if show_truth
                 else np.zeros(0, np.int64))
        state = (key, cells.tobytes())
        if state == self.drawn_opened:
            return
        if not len(cells) and self.opened is None:
            self.drawn_opened = state
            return
        pts = self._points(cells, centres, 0.8 * Z_CURVE * WORLD)
        if self.opened is None:
            self.opened = self.view.scene.add_point_cloud(
                OPENED_NODE, pts, OPENED_RGB, point_size=0.3 * self.cell,
                point_shape="square", point_shading="flat")
        else:
            self.opened.points = pts
        self.view.traffic.add("movers", pts.nbytes, overhead=UPDATE_OVERHEAD)
        self.drawn_opened = state

    def update_spans(self, snap, centres: np.ndarray, key: tuple | None,
                     show_truth: bool) -> None:
        spans = snap.spans
        cells = (np.flatnonzero(spans) if spans is not None and show_truth
                 else np.zeros(0, np.int64))
        state = (key, cells.tobytes())
        if state == self.drawn_spans:
            return
        if spans is None and self.spans is not None:
            self.spans.remove()
            self.spans = None
        elif spans is not None:
            pts = self._points(cells, centres, 0.75 * Z_CURVE * WORLD)
            if self.spans is None:
                self.spans = self.view.scene.add_point_cloud(
                    SPANS_NODE, pts, SPAN_RGB, point_size=0.5 * self.cell,
                    point_shape="square", point_shading="flat")
            else:
                self.spans.points = pts
            self.view.traffic.add("movers", pts.nbytes, overhead=UPDATE_OVERHEAD)
        self.drawn_spans = state

    def _points(self, cells: np.ndarray, centres: np.ndarray, z: float) -> np.ndarray:
        cells = cells[cells >= 0]
        if not cells.size:  # viser needs a point: one far under the grid, hidden
            return np.array([[0.0, 0.0, -WORLD]], np.float32)
        pts = centres[cells].astype(np.float32).copy()
        pts[:, 2] = z
        return pts

    def update(self, snap, centres: np.ndarray, key: tuple | None,
               show_truth: bool = True) -> None:
        """Draw the snapshot's spans, movers and trails (none: their nodes go)."""
        self.update_spans(snap, centres, key, show_truth)
        self.update_opened(snap, centres, key, show_truth)
        movers = snap.movers
        if movers is None or not len(movers):
            for h in (self.movers, self.trail):
                if h is not None:
                    h.remove()
            self.movers = self.trail = None
            self.drawn = None
            return
        trail = np.asarray(snap.mover_trail)
        state = (key, np.asarray(movers).tobytes(), trail.tobytes())
        if state == self.drawn:
            return
        sc = self.view.scene
        pts = self._points(np.asarray(movers), centres, (Z_MARK + 0.001) * WORLD)
        # The trail: nearest steps first; a cell the mover stands on now is left out.
        ahead = trail[:, ::-1].ravel()
        ahead = ahead[~np.isin(ahead, movers)]
        tpts = self._points(ahead, centres, Z_MARK * WORLD)
        if self.movers is None:
            self.movers = sc.add_point_cloud(MOVERS_NODE, pts, MOVER_RGB,
                                             point_size=self.size * 1.1, point_shape="square",
                                             point_shading="flat")
            self.trail = sc.add_point_cloud(TRAIL_NODE, tpts, MOVER_TRAIL_RGB,
                                            point_size=self.size * 0.5, point_shape="circle",
                                            point_shading="flat")
        else:
            self.movers.points = pts
            self.trail.points = tpts
        self.view.traffic.add("movers", pts.nbytes + tpts.nbytes, overhead=2 * UPDATE_OVERHEAD)
        self.drawn = state

"""The legend drawn in the scene beside the grid (issue 22 §2): where the panel cannot hold
it (a projector, a narrow window, the panel folded away), and so that it is in every
screenshot, "Save picture" and recording of the canvas.

The same entries as the panel's (``legend.entries``: only what is drawn now), as one point
cloud of swatches and one label a row; the visit counts' colour map as its swatches with
the count under each.  Nodes change only when the entries do (a role appears or goes), and
then only where they differ, so a frame while playing sends nothing here.  It is drawn when
the View tab says "always", or by default when a tab's window is too short for the panel to
show its legend (``SceneView.legend_wanted``, ``app.gui.panel_fit``); the 2D camera then
frames the grid (or Compare's two grids) and the legend together (``framing``).  With
Compare side by side it is drawn under the two grids, in two columns (``below``): a column
right of both grids left them and its words too small to read at 1280 x 800."""

from __future__ import annotations

import math

import numpy as np

from .compare_grid import OFFSET
from .geometry import WORLD
from .legend import Entry

ROOT = "/legend"
X = 1.03 * WORLD  # the swatches' column, right of the grid
X_WIDE = OFFSET + X  # right of B's grid (Compare draws the legend under both now)
_ROW = 0.038 * WORLD  # one row (at scale 1)
_TEXT_H = 0.021 * WORLD  # the letters' height in scene units
_SWATCH = 0.011 * WORLD  # a swatch's point_size (a square about twice as wide)
_STEP = 0.026 * WORLD  # between a scale's swatches
WIDTH = 0.62 * WORLD  # room for the longest entry, right of the grid
# Under Compare's two grids: the legend's top row, and each of its two columns' width
Y_BELOW = -0.15 * WORLD
COLUMN = (OFFSET + WORLD) / 2
# ... and the rows of two it is framed and sized for whatever it holds now, so that the
# camera stays put while entries come and go during a run
ROWS_BELOW = 8
# ... and beside the grid, the rows it is sized and framed for at the least: a lone agent's
# legend on a static map holds 5 to 12 (the route comes and goes with each detour), and
# sized for the rows of the moment it grew and shrank, and the camera moved, mid-run
ROWS_BESIDE = 12
MAX_SCALE = 2.2
WIDEN = 1.25  # a larger legend may widen the view this much (the grids shrink)
Z = 0.02
# The View tab's "Legend in the scene": by default where a tab's window is too short for the
# panel's legend, always, or never.
LEGEND_AUTO, LEGEND_ON, LEGEND_OFF = "auto", "on", "off"
LEGEND_MODES = (LEGEND_AUTO, LEGEND_ON, LEGEND_OFF)


class SceneLegend:
    """The legend's nodes under ``/legend`` (none while it is off)."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.enabled = False
        self.nodes: list = []
        self.key: tuple | None = None
        self.texts: list[str] = []  # each row's words, as drawn (for tests)
        self.rows = 8  # rows drawn (the camera frames them)
        self.x = X  # the swatches' column (X; 0 under Compare's two grids)
        self.scale = 1.0  # its size: larger where a wide canvas has room beside the grid
        self.below = False  # under Compare's two grids, in two columns

    def framed(self) -> tuple:
        """What the camera's framing depends on (``framing``): the rows it is sized for
        (never fewer than ROWS_BESIDE or ROWS_BELOW), the column, the size, the place.
        An entry that comes or goes within those rows leaves it as it was, so the view
        does not point the cameras again (and put back a camera a user moved) mid-run."""
        least = ROWS_BELOW if self.below else ROWS_BESIDE
        return (max(self.rows, least), self.x, self.scale, self.below)

    def set_enabled(self, on: bool) -> None:
        self.enabled = bool(on)
        if not on:
            self.clear()

    def clear(self) -> None:
        for n in self.nodes:
            n.remove()
        self.nodes, self.key, self.texts = [], None, []

    def update(self, items: list[Entry], x: float = X, scale: float = 1.0,
               below: bool = False) -> None:
        """Draw ``items`` (the panel's entries) at column ``x``, ``scale`` times the usual
        size, if they differ from what is drawn; ``below``: under Compare's two grids, in
        two columns from ``x``.  A label already drawn under the same name keeps its node
        and gets only what changed (its words, its place): a new grid or a row coming or
        going made and removed the dozen labels in every tab of a class (a tenth of an
        iteration change's time)."""
        if not self.enabled:
            return
        key = (x, scale, below, *((e.role, e.colours, e.text, e.labels) for e in items))
        if key == self.key:
            return
        self.key = key
        self.x = x0 = float(x)
        self.scale = k = float(scale)
        self.below = below
        ROW, TEXT_H, STEP, SWATCH = (v * k for v in (_ROW, _TEXT_H, _STEP, _SWATCH))
        labels: list[tuple[str, str, tuple[float, float, float], str, float]] = []
        pts, cols = [], []
        top = Y_BELOW if below else WORLD
        y = top - 0.5 * ROW
        labels.append((f"{ROOT}/title", "legend", (x0 - 0.01 * WORLD, top + 0.01 * WORLD, Z),
                       "bottom-left", TEXT_H))
        texts = []
        for i, e in enumerate(items):
            x = x0
            if below:  # row by row, two to a row (as the panel's)
                x = x0 + (i % 2) * COLUMN
                y = top - 0.5 * ROW - sum(ROW * (1.3 if any(f.labels for f in items[j:j + 2])
                                                 else 1.0) for j in range(0, i - i % 2, 2))
            if e.labels:  # a colour map: each swatch with its count under it
                for j, (c, t) in enumerate(zip(e.colours, e.labels)):
                    pts.append((x + j * STEP, y + 0.004 * WORLD * k, Z))
                    cols.append(c)
                    labels.append((f"{ROOT}/scale/{j}", t,
                                   (x + j * STEP, y - 0.012 * WORLD * k, Z), "center-center",
                                   0.75 * TEXT_H))
                x += len(e.colours) * STEP
            else:
                for j, c in enumerate(e.colours[:4]):  # a role of several colours
                    pts.append((x + j * STEP, y, Z))
                    cols.append(c)
                x += min(len(e.colours), 4) * STEP
            labels.append((f"{ROOT}/{i}", e.text, (x + 0.004 * WORLD * k, y, Z), "center-left",
                           TEXT_H))
            texts.append(e.text)
            if not below:
                y -= ROW * (1.3 if e.labels else 1.0)
        old = {n.name: n for n in self.nodes}
        nodes = []
        sc = self.scene
        for name, text, pos, anchor, height in labels:
            n = old.pop(name, None)
            if n is not None and (n.anchor, n.font_scene_height) == (anchor, height):
                if n.text != text:
                    n.text = text
                if tuple(float(v) for v in n.position) != pos:
                    n.position = pos
            else:
                if n is not None:
                    n.remove()
                n = sc.add_label(name, text, position=pos, anchor=anchor,
                                 font_size_mode="scene", font_scene_height=height,
                                 depth_test=False)
            nodes.append(n)
        cloud = old.pop(f"{ROOT}/swatches", None)
        if pts:
            p, rgb = np.asarray(pts, np.float32), np.asarray(cols, np.uint8)
            # in place only at the same count: points and colours are two messages, and a
            # tab must never hold a cloud whose colours do not match its points
            if (cloud is not None and cloud.point_size == SWATCH
                    and len(np.asarray(cloud.points)) == len(p)):
                cloud.points, cloud.colors = p, rgb
            else:
                if cloud is not None:
                    cloud.remove()
                cloud = sc.add_point_cloud(
                    f"{ROOT}/swatches", p, rgb, point_size=SWATCH, point_shape="square",
                    point_shading="flat", precision="float32")
            nodes.append(cloud)
        elif cloud is not None:
            cloud.remove()
        for n in old.values():  # rows no longer drawn
            n.remove()
        self.nodes, self.texts = nodes, texts
        self.rows = (len(items) + 1) // 2 if below else len(items)


def _grid_box(x: float, wide: bool) -> tuple[float, float, float, float]:
    """The grids' box (x0, x1, y0, y1) the camera shows beside a legend at column ``x``:
    Compare's two with their titles over and numbers under them."""
    return (-0.02 * WORLD, x - 0.03 * WORLD, -0.05 * WORLD if wide else -0.02 * WORLD,
            WORLD + (0.07 if wide else 0.05) * WORLD)


def legend_scale(aspect: float | None, rows: int, x: float = X, wide: bool = False,
                 below: bool = False) -> float:
    """How many times its usual size the legend is drawn for a canvas ``aspect`` wide: as
    large as the room beside the grid allows without widening the view past the grid's
    height by more than WIDEN (a short, wide window), from 1 to MAX_SCALE; ``below``:
    ``rows`` rows of two under Compare's grids, as large as a column's width and the room
    the grids leave under them allow."""
    a = float(aspect) if aspect and aspect > 0 else 1.15
    if below:
        x0, x1, y0, y1 = _below_box()
        room = max((x1 - x0) / a - (y1 - y0), 0.0)
        rows = max(rows, ROWS_BELOW)
        # (0.8: a column holds the longest entry, swatches and all, within the grids)
        return max(1.0, min(MAX_SCALE, 0.8 * COLUMN / WIDTH, room / ((rows + 1.5) * _ROW)))
    x0, x1, y0, y1 = _grid_box(x, wide)
    h = y1 - y0
    by_height = h / ((max(rows, ROWS_BESIDE) + 2) * _ROW)
    by_width = (WIDEN * h * a - (x - x0)) / WIDTH
    return max(1.0, min(MAX_SCALE, by_height, by_width))


def _below_box() -> tuple[float, float, float, float]:
    """Compare's two grids with their titles and numbers (x0, x1, y0, y1), the legend
    under them."""
    return (-0.02 * WORLD, OFFSET + 1.02 * WORLD, Y_BELOW + 0.06 * WORLD, WORLD + 0.07 * WORLD)


def framing(pose: dict, aspect: float | None, rows: int, x: float = X,
            wide: bool = False, scale: float = 1.0, below: bool = False) -> dict:
    """The 2D pose (straight down, a hair off vertical) widened to the grid and the legend
    right of it (its column at ``x``, ``scale`` times its usual size), for a canvas
    ``aspect`` (width / height) wide; ``wide``: Compare's two grids; ``below``: the legend
    under them (``rows`` rows of two)."""
    a = float(aspect) if aspect and aspect > 0 else 1.15
    if below:
        x0, x1, y0, y1 = _below_box()
        y0 = Y_BELOW - (max(rows, ROWS_BELOW) + 0.8) * _ROW * scale
        y1 = y1 + 0.02 * WORLD
    else:
        x0, _, y0, y1 = _grid_box(x, wide)
        x1 = x + WIDTH * scale
        y0 = min(y0, WORLD - (max(rows, ROWS_BESIDE) + 2) * _ROW * scale)
        y1 = max(y1, WORLD + 0.01 * WORLD + 1.4 * _TEXT_H * scale)  # "legend" over it
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    fov = float(pose["fov"])
    half = max((y1 - y0) / 2, (x1 - x0) / 2 / a) * 1.02
    h = half / math.tan(fov / 2)
    return dict(pose, position=(cx, cy - 1e-3 * h, h), look_at=(cx, cy, 0.0))

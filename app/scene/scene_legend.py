"""The legend drawn in the scene beside the grid (issue 22 §2): where the panel cannot hold
it (a projector, a narrow window, the panel folded away), and so that it is in every
screenshot, "Save picture" and recording of the canvas.

The same entries as the panel's (``legend.entries``: only what is drawn now), as one point
cloud of swatches and one label a row; the visit counts' colour map as its swatches with
the count under each.  Nodes are rebuilt only when the entries change (a role appears or
goes), so a frame while playing sends nothing here.  The View tab's switch turns it on;
the 2D camera then frames the grid and the legend together (``framing``)."""

from __future__ import annotations

import math

import numpy as np

from .geometry import WORLD
from .legend import Entry

ROOT = "/legend"
X = 1.03 * WORLD  # the swatches' column, right of the grid
ROW = 0.038 * WORLD  # one row
TEXT_H = 0.021 * WORLD  # the letters' height in scene units
SWATCH = 0.011 * WORLD  # a swatch's point_size (a square about twice as wide)
STEP = 0.026 * WORLD  # between a scale's swatches
WIDTH = 0.62 * WORLD  # room for the longest entry, right of the grid
Z = 0.02


class SceneLegend:
    """The legend's nodes under ``/legend`` (none while it is off)."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.enabled = False
        self.nodes: list = []
        self.key: tuple | None = None
        self.texts: list[str] = []  # each row's words, as drawn (for tests)
        self.rows = 8  # rows drawn (the camera frames them)

    def set_enabled(self, on: bool) -> None:
        self.enabled = bool(on)
        if not on:
            self.clear()

    def clear(self) -> None:
        for n in self.nodes:
            n.remove()
        self.nodes, self.key, self.texts = [], None, []

    def update(self, items: list[Entry]) -> None:
        """Draw ``items`` (the panel's entries) if they differ from what is drawn."""
        if not self.enabled:
            return
        key = tuple((e.role, e.colours, e.text, e.labels) for e in items)
        if key == self.key:
            return
        self.clear()
        self.key = key
        sc = self.scene
        font = dict(font_size_mode="scene", font_scene_height=TEXT_H, depth_test=False)
        pts, cols = [], []
        y = WORLD - 0.5 * ROW
        self.nodes.append(sc.add_label(f"{ROOT}/title", "legend", position=(X - 0.01 * WORLD,
                                       WORLD + 0.01 * WORLD, Z), anchor="bottom-left",
                                       **font))
        for i, e in enumerate(items):
            x = X
            if e.labels:  # a colour map: each swatch with its count under it
                for j, (c, t) in enumerate(zip(e.colours, e.labels)):
                    pts.append((x + j * STEP, y + 0.004 * WORLD, Z))
                    cols.append(c)
                    self.nodes.append(sc.add_label(
                        f"{ROOT}/scale/{j}", t, position=(x + j * STEP, y - 0.012 * WORLD, Z),
                        anchor="center-center", font_size_mode="scene",
                        font_scene_height=0.75 * TEXT_H, depth_test=False))
                x += len(e.colours) * STEP
            else:
                for j, c in enumerate(e.colours[:4]):  # a role of several colours
                    pts.append((x + j * STEP, y, Z))
                    cols.append(c)
                x += min(len(e.colours), 4) * STEP
            self.nodes.append(sc.add_label(f"{ROOT}/{i}", e.text,
                                           position=(x + 0.004 * WORLD, y, Z),
                                           anchor="center-left", **font))
            self.texts.append(e.text)
            y -= ROW * (1.3 if e.labels else 1.0)
        if pts:
            self.nodes.append(sc.add_point_cloud(
                f"{ROOT}/swatches", np.asarray(pts, np.float32), np.asarray(cols, np.uint8),
                point_size=SWATCH, point_shape="square", point_shading="flat",
                precision="float32"))
        self.rows = len(items)


def framing(pose: dict, aspect: float | None, rows: int) -> dict:
    """The 2D pose (straight down, a hair off vertical) widened to the grid and the legend
    right of it, for a canvas ``aspect`` (width / height) wide."""
    a = float(aspect) if aspect and aspect > 0 else 1.15
    x0, x1 = -0.02 * WORLD, X + WIDTH
    y0 = min(-0.02 * WORLD, WORLD - (rows + 2) * ROW)
    y1 = WORLD + 0.05 * WORLD
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    fov = float(pose["fov"])
    half = max((y1 - y0) / 2, (x1 - x0) / 2 / a) * 1.02
    h = half / math.tan(fov / 2)
    return dict(pose, position=(cx, cy - 1e-3 * h, h), look_at=(cx, cy, 0.0))

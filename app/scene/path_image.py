"""The older part of a long modified path, painted into one transparent image (issue 17, many
tabs: a tab's frame must not grow with the path)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .append import UPDATE_OVERHEAD
from .geometry import WORLD
from .palette import PATH_RGB
from .png import encode_indexed_png

if TYPE_CHECKING:
    from viser import ImageHandle

    from .view import SceneView

# From 128 x 128 (iterations 7-8) only the last PATH_LIVE_MAX segments are lines; the older
# path is painted into one image, so what a tab draws per frame does not grow with the path.
PATH_IMAGE_MIN_SIDE = 128
PATH_LIVE_MAX = 1024


class PathImage:
    """The older part of a long modified path, painted into one transparent image.

    In software WebGL every line segment costs every tab every frame (a finished run at
    256 x 256, 99,511 segments, drew at 0.43 frames a second against 16 without them), so on
    grids from PATH_IMAGE_MIN_SIDE the view keeps at most PATH_LIVE_MAX segments as lines and
    paints the rest here: the same line through the same cell centres, one texel (half a
    cell) wide, in an image of two texels a cell shifted a quarter cell down and left, so
    that a texel's centre is each cell's centre.  That keeps the texture small and a power
    of two (512 x 512 at 256 x 256, like the cell image): a tab samples it every frame, and
    in software WebGL a 1024 x 1024 one, or a 513 x 513 one, cost it more.  One
    image node over the whole grid (its centre above the cell image's, so a tab draws them
    in the right order from any camera above the grid), re-sent only when segments are
    painted in or a scrub cuts into it."""

    def __init__(self, view: SceneView, name: str, rgb=PATH_RGB) -> None:
        self.view = view
        self.name = name
        self.rgb = tuple(int(v) for v in rgb)  # an agent's own colour (issue 11)
        self.handle: ImageHandle | None = None
        self.raster = np.zeros((0, 0), np.uint8)  # [y, x]: 1 where the path is painted
        self.texel = WORLD  # a texel's side in scene units
        self.baked = 0  # path segments painted
        self.bakes = 0  # images sent
        self.last_png: bytes | None = None
        self.visible = True

    def reset(self, side: int) -> None:
        """A new grid: nothing painted."""
        self.texel = WORLD / (2 * max(side, 1))
        n = 2 * side
        self.raster = np.zeros((n, n), np.uint8)
        self.baked = 0
        if self.handle is not None:
            self.handle.remove()
            self.handle = None
            self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)

    def _paint(self, cen: np.ndarray, cells: np.ndarray) -> None:
        """Paint the segments between consecutive ``cells`` (waypoint indices)."""
        if len(cells) < 2:
            return
        n = self.raster.shape[0]
        # texel k covers [k - 1/2, k + 1/2) texels of the scene: cell x's centre is at 2x + 1.5
        a = cen[cells[:-1], :2].astype(np.float64) / self.texel + 0.5
        b = cen[cells[1:], :2].astype(np.float64) / self.texel + 0.5
        k = np.ceil(np.abs(b - a).max(axis=1)).astype(np.int64) + 1  # a sample a texel
        seg = np.repeat(np.arange(len(a)), k)
        step = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
        t = step / np.repeat(np.maximum(k - 1, 1), k)
        p = a[seg] + (b - a)[seg] * t[:, None]
        k = np.clip(np.floor(p).astype(np.int64), 0, n - 1)
        self.raster[k[:, 1], k[:, 0]] = 1

    def bake(self, cen: np.ndarray, path: np.ndarray, upto: int) -> None:
        """Have exactly the first ``upto`` segments of ``path`` painted, and send the image."""
        if upto == self.baked and self.handle is not None:
            return
        if upto < self.baked:  # scrubbed back into the painted part: paint it again
            self.raster[:] = 0
            self.baked = 0
        self._paint(cen, np.asarray(path[self.baked: upto + 1]))
        self.baked = upto
        png = encode_indexed_png(self.raster, np.array([self.rgb, self.rgb], np.uint8),
                                 level=1, alpha=b"\x00\xff")
        if self.handle is None:
            size = self.raster.shape[0] * self.texel
            mid = (size - self.texel) / 2  # texel k's centre is at k * texel
            self.handle = self.view.scene.add_image(
                self.name, np.zeros((1, 1, 4), np.uint8), size, size, format="png",
                position=(mid, mid, 0.0), cast_shadow=False,
                receive_shadow=False, visible=self.visible)
            self.view.traffic.add(self.name, 0, messages=2)
        self.handle._data = png  # the props field viser's own image setter writes
        self.view.traffic.add(self.name, len(png), overhead=UPDATE_OVERHEAD)
        self.bakes += 1
        self.last_png = png

    def set_visible(self, on: bool) -> None:
        self.visible = bool(on)
        if self.handle is not None and self.handle.visible != self.visible:
            self.handle.visible = self.visible
            self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)


# -- the view --------------------------------------------------------------------------------

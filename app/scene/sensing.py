"""The sensing disc: a circle of the sensing radius s around the agent, one line-segment
node that only moves with the agent (its points change with the radius).  The radius is a
share of the region's side (s / L), since the region is the grid."""

from __future__ import annotations

import math

import numpy as np

from .append import UPDATE_OVERHEAD, Traffic
from .geometry import WORLD, Z_MARK
from .palette import SENSING_RGB

DISC_SEGMENTS = 96  # the sensing disc's circle


class SensingDisc:
    """The disc's node (made when first shown) and the radius it is drawn at."""

    def __init__(self, scene, traffic: Traffic) -> None:
        self.scene = scene
        self.traffic = traffic
        self.node = None  # the circle node, made when first shown
        self.radius: float | None = None  # share of the region's side, None = hidden
        self._drawn: float | None = None  # radius of the node's points
        self._pos: tuple[float, float, float] | None = None

    def set_radius(self, radius: float | None) -> None:
        """Show a circle of ``radius`` (a share of the region's side: s / L, so 1 is the
        whole grid's side) around the agent, or hide it (None)."""
        if radius is not None:
            r = float(radius)
            if not (math.isfinite(r) and r > 0):
                raise ValueError(f"sensing disc: radius {radius!r} must be positive")
            radius = r
        self.radius = radius

    def update(self, centre: tuple[float, ...]) -> None:
        """Made once, its points re-sent when the radius changes, its pose when the agent
        moves (or the grid changes); ``centre`` is the agent's cell centre, (x, y) or, in a
        voxel, (x, y, z): the disc then lies in the agent's layer."""
        r = self.radius
        disc = self.node
        if r is None:
            if disc is not None and disc.visible:
                disc.visible = False
                self.traffic.add("sensing", 0, overhead=UPDATE_OVERHEAD)
            return
        if disc is None or r != self._drawn:
            a = np.linspace(0.0, 2 * math.pi, DISC_SEGMENTS + 1)
            ring = np.zeros((DISC_SEGMENTS + 1, 3), np.float32)
            ring[:, 0] = r * WORLD * np.cos(a)
            ring[:, 1] = r * WORLD * np.sin(a)
            seg = np.stack([ring[:-1], ring[1:]], axis=1)
            if disc is None:
                disc = self.node = self.scene.add_line_segments(
                    "/marks/sensing", seg, SENSING_RGB, thickness=2.0,
                    thickness_units="screen")
                self._pos = None
                self.traffic.add("sensing", seg.nbytes)
            else:
                disc.points = seg
                self.traffic.add("sensing", seg.nbytes, overhead=UPDATE_OVERHEAD)
            self._drawn = r
        cx, cy, *cz = centre
        pos = (cx, cy, Z_MARK * WORLD + 0.001 * WORLD + (cz[0] if cz else 0.0))
        if pos != self._pos:
            self._pos = pos
            disc.position = pos
            self.traffic.add("sensing", 12, overhead=UPDATE_OVERHEAD)
        if not disc.visible:
            disc.visible = True
            self.traffic.add("sensing", 0, overhead=UPDATE_OVERHEAD)

"""The smoothed trajectory in the scene (issue 14): the curve over the grid path, the swept
footprint (the robot's disc of radius a along it) shaded, violations in red and the
fallbacks (pivot, three-point turn) marked.  On voxels (issue 26) a drone's curve is a 3D
line through the voxels, its violations and pivots where they are (``_draw_3d``).

What is drawn, and why so:

- the footprint is one transparent palette image over the grid (``FOOTPRINT_TEXELS`` texels
  at most on a side), each agent's disc stamped into it: a shaded area costs a tab one
  texture, whatever the path's length;
- the curve is a line node per agent up to ``CURVE_LINES_MAX_SIDE`` (and MAX_LINE_SEGMENTS
  in all), with only as many vertices as the screen shows (an arc's chords keep within a
  third of a pixel of it, a straight leg is one segment).  On bigger grids every line
  segment costs each tab every frame in software WebGL (``path_image``), and an arc of
  radius d/2 is under 4 px wide, so the curve is painted into the footprint image instead,
  opaque;
- violations are red points on their samples (at most ``MAX_MARKS``), fallbacks a point of
  their own shape and colour at the corner they replace.

The layer redraws only when the overlay hands it a new result (``TrajectoryOverlay.due``
decides when smoothing is worth doing), so a frame while playing costs nothing here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .append import UPDATE_OVERHEAD
from .geometry import WORLD, Z_CURVE, Z_PATH, Z_ROUTE
from .palette import (
    AGENT_COLOURS,
    FOOTPRINT_RGB,
    PIVOT_RGB,
    THREE_POINT_RGB,
    TRAJECTORY_RGB,
    VIOLATION_RGB,
)
from .image_node import add_png
from .png import encode_indexed_png

if TYPE_CHECKING:
    from app.session.trajectory import TrajectoryOverlay, TrajectoryResult

    from .view import SceneView

CURVE_LINES_MAX_SIDE = 64  # the curve as lines up to 64 x 64 (iteration 6), painted beyond
FOOTPRINT_TEXELS = 512  # the footprint image's side in texels (more texels than cells beyond)
MAX_TEXELS_PER_CELL = 64  # 8 x 8 (Example 1): a cell is about 100 px on screen
MAX_LINE_SEGMENTS = 20_000  # beyond (all agents together) the curve is painted too
CURVE_TEXELS = 0.75  # a painted curve's half-width, in texels
MAX_MARKS = 4096  # violation points drawn (evenly thinned beyond)
CHORD_PX = 0.33  # an arc's chords stay within this many pixels of it
SCREEN_PX = 900.0  # the grid's side on a typical screen, in pixels
SCREEN_PX_3D = 450.0  # the voxel cube's side as its oblique camera shows it, about

FOOTPRINT_ALPHA = 0x5C  # the footprint's shade: the cells show through
FALLBACK_STYLE = {"pivot": (PIVOT_RGB, "diamond"), "three_point": (THREE_POINT_RGB, "square")}
Z_FOOTPRINT = 0.25 * Z_CURVE  # above the cells, below the detections and the paths
Z_LINE = 0.5 * (Z_PATH + Z_ROUTE)  # over the grid path, under the route and the markers
Z_MARKS = Z_ROUTE + 0.001


def agent_rgb(agent: int | None) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """(curve, footprint) colours: the classic run's own, or a darker shade of the agent's
    colour for its curve (over its grid path, in the colour itself) and the colour for its
    footprint."""
    if agent is None:
        return TRAJECTORY_RGB, FOOTPRINT_RGB
    c = np.array(AGENT_COLOURS[agent % len(AGENT_COLOURS)], np.float64)
    dark = tuple(int(v) for v in np.round(0.55 * c))
    return dark, tuple(int(v) for v in c)  # type: ignore[return-value]


def drawn_indices(samples: np.ndarray, px_per_cell: float) -> np.ndarray:
    """The samples a line needs on screen: both ends, every end of a straight stretch, and
    along a curved stretch one sample per chord that keeps within CHORD_PX of the arc.
    ``samples``: a 2D trajectory's (x, y, heading, curvature, s) or a drone's on voxels
    (x, y, z, tx, ty, tz, curvature, s)."""
    n = len(samples)
    if n <= 2:
        return np.arange(n)
    three = samples.shape[1] == 8
    kappa = np.abs(samples[:, 6 if three else 3])
    curved = kappa > 1e-9
    s = samples[:, 7 if three else 4]
    k_max = float(kappa.max()) if curved.any() else 0.0
    keep = np.zeros(n, bool)
    keep[[0, -1]] = True
    change = np.flatnonzero(curved[1:] != curved[:-1])
    keep[change] = keep[change + 1] = True
    # A jump in place (a pivot: the same point, a new heading) keeps its ends too.
    xy = samples[:, :3 if three else 2]
    still = np.flatnonzero(np.abs(np.diff(xy, axis=0)).sum(axis=1) < 1e-12)
    keep[still] = keep[still + 1] = True
    if k_max > 0:
        r_px = px_per_cell / k_max  # the tightest arc's radius on screen
        theta = 2 * math.acos(max(-1.0, 1 - CHORD_PX / r_px)) if r_px > CHORD_PX else math.pi
        # Every m-th sample of a curved stretch (counted from its first): m samples apart
        # span at most one chord's arc length.
        ds = float(np.diff(s).max())
        m = max(1, int((theta / k_max) // ds)) if ds > 0 else 1
        first = np.maximum.accumulate(np.where(
            curved & ~np.r_[False, curved[:-1]], np.arange(n), 0))
        keep |= curved & ((np.arange(n) - first) % m == 0)
    return np.flatnonzero(keep)


def stamp_discs(raster: np.ndarray, uv: np.ndarray, radius: float, value: int) -> None:
    """Set ``raster[j, i] = value`` on every texel whose centre lies within ``radius`` texels
    of a point of ``uv`` (k, 2) texel coordinates (x right, y up: texel (i, j) is the square
    [i, i+1] x [j, j+1])."""
    if len(uv) == 0 or radius <= 0:
        return
    h, w = raster.shape
    uv = np.asarray(uv, np.float64)
    k = int(math.ceil(radius))
    offs = np.arange(-k, k + 1)  # from the texel whose centre is just below the point
    chunk = max(1, 2_000_000 // len(offs) ** 2)
    for lo in range(0, len(uv), chunk):
        p = uv[lo: lo + chunk]
        base = np.floor(p - 0.5).astype(np.int64)
        ii = base[:, 0, None, None] + offs[None, None, :]
        jj = base[:, 1, None, None] + offs[None, :, None]
        dx = ii + 0.5 - p[:, 0, None, None]
        dy = jj + 0.5 - p[:, 1, None, None]
        inside = (dx * dx + dy * dy <= radius * radius) & (ii >= 0) & (ii < w) \
            & (jj >= 0) & (jj < h)
        ii, jj = np.broadcast_to(ii, inside.shape), np.broadcast_to(jj, inside.shape)
        raster[jj[inside], ii[inside]] = value


def stride_for(samples: np.ndarray, radius: float) -> int:
    """Every how many samples a disc of ``radius`` texels (the samples in texels) must be
    stamped so that the union's edge between two stamps dips under a quarter texel."""
    if len(samples) < 2:
        return 1
    gap = max(2 * math.sqrt(max(0.5 * radius - 0.0625, 0.0)), 0.5)  # texels
    ds = float(np.median(np.diff(samples[:: max(1, len(samples) // 1000), 4]))) \
        if len(samples) > 2 else 0.0
    return 1 if ds <= 0 else max(1, int(gap / ds))


def thin(idx: np.ndarray, m: int) -> np.ndarray:
    if len(idx) <= m:
        return idx
    return idx[np.unique(np.linspace(0, len(idx) - 1, m).astype(np.int64))]


class TrajectoryLayer:
    """The trajectory's nodes under ``/trajectory``; ``update`` once a frame."""

    def __init__(self, view: SceneView, overlay: TrajectoryOverlay) -> None:
        self.view = view
        self.scene = view.scene
        self.traffic = view.traffic
        self.overlay = overlay
        self.frame = self.scene.add_frame("/trajectory", show_axes=False)
        self.lines: dict[int, object] = {}  # agent (0 for the classic run) -> line node
        self.footprint = None  # the image node
        self.violations = None
        self.fallbacks: dict[str, object] = {}
        self.drawn: TrajectoryResult | None = None
        self._grid_key: tuple | None = None
        self._lift: float | None = None
        self.draws = 0  # results drawn (tests)
        self.footprint_texels = 0  # the image's side
        self.raster = np.zeros((0, 0), np.uint8)  # [y, x] the image's palette indices
        self.last_png: bytes | None = None

    @property
    def grid_key(self) -> tuple | None:
        """The view's grid the drawing was made for."""
        return self._grid_key

    # -- nodes
    def clear(self) -> None:
        for h in [*self.lines.values(), self.footprint, self.violations,
                  *self.fallbacks.values()]:
            if h is not None:
                h.remove()  # type: ignore[attr-defined]
                self.traffic.add("trajectory", 0, overhead=UPDATE_OVERHEAD)
        self.lines, self.footprint, self.violations, self.fallbacks = {}, None, None, {}
        self.drawn = None

    def update(self, snap, grid_key: tuple | None, lift: float = 0.0) -> None:
        """Draw the overlay's result for ``snap`` (on the grid ``grid_key``, the view's;
        ``lift``: the path's height over the grid, in 3D)."""
        if lift != self._lift:
            self._lift = lift
            self.frame.position = (0.0, 0.0, lift)
        if grid_key != self._grid_key:  # a new grid: the old drawing does not fit
            self._grid_key = grid_key
            self.clear()
        res = self.overlay.update(snap)
        if res is None:
            if self.drawn is not None:
                self.clear()
            return
        if res is self.drawn:
            return
        self.clear()
        self.drawn = res
        self.draws += 1
        if res.agents:
            self._draw(res)

    def _draw(self, res: TrajectoryResult) -> None:
        if res.agents[0].trajectory.samples.shape[1] == 8:
            self._draw_3d(res)
            return
        side = max(self.view.side, 1)
        cell = WORLD / side
        px = SCREEN_PX / side
        thick = float(self.view.path.style.get("thickness", 3.0))
        keeps = [drawn_indices(np.asarray(a.trajectory.samples, np.float64), px)
                 if side <= CURVE_LINES_MAX_SIDE else None for a in res.agents]
        if sum(len(k) for k in keeps if k is not None) > MAX_LINE_SEGMENTS:
            keeps = [None] * len(keeps)  # too many for a tab to draw every frame: painted
        self._draw_footprint(res, side, paint_curve=[k is None for k in keeps])
        for a, keep in zip(res.agents, keeps):
            samples = np.asarray(a.trajectory.samples, np.float64)
            i = 0 if a.agent is None else int(a.agent)
            if keep is not None and len(samples) >= 2:
                pts = np.zeros((len(keep), 3), np.float32)
                pts[:, :2] = samples[keep, :2] * cell
                pts[:, 2] = Z_LINE * WORLD
                segs = np.ascontiguousarray(np.stack([pts[:-1], pts[1:]], axis=1))
                self.lines[i] = self.scene.add_line_segments(
                    f"/trajectory/curve/{i}", segs, agent_rgb(a.agent)[0],
                    thickness=max(1.5, 0.6 * thick), thickness_units="screen")
                self.traffic.add("trajectory", segs.nbytes)
        self._draw_marks(res, cell)

    def _draw_3d(self, res: TrajectoryResult) -> None:
        """A drone's trajectory on voxels: each agent's curve a 3D line through the voxel
        centres' space (the path's frame: no lift), its violations and pivots points where
        they are.  No footprint: the robot's ball swept along the curve would hide the
        voxels it flies between; the certificate in the panel gives its clearances.  A curve
        of more than MAX_LINE_SEGMENTS points in all is thinned evenly (iteration 6)."""
        side = max(self.view.side, 1)
        cell = WORLD / side
        px = SCREEN_PX_3D / side
        thick = float(self.view.path.style.get("thickness", 3.0))
        keeps = [drawn_indices(np.asarray(a.trajectory.samples, np.float64), px)
                 for a in res.agents]
        total = sum(len(k) for k in keeps)
        if total > MAX_LINE_SEGMENTS:
            keeps = [thin(k, max(2, MAX_LINE_SEGMENTS * len(k) // total)) for k in keeps]
        self.footprint_texels = 0
        self.raster = np.zeros((0, 0), np.uint8)
        for a, keep in zip(res.agents, keeps):
            samples = np.asarray(a.trajectory.samples, np.float64)
            i = 0 if a.agent is None else int(a.agent)
            if len(keep) < 2:
                continue
            pts = (samples[keep, :3] * cell).astype(np.float32)
            segs = np.ascontiguousarray(np.stack([pts[:-1], pts[1:]], axis=1))
            self.lines[i] = self.scene.add_line_segments(
                f"/trajectory/curve/{i}", segs, agent_rgb(a.agent)[0],
                thickness=max(1.5, 0.6 * thick), thickness_units="screen")
            self.traffic.add("trajectory", segs.nbytes)
        size = max(0.22 * cell, WORLD / 300)
        xyz = violation_samples(res, 3)
        if xyz is not None:
            pts = (xyz[thin(np.arange(len(xyz)), MAX_MARKS)] * cell).astype(np.float32)
            self.violations = self.scene.add_point_cloud(
                "/trajectory/violations", pts, VIOLATION_RGB, point_size=size,
                point_shape="circle", point_shading="flat", precision="float32")
            self.traffic.add("trajectory", pts.nbytes)
        for kind, (rgb, shape) in FALLBACK_STYLE.items():
            where = [(f.x, f.y, f.z) for a in res.agents for f in a.trajectory.fallbacks
                     if f.kind == kind]
            if where:
                pts = (np.asarray(where, np.float64) * cell).astype(np.float32)
                self.fallbacks[kind] = self.scene.add_point_cloud(
                    f"/trajectory/fallback_{kind}", pts, rgb, point_size=size,
                    point_shape=shape, point_shading="flat", precision="float32")
                self.traffic.add("trajectory", pts.nbytes)

    def _draw_footprint(self, res: TrajectoryResult, side: int,
                        paint_curve: list[bool]) -> None:
        per = int(np.clip(FOOTPRINT_TEXELS // side, 2, MAX_TEXELS_PER_CELL))
        n = side * per
        raster = np.zeros((n, n), np.uint8)
        a_texels = res.settings.robot_radius * per
        palette = [(0, 0, 0)]
        alpha = [0]
        for a in res.agents:
            curve_rgb, foot_rgb = agent_rgb(a.agent)
            palette += [foot_rgb, curve_rgb]
            alpha += [FOOTPRINT_ALPHA, 0xFF]
        for j, a in enumerate(res.agents):
            stamp_discs(raster, self._texels(a, per, a_texels), a_texels, 1 + 2 * j)
        for j, a in enumerate(res.agents):
            if paint_curve[j]:
                stamp_discs(raster, self._texels(a, per, CURVE_TEXELS), CURVE_TEXELS, 2 + 2 * j)
        png = encode_indexed_png(raster, np.array(palette, np.uint8), level=6,
                                 alpha=bytes(alpha))
        self.footprint, messages = add_png(
            self.scene, "/trajectory/footprint", png, WORLD, WORLD,
            position=(WORLD / 2, WORLD / 2, Z_FOOTPRINT * WORLD))
        self.footprint_texels = n
        self.raster = raster
        self.last_png = png
        self.traffic.add("trajectory", len(png), messages=messages)

    @staticmethod
    def _texels(a, per: int, radius: float) -> np.ndarray:
        """An agent's samples in texels, as many as a disc of ``radius`` needs; both ends
        kept.  (The samples are their own units along s: ``stride_for`` reads them in
        texels.)"""
        smp = np.asarray(a.trajectory.samples, np.float64)
        step = stride_for(smp * np.array([1, 1, 1, 1, per]), radius)
        idx = np.r_[np.arange(0, len(smp), step), len(smp) - 1]
        return smp[idx, :2] * per

    def _draw_marks(self, res: TrajectoryResult, cell: float) -> None:
        size = max(0.22 * cell, WORLD / 300)
        xy = violation_samples(res, 2)
        if xy is not None:
            xy = xy[thin(np.arange(len(xy)), MAX_MARKS)]
            pts = np.zeros((len(xy), 3), np.float32)
            pts[:, :2] = xy * cell
            pts[:, 2] = Z_MARKS * WORLD
            self.violations = self.scene.add_point_cloud(
                "/trajectory/violations", pts, VIOLATION_RGB, point_size=size,
                point_shape="circle", point_shading="flat", precision="float32")
            self.traffic.add("trajectory", pts.nbytes)
        for kind, (rgb, shape) in FALLBACK_STYLE.items():
            where = [(f.x, f.y) for a in res.agents for f in a.trajectory.fallbacks
                     if f.kind == kind]
            if not where:
                continue
            pts = np.zeros((len(where), 3), np.float32)
            pts[:, :2] = np.asarray(where, np.float64) * cell
            pts[:, 2] = (Z_MARKS + 0.001) * WORLD
            self.fallbacks[kind] = self.scene.add_point_cloud(
                f"/trajectory/fallback_{kind}", pts, rgb, point_size=size,
                point_shape=shape, point_shading="flat", precision="float32")
            self.traffic.add("trajectory", pts.nbytes)


def violation_samples(res: TrajectoryResult, dims: int) -> np.ndarray | None:
    """Every agent's samples at which its certificate found a violation, each sample's
    first ``dims`` coordinates (x, y or x, y, z), or None where there are none."""
    bad = []
    for a in res.agents:
        samples = np.asarray(a.trajectory.samples, np.float64)
        idx = np.unique(np.array([v.sample for v in a.certificate.violations], np.int64))
        idx = idx[(idx >= 0) & (idx < len(samples))]
        if len(idx):
            bad.append(samples[idx, :dims])
    return np.concatenate(bad) if bad else None

"""The agent, the start and the target p: single nodes whose points move; and the route R,
one node whose points change when a new detour starts.

They move by their ``points`` (props), never by ``position`` or ``visible`` (a pose, which
viser's browser client applies one frame before props): the cells' overlay changes as
props, so only then do the marks and the cells of one step reach the screen in one frame
(``cells.py``).  Hidden means moved far out of sight (``FAR``)."""

from __future__ import annotations

from typing import TYPE_CHECKING
from collections.abc import Callable

import numpy as np

from .append import UPDATE_OVERHEAD, Traffic
from .geometry import WORLD, Z_MARK, Z_PATH, Z_ROUTE, square
from .palette import AGENT_RGB, AGENT_RING_RGB, ROUTE_RGB, START_RGB, TARGET_RGB

if TYPE_CHECKING:
    from viser import LineSegmentsHandle, PointCloudHandle

ROUTE_MIN_S = 0.25  # while playing fast, R is drawn only if walking it takes this long
FAR = (-1e4, -1e4, -1e4)  # where a hidden mark goes (out of any camera's sight)
RING = 1.25  # an agent marker's white ring, as a share of its disc


def at(p) -> np.ndarray:
    """One point at ``p``, as a point cloud's ``points``."""
    return np.asarray([p], np.float32)


def point_of(node) -> np.ndarray:
    """Where a mark stands: its node's position plus the middle of its points (a point,
    or the segments of p's square)."""
    pts = np.asarray(node.points, float).reshape(-1, 3)
    return np.asarray(node.position, float) + pts.mean(axis=0)


def shown(node) -> bool:
    """Whether a mark is in sight (visible, and not parked at FAR)."""
    return bool(node.visible) and bool(np.abs(point_of(node)).max() < 1e3)


class AgentMarker:
    """An agent's disc in its colour (the colour of its path too) over a white ring (a
    child node, so it hides and goes with the disc).  Both move by their points, together
    (``points``), so the marker moves in the same frame as the cells (see above); the
    rest reads and writes the disc's node."""

    def __init__(self, scene, name: str, rgb, size: float, visible: bool = True) -> None:
        self.disc = scene.add_point_cloud(name, at(FAR), rgb, point_size=size,
                                          point_shape="circle", point_shading="flat",
                                          visible=visible, precision="float32")
        self.ring = scene.add_point_cloud(f"{name}/ring", at(FAR), AGENT_RING_RGB,
                                          point_size=size * RING, point_shape="circle",
                                          point_shading="flat", precision="float32")

    def alive(self) -> bool:
        return alive(self.disc, self.ring)

    def resize(self, size: float, visible: bool = True) -> None:
        """Sized for a new grid, parked (FAR): the same nodes, so no node is made again."""
        self.disc.point_size = size
        self.ring.point_size = size * RING
        self.points = at(FAR)
        if self.disc.visible != visible:
            self.disc.visible = visible

    @property
    def points(self) -> np.ndarray:
        return self.disc.points

    @points.setter
    def points(self, pts) -> None:
        pts = np.asarray(pts, np.float32)
        self.disc.points = pts
        self.ring.points = pts - np.asarray([0.0, 0.0, 0.001 * WORLD], np.float32)

    @property
    def visible(self) -> bool:
        return self.disc.visible

    @visible.setter
    def visible(self, on: bool) -> None:
        self.disc.visible = on

    @property
    def point_shape(self):
        return self.disc.point_shape

    @point_shape.setter
    def point_shape(self, shape) -> None:
        self.disc.point_shape = shape
        self.ring.point_shape = shape

    def __getattr__(self, name: str):
        return getattr(self.disc, name)


def alive(*nodes) -> bool:
    """Whether every node is still in the scene (not removed, nor replaced by name)."""
    return all(n is not None and not n._impl.removed for n in nodes)  # viser 1.1 (private)


def add_agent_marker(scene, name: str, rgb, size: float, visible: bool = True) -> AgentMarker:
    """An agent's marker (``AgentMarker``)."""
    return AgentMarker(scene, name, rgb, size, visible)


class TargetRoute:
    """One agent's target p (a square that only moves) and route R (one node whose points
    change when a new detour starts): the single agent's, and each of several agents'
    (``agents.AgentLayers``) in its colour."""

    def __init__(self, scene, traffic: Traffic, target_name: str, route_name: str,
                 target_rgb, route_rgb) -> None:
        self.scene = scene
        self.traffic = traffic
        self.names = (target_name, route_name)
        self.rgb = (target_rgb, route_rgb)
        self.target: LineSegmentsHandle | None = None
        self.route: LineSegmentsHandle | None = None
        self.route_cells: set = set()  # the cells of the route R drawn
        self._shown: int | None = -1  # the target drawn (-1: not drawn yet)
        self._route_key: tuple | None = None  # (target, path length) R was drawn for

    def build(self, cell: float, route_thickness: float) -> None:
        """The nodes for a new grid, sized to its cell (the same nodes again when they are
        still in the scene: made anew, they were a fifth of an iteration change's frame,
        in every tab of a class)."""
        half = max(0.5 * cell, 0.0084 * WORLD * 1.2)  # >= 12 px a side (view.MARKER_MIN)
        self._half = half
        if alive(self.target, self.route):
            assert self.target is not None and self.route is not None
            self.target.points = self._square(FAR, 0.0)
            self.route.points = self._far_segment()
            self.route.thickness = route_thickness
        else:
            self.target = self.scene.add_line_segments(
                self.names[0], self._square(FAR, 0.0), self.rgb[0],
                thickness=3.0, thickness_units="screen")
            self.route = self.scene.add_line_segments(
                self.names[1], self._far_segment(), self.rgb[1],
                thickness=route_thickness, thickness_units="screen")
        self.target_at: tuple | None = None  # where p's square stands (None: hidden)
        self.route_shown = False
        self._route_key = None
        self._shown = -1

    def _square(self, p, z: float) -> np.ndarray:
        h = self._half
        return square(p[0] - h, p[1] - h, p[0] + h, p[1] + h, z)

    @staticmethod
    def _far_segment() -> np.ndarray:
        return np.asarray([[FAR, FAR]], np.float32)

    def remove(self) -> None:
        for node in (self.target, self.route):
            if node is not None:
                node.remove()
                self.traffic.add("marks", 0, overhead=UPDATE_OVERHEAD)
        self.target = self.route = None

    def hide(self) -> None:
        if self.target is not None and self.target_at is not None:
            self.target.points = self._square(FAR, 0.0)
            self.target_at = None
            self.traffic.add("marks", 96, overhead=UPDATE_OVERHEAD)
        if self.route is not None and self.route_shown:
            self.route.points = self._far_segment()
            self.route_shown = False
            self.traffic.add("marks", 24, overhead=UPDATE_OVERHEAD)
        self._shown = -1
        self._route_key = None

    def set_target(self, target: int | None, centre: Callable[[int], tuple[float, ...]],
                   z: float) -> None:
        """Move p's square to ``target`` (None: hide it)."""
        assert self.target is not None, "build() comes first"
        if target == self._shown:
            return
        self._shown = target
        if target is None:
            self.target.points = self._square(FAR, 0.0)
            self.target_at = None
        else:
            tx, ty, *tz = centre(target)  # (x, y), or (x, y, z) in a voxel
            self.target_at = (tx, ty, z + (tz[0] if tz else 0.0))
            self.target.points = self._square(self.target_at, self.target_at[2])
        self.traffic.add("marks", 96, overhead=UPDATE_OVERHEAD)

    def set_route(self, route, target: int | None, current: int, path_len: int,
                  speed: float, centres: np.ndarray, *, fast: bool) -> None:
        """Draw R = [c, ..., p] once per target when it is a real detour (more than one
        step) that, played fast, stays on screen for a while (ROUTE_MIN_S at ``speed``)."""
        assert self.route is not None, "build() comes first"
        route = list(route)
        key = None
        if len(route) > 2 and target is not None and not (
                fast and (len(route) - 1) / max(speed, 1e-9) < ROUTE_MIN_S):
            key = (target, path_len)
            if self._route_key is not None and self._route_key[0] == target and \
                    current in self.route_cells:
                key = self._route_key  # the agent is walking the route already drawn
        if key == self._route_key:
            return
        self._route_key = key
        if key is None:
            if self.route_shown:
                self.route.points = self._far_segment()
                self.route_shown = False
                self.traffic.add("route", 24, overhead=UPDATE_OVERHEAD)
            return
        pts = centres[np.asarray(route)].copy()
        pts[:, 2] += (Z_ROUTE - Z_PATH) * WORLD  # over the cells (0) or in the voxels
        seg = np.stack([pts[:-1], pts[1:]], axis=1)
        self.route_cells = set(route)
        self.route.points = seg
        self.route_shown = True
        self.traffic.add("route", seg.nbytes, messages=2, overhead=UPDATE_OVERHEAD)


class Markers:
    """The agent, start, target and route nodes of one grid, and what they show."""

    def __init__(self, scene, traffic: Traffic, marks: str = "/marks", path: str = "/path",
                 agent_rgb=AGENT_RGB, target_rgb=TARGET_RGB, route_rgb=ROUTE_RGB) -> None:
        """``marks``, ``path``: the frames the nodes go under (Compare's B on voxels has
        its own, beside A's cube), and the nodes' colours."""
        self.scene = scene
        self.traffic = traffic
        self.marks_root = marks
        self.agent_rgb = agent_rgb
        # Made with each grid (their size is a cell's): None until the first build().
        self.agent: AgentMarker | None = None
        self.start: PointCloudHandle | None = None
        self.p_r = TargetRoute(scene, traffic, f"{marks}/target", f"{path}/route", target_rgb,
                               route_rgb)
        self._marks: tuple | None = None  # (agent, start, target) drawn

    @property
    def target(self) -> LineSegmentsHandle | None:
        return self.p_r.target

    @property
    def route(self) -> LineSegmentsHandle | None:
        return self.p_r.route

    @property
    def route_cells(self) -> set:
        return self.p_r.route_cells

    def build(self, marker_size: float, cell: float, route_thickness: float) -> None:
        """The nodes for a new grid, sized to its cell (the same nodes, resized, while
        they are in the scene)."""
        m = marker_size
        sc = self.scene
        start_size = max(m * 0.8, 0.0084 * WORLD * 1.2)
        if self.agent is not None and self.agent.alive() and alive(self.start):
            assert self.start is not None
            self.agent.resize(m)
            self.start.point_size = start_size
            self.start.points = at(FAR)
        else:
            self.agent = add_agent_marker(sc, f"{self.marks_root}/agent", self.agent_rgb, m)
            self.start = sc.add_point_cloud(
                f"{self.marks_root}/start", at(FAR), START_RGB, point_size=start_size,
                point_shape="diamond", point_shading="flat", precision="float32")
        self.agent_shown = True
        self.p_r.build(cell, route_thickness)
        self._marks = None

    def hide_agent_marks(self, start: int,
                         centre: Callable[[int], tuple[float, ...]]) -> None:
        """A run of several agents (and every run on a map that changes with time) draws
        its own agents (``agents.AgentLayers``): the single agent, its target and route go;
        the start stays, in cell ``start``; ``update`` brings them back."""
        assert self.agent and self.start and self.target and self.route, \
            "build() comes first"
        if self.agent_shown:
            self.agent.points = at(FAR)
            self.agent_shown = False
            self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
        self.p_r.hide()
        self._place_start(start, centre)
        self._marks = None

    def _place_start(self, start: int, centre: Callable[[int], tuple[float, ...]]) -> None:
        assert self.start is not None, "build() comes first"
        sx, sy, *sz = centre(start)
        pos = at((sx, sy, Z_MARK * WORLD + (sz[0] if sz else 0.0)))
        if not np.array_equal(np.asarray(self.start.points), pos):
            self.start.points = pos
            self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)

    def update(self, snap, centre: Callable[[int], tuple[float, ...]], centres: np.ndarray,
               *, fast: bool, flicker: bool, finished: bool) -> None:
        """Move the marks to the snapshot's agent, start and target, and draw its route;
        ``fast``: playing above teaching speed, ``flicker``: at more than two steps a frame."""
        assert self.agent and self.start and self.target and self.route, "build() comes first"
        z = Z_MARK * WORLD
        # p is the target being walked to; between two targets it is the next one, which by
        # Algorithm 1 is min(A(V,G) - O): the first of the (ascending) frontier.  When
        # playing fast, at more than two steps a frame, it would only flicker next to the agent.
        target = snap.target
        if target is None and len(snap.frontier) and not finished:
            target = int(snap.frontier[0])
        if flicker:
            target = None
        marks = (snap.current, snap.start, target)
        old = self._marks or (None, None, -1)
        if marks != old:
            self._marks = marks
            if marks[0] != old[0] or not self.agent_shown:  # (after several agents)
                cx, cy, *cz = centre(snap.current)
                self.agent.points = at((cx, cy, z + 0.002 * WORLD + (cz[0] if cz else 0.0)))
                self.agent_shown = True
                self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
            if marks[1] != old[1]:
                self._place_start(snap.start, centre)
            if marks[2] != old[2]:
                self.p_r.set_target(target, centre, z)
        self.p_r.set_route(snap.route, snap.target, snap.current, len(snap.path), snap.speed,
                           centres, fast=fast)

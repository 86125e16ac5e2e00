"""The agent, the start and the target p: single nodes that only move (a pose update); and
the route R, one node whose points change when a new detour starts."""

from __future__ import annotations

from typing import TYPE_CHECKING
from collections.abc import Callable

import numpy as np

from .append import UPDATE_OVERHEAD, Traffic
from .geometry import WORLD, Z_MARK, Z_PATH, Z_ROUTE, square
from .palette import AGENT_RGB, ROUTE_RGB, START_RGB, TARGET_RGB

if TYPE_CHECKING:
    from viser import LineSegmentsHandle, PointCloudHandle

ROUTE_MIN_S = 0.25  # while playing fast, R is drawn only if walking it takes this long


class Markers:
    """The agent, start, target and route nodes of one grid, and what they show."""

    def __init__(self, scene, traffic: Traffic) -> None:
        self.scene = scene
        self.traffic = traffic
        # Made with each grid (their size is a cell's): None until the first build().
        self.agent: PointCloudHandle | None = None
        self.start: PointCloudHandle | None = None
        self.target: LineSegmentsHandle | None = None
        self.route: LineSegmentsHandle | None = None
        self.route_cells: set = set()  # the cells of the route R drawn
        self._marks: tuple | None = None  # (agent, start, target) drawn
        self._route_key: tuple | None = None  # (target, path length) R was drawn for

    def build(self, marker_size: float, cell: float, route_thickness: float) -> None:
        """The nodes for a new grid, sized to its cell."""
        m = marker_size
        sc = self.scene
        self.agent = sc.add_point_cloud(
            "/marks/agent", np.zeros((1, 3), np.float32), AGENT_RGB, point_size=m,
            point_shape="circle", point_shading="flat")
        self.start = sc.add_point_cloud(
            "/marks/start", np.zeros((1, 3), np.float32), START_RGB, point_size=m * 0.8,
            point_shape="diamond", point_shading="flat")
        half = max(0.5 * cell, WORLD / 160)
        self.target = sc.add_line_segments(
            "/marks/target", square(-half, -half, half, half, 0.0), TARGET_RGB,
            thickness=3.0, thickness_units="screen", visible=False)
        self.route = sc.add_line_segments(
            "/path/route", np.zeros((1, 2, 3), np.float32), ROUTE_RGB,
            thickness=route_thickness, thickness_units="screen", visible=False)
        self._route_key = None
        self._marks = None

    def hide_agent_marks(self) -> None:
        """A run of several agents draws its own agents (``agents.AgentLayers``): the single
        agent, its target and route go (the start stays); ``update`` brings them back."""
        assert self.agent and self.target and self.route, "build() comes first"
        for node in (self.agent, self.target, self.route):
            if node.visible:
                node.visible = False
                self.traffic.add("marks", 0, overhead=UPDATE_OVERHEAD)
        self._marks = None
        self._route_key = None

    def update(self, snap, centre: Callable[[int], tuple[float, float]], centres: np.ndarray,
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
            if not self.agent.visible:  # after a run of several agents
                self.agent.visible = True
            self._marks = marks
            if marks[0] != old[0]:
                cx, cy = centre(snap.current)
                self.agent.position = (cx, cy, z + 0.002 * WORLD)
                self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
            if marks[1] != old[1]:
                sx, sy = centre(snap.start)
                self.start.position = (sx, sy, z)
                self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
            if marks[2] != old[2]:
                if target is None:
                    self.target.visible = False
                else:
                    tx, ty = centre(target)
                    self.target.position = (tx, ty, z)
                    self.target.visible = True
                self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
        # The route R: drawn once per target when it is a real detour (more than one step)
        # that, played fast, stays on screen for a while (ROUTE_MIN_S at the playing speed).
        route = list(snap.route)
        key = None
        if len(route) > 2 and snap.target is not None and not (
                fast and (len(route) - 1) / max(snap.speed, 1e-9) < ROUTE_MIN_S):
            key = (snap.target, len(snap.path))
            if self._route_key is not None and self._route_key[0] == snap.target and \
                    snap.current in self.route_cells:
                key = self._route_key  # the agent is walking the route already drawn
        if key == self._route_key:
            return
        self._route_key = key
        if key is None:
            if self.route.visible:
                self.route.visible = False
                self.traffic.add("route", 0, overhead=UPDATE_OVERHEAD)
            return
        pts = centres[np.asarray(route)].copy()
        pts[:, 2] = (Z_ROUTE - Z_PATH) * WORLD
        seg = np.stack([pts[:-1], pts[1:]], axis=1)
        self.route_cells = set(route)
        self.route.points = seg
        self.route.visible = True
        self.traffic.add("route", seg.nbytes, messages=2, overhead=UPDATE_OVERHEAD)

"""Several agents (issue 11): each agent's path as its own append-only layer, and its marker,
in its own colour (``palette.AGENT_COLOURS``); run B's agents, in compare mode, all in B's
colour and thinner.  The faint tint of each agent's segment is in the cell texture
(``texture.cell_states``), so it costs no node of its own.

A path layer only ever gets the new segments (``path.sync_path``); a marker is one node that
only moves (a pose update), so a frame of K agents costs about K small messages."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np

from .append import UPDATE_OVERHEAD, AppendLayer
from .geometry import WORLD, Z_MARK
from .markers import AgentMarker, TargetRoute, add_agent_marker
from .path import sync_long_path, sync_path
from .path_image import PathImage

if TYPE_CHECKING:

    from .view import SceneView


class AgentLayers:
    """The path layers and markers of a run's agents, created as agents appear and taken
    away when the run has fewer (or is the classic single-agent run)."""

    def __init__(self, view: SceneView, path_prefix: str, mark_prefix: str) -> None:
        self.view = view
        self.scene = view.scene
        self.traffic = view.traffic
        self.path_prefix, self.mark_prefix = path_prefix, mark_prefix
        self.layers: list[AppendLayer] = []
        self.markers: list[AgentMarker] = []
        self.targets: list[TargetRoute] = []  # each agent's p and R (A's agents only)
        self.images: list[PathImage] = []  # each path's older part, where the view paints it
        self.drawn: list[np.ndarray] = []
        self.positions: list[tuple | None] = []
        self.marker_size = WORLD / 160
        self.thickness = 3.0
        self.cell = WORLD / 8
        self.key: tuple | None = None  # the lattice the centres were made for

    def build(self, marker_size: float, thickness: float, cell: float | None = None) -> None:
        """A new grid: every node goes (the next update makes those it needs)."""
        self.clear()
        self.marker_size, self.thickness = marker_size, thickness
        if cell is not None:
            self.cell = cell

    def clear(self) -> None:
        for layer in self.layers:
            layer.clear()
        for m in self.markers:
            m.remove()
            self.traffic.add("agents", 0, overhead=UPDATE_OVERHEAD)
        for tr in self.targets:
            tr.remove()
        for im in self.images:
            im.reset(1)
        self.layers, self.markers, self.drawn, self.positions = [], [], [], []
        self.targets = []
        self.images = []
        self.key = None

    def _grow(self, k: int, colours: list[tuple[int, int, int]], size: float,
              targets: bool, target_colour: tuple[int, int, int] | None = None) -> None:
        while len(self.layers) < k:
            i = len(self.layers)
            layer = AppendLayer(self.view, f"{self.path_prefix}/{i}", "segments", fanout=8,
                                final=64, fanout1=8)
            layer.style = dict(color=colours[i], thickness=self.thickness)
            self.layers.append(layer)
            self.markers.append(add_agent_marker(self.scene, f"{self.mark_prefix}/{i}",
                                                 colours[i], size))
            self.traffic.add("agents", 12)
            self.drawn.append(np.zeros(0, np.int32))
            self.positions.append(None)
            image = PathImage(self.view, f"{self.path_prefix}/image/{i}", colours[i])
            image.reset(self.view.side)
            self.images.append(image)
            if targets:  # under /marks and /path, so 3D lifts them with the single agent's
                tr = TargetRoute(self.scene, self.traffic, f"{self.mark_prefix}_target/{i}",
                                 f"{self.path_prefix}_route/{i}",
                                 target_colour or colours[i], target_colour or colours[i])
                tr.build(self.cell, max(2.0, self.thickness * 0.7))
                self.targets.append(tr)

    def update(self, agents, centres: np.ndarray, colours: list[tuple[int, int, int]], *,
               key: tuple | None, lines: bool, lift: float = 0.0, scale: float = 1.0,
               targets: bool = False, fast: bool = False, flicker: bool = False,
               speed: float = 1.0, long_paths: bool = False,
               target_colour: tuple[int, int, int] | None = None) -> None:
        """Draw ``agents`` (``Snapshot.agents``; empty: take every node away) over the
        cell ``centres``; ``lines``: whether paths are drawn at this size; ``lift`` raises
        the markers a little (run B's over A's), ``scale`` sizes them; ``targets``: each
        agent's p and R too (``markers.TargetRoute``, as the single agent's: ``fast`` and
        ``flicker`` as there, ``speed`` the playing speed); ``long_paths``: paint each
        path's older part into its image (``path_image.PathImage``); ``target_colour``:
        every agent's p and R in this one colour (run B's), not each in its agent's."""
        if not agents:
            if self.layers:
                self.clear()
            return
        if key != self.key or len(agents) < len(self.layers):
            self.clear()
            self.key = key
        if targets and len(self.targets) < len(self.layers):
            self.clear()  # drawn before without p and R
        self._grow(len(agents), colours, self.marker_size * scale, targets, target_colour)
        z = Z_MARK * WORLD + lift

        def centre(c: int) -> tuple[float, ...]:  # a voxel's has its z, the plane's is 0
            return tuple(float(v) for v in centres[c, :3])

        for i, a in enumerate(agents):
            if targets:
                tr = self.targets[i]
                tr.set_target(None if flicker else a.target, centre, z)
                tr.set_route(a.route, a.target, int(a.current), len(a.path), speed, centres,
                             fast=fast)
            if lines:
                path = np.asarray(a.path)
                # From 128 x 128 the older part of a path is painted into an image, as the
                # single agent's is, so a tab's frame does not grow with K long paths.
                sync = (sync_long_path(self.layers[i], self.images[i], centres, self.drawn[i],
                                       path) if long_paths else
                        sync_path(self.layers[i], centres, self.drawn[i], path))
                if sync is not None:
                    self.drawn[i] = path.copy()
            # (a voxel's centre has its z; in the plane z is 0)
            x, y, zc = (float(v) for v in centres[int(a.current), :3])
            pos = (x, y, z + zc)
            if pos != self.positions[i]:
                self.positions[i] = pos
                self.markers[i].points = np.asarray([pos], np.float32)  # props: cells.py
                self.traffic.add("agents", 12, overhead=UPDATE_OVERHEAD)
            # A stopped agent's marker stays where it stopped, as a square (its cell is
            # passable): it stays in its colour, so the map still says whose path it was.
            shape: Literal["square", "circle"] = "square" if a.status == "failed" else "circle"
            if self.markers[i].point_shape != shape:
                self.markers[i].point_shape = shape
                self.traffic.add("agents", 0, overhead=UPDATE_OVERHEAD)

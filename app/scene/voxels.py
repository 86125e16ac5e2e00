"""The 3D viewer's voxels (issue 13): batched instanced boxes, never one node per voxel.

Each kind of voxel is a ``BoxChunks``: its instances in a stable order, cut into chunks of
``CHUNK`` boxes, one batched mesh each; a frame re-sends only the chunks whose positions,
colours or scales changed (viser re-sends a whole array on every assignment), so a step
costs one chunk's colours, not the whole map.

- obstacles: every blocked (or detected) voxel in waypoint order, full-size boxes; detected
  ones dark (O), the others grey (blocked, not yet sensed; scale 0 when the ground truth is
  hidden).  X-ray makes them translucent.
- visited: small boxes in first-visit order (append-only while the run goes forward),
  shaded by visit count with the 2D heat palette, so the path line through them shows.
- free (off by default): tiny boxes on every free, unvisited voxel.
- a z-slice: one layer drawn as the 2D view draws its grid (the same cell-state texture) at
  that layer's height, with the boxes hidden.
"""

from __future__ import annotations

import math

import numpy as np

from .append import Traffic
from .geometry import WORLD, square
from .palette import (BLOCK_DETECTED_RGB, BLOCK_TRUTH_RGB, HEAT, PALETTE, VISIT0)
from .png import encode_indexed_png
from .texture import cell_states, image_index

CHUNK = 1024  # boxes per batched-mesh node
COMPARE_RIGHT = 1.25 * WORLD  # Compare's run B: its cube's left face, right of A's
XRAY_OPACITY = 0.18
OBSTACLE_SIZE = 0.94  # a box's side, in cells
VISITED_SIZE = 0.34
FREE_SIZE = 0.16
FREE_RGB = (0xC8, 0xCC, 0xD4)

_CUBE_V = np.array([[x, y, z] for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)],
                   np.float32)
_CUBE_F = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                    [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]],
                   np.uint32)


def voxel_camera_pose(wide: bool = False) -> dict:
    """An oblique view of the whole cube from the front right, +z up; ``wide``: of two
    cubes side by side (Compare's run B right of A's, ``right`` apart), from the front."""
    c = WORLD / 2
    if wide:
        mid = (WORLD + COMPARE_RIGHT) / 2
        return dict(position=(mid + 0.55 * WORLD, c - 3.1 * WORLD, c + 2.1 * WORLD),
                    look_at=(mid + 0.12 * WORLD, c, 0.30 * WORLD), up=(0.0, 0.0, 1.0),
                    fov=math.radians(40))
    return dict(position=(c + 1.25 * WORLD, c - 1.55 * WORLD, c + 1.35 * WORLD),
                look_at=(c, c, 0.42 * WORLD), up=(0.0, 0.0, 1.0), fov=math.radians(40))


def first_visit_order(path: np.ndarray) -> np.ndarray:
    """The voxels of ``path`` in the order they were first entered."""
    path = np.asarray(path, np.int64)
    if not len(path):
        return np.zeros(0, np.int64)
    _, first = np.unique(path, return_index=True)
    return path[np.sort(first)]


class BoxChunks:
    """Boxes of one kind in a stable order, one batched mesh per ``CHUNK`` of them."""

    def __init__(self, scene, traffic: Traffic, name: str, size: float) -> None:
        self.scene = scene
        self.traffic = traffic
        self.name = name
        self.verts = _CUBE_V * np.float32(size)
        self.nodes: list = []
        self._drawn: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.visible = True
        self.opacity: float | None = None
        self.count = 0

    def clear(self) -> None:
        for h in self.nodes:
            h.remove()
        self.nodes, self._drawn, self.count = [], [], 0

    def sync(self, pos: np.ndarray, cols: np.ndarray, scales: np.ndarray) -> None:
        """Make the boxes ``pos`` (m, 3), ``cols`` (m, 3) uint8, ``scales`` (m,) (0 hides
        one), re-sending only what changed chunk by chunk.

        Every chunk holds ``CHUNK`` instances, the last one's spare ones at scale 0: a chunk
        that grows by a box (a visited voxel a step) updates its node's arrays instead of
        making a new node, which cost 2 ms of server time (viser's type checks of a new
        node's props) on two steps in three at iteration 5."""
        m = len(pos)
        self.count = m
        n_chunks = (m + CHUNK - 1) // CHUNK
        spare = n_chunks * CHUNK - m
        if spare:
            pos = np.concatenate([pos, np.zeros((spare, 3), pos.dtype)])
            cols = np.concatenate([cols, np.zeros((spare, 3), np.uint8)])
            scales = np.concatenate([scales, np.zeros(spare, np.float32)])
        for i in range(n_chunks):
            sl = slice(i * CHUNK, (i + 1) * CHUNK)
            p, c, s = pos[sl], cols[sl], scales[sl]
            if i < len(self.nodes) and len(self._drawn[i][0]) == len(p):
                h = self.nodes[i]
                dp, dc, ds = self._drawn[i]
                if not np.array_equal(dp, p):
                    h.batched_positions = p
                    self.traffic.add("voxels", p.nbytes)
                if not np.array_equal(dc, c):
                    h.batched_colors = c
                    self.traffic.add("voxels", c.nbytes)
                if not np.array_equal(ds, s):
                    h.batched_scales = s
                    self.traffic.add("voxels", s.nbytes)
                self._drawn[i] = (p.copy(), c.copy(), s.copy())
                continue
            if i < len(self.nodes):
                self.nodes[i].remove()
            h = self.scene.add_batched_meshes_simple(
                f"{self.name}/{i}", self.verts, _CUBE_F,
                batched_wxyzs=np.tile(np.array([1, 0, 0, 0], np.float32), (len(p), 1)),
                batched_positions=p, batched_scales=s, batched_colors=c, flat_shading=True,
                cast_shadow=False, receive_shadow=False, lod="off", opacity=self.opacity,
                visible=self.visible)
            self.traffic.add("voxels", p.nbytes + c.nbytes + s.nbytes + 16 * len(p))
            if i < len(self.nodes):
                self.nodes[i], self._drawn[i] = h, (p.copy(), c.copy(), s.copy())
            else:
                self.nodes.append(h)
                self._drawn.append((p.copy(), c.copy(), s.copy()))
        for h in self.nodes[n_chunks:]:
            h.remove()
        del self.nodes[n_chunks:], self._drawn[n_chunks:]

    def set_visible(self, on: bool) -> None:
        if on != self.visible:
            self.visible = on
            for h in self.nodes:
                h.visible = on

    def set_opacity(self, opacity: float | None) -> None:
        if opacity != self.opacity:
            self.opacity = opacity
            for h in self.nodes:
                h.opacity = opacity


class VoxelLayers:
    """The voxel map's nodes: obstacles, visited, free, the cube's outline and the slice."""

    def __init__(self, scene, traffic: Traffic, root: str = "/voxels") -> None:
        """``root``: the frame the nodes go under (Compare's run B has its own cube)."""
        self.scene = scene
        self.traffic = traffic
        self.root = root
        self.obstacles = BoxChunks(scene, traffic, f"{root}/obstacles", OBSTACLE_SIZE)
        self.visited = BoxChunks(scene, traffic, f"{root}/visited", VISITED_SIZE)
        self.free = BoxChunks(scene, traffic, f"{root}/free", FREE_SIZE)
        self.cage = None
        self.slice_node = None
        self.side = 0
        self.cell = WORLD
        self.centres = np.zeros((0, 3), np.float32)
        self.grid: np.ndarray | None = None  # [z, y, x] -> waypoint
        self._order = np.zeros(0, np.int64)  # visited voxels in first-visit order
        self._seen = np.zeros(0, bool)
        self._path_len = 0
        self._path_last = -1
        self._slice_key: tuple | None = None
        self.solid = np.zeros((0, 0, 0), bool)  # [z, y, x] the obstacle boxes shown
        self.slice_png = b""

    def build(self, snap, centres: np.ndarray, cell: float) -> None:
        """The nodes of a new voxel grid."""
        self.remove()
        self.side = int(snap.side)
        self.cell = cell
        self.centres = centres
        self.grid = np.asarray(snap.voxel_grid)
        n = len(centres)
        self._order = np.zeros(0, np.int64)
        self._seen = np.zeros(n, bool)
        self._path_len, self._path_last = 0, -1
        for layer, size in ((self.obstacles, OBSTACLE_SIZE), (self.visited, VISITED_SIZE),
                            (self.free, FREE_SIZE)):
            layer.verts = _CUBE_V * np.float32(size * cell)
        w = WORLD
        edges = np.concatenate([square(0, 0, w, w, 0.0), square(0, 0, w, w, w),
                                np.array([[(x, y, 0.0), (x, y, w)] for x in (0, w)
                                          for y in (0, w)], np.float32)]).astype(np.float32)
        self.cage = self.scene.add_line_segments(f"{self.root}/cage", edges, (0x55, 0x55, 0x5C),
                                                 thickness=1.5, thickness_units="screen")
        self.slice_node = self.scene.add_image(
            f"{self.root}/slice", np.zeros((2, 2, 3), np.uint8), WORLD, WORLD, format="png",
            position=(WORLD / 2, WORLD / 2, 0.0), cast_shadow=False, receive_shadow=False,
            visible=False)
        self._slice_key = None

    def remove(self) -> None:
        for layer in (self.obstacles, self.visited, self.free):
            layer.clear()
        for h in (self.cage, self.slice_node):
            if h is not None:
                h.remove()
        self.cage = self.slice_node = None

    def _visited_order(self, path: np.ndarray) -> np.ndarray:
        """First-visit order, kept incrementally while the path only grows."""
        p = len(path)
        grows = p >= self._path_len and self._path_len > 0 and \
            int(path[self._path_len - 1]) == self._path_last
        if not grows:
            self._order = first_visit_order(path)
            self._seen[:] = False
            self._seen[self._order] = True
        elif p > self._path_len:
            new = np.asarray(path[self._path_len:], np.int64)
            fresh = first_visit_order(new)
            fresh = fresh[~self._seen[fresh]]
            self._seen[fresh] = True
            self._order = np.concatenate([self._order, fresh])
        self._path_len = p
        self._path_last = int(path[-1]) if p else -1
        return self._order

    def update(self, snap, *, show_truth: bool, show_free: bool, xray: bool,
               slice_z: int | None) -> None:
        cen = self.centres
        blocked = np.asarray(snap.blocked, bool)
        det = np.asarray(snap.detected, bool)
        vc = np.asarray(snap.visit_count)
        sliced = slice_z is not None and 0 <= slice_z < self.side
        for layer in (self.obstacles, self.visited, self.free):
            layer.set_visible(not sliced)
        self.obstacles.set_opacity(XRAY_OPACITY if xray else None)
        # Obstacles: a stable order (waypoints), so a detection re-sends one chunk's colours.
        ob = np.flatnonzero(blocked | det)
        shown = det[ob] | show_truth
        cols = np.where(det[ob, None], np.array(BLOCK_DETECTED_RGB, np.uint8),
                        np.array(BLOCK_TRUTH_RGB, np.uint8)).astype(np.uint8)
        self.obstacles.sync(cen[ob], cols, shown.astype(np.float32))
        solid = np.zeros(len(cen), bool)
        solid[ob[shown]] = True
        assert self.grid is not None
        self.solid = solid[self.grid]
        # Visited: small boxes shaded by visit count (the 2D heat palette).
        order = self._visited_order(np.asarray(snap.path))
        heat = (VISIT0 - 1 + np.minimum(vc[order], HEAT)).astype(np.int64)
        self.visited.sync(cen[order], PALETTE[np.maximum(heat, VISIT0)],
                          np.ones(len(order), np.float32))
        if show_free:
            free = (~blocked) & (vc == 0)
            self.free.sync(cen, np.broadcast_to(np.array(FREE_RGB, np.uint8), cen.shape),
                           free.astype(np.float32))
        elif self.free.count:
            self.free.clear()
        self._update_slice(snap, show_truth, slice_z if sliced else None)

    def _update_slice(self, snap, show_truth: bool, z: int | None) -> None:
        node = self.slice_node
        assert node is not None
        if z is None:
            if node.visible:
                node.visible = False
            self._slice_key = None
            return
        key = (snap.version, show_truth, z)
        if key != self._slice_key:
            self._slice_key = key
            assert self.grid is not None
            img = image_index(cell_states(snap, show_truth), self.grid[z], self.side, None)
            png = encode_indexed_png(img, PALETTE, level=6)
            node._data = png  # the props field viser's own image setter writes
            node.position = (WORLD / 2, WORLD / 2, (z + 0.5) * self.cell)
            self.slice_png = png
            self.traffic.add("slice", len(png))
        if not node.visible:
            node.visible = True

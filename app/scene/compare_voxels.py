"""Compare on voxels (issue 26): run B drawn as a second cube right of A's, in 3D, with the
voxels A's cube shows (obstacles, O, visited voxels shaded by visits, a z-slice), its own
path, agent, target p and route R in B's colours, its agents when it has several, and a
title over each cube with its run's numbers (``compare_grid.run_title``: step, moves,
revisits, coverage).

Everything of B's lies under the frame ``/compare_vox`` at (``COMPARE_RIGHT``, 0, 0), in the
same local coordinates as A's cube ([0, WORLD] cubed), and is drawn in the frame A's cube
is, so the two cubes always show the same step of the shared clock.  The camera frames both
(``voxels.voxel_camera_pose(wide=True)``).  B's waypoints are its own curve's: a B on
another 3D curve numbers the same voxels otherwise.  Compare layout "overlay" draws B's
path, agents, p and R over A's cube instead, a fifth of a voxel aside, and no cube of B's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.grid import index_grid

from .agents import AgentLayers
from .append import AppendLayer
from .compare_grid import run_title
from .geometry import WORLD, Z_MARK
from .markers import Markers
from .palette import COMPARE_RGB, ROUTE_B_RGB, TARGET_B_RGB, compare_agent_colours
from .path import COMPARE_OFFSET, sync_path
from .voxels import COMPARE_RIGHT, VoxelLayers

if TYPE_CHECKING:
    from .view import SceneView

ROOT = "/compare_vox"
TITLE_Z = 1.04 * WORLD  # the titles stand over each cube's back top edge


class _RunB:
    """Run B's ``CompareSnapshot`` read as the voxel layers and the markers read A's
    snapshot: with the frame's version, A's speed and B's [z, y, x] -> waypoint grid."""

    def __init__(self, cmp, version: int, speed: float, grid: np.ndarray) -> None:
        self._cmp = cmp
        self.version = version
        self.speed = speed
        self.voxel_grid = grid

    def __getattr__(self, name: str) -> Any:
        return getattr(self._cmp, name)


class CompareVoxels:
    """Run B's cube beside A's, and both runs' titles; hidden while compare is off."""

    def __init__(self, view: SceneView) -> None:
        self.view = view
        sc = view.scene
        self.scene = sc
        self.traffic = view.traffic
        self.root = sc.add_frame(ROOT, show_axes=False, position=(COMPARE_RIGHT, 0.0, 0.0),
                                 visible=False)
        # As A's marks: placed Z_MARK over a point, their frame takes it back to the voxel.
        self.marks_frame = sc.add_frame(f"{ROOT}/marks", show_axes=False,
                                        position=(0.0, 0.0, -Z_MARK * WORLD))
        self.path_frame = sc.add_frame(f"{ROOT}/path", show_axes=False)
        self.voxels = VoxelLayers(sc, view.traffic, root=f"{ROOT}/voxels")
        self.path = AppendLayer(view, f"{ROOT}/path/seg", "segments", fanout=8, fanout1=4)
        self.markers = Markers(sc, view.traffic, marks=f"{ROOT}/marks", path=f"{ROOT}/path",
                               agent_rgb=COMPARE_RGB, target_rgb=TARGET_B_RGB,
                               route_rgb=ROUTE_B_RGB)
        self.team = AgentLayers(view, f"{ROOT}/path/agents", f"{ROOT}/marks/agents")
        self.title_a = sc.add_label("/compare_vox_title_a", "", position=(0.0, WORLD, TITLE_Z),
                                    anchor="bottom-left", font_screen_scale=0.9, visible=False)
        self.numbers_a = sc.add_label("/compare_vox_numbers_a", "", position=(0.0, 0.0, 0.0),
                                      anchor="top-left", font_screen_scale=0.9, visible=False)
        self.title_b = sc.add_label(f"{ROOT}/title", "", position=(0.0, WORLD, TITLE_Z),
                                    anchor="bottom-left", font_screen_scale=0.9)
        self.numbers_b = sc.add_label(f"{ROOT}/numbers", "", position=(0.0, 0.0, 0.0),
                                      anchor="top-left", font_screen_scale=0.9)
        self.shown = False
        self.overlay = False  # B drawn over A's cube (Compare layout "overlay")
        self.key: tuple | None = None  # (A's grid key, B's lattice, overlay) drawn
        self.centres = np.zeros((0, 3), np.float32)  # B's voxel centres, in the cube
        self.grid = np.zeros((0, 0, 0), np.int64)  # B's [z, y, x] -> waypoint
        self._drawn = np.zeros(0, np.int32)
        self.titles: tuple[tuple[str, str], ...] = ()

    def hide(self) -> None:
        if not self.shown and self.key is None:
            return
        self.shown = False
        self.root.visible = False
        self.title_a.visible = self.numbers_a.visible = False
        self.voxels.remove()
        self.path.clear()
        self.team.clear()
        self.key = None
        self._drawn = np.zeros(0, np.int32)
        self.titles = ()

    def _build(self, cmp, key: tuple) -> None:
        self.key = key
        side = int(cmp.side)
        c = WORLD / side
        self.grid = index_grid(np.asarray(cmp.cells))
        self.centres = ((np.asarray(cmp.cells, np.float32) + 0.5) * c).astype(np.float32)
        a = self.view.path.style
        self.path.clear()
        self.path.style = dict(color=COMPARE_RGB, thickness=float(a.get("thickness", 3.0)))
        self._drawn = np.zeros(0, np.int32)
        m = max(0.5 * c, WORLD / 160)
        self.markers.build(0.85 * m, c, max(2.0, self.path.style["thickness"] * 0.7))
        self.team.clear()
        self.team.build(0.85 * m, max(1.5, 0.5 * self.path.style["thickness"]), c)
        self.voxels.build(_RunB(cmp, 0, 1.0, self.grid), self.centres, c)
        self.titles = ()

    @property
    def wide(self) -> bool:
        """Whether two cubes are drawn side by side (the camera frames both)."""
        return self.shown and not self.overlay

    def update(self, snap, grid_key, *, show_truth: bool, show_free: bool, xray: bool,
               slice_z: int | None, text: bool = True, overlay: bool = False) -> None:
        """Draw run B (``snap.compare``, None: take B's cube away) at the step A's cube is
        drawn at; ``text``: bring the titles up to date (as ``CompareGrid.update``);
        ``overlay`` (Compare layout "overlay"): no cube of B's, its path, agents, p and R
        over A's cube, a fifth of a voxel aside on every axis (``path.COMPARE_OFFSET``), so
        that where both runs fly the same step both lines show."""
        cmp = snap.compare
        if cmp is None:
            self.hide()
            return
        key = (grid_key, cmp.curve, cmp.iteration, cmp.side, overlay)
        if key != self.key:
            self._build(cmp, key)
            self.overlay = overlay
            if overlay:  # B's cells are A's: only its thinner path and its marks
                self.voxels.remove()
                self.path.style["thickness"] = max(1.5, 0.5 * self.path.style["thickness"])
                o = COMPARE_OFFSET * WORLD / int(cmp.side)
                self.root.position = (o, o, o)
            else:
                self.root.position = (COMPARE_RIGHT, 0.0, 0.0)
            self.shown = False
        if not self.shown:
            self.shown = True
            self.root.visible = True
            self.title_a.visible = self.numbers_a.visible = not overlay
        b = _RunB(cmp, snap.version, float(snap.speed), self.grid)
        cen = self.centres
        if cmp.agents:  # B on the shared clock: each agent's path, marker, p and R
            if len(self._drawn):
                self.path.clear()
                self._drawn = np.zeros(0, np.int32)
            self.team.update(cmp.agents, cen, compare_agent_colours(len(cmp.agents)),
                             key=self.key, lines=True, targets=True,
                             target_colour=TARGET_B_RGB)  # B's p and R, as in 2D
            self.markers.hide_agent_marks(cmp.start, self._centre)
        else:
            self.team.update((), cen, [COMPARE_RGB], key=None, lines=False)
            path = np.asarray(cmp.path)
            if sync_path(self.path, cen, self._drawn, path) is not None:
                self._drawn = path.copy()
            finished = bool(cmp.finished) and cmp.t >= cmp.total
            self.markers.update(b, self._centre, cen, fast=False, flicker=False,
                                finished=finished)
        if overlay:
            return
        self.voxels.update(b, show_truth=show_truth, show_free=show_free, xray=xray,
                           slice_z=slice_z)
        if not text and self.titles:
            return
        titles = (run_title("A", snap.curve, snap.strategy, snap.t, snap.total, snap.metrics,
                            snap.finished),
                  run_title("B", cmp.curve, cmp.strategy, cmp.t, cmp.total, cmp.metrics,
                            cmp.finished))
        if titles != self.titles:
            self.titles = titles
            (self.title_a.text, self.numbers_a.text), (self.title_b.text,
                                                         self.numbers_b.text) = titles
            self.traffic.add("compare_titles", sum(len(s) for pair in titles for s in pair))

    def _centre(self, v: int) -> tuple[float, ...]:
        x, y, z = self.centres[v]
        return float(x), float(y), float(z)

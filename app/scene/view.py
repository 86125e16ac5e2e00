"""The scene: draws a controller Snapshot with viser.

The grid always spans ``[0, WORLD] x [0, WORLD]`` on the z = 0 plane, x right, y up, whatever
its side, so the camera and the line widths do not depend on the iteration.  What goes over the
wire is kept proportional to what changed (viser re-sends a whole array on every assignment):

- Cell states (free, blocked-not-yet-detected, detected O, frontier, visited with a revisit heat
  shade) are a base texture (one indexed-colour PNG, shown only once every tab has decoded
  it) under an overlay of square points for the cells that changed since (``cells.py``), so
  every frame a tab shows is one state of the run: V, O, the frontier, p, R, the path and
  the agent all change as props of one React commit in the browser, never as a pose (which
  the client applies a frame earlier) or a texture (which it decodes frames later).
- The modified path and the detections are append-only layers (``append.AppendLayer``): a frame
  overwrites one of a few reusable slot nodes with only its new segments, and full sets of
  slots are merged into final nodes, so a segment is sent about twice and a run never re-sends
  the whole path.  Scrubbing back re-sends only the node it cuts; a new grid starts afresh.
  Beyond 256 x 256 a cell is under 2 px, and the visited cells show the path instead of lines.
  From 64 x 64 only the path's recent tail (up to ``PATH_LIVE_MAX`` segments) is lines; the
  older part is carried by the visit shading (path_image.py), so a tab's frame does not grow
  with it.
- The agent, the start and the target p are single nodes that only move (a pose update); the
  route R is one node whose points change when a new detour starts (``markers.Markers``).
- The original curve is drawn faint where it can be seen (iteration <= 7), with the waypoint
  numbers as labels at iteration <= 4 (in 3D too, lifted over the blocks).
- Compare mode (``snap.compare``): side by side (the default), run B is a second grid to
  the right of A's with its own cells, curve, numbers and title (``compare_grid``), and the
  camera frames both; as an overlay, B's path and agent lie over A's grid a fifth of a cell
  aside and the cells are A's.  B's path is a second append-only layer in its own colour
  and B's agent a smaller marker (``path.ComparePath``).
- The sensing disc (optional): a circle of the sensing radius s around the agent, one
  line-segment node that only moves with the agent (its points change with the radius).  The
  radius is given as a share of the region's side (s / L), since the region is the grid.
- 3D view: obstacles are extruded boxes (one batched mesh, up to ``MAX_BLOCKS``), the path and
  the agent are lifted above the grid.

``SceneView`` is drawn from one thread (the viewer's loop); GUI callbacks only flip flags
through the locked setters and ask for a redraw.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.grid import index_grid

from ..session.trajectory import TrajectoryOverlay

if TYPE_CHECKING:
    from viser import LineSegmentsHandle

from .agents import AgentLayers
from .append import AppendLayer, Traffic
from .blocks import Blocks3D
from .compare_grid import COMPARE_LAYOUTS, OFFSET, SIDE_BY_SIDE, CompareGrid
from .compare_voxels import CompareVoxels
from .curve import CURVE_MAX_ITERATION, draw_curve, draw_numbers, is_number, lift_labels
from .geometry import (WORLD, Z_CURVE, Z_MARK, Z_PATH, Z_ROUTE, camera_pose_for, project,
                       square)
from .follow import CameraFollow, view_centre, zoomed_pose
from .legend import entries as legend_entries
from .scene_legend import X as LEGEND_X
from .scene_legend import LEGEND_AUTO, LEGEND_MODES, LEGEND_OFF, LEGEND_ON, SceneLegend, framing
from .scene_legend import legend_scale
from .handover import HandoverMarks
from .markers import Markers
from .movers import MoverLayer
from .contrast import HIGH_CONTRAST, PRESENTATION_SCALE
from .palette import (AGENT_COLOURS, DETECTED, PALETTE, PATH_RGB, REGION_RGB,
                      TARGET_B_RGB, compare_agent_colours)
from .path import PATH_LINES_MAX_SIDE, ComparePath, sync_long_path, sync_path
from .path_image import PATH_IMAGE_MIN_SIDE, PATH_LIVE_MAX, PathImage
from .sensing import SensingDisc
from .raycast import first_solid, plane_cell
from .cells import CellLayer
from .rectpick import cells_covered
from .texture import cell_states, image_index
from .trajectory import TrajectoryLayer
from .voxels import VoxelLayers, voxel_camera_pose

# Up to TEACHING_SPEED steps/s p and R are drawn in every frame; above it, at more than two
# steps a frame, p would only flicker next to the agent and a short R is left out.
TEACHING_SPEED = 100.0
DETECT_BATCH_S = 0.5  # while playing fast, new detections are sent at most this often
LEGEND_S = 0.5  # while playing, the legend in the scene looks at what is drawn this often
CAMERA_NEAR = 0.1
# The flat 2D view's near plane: past the 1-unit distance at which viser's client keeps its
# background-image quad in front of the camera, so that the quad (drawn over the whole
# canvas in every frame, and discarded pixel by pixel when no background is set) is
# clipped whole; about 14 % of a frame in software GL (docs/performance.md).  The closest
# 2D view (zoom 32) is 1.4 units above the grid.
CAMERA_NEAR_FLAT = 1.2
# The 2D camera shows 1.12 WORLD of height: 12 px of an 800 px canvas is 0.0168 WORLD.
MARKER_MIN = 0.0084 * WORLD * 1.2  # a marker's point_size floor (2x wide), with a margin
Z_MARK_WORLD = Z_MARK * WORLD


def _mode(snap) -> str:
    return snap.mode.value


def _playing(snap) -> bool:
    return _mode(snap) == "running"


def _fast(snap) -> bool:
    """Playing above teaching speed: only then may the image, the detections, p and R
    trail the agent."""
    return _playing(snap) and float(snap.speed) > TEACHING_SPEED


class SceneView:
    """Draws Snapshots into ``server.scene`` (shared by every tab)."""

    def __init__(self, server, *, show_truth: bool = True, show_curve: bool = True,
                 mode_3d: bool = False) -> None:
        self.server = server
        self.scene = server.scene
        self.lock = threading.RLock()
        self.clock = time.perf_counter  # what "now" is for the throttles (a benchmark's clock)
        self.traffic = Traffic()
        self.show_truth = show_truth
        self.show_curve = show_curve
        self.mode_3d = mode_3d
        self.last_frame_seconds = 0.0
        self.last_build_seconds = 0.0
        self._snap: Any = None  # the last Snapshot drawn
        self._dirty_style = True
        self._grid_key: tuple | None = None
        self._side = 0
        self._cell = WORLD
        # Empty until the first draw builds the grid (draw builds it before anything reads it).
        self._order = np.zeros(0, np.int64)
        self._centres = np.zeros((0, 3), np.float32)  # (n, 3) float32 cell centres at z = 0
        # (n,) a mosaic cell's side in finest cells, None on a lattice
        self._block: np.ndarray | None = None
        self.region_lines: LineSegmentsHandle | None = None  # a mosaic's region borders
        self.handovers = HandoverMarks(self.scene, self.traffic)  # crossing "handover"
        self._curve_nodes: list = []
        self._numbers: tuple | None = None  # (grid, cell, px, mosaic, scale, as labels)
        self._drawn_path = np.zeros(0, np.int32)
        self._drawn_detected: np.ndarray | None = None
        self._det_time = 0.0
        self._image_key: tuple | None = None  # (snapshot version, truth shown) drawn
        self._run_path_bytes = 0
        self.blocks3d = Blocks3D(self.scene, self.traffic)
        self.disc = SensingDisc(self.scene, self.traffic)
        self.markers = Markers(self.scene, self.traffic)
        # A 3D curve's voxels (issue 13): drawn instead of the 2D grid while the snapshot's
        # curve is 3D; the z-slice (None: every layer), x-ray and free voxels are view state.
        self.voxels = VoxelLayers(self.scene, self.traffic)
        self.voxel_mode = False
        self.slice_z: int | None = None
        self.xray = True  # the voxel view opens with the obstacles translucent (issue 22)
        self.show_free = False
        self.compare_layout = SIDE_BY_SIDE  # or "overlay" (issue 22 §4)
        self._wide = False  # the cameras frame two grids (compare side by side)
        # Presentation mode (issue 22): larger markers, path and numbers, and the cells in
        # high contrast; ``cell_palette`` is what the cells are drawn in.
        self.presentation = False
        self.cell_palette = PALETTE
        self.camera_follow = CameraFollow()  # the 2D camera's zoom and follow (issue 22 §5)
        self._build_static()
        # The legend beside the grid (issue 22 §2): by default (LEGEND_AUTO) drawn while a
        # tab's window is shorter than the panel's legend reaches (``panel_legend_px``, the
        # panel's estimate; None: no panel); while playing it is looked at every LEGEND_S.
        self.scene_legend = SceneLegend(self.scene)
        self.legend_mode = LEGEND_AUTO
        self.panel_legend_px: float | None = None
        self.panel_transport_px: float | None = None  # the panel's Timeline's bottom
        # called when the scene's legend comes or goes (the viewer redraws, so that the
        # panel leaves its own legend out, or shows it again, in the same frame)
        self.on_legend_change = lambda: None
        # whether some tab has folded its panel away (the viewer's FrameSync: the page says
        # so in each frame's answer), so the panel's legend is out of its view
        self.panel_folded: Callable[[], bool] = lambda: False
        self._legend_time = -1e9
        # Each tab's canvas (aspect, height) its camera was last framed for: a canvas that
        # changes (the panel docked after the first frame, a resized window) is framed
        # again where the framing depends on it (Compare's two grids, the legend).
        self._framed: dict[int, tuple] = {}
        self._watched: set[int] = set()
        self.trajectory = TrajectoryLayer(self, TrajectoryOverlay())  # issue 14

    # ---- static nodes
    def _build_static(self) -> None:
        sc = self.scene
        sc.configure_default_lights(enabled=True, cast_shadow=False)  # shadows cost frames
        # No HDR environment: it washes the block tops out (and costs ~100 KB per client).
        sc.configure_environment_map(hdri=None)
        sc.add_light_ambient("/ambient", intensity=0.6)
        self._frame_path = sc.add_frame("/path", show_axes=False)
        self._frame_marks = sc.add_frame("/marks", show_axes=False)
        # The waypoint numbers, lifted over the blocks in 3D.
        self._frame_labels = sc.add_frame("/curve/labels", show_axes=False)
        self.cell_layer = CellLayer(sc, self.traffic)
        self.cells = self.cell_layer.root  # the /cells frame: bases, overlay, grid lines
        # Few slots: every node is a draw call, and software GL pays about a millisecond
        # for each (docs/performance.md); an item is then sent about three times, not two.
        self.path = AppendLayer(self, "/path/seg", "segments", fanout=8, fanout1=4)
        self.path_image = PathImage(self, "/path/image")
        self.compare = ComparePath(self)
        self.compare_grid = CompareGrid(sc, self.traffic)  # run B's own grid, side by side
        self.compare_vox = CompareVoxels(self)  # run B's own cube, on voxels (issue 26)
        # Several agents (issue 11): A's in their colours, B's (compare) in B's colour.
        self.team = AgentLayers(self, "/path/agents", "/marks/agents")
        self.team_b = AgentLayers(self, "/path/agents_b", "/marks/agents_b")
        self.det = AppendLayer(self, "/marks/det", "points", fanout=8, fanout1=4)
        self.dynamic = MoverLayer(self)  # issue 12: spans blocked now, movers, their trails
        self.border = sc.add_line_segments(
            "/border", square(0, 0, WORLD, WORLD, 0.0), (0x55, 0x55, 0x5C),
            thickness=1.5, thickness_units="screen")

    # ---- the markers' and run B's nodes (their components own them)
    @property
    def agent(self):
        return self.markers.agent

    @property
    def target(self):
        return self.markers.target

    @property
    def route(self):
        return self.markers.route

    @property
    def path_b(self) -> AppendLayer:
        """Run B's path layer."""
        return self.compare.path

    @property
    def agent_b(self):
        return self.compare.agent

    # ---- public knobs (GUI callbacks call these; the loop redraws)
    def set_show_truth(self, on: bool) -> None:
        with self.lock:
            self.show_truth = bool(on)
            self._image_key = None
            self.blocks3d.invalidate()

    def set_show_curve(self, on: bool) -> None:
        with self.lock:
            self.show_curve = bool(on)
            self._dirty_style = True

    def set_3d(self, on: bool) -> None:
        with self.lock:
            self.mode_3d = bool(on)
            self._dirty_style = True
            self.blocks3d.invalidate()

    def set_slice(self, z: int | None) -> None:
        """Show only layer z of a 3D map, in the 2D style (None: every layer)."""
        with self.lock:
            self.slice_z = None if z is None else int(z)

    def set_xray(self, on: bool) -> None:
        """Obstacle boxes translucent, so the path and the visited voxels behind show."""
        with self.lock:
            self.xray = bool(on)

    def set_show_free(self, on: bool) -> None:
        with self.lock:
            self.show_free = bool(on)

    def set_compare_layout(self, layout: str) -> None:
        """Compare's run B "side by side" (its own grid beside A's) or "overlay" (over
        A's grid)."""
        if layout not in COMPARE_LAYOUTS:
            from ..session.inputs import UserError

            raise UserError(f"compare layout: {layout!r} is not one of "
                            f"{', '.join(COMPARE_LAYOUTS)}")
        with self.lock:
            self.compare_layout = layout

    def side_by_side(self, snap=None) -> bool:
        """Whether run B is drawn as its own grid (compare on, side by side, a 2D map)."""
        snap = self._snap if snap is None else snap
        return (snap is not None and snap.compare is not None and not self.voxel_mode
                and getattr(snap, "dim", 2) != 3 and self.compare_layout == SIDE_BY_SIDE)
    def set_zoom(self, zoom: int) -> None:
        """Show 1/zoom of the grid's side (1: the whole grid), in every tab now."""
        with self.lock:
            self.camera_follow.zoom = int(zoom)
            self.camera_follow.sent = None
            self._point_cameras()
            self._resize_marks()

    def set_scene_legend(self, on: bool) -> None:
        """The legend drawn in the scene beside the grid always (True) or never."""
        self.set_legend_mode(LEGEND_ON if on else LEGEND_OFF)

    def set_legend_mode(self, mode: str) -> None:
        """"auto" (drawn while a tab's window is too short for the panel's legend), "on"
        or "off"."""
        if mode not in LEGEND_MODES:
            from ..session.inputs import UserError

            raise UserError(f"legend in the scene: {mode!r} is not one of "
                            f"{', '.join(LEGEND_MODES)}")
        with self.lock:
            self.legend_mode = mode
            self._refresh_legend()

    def set_panel_legend_bottom(self, px: float | None,
                                transport_px: float | None = None) -> None:
        """Where the panel's legend ends on the page (CSS px from the top; None: no
        panel), and its transport (the Timeline, below it; None: not known), as the panel
        works them out with its legend shown (``app.gui.panel_fit``)."""
        with self.lock:
            if (px, transport_px) == (self.panel_legend_px, self.panel_transport_px):
                return
            self.panel_legend_px = px
            self.panel_transport_px = transport_px
            self._refresh_legend()

    def legend_wanted(self) -> bool:
        """Whether the legend is drawn in the scene now: a 2D view, and "on", or "auto"
        while some tab's window is shorter than the panel's legend, or its transport below
        the legend, reaches (the panel then leaves its legend out), or while some tab has
        folded its panel away (``panel_folded``)."""
        if self.mode_3d or self.voxel_mode or self.legend_mode == LEGEND_OFF:
            return False
        if self.legend_mode == LEGEND_ON:
            return True
        if self.panel_folded():
            return True
        px = self.panel_legend_px
        if px is None:
            return False
        # the legend and the transport must both be in view: the panel cannot show them
        px = max(px, self.panel_transport_px or 0.0)
        for client in list(self.server.get_clients().values()):
            try:
                h = int(client.camera.image_height)
            except Exception:  # a tab that just left
                continue
            if 0 < h < px:
                return True
        return False

    def _refresh_legend(self) -> None:
        """Draw or remove the legend as ``legend_wanted`` says (the cameras follow)."""
        want = self.legend_wanted()
        lg = self.scene_legend
        if want == lg.enabled:
            return
        lg.set_enabled(want)
        self._legend_time = -1e9
        if want and self._snap is not None:
            self._sync_scene_legend(self._snap)
        self._point_cameras()
        self._resize_marks()
        self.on_legend_change()

    def _legend_x(self) -> float:
        return 0.0 if self._wide else LEGEND_X  # Compare side by side: under both grids

    def _narrowest_aspect(self) -> float | None:
        """The narrowest canvas of the tabs (the shared legend's size must suit it)."""
        got = []
        for client in list(self.server.get_clients().values()):
            try:
                if int(client.camera.image_height) > 0:
                    got.append(float(client.camera.aspect))
            except Exception:  # a tab that just left
                continue
        return min(got) if got else None

    def _sync_scene_legend(self, snap, force: bool = False) -> None:
        lg = self.scene_legend
        if not lg.enabled or self.voxel_mode:
            return
        now = self.clock()
        x = self._legend_x()
        if (not force and _playing(snap) and now - self._legend_time < LEGEND_S
                and x == lg.x):
            return
        self._legend_time = now
        was = lg.framed()
        items = legend_entries(snap, self)
        below = self._wide
        lg.update(items, x, legend_scale(self._narrowest_aspect(),
                                         (len(items) + 1) // 2 if below else len(items), x,
                                         wide=self._wide, below=below), below=below)
        if lg.framed() != was:  # the cameras frame the legend
            self._point_cameras()

    def set_follow(self, on: bool) -> None:
        """Keep the 2D view centred on the agent (inside the grid) in every tab."""
        with self.lock:
            self.camera_follow.follow = bool(on)
            self.camera_follow.sent = None
            self._point_cameras()
            self._resize_marks()

    def _flat_view(self) -> bool:
        """Whether the camera is the plain 2D top view that zoom and follow move."""
        return not (self.mode_3d or self.voxel_mode or self._wide)

    def _view_centre(self) -> tuple[float, float]:
        f = self.camera_follow
        agent = None
        if f.follow and self._snap is not None and self._side:
            try:
                agent = self.centre(int(self._snap.current))[:2]
            except (IndexError, TypeError, ValueError):
                agent = None
        return view_centre(f.zoom, agent)  # type: ignore[arg-type]

    def _follow_cameras(self) -> None:
        """In a drawn frame: move every tab's camera with the agent (follow on), only when
        the view's centre changed; untouched while neither zoom nor follow was ever set."""
        f = self.camera_follow
        if not self._flat_view() or (not f.active and f.sent is None):
            return
        cx, cy = self._view_centre()
        key = (round(cx, 4), round(cy, 4), float(f.zoom))
        if key == f.sent:
            return
        f.sent = key
        pose = zoomed_pose(self.camera_pose(), f.zoom, (cx, cy))
        for client in self.server.get_clients().values():
            try:  # only the pose: the fov and near plane stay as apply_camera set them
                client.camera.position = pose["position"]
                client.camera.look_at = pose["look_at"]
            except Exception:  # a tab that just left, or has not sent its camera yet
                pass

    def set_presentation(self, on: bool) -> None:
        """Presentation mode on or off: the grid is built again at the new sizes."""
        with self.lock:
            if bool(on) == self.presentation:
                return
            self.presentation = bool(on)
            self.cell_palette = HIGH_CONTRAST if on else PALETTE
            self._grid_key = None
            self._image_key = None

    def set_sensing_disc(self, radius: float | None) -> None:
        """Show a circle of ``radius`` (a share of the region's side: s / L, so 1 is the
        whole grid's side) around the agent, or hide it (None)."""
        with self.lock:
            self.disc.set_radius(radius)

    @property
    def sensing_radius(self) -> float | None:
        """The disc's radius in scene units, or None when it is hidden."""
        return None if self.disc.radius is None else self.disc.radius * WORLD

    @property
    def sensing_disc(self):
        """The sensing disc's node, None until it is first shown."""
        return self.disc.node

    @property
    def blocks(self):
        """The 3D blocks' batched mesh, None when none are drawn."""
        return self.blocks3d.node

    @property
    def handover_nodes(self) -> dict:
        """A mosaic's handover labels and lines: (j, "A" | "B" | "C" | "BC") -> (key, node)."""
        return self.handovers.nodes

    # ---- geometry helpers
    @property
    def side(self) -> int:
        return self._side

    def centre(self, v: int) -> tuple[float, ...]:
        if self.voxel_mode:  # (x, y, z): the markers stand in the voxel
            x, y, z = self._centres[v]
            return float(x), float(y), float(z)
        if self._centres is not None and self._block is not None:
            x, y = self._centres[v, :2]
            return float(x), float(y)
        x, y = self._snap.cells[v]
        return ((x + 0.5) * self._cell, (y + 0.5) * self._cell)

    def cell_from_ray(self, origin, direction) -> tuple[int, int] | None:
        """The lattice cell (x, y) under a click ray (it may lie outside the grid), or None
        when the ray does not meet the ground plane.  In 3D an extruded block's top face is
        tried first, so clicking a block selects that block."""
        o = np.asarray(origin, float)
        d = np.asarray(direction, float)
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or abs(d[2]) < 1e-12:
            return None
        snap = self._snap
        if self.mode_3d and self.blocks is not None and snap is not None:
            z = self._block_height()
            s = (z - o[2]) / d[2]
            if s > 0:
                hx, hy = (o + s * d)[:2] / self._cell
                x, y = math.floor(hx), math.floor(hy)
                if 0 <= x < self._side and 0 <= y < self._side:
                    v = self._order[y, x]
                    if snap.blocked[v] and (self.show_truth or snap.detected[v]):
                        return x, y
        s = -o[2] / d[2]
        if s <= 0:
            return None
        hx, hy = (o + s * d)[:2] / self._cell
        if not (abs(hx) < 1e9 and abs(hy) < 1e9):
            return None
        return math.floor(hx), math.floor(hy)

    def voxel_from_ray(self, origin, direction) -> tuple[int, int, int] | None:
        """The voxel (x, y, z) a click ray picks on a 3D map: with a z-slice shown, the
        layer's voxel under the pointer (maybe outside the grid); else the first obstacle
        box the ray meets (Amanatides-Woo), or where no box is, the bottom layer's voxel
        under the pointer.  None when the ray picks nothing."""
        with self.lock:
            if not self.voxel_mode:
                return None
            c = self._cell
            z = self.slice_z
            if z is not None and 0 <= z < self._side:
                hit = plane_cell(origin, direction, (z + 0.5) * c, c)
                return None if hit is None else (hit[0], hit[1], z)
            v = first_solid(origin, direction, self.voxels.solid, c)
            if v is not None:
                return v
            hit = plane_cell(origin, direction, 0.0, c)
            return None if hit is None else (hit[0], hit[1], 0)

    def voxels_in_screen_rect(self, camera, smin, smax) -> np.ndarray:
        """(k, 2) (x, y) of the current slice's voxels that the screen rectangle covers, as
        the camera shows the slice (its plane through the voxels' centres; every voxel it
        overlaps, ``rectpick.cells_covered``); empty without a slice."""
        with self.lock:
            z = self.slice_z
            if not self.voxel_mode or z is None or not 0 <= z < self._side:
                return np.zeros((0, 2), np.int64)
            return cells_covered(camera, self._side, self._cell, smin, smax,
                                 z=(z + 0.5) * self._cell)

    project = staticmethod(project)

    def cell_centres_world(self, cells) -> np.ndarray:
        cells = np.asarray(cells, float).reshape(-1, 2)
        out = np.zeros((len(cells), 3))
        out[:, :2] = (cells + 0.5) * self._cell
        return out

    def cells_in_screen_rect(self, camera, smin, smax) -> np.ndarray:
        """(k, 2) cells of the finest lattice that the screen rectangle (OpenCV image
        coordinates in 0..1) covers, as the client's camera shows them: every cell it
        overlaps (``rectpick.cells_covered``).  Works for any camera pose."""
        if self._snap is None:
            return np.zeros((0, 2), np.int64)
        return cells_covered(camera, self._side, self._cell, smin, smax)

    def camera_pose(self, mode_3d: bool | None = None) -> dict:
        if self.voxel_mode:
            return voxel_camera_pose(wide=self._wide)
        return self.camera_pose_for(self.mode_3d if mode_3d is None else mode_3d,
                                    wide=self._wide)

    camera_pose_for = staticmethod(camera_pose_for)

    def apply_camera(self, camera=None) -> None:
        """Point one client's camera (or the initial camera of new clients) at the grid."""
        pose = self.camera_pose()
        aspect = None
        if camera is not None:
            self._watch_camera(camera)
            try:
                aspect = float(camera.aspect)
            except Exception:  # a tab that has not sent its canvas size yet
                aspect = None
        if self._wide and not self.voxel_mode and camera is not None:
            pose = self.camera_pose_for(self.mode_3d, wide=True, aspect=aspect)
        if self._flat_view() and self.camera_follow.active:
            pose = zoomed_pose(pose, self.camera_follow.zoom, self._view_centre())
        elif (self._flat_view() or (self._wide and not self.mode_3d)) \
                and self.scene_legend.enabled and not self.voxel_mode:  # (voxels: none)
            pose = framing(pose, aspect, self.scene_legend.rows, self.scene_legend.x,
                           wide=self._wide, scale=self.scene_legend.scale,
                           below=self.scene_legend.below)
        target = self.server.initial_camera if camera is None else camera
        target.fov = pose["fov"]
        # The near plane at 0.1, not viser's 0.01: ten times the depth resolution, which
        # the cells' overlay needs a hair over the base from 45 units away.
        flat = not (self.mode_3d or self.voxel_mode)  # a top view (Compare's two grids too)
        target.near = CAMERA_NEAR_FLAT if flat else CAMERA_NEAR
        target.position = pose["position"]
        target.look_at = pose["look_at"]
        if camera is None:
            target.up = pose["up"]
        else:
            target.up_direction = pose["up"]

    @staticmethod
    def _canvas(camera) -> tuple:
        try:
            return (round(float(camera.aspect), 3), int(camera.image_height))
        except Exception:  # no size yet
            return (0.0, 0)

    def _watch_camera(self, camera) -> None:
        """Note the canvas this tab's camera is framed for, and (once a tab) be told when
        its canvas changes."""
        try:
            cid = camera.client.client_id
        except Exception:  # not a viser camera (tests' stand-ins)
            return
        self._framed[cid] = self._canvas(camera)
        if cid not in self._watched:
            self._watched.add(cid)
            camera.on_update(self._camera_moved)

    def _camera_moved(self, camera) -> None:
        """A tab's camera message: when its canvas changed size (the panel docked beside
        it after the first frame, a resized window, a browser's zoom), the legend is
        looked at again and the framings that depend on the canvas are made again; a
        user's own orbit or pan (the same canvas) is left alone."""
        canvas = self._canvas(camera)
        with self.lock:
            cid = camera.client.client_id
            if canvas == self._framed.get(cid) or canvas[1] == 0:
                return
            self._framed[cid] = canvas
            # a frame (and its probe) for the new canvas: the tab's answer says whether
            # its panel was folded away, the cause of a wider canvas
            self.on_legend_change()
            was = self.scene_legend.enabled
            self._refresh_legend()  # points every camera when the legend came or went
            lg = self.scene_legend
            if lg.enabled and was and self._snap is not None:
                scale = lg.scale
                self._sync_scene_legend(self._snap, force=True)  # its size for this canvas
                if lg.scale != scale:
                    return  # every camera was pointed
            if lg.enabled == was and not self.camera_follow.active and (
                    self._wide or lg.enabled):
                try:
                    self.apply_camera(camera)
                except Exception:  # a tab that just left
                    pass

    # ---- drawing
    def redraw(self) -> None:
        """Draw the last snapshot again (after a style toggle)."""
        with self.lock:
            if self._snap is not None:
                self.draw(self._snap)

    def draw(self, snap, tabs_have=None, *, text: bool = True) -> bool:
        """Draw ``snap``; False when it is not drawn yet (the tabs are decoding the cell
        base it needs: nothing is sent but the base, so they keep the last state whole).
        ``tabs_have(token)``: whether every tab has decoded that base (None: no tabs);
        ``text``: whether the scene's text (Compare's titles) comes up to date in this
        frame, which the viewer asks in the frames the panel's text does (``Panel.text_due``)."""
        with self.lock:
            t0 = time.perf_counter()
            if getattr(snap, "dim", 2) == 3:
                self._draw_voxels(snap, text)
                self.last_frame_seconds = time.perf_counter() - t0
                return True
            if self.voxel_mode:
                self._leave_voxels()
            grid_key = (snap.grid_version, snap.curve, snap.iteration, snap.side,
                        snap.regions)
            rebuilt = grid_key != self._grid_key
            self._snap = snap
            if rebuilt:
                self._rebuild_grid(snap)
            if self._dirty_style:
                self._apply_style()
            # The cells first: if they cannot be shown whole yet, nothing else moves.
            if not self.cell_layer.update(self.cell_states(snap),
                                          tabs_have or (lambda _t: True),
                                          playing=_playing(snap)):
                self._image_key = None
                self.last_frame_seconds = time.perf_counter() - t0
                return False
            self._image_key = (snap.version, self.show_truth)
            several = bool(snap.agents)
            if several:
                self._clear_single_path()
            else:
                self._update_path(snap)
            fast = _fast(snap)
            self.team.update(snap.agents, self._centres, AGENT_COLOURS, key=self._grid_key,
                             lines=self.path_lines(), targets=True, fast=fast,
                             flicker=fast and snap.speed > 2 * self.frame_rate(),
                             speed=snap.speed, long_paths=self.path_image_on())
            beside = self.side_by_side(snap)
            self.compare.update(snap.compare, self._grid_key, self._cell,
                                float(self.path.style.get("thickness", 3.0)),
                                OFFSET if beside else None, fast=fast,
                                flicker=fast and snap.speed > 2 * self.frame_rate(),
                                speed=snap.speed)
            cmp = snap.compare
            # B's agent 0 is ComparePath's; the others are drawn alike beside it, each
            # with its own p and R in B's target colour.
            if self.compare.side:
                self.team_b.cell = WORLD / self.compare.side
            self.team_b.update(cmp.agents[1:] if cmp is not None else (),
                               self.compare.centres,
                               compare_agent_colours(len(AGENT_COLOURS))[1:],
                               key=(self.compare.key,),
                               lines=self.compare.side <= PATH_LINES_MAX_SIDE,
                               lift=0.003 * WORLD, scale=0.7, targets=True, fast=fast,
                               flicker=fast and snap.speed > 2 * self.frame_rate(),
                               speed=snap.speed, target_colour=TARGET_B_RGB)
            self._update_detections(snap)
            self.dynamic.update(snap, self._centres, self._grid_key, self.show_truth)
            if several:
                self.markers.hide_agent_marks(snap.start, self.centre)
            else:
                self._update_markers(snap)
            self.disc.update(self.centre(snap.current))
            self._follow_cameras()
            if beside:  # B's cells change in the frame A's do: both show one step
                self.compare_grid.update(snap, self._grid_key, show_truth=self.show_truth,
                                         show_curve=self.show_curve,
                                         palette=self.cell_palette,
                                         label_scale=PRESENTATION_SCALE if self.presentation
                                         else 1.0, tabs_have=tabs_have,
                                         playing=_playing(snap), text=text)
            else:
                self.compare_grid.hide()
            if beside != self._wide:  # two grids, or one again: the cameras frame them
                self._wide = beside
                self._point_cameras()
            self.blocks3d.update(snap, mode_3d=self.mode_3d, show_truth=self.show_truth,
                                 fast=_fast(snap), image_key=self._image_key,
                                 grid_key=self._grid_key, centres=self._centres,
                                 cell=self._cell, block=self._block)
            self._swap_numbers()
            if self.mode_3d:  # in 2D the numbers are one mesh on the plane
                lift_labels(self._curve_nodes, self.blocks3d.shown,
                            self._block_height() * 1.02)
            self.handovers.update(snap, self._centres, self._grid_key)
            self.trajectory.update(snap, self._grid_key, self._block_height() * 0.55
                                   if self.mode_3d else 0.0)
            self._refresh_legend()
            if not self.mode_3d:
                self._sync_scene_legend(snap)
            dt = time.perf_counter() - t0
            self.last_frame_seconds = dt
            if rebuilt:
                self.last_build_seconds = dt
            return True

    def watch(self) -> tuple[str, int] | None:
        """The hidden cell base this frame's probe asks each tab about (``FrameSync``)."""
        if self.voxel_mode:
            return None
        return self.cell_layer.watch() or self.compare_grid.watch()

    # ---- a 3D curve's voxels (issue 13)
    def _set_2d_visible(self, on: bool) -> None:
        self.cells.visible = on
        self.border.visible = on
        self.det.set_visible(on and not self.mode_3d)
        for h in self._curve_nodes:
            h.visible = on and self.show_curve
        disc = self.disc.node
        if disc is not None:
            disc.visible = on and self.disc.radius is not None

    def _point_cameras(self) -> None:
        self.apply_camera(None)
        for client in self.server.get_clients().values():
            try:
                self.apply_camera(client.camera)
            except Exception:  # a tab that just left
                pass

    def _leave_voxels(self) -> None:
        self.voxel_mode = False
        self.voxels.remove()
        self.compare_vox.hide()
        self._wide = False
        self._set_2d_visible(True)
        self._grid_key = None  # the 2D grid is built afresh
        self._point_cameras()

    def _draw_voxels(self, snap, text: bool = True) -> None:
        t0 = time.perf_counter()
        entering = not self.voxel_mode
        if entering:
            self.voxel_mode = True
            self.scene_legend.set_enabled(False)  # 2D only; drawn again on leaving
            self._set_2d_visible(False)
            self.blocks3d.update(snap, mode_3d=False, show_truth=False, fast=False,
                                 image_key=None, grid_key=None, centres=self._centres,
                                 cell=self._cell, block=None)
            self.team.update((), self._centres, AGENT_COLOURS, key=None, lines=False)
            self.compare.update(None, None, self._cell, 1.0)
            self.compare_grid.hide()
            self._wide = False
            # The path and the marks stand at the voxels' centres, not lifted over a plane.
            self._frame_path.position = (0.0, 0.0, 0.0)
            self._frame_marks.position = (0.0, 0.0, -Z_MARK_WORLD)
            self._frame_labels.position = (0.0, 0.0, 0.0)
        grid_key = ("voxels", snap.grid_version, snap.curve, snap.iteration, snap.side)
        rebuilt = grid_key != self._grid_key
        self._snap = snap
        if rebuilt:
            self._grid_key = grid_key
            self._side = int(snap.side)
            self._cell = c = WORLD / self._side
            self._block = None
            self._order = np.zeros(0, np.int64)
            self._centres = ((np.asarray(snap.cells, np.float32) + 0.5) * c).astype(np.float32)
            for h in self._curve_nodes:
                h.remove()
            self._curve_nodes = []
            self._numbers = None
            px = 900.0 / self._side
            self.path.style = dict(color=PATH_RGB, thickness=float(np.clip(0.4 * px, 2.0, 6.0)))
            m = max(0.5 * c, WORLD / 160)
            self.markers.build(m, c, max(2.0, self.path.style["thickness"] * 0.7))
            self.path.clear()
            self.path_image.reset(self._side)
            self.det.clear()
            self._drawn_path = np.zeros(0, np.int32)
            self.voxels.build(snap, self._centres, c)
        if entering:
            self._point_cameras()
        if snap.agents:  # a team on voxels: each agent's path, marker and p, as in 2D
            self._clear_single_path()
            self.team.update(snap.agents, self._centres, AGENT_COLOURS, key=self._grid_key,
                             lines=self.path_lines(), targets=True)
            self.markers.hide_agent_marks(snap.start, self.centre)
        else:
            self.team.update((), self._centres, AGENT_COLOURS, key=None, lines=False)
            self._update_path(snap)
            self._update_markers(snap)
        self.voxels.update(snap, show_truth=self.show_truth, show_free=self.show_free,
                           xray=self.xray, slice_z=self.slice_z)
        self.trajectory.update(snap, self._grid_key, 0.0)  # in the voxels' own space
        self.compare_vox.update(snap, self._grid_key, show_truth=self.show_truth,
                                show_free=self.show_free, xray=self.xray,
                                slice_z=self.slice_z, text=text,
                                overlay=self.compare_layout != SIDE_BY_SIDE)
        if self.compare_vox.wide != self._wide:  # two cubes, or one again: frame them
            self._wide = self.compare_vox.wide
            self._point_cameras()
        if rebuilt:
            self.last_build_seconds = time.perf_counter() - t0

    def _rebuild_grid(self, snap) -> None:
        regions = snap.regions
        self._grid_key = (snap.grid_version, snap.curve, snap.iteration, snap.side, regions)
        self._side = int(snap.side)
        self._cell = WORLD / self._side
        block = snap.cell_block
        self._block = None if block is None else np.asarray(block)
        self._order = index_grid(snap.cells) if self._block is None else np.asarray(snap.order)
        cen = np.zeros((len(snap.cells), 3), np.float32)
        half = 0.5 if self._block is None else self._block[:, None] * 0.5
        cen[:, :2] = (snap.cells + half) * self._cell
        self._centres = cen
        # A mosaic's region borders, drawn as lines in unit-square coordinates.
        if self.region_lines is not None:
            self.region_lines.remove()
            self.region_lines = None
        if regions:
            segs = np.concatenate([square(r.x0 * WORLD, r.y0 * WORLD, r.x1 * WORLD,
                                                r.y1 * WORLD, Z_ROUTE * WORLD)
                                   for r in regions]).astype(np.float32)
            self.region_lines = self.scene.add_line_segments(
                "/regions", segs, REGION_RGB, thickness=3.0, thickness_units="screen")
            self.traffic.add("regions", segs.nbytes)
        c = self._cell
        px = 900.0 / self._side  # a cell's size on a typical screen
        big = PRESENTATION_SCALE if self.presentation else 1.0
        self.path.style = dict(color=PATH_RGB,
                               thickness=big * float(np.clip(0.4 * px, 1.6, 6.0)))
        self.det.style = dict(color=tuple(int(v) for v in PALETTE[DETECTED]), size=0.46 * c,
                              shape="square",
                              precision="float32" if self._side >= 256 else "float16")
        # The original curve, faint, where it can be seen.
        for h in self._curve_nodes:
            h.remove()
        self._curve_nodes = draw_curve(self.scene, self.traffic, snap, cen, c, px,
                                       mosaic=self._block is not None,
                                       visible=self.show_curve, label_scale=big,
                                       as_labels=self.mode_3d)
        # what the numbers are drawn again from when 2D and 3D swap mesh and labels
        self._numbers = (snap, c, px, self._block is not None, big, self.mode_3d)
        # Markers sized to the cell, with a floor so they stay visible on big grids: at
        # least 12 px on an 800 px tall canvas under the 2D camera (issue 22 §5).
        # (viser draws a point of point_size s about 2 s wide in world units.)
        m = self._marker_size()
        self.markers.build(m, c, max(2.0, self.path.style["thickness"] * 0.7))
        self.compare.build(m)  # B's agent; B's path restarts
        thick = float(self.path.style["thickness"])
        self.team.build(m, thick, c)
        self.team_b.build(m, max(1.5, 0.5 * thick))
        self.dynamic.build(m, c)
        self.traffic.add("marks", 5 * 64, messages=5)
        # Reset the layers that belong to the old grid.
        self.path.clear()
        self.path_image.reset(self._side)
        self.det.clear()
        self._drawn_path = np.zeros(0, np.int32)
        self._drawn_detected = np.zeros(len(snap.cells), bool)
        self._image_key = None
        self.cell_layer.build(self._side, self._order, self._block, cen, c,
                              self.cell_palette)
        self.blocks3d.invalidate()
        self._run_path_bytes = 0
        self._dirty_style = True

    def _marker_size(self) -> float:
        """The lone agent's and the start's point size on this grid: its floor is raised by
        as much as the scene's legend, framed beside the grid, makes the grid smaller on
        screen (1.36 times at 1280 x 800, where a 256 x 256 disc was about 9 px)."""
        c, big = self._cell, PRESENTATION_SCALE if self.presentation else 1.0
        m = max(0.36 * c, MARKER_MIN * self._legend_shrink())
        if self.presentation:  # larger, but on a small grid still inside its cell
            m = min(big * m, 0.40 * c) if self._side < 32 else big * m
        return m

    def _legend_shrink(self) -> float:
        """How many times farther the 2D camera is with the legend framed in the scene
        than without it (1: no legend there)."""
        lg = self.scene_legend
        if not lg.enabled or self.mode_3d or self.voxel_mode or self._wide or \
                self.camera_follow.active:  # (zoomed in, the camera frames no legend)
            return 1.0
        aspect = self._narrowest_aspect()
        plain = camera_pose_for(False, aspect=aspect)
        framed = framing(plain, aspect, lg.rows, lg.x, scale=lg.scale, below=lg.below)
        return max(1.0, float(framed["position"][2]) / float(plain["position"][2]))

    def _resize_marks(self) -> None:
        """The lone agent's marks sized again (``_marker_size``) when the legend came or
        went, and drawn where they were."""
        agent = self.markers.agent
        if self._snap is None or self._grid_key is None or agent is None:
            return
        m = self._marker_size()
        if abs(m - float(agent.disc.point_size)) < 1e-9:
            return
        self.markers.build(m, self._cell, max(2.0, self.path.style["thickness"] * 0.7))
        self.draw(self._snap)

    def _swap_numbers(self) -> None:
        """The waypoint numbers as one mesh in 2D and as labels in 3D (``numbers.py``):
        drawn again when the view changed between them."""
        spec = self._numbers
        if spec is None or spec[5] == self.mode_3d:
            return
        snap, c, px, mosaic, big, _ = spec
        keep = []
        for h in self._curve_nodes:
            if is_number(h):
                h.remove()
            else:
                keep.append(h)
        self._curve_nodes = keep + draw_numbers(
            self.scene, self.traffic, snap, c, px, mosaic=mosaic, visible=self.show_curve,
            label_scale=big, as_labels=self.mode_3d)
        self._numbers = (snap, c, px, mosaic, big, self.mode_3d)

    def _apply_style(self) -> None:
        """2D/3D: lift the path and the marks, hide what does not belong to the mode."""
        self._dirty_style = False
        lift = self._block_height() * 0.55 if self.mode_3d else 0.0
        self._frame_path.position = (0.0, 0.0, lift + Z_PATH * WORLD)
        self._frame_marks.position = (0.0, 0.0, lift)
        # In 3D each number lies in its own cell: on the floor, or on its block's top
        # (``curve.lift_labels``); a frame lifting them all put them a row up in the view.
        self._frame_labels.position = (0.0, 0.0, 0.0)
        self.det.set_visible(not self.mode_3d)  # in 3D the blocks show O
        for h in self._curve_nodes:
            h.visible = self.show_curve

    def _block_height(self) -> float:
        return self._cell * 0.8

    # path
    @property
    def notice(self) -> str | None:
        """What the view leaves out at this size, for the panel."""
        parts = []
        if self._side > PATH_LINES_MAX_SIDE:
            parts.append(f"At {self._side}×{self._side} a cell is under 2 px: the path is shown by "
                         "the visited cells (the blue heat) rather than as lines.")
        if self.path_image_on() and self.path_image.baked:
            parts.append(f"The modified path is long: only its last {PATH_LIVE_MAX // 2:,} to "
                         f"{PATH_LIVE_MAX:,} steps are drawn as lines; the visited cells' "
                         "shading shows where it went before.")
        if self._side > 2 ** CURVE_MAX_ITERATION:
            k = getattr(self._snap, "iteration", None)
            here = f"iteration {k}" if k is not None else f"{self._side}×{self._side}"
            parts.append(f"The original curve is hidden at {here}: its lines are drawn only "
                         f"up to iteration {CURVE_MAX_ITERATION} "
                         f"({2 ** CURVE_MAX_ITERATION}×{2 ** CURVE_MAX_ITERATION}).")
        side_b = self.compare.side
        if side_b > PATH_LINES_MAX_SIDE and self.compare.key is not None:
            parts.append(f"Compare: run B's path is drawn up to {PATH_LINES_MAX_SIDE}×"
                         f"{PATH_LINES_MAX_SIDE}; at {side_b}×{side_b} only its "
                         "agent and metrics are shown.")
        if self.mode_3d and self.blocks3d.notice:
            parts.append(self.blocks3d.notice)
        return " ".join(parts) or None

    def path_lines(self) -> bool:
        return self._side <= PATH_LINES_MAX_SIDE

    def path_image_on(self) -> bool:
        """Whether only the recent tail of a long path is drawn as lines (PathImage)."""
        return PATH_IMAGE_MIN_SIDE <= self._side <= PATH_LINES_MAX_SIDE

    def _update_path(self, snap) -> None:
        if not self.path_lines():
            return
        path = np.asarray(snap.path)
        names = (self.path.name, self.path_image.name)
        before = sum(self.traffic.bytes.get(k, 0) for k in names)
        if self.path_image_on():
            cut = sync_long_path(self.path, self.path_image, self._centres, self._drawn_path,
                                 path)
        else:
            cut = sync_path(self.path, self._centres, self._drawn_path, path)
        if cut is None:
            return
        if cut:
            self._run_path_bytes = 0
        self._run_path_bytes += sum(self.traffic.bytes.get(k, 0) for k in names) - before
        self._drawn_path = path.copy()

    def _clear_single_path(self) -> None:
        """A run of several agents draws each path itself: the single path's layers go."""
        if len(self._drawn_path):
            self.path.clear()
            self.path_image.reset(self._side)
            self._drawn_path = np.zeros(0, np.int32)

    def _update_detections(self, snap) -> None:
        det = np.asarray(snap.detected, bool)
        drawn = self._drawn_detected
        if drawn is None or len(drawn) != len(det):
            drawn = self._drawn_detected = np.zeros(len(det), bool)
        if (drawn & ~det).any():  # scrubbed back or reset: the detections are few, redo them
            self.det.rebuild(self._det_points(np.flatnonzero(det)))
            self._drawn_detected = det.copy()
            self._det_time = self.clock()
            return
        new = np.flatnonzero(det & ~drawn)
        if not len(new):
            return
        # Played fast, detections are sent in batches (a few per second): a node per
        # frame would cost more in message overhead than the points themselves.
        now = self.clock()
        if _fast(snap) and len(new) < 256 and now - self._det_time < DETECT_BATCH_S:
            return
        self._det_time = now
        self.det.append(self._det_points(new))
        self._drawn_detected = det.copy()

    def _det_points(self, idx: np.ndarray) -> np.ndarray:
        pts = self._centres[idx].copy()
        pts[:, 2] = 0.5 * Z_CURVE * WORLD
        return pts

    def _update_markers(self, snap) -> None:
        fast = _fast(snap)
        self.markers.update(snap, self.centre, self._centres, fast=fast,
                            flicker=fast and snap.speed > 2 * self.frame_rate(),
                            finished=_mode(snap) == "finished")

    def frame_rate(self, speed: float | None = None) -> float:
        """Frames per second the viewer loop draws at while playing: 60 on grids up to
        128 x 128; from 256 x 256 on, where each frame's message overhead counts, 30, or down
        to 20 when playing under 480 steps/s so that a frame carries at least 16 moves."""
        if speed is None:
            speed = self._snap.speed if self._snap is not None else 1e9
        return 60.0 if self._side <= 128 else float(np.clip(speed / 16.0, 20.0, 30.0))

    @property
    def last_png(self) -> bytes | None:
        """The newest cell base sent (a palette PNG)."""
        return self.cell_layer.last_png

    @property
    def image_refreshes(self) -> int:
        """Cell bases sent."""
        return self.cell_layer.rebakes

    def cell_states(self, snap) -> np.ndarray:
        """Palette index of every waypoint."""
        return cell_states(snap, self.show_truth)

    def image_index(self, snap) -> np.ndarray:
        """The (H, W) palette-index texture of the snapshot (``texture.image_index``)."""
        return image_index(self.cell_states(snap), self._order, self._side, self._block)

    # 3D blocks
    def stats(self) -> dict:
        return {
            "path_nodes": self.path.nodes,
            "path_segments": self.path.count + self.path_image.baked,
            "path_line_segments": self.path.count,
            "path_image_segments": self.path_image.baked,
            "path_image_bakes": self.path_image.bakes,
            "compare_path_segments": self.path_b.count,
            "agent_path_segments": [layer.count for layer in self.team.layers],
            "detection_nodes": self.det.nodes,
            "image_refreshes": self.image_refreshes,
            "image_png_bytes": self.cell_layer.png_len,
            "overlay_cells": self.cell_layer.overlay_cells,
            "frames_held": self.cell_layer.holds,
            "traffic_bytes": dict(self.traffic.bytes),
            "traffic_total": self.traffic.total,
        }

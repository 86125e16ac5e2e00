"""The modified path as lines: an append-only layer brought from the path drawn to the path
now (only the new segments are sent; after a scrub back or a new run it is cut back to the
common prefix first), its long-path form of which only the recent tail is lines,
and compare mode's run B (its path and its agent).

Run B's path is drawn in unit-square coordinates, so a B on another lattice (peano's 3^k)
fills the same square: side by side (the default, issue 22 §4) on B's own grid to the right
of A's (``compare_grid.CompareGrid``), as thick as A's; as an overlay over A's grid, a fifth
of a cell up and right of A's and thinner, so that where both take the same step both lines
show.  Beyond 256 x 256 it is not drawn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .append import UPDATE_OVERHEAD, AppendLayer
from .geometry import WORLD, Z_MARK
from .markers import FAR, AgentMarker, TargetRoute, add_agent_marker, alive, at
from .palette import COMPARE_RGB, ROUTE_B_RGB, START_RGB, TARGET_B_RGB
from .path_image import PATH_LIVE_MAX, PathImage

if TYPE_CHECKING:

    from .view import SceneView

PATH_LINES_MAX_SIDE = 256  # the path as lines up to 256 x 256 (iteration 8); beyond, a cell
#                            is under 2 px and the visited cells (heat) show the path
COMPARE_OFFSET = 0.2  # run B's path sits this share of a cell up and right of A's


def _unchanged(drawn: np.ndarray, path: np.ndarray) -> bool:
    d = len(drawn)
    return d == len(path) and (d == 0 or (path[-1] == drawn[-1] and np.array_equal(path, drawn)))


def _common_prefix(drawn: np.ndarray, path: np.ndarray) -> int:
    m = min(len(drawn), len(path))
    if not m:
        return 0
    diff = np.flatnonzero(path[:m] != drawn[:m])
    return m if len(diff) == 0 else int(diff[0])


def sync_path(layer: AppendLayer, cen: np.ndarray, drawn: np.ndarray,
              path: np.ndarray) -> bool | None:
    """Bring an append-only path layer from ``drawn`` to ``path``: only the new segments
    are sent; after a scrub back or a new run, the layer is cut back to the common prefix
    first.  Returns None when nothing changed, else whether it was cut."""
    if _unchanged(drawn, path):
        return None
    d = len(drawn)
    same = _common_prefix(drawn, path)
    cut = same < d
    if cut:  # scrubbed back, reset, or a different run: cut back to the common part
        layer.truncate(max(same - 1, 0))
        start = max(same - 1, 0)
    else:
        start = max(d - 1, 0)
    new = path[start:]
    if len(new) > 1:
        layer.append(np.stack([cen[new[:-1]], cen[new[1:]]], axis=1))
    return cut


def sync_long_path(layer: AppendLayer, image: PathImage, cen: np.ndarray, drawn: np.ndarray,
                   path: np.ndarray) -> bool | None:
    """``sync_path`` for grids where only the path's recent tail is lines: its first
    ``image.baked`` segments are left out and the line layer holds the ones after; once
    those would pass PATH_LIVE_MAX, the layer is cut back to the last PATH_LIVE_MAX / 2
    (in one frame: removals and new nodes reach a tab in one commit)."""
    if _unchanged(drawn, path):
        return None
    d = len(drawn)
    same = _common_prefix(drawn, path)
    cut = same < d
    keep = max((same if cut else d) - 1, 0)  # segments drawn that are still right
    total = max(len(path) - 1, 0)
    if keep < image.baked or total - image.baked > PATH_LIVE_MAX:
        layer.clear()
        image.bake(cen, path, max(0, total - PATH_LIVE_MAX // 2))
    else:
        layer.truncate(keep - image.baked)
    new = path[image.baked + layer.count:]
    if len(new) > 1:
        layer.append(np.stack([cen[new[:-1]], cen[new[1:]]], axis=1))
    return cut


def compare_target(cmp) -> int | None:
    """The target p run B's grid marks (as A's, ``markers.Markers``): the one B walks to;
    between two targets the next, min(A(V, G) - O), the first of B's frontier; none once
    B is over.  A B on the shared clock (several agents, a changing map): its agent 0's
    p, as A's agents' are drawn (``agents.AgentLayers``)."""
    if cmp is None:
        return None
    if cmp.agents:
        return cmp.agents[0].target
    if cmp.target is not None:
        return int(cmp.target)
    over = cmp.finished and cmp.t >= cmp.total
    front = cmp.frontier
    return int(front[0]) if front is not None and len(front) and not over else None


class ComparePath:
    """Run B in the scene: its path layer (own lattice, unit-square coordinates) and its
    agent, a smaller marker on top of A's."""

    def __init__(self, view: SceneView) -> None:
        self.scene = view.scene
        self.traffic = view.traffic
        self.path = AppendLayer(view, "/path/b", "segments")
        self.agent: AgentMarker | None = None  # B's agent's node, made with each grid
        # B's target p and route R, in B's colours, made with each of B's lattices
        self.p_r = TargetRoute(view.scene, view.traffic, "/marks/target_b", "/path/route_b",
                               TARGET_B_RGB, ROUTE_B_RGB)
        self._p_r_built = False
        self.centres = np.zeros((0, 3), np.float32)  # (n_B, 3) B's cell centres in the scene
        self.side = 0  # B's lattice side, 0 when no run B is drawn
        self.key: tuple | None = None  # (A's grid key, B's curve, B's iteration, lattice)
        self._drawn = np.zeros(0, np.int32)
        self._agent_pos: tuple | None = None
        # B's start on B's own grid (side by side; over A's grid it is A's start cell)
        self.start = None
        self._start_pos: tuple | None = None

    def build(self, marker_size: float) -> None:
        """B's agent node for a new grid (hidden until a run B is shown); its path restarts."""
        # Resized, not made again, when they are still in the scene (as A's marks,
        # markers.Markers.build): three nodes fewer for every tab at every new grid.
        start_size = max(marker_size * 0.8, 0.0084 * WORLD * 1.2)
        if self.agent is not None and self.agent.alive():
            self.agent.resize(marker_size * 0.7, visible=False)
        else:
            self.agent = add_agent_marker(self.scene, "/marks/agent_b", COMPARE_RGB,
                                          marker_size * 0.7, visible=False)
        if self.start is not None and alive(self.start):
            self.start.point_size = start_size
            self.start.points = at(FAR)
        else:
            # as A's start (markers.Markers.build): a diamond in the start's colour
            self.start = self.scene.add_point_cloud(
                "/marks/start_b", at(FAR), START_RGB, point_size=start_size,
                point_shape="diamond", point_shading="flat", precision="float32")
        self._start_pos = None
        self.path.clear()
        self._drawn = np.zeros(0, np.int32)
        self.key = None
        self._agent_pos = None
        if self._p_r_built:
            self.p_r.hide()

    def _place_start(self, pos: tuple | None) -> None:
        """B's start diamond at ``pos`` (None: out of sight)."""
        if self.start is None or pos == self._start_pos:
            return
        self._start_pos = pos
        self.start.points = at(FAR if pos is None else pos)
        self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)

    def update(self, cmp, grid_key, cell: float, thickness: float,
               offset: float | None = None, *, fast: bool = False, flicker: bool = False,
               speed: float = 1.0) -> None:
        """Draw run B (``snap.compare``, None: take it away); ``cell`` is A's cell side and
        ``thickness`` A's line width; ``offset``: B's own grid's left edge (side by side),
        None to draw B over A's grid; ``fast``, ``flicker``, ``speed``: as A's p and R
        are drawn (``markers.Markers.update``)."""
        if cmp is None:
            if self.key is not None:
                self.path.clear()
                self._drawn = np.zeros(0, np.int32)
                self.key = None
                self.side = 0
                self._agent_pos = None
                if self.agent is not None and self.agent.visible:
                    self.agent.visible = False
                    self.traffic.add("marks", 0, overhead=UPDATE_OVERHEAD)
                if self._p_r_built:
                    self.p_r.hide()
                self._place_start(None)
            return
        block = cmp.cell_block
        key = (grid_key, cmp.curve, cmp.iteration, block is None, offset)
        if key != self.key:
            self.key = key
            self.side = int(cmp.side)
            cb = WORLD / self.side
            cen = np.zeros((len(cmp.cells), 3), np.float32)
            half = 0.5 if block is None else np.asarray(block)[:, None] / 2.0  # a mosaic
            cen[:, :2] = (np.asarray(cmp.cells) + half) * cb
            if offset is None:
                # Beside A's path, not over it: where both runs take the same step, B's
                # thinner line runs a fifth of a cell up and right of A's.
                cen[:, :2] += COMPARE_OFFSET * min(cb, cell)
                width = max(1.5, 0.5 * thickness)
            else:  # on B's own grid
                cen[:, 0] += offset
                width = thickness
            cen[:, 2] = 0.001 * WORLD  # just above A's path, below the route R
            self.centres = cen
            self.path.clear()
            self._drawn = np.zeros(0, np.int32)
            self.path.style = dict(color=COMPARE_RGB, thickness=width)
            self.p_r.build(cb if offset is not None else min(cb, cell), max(2.0, 0.7 * width))
            self._p_r_built = True
        if self.side <= PATH_LINES_MAX_SIDE:
            path = np.asarray(cmp.path)
            if sync_path(self.path, self.centres, self._drawn, path) is not None:
                self._drawn = path.copy()
        if offset is None:
            self._place_start(None)
        else:
            sx, sy, _ = (float(v) for v in self.centres[int(cmp.start)])
            self._place_start((sx, sy, Z_MARK * WORLD))
        x, y, _ = (float(v) for v in self.centres[int(cmp.current)])
        pos = (x, y, Z_MARK * WORLD + 0.003 * WORLD)
        assert self.agent is not None, "build() comes first"
        if pos != self._agent_pos:
            self._agent_pos = pos
            self.agent.points = np.asarray([pos], np.float32)  # props, as A's (cells.py)
            if not self.agent.visible:
                self.agent.visible = True
            self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
        # B's p and R: props in the frame B's cells and agent change (markers.py)
        target = None if flicker else compare_target(cmp)
        self.p_r.set_target(target, lambda v: tuple(float(c) for c in self.centres[v][:2]),
                            Z_MARK * WORLD)
        a0 = cmp.agents[0] if cmp.agents else cmp
        self.p_r.set_route(a0.route, a0.target, int(a0.current), len(a0.path), speed,
                           self.centres, fast=fast)

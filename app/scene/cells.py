"""The cell states on screen, so that every frame a tab shows is ONE state of the run
(issue 22 §1).

Why not a texture alone: viser's browser client applies a scene node's pose and visibility
in the frame its message is drained, a node's props (points, colours, new nodes) at the
React commit right after that frame, and an image's texture only once the browser has
decoded it, which is frames later; and a newer image cancels the decode of the one before
it (``useAsyncTexture``), so while one arrives every frame the texture never changes at all
(issue 22 saw the shading stay at step 0 at 20 steps/s).  So what changes from one step to
the next travels as props only (the point clouds' ``points``), which one React commit
applies together, and the texture is only ever shown once every tab has decoded it.

- The *base*: one indexed-colour PNG of every cell's state (``texture.image_index``), as
  at some step.  It never changes; a new one is a new node, sent hidden.
- The *overlay*: one flat square point cloud per cell state (its colour fixed, so only its
  ``points`` change), holding each cell whose state now differs from a base a tab may be
  showing.  Drawn over the base, it makes the frame the state at its step, whatever the
  base.
- When the overlay grows past ``REBAKE`` cells a new base of the current state is sent
  hidden.  Every frame's probe (``viewer.FrameSync``) asks each tab whether its texture is
  decoded; once every tab says so it is shown, the old base goes and the overlay shrinks,
  in one frame.  While two bases are live the overlay covers the cells where either
  differs from the state, so it does not matter which one a tab draws.
- A jump that would need more than ``HOLD`` overlay cells (a scrub, a reset on a big grid)
  is not drawn at all until the new base is decoded everywhere: the tabs keep showing the
  last state until they can show the new one whole (``update`` returns False).
- Grid lines, where a cell is big enough to have them, are one node over the overlay, so
  an overlay cell looks like a base cell: line segments, or from ``GRID_MESH_MIN_SIDE``
  (where there are hundreds of them) unlit GL lines (``glb.py``), which software GL
  draws for a fraction of the segments' cost.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable

import numpy as np

from .append import MSG_OVERHEAD, UPDATE_OVERHEAD, Traffic
from .geometry import WORLD
from .glb import segments, unlit_glb
from .image_node import add_png
from .png import encode_indexed_png
from .texture import image_index

REBAKE = 2048  # overlay cells that make a new base worth sending
HOLD = 16384  # overlay cells beyond which a frame waits for the new base instead
PENDING_MAX_S = 10.0  # a tab that has not decoded a base in this long no longer holds it
Z_OVERLAY = 0.0015 * WORLD  # over the base (z = 0), under the curve (Z_CURVE)
FAR = np.array([[-1e4, -1e4, -1e4]], np.float32)  # where an empty cloud's one point goes
GRID_LINE_MIN_PX = 12.0  # a cell this many pixels wide (at the usual zoom) gets lines
GRID_LINE_RGB = (0xD2, 0xD0, 0xC8)
GRID_MESH_MIN_SIDE = 64  # a lattice this wide gets its grid lines as GL lines (glb.py)


# One numbering for every layer's bases (A's and Compare's B's), so that a tab's newest
# decoded token (``viewer.FrameSync``) means the same whichever layer's base was watched.
_TOKENS = itertools.count(1)


class _Base:
    def __init__(self, token: int, node, states: np.ndarray) -> None:
        self.token = token
        self.node = node
        self.states = states
        self.sent_at = time.monotonic()

    @property
    def name(self) -> str:
        return self.node.name


class CellLayer:
    """The cells of one 2D grid: bases, overlay and grid lines under ``root`` (``/cells``;
    Compare's run B draws its own grid under ``/compare/cells``)."""

    def __init__(self, scene, traffic: Traffic, root: str = "/cells") -> None:
        self.scene = scene
        self.traffic = traffic
        self.prefix = root
        self.root = scene.add_frame(root, show_axes=False)
        self.palette = np.zeros((1, 3), np.uint8)
        self.shown: _Base | None = None
        self.pending: _Base | None = None
        self._token = 0
        self._clouds: dict[tuple[int, int], object] = {}  # (state, block) -> node
        self._cloud_cells: dict[tuple[int, int], np.ndarray] = {}
        self._lines = None
        self._order = np.zeros((0, 0), np.int64)
        self._side = 0
        self._block: np.ndarray | None = None
        self._centres = np.zeros((0, 3), np.float32)
        self._cell = WORLD
        self.overlay_cells = 0  # cells the overlay draws now
        self.rebakes = 0
        self.holds = 0
        self.last_png: bytes | None = None
        self.png_len = 0
        self.encode_s = 0.0

    # ---- a new grid
    def build(self, side: int, order: np.ndarray, block: np.ndarray | None,
              centres: np.ndarray, cell: float, palette: np.ndarray) -> None:
        self.clear()
        self._side, self._order, self._block = int(side), order, block
        self._centres = centres
        self._cell = cell
        self.palette = np.asarray(palette, np.uint8)
        px = 900.0 / self._side
        if px >= GRID_LINE_MIN_PX:
            self._lines = self._grid_lines(max(1.0, min(3.0, 0.03 * px)))

    def clear(self) -> None:
        for b in (self.shown, self.pending):
            if b is not None:
                b.node.remove()
        self.shown = self.pending = None
        for node in self._clouds.values():
            node.remove()  # type: ignore[attr-defined]
        self._clouds, self._cloud_cells = {}, {}
        if self._lines is not None:
            self._lines.remove()
            self._lines = None
        self.overlay_cells = 0

    def set_palette(self, palette: np.ndarray) -> None:
        """New cell colours (the bases are re-sent with them)."""
        palette = np.asarray(palette, np.uint8)
        if palette.shape == self.palette.shape and (palette == self.palette).all():
            return
        grid = (self._side, self._order, self._block, self._centres, self._cell)
        self.build(*grid, palette)

    def _grid_lines(self, thickness: float):
        c = self._cell
        z = 1.6 * Z_OVERLAY
        if self._block is None:
            n = self._side
            t = np.arange(n + 1, dtype=np.float32) * c
            lo, hi = 0.0, n * c
            v = np.stack([np.stack([np.c_[t, np.full_like(t, lo)], np.c_[t, np.full_like(t, hi)]],
                                   axis=1)], axis=0)[0]
            h = v[:, :, ::-1].copy()
            seg2 = np.concatenate([v, h])
            if n >= GRID_MESH_MIN_SIDE:  # one pixel wide, as ``thickness`` is here
                glb = unlit_glb([(segments(seg2[:, 0], seg2[:, 1], z), None, GRID_LINE_RGB)])
                self.traffic.add("cells", len(glb))
                return self.scene.add_glb(f"{self.prefix}/lines", glb, cast_shadow=False,
                                          receive_shadow=False)
        else:
            if len(self._centres) > 4096:
                return None
            half = (self._block[:, None] * 0.5 * c).astype(np.float32)
            lo = self._centres[:, :2] - half
            hi = self._centres[:, :2] + half
            corners = [np.c_[lo[:, 0], lo[:, 1]], np.c_[hi[:, 0], lo[:, 1]],
                       np.c_[hi[:, 0], hi[:, 1]], np.c_[lo[:, 0], hi[:, 1]]]
            seg2 = np.concatenate([np.stack([corners[i], corners[(i + 1) % 4]], axis=1)
                                   for i in range(4)])
        seg = np.zeros((len(seg2), 2, 3), np.float32)
        seg[:, :, :2] = seg2
        seg[:, :, 2] = z
        self.traffic.add("cells", seg.nbytes)
        return self.scene.add_line_segments(f"{self.prefix}/lines", seg, GRID_LINE_RGB,
                                            thickness=thickness, thickness_units="screen")

    # ---- bases
    def _new_base(self, states: np.ndarray, visible: bool, playing: bool) -> _Base:
        t0 = time.perf_counter()
        # No grid lines in the texture where the line node draws them: the browser samples
        # the texture through mipmaps when it lowers the canvas' resolution (a busy tab,
        # software GL), and a baked line then bled into its cell's low edge, in a shade
        # that is another state's colour (a 5-times visited cell read as the ground truth).
        img = image_index(states, self._order, self._side, self._block,
                          lines=self._lines is None or self._block is not None)
        level = 6 if img.size <= 1 << 16 or (not playing and img.size <= 1 << 18) else (
            3 if img.size <= 1 << 18 else 1)
        png = encode_indexed_png(img, self.palette, level=level)
        self._token = next(_TOKENS)
        name = f"{self.prefix}/base/{self._token}"
        node, messages = add_png(self.scene, name, png, WORLD, WORLD,
                                 position=(WORLD / 2, WORLD / 2, 0.0), visible=visible)
        self.encode_s = time.perf_counter() - t0
        self.last_png = png
        self.png_len = len(png)
        self.rebakes += 1
        self.traffic.add("image", len(png), messages=messages)
        return _Base(self._token, node, states.copy())

    def watch(self) -> tuple[str, int] | None:
        """The hidden base each tab is asked about in this frame's probe."""
        return None if self.pending is None else (self.pending.name, self.pending.token)

    def drawn_states(self) -> np.ndarray:
        """Per waypoint, the state a tab draws now, read off the nodes: the shown base's
        states with each overlay cloud's points over them (for tests and pictures)."""
        assert self.shown is not None, "nothing drawn yet"
        got = self.shown.states.astype(np.int64).copy()
        for (state, _b), node in self._clouds.items():
            pts = np.asarray(node.points, np.float64)  # type: ignore[attr-defined]
            pts = pts[np.abs(pts).max(axis=1) < 1e3]  # not parked far away
            if not len(pts):
                continue
            if self._block is None:
                xy = np.floor(pts[:, :2] / self._cell).astype(int)
                got[self._order[xy[:, 1], xy[:, 0]]] = state
            else:  # a mosaic cell: its centre
                d = np.abs(self._centres[None, :, :2] - pts[:, None, :2]).sum(axis=2)
                got[d.argmin(axis=1)] = state
        return got

    # ---- a frame
    def update(self, states: np.ndarray, tabs_have: Callable[[int], bool], *,
               playing: bool) -> bool:
        """Show ``states`` (palette index per waypoint).  False: not drawn, the frame waits
        for a base the tabs are still decoding (draw nothing else either)."""
        states = np.asarray(states)
        diff = self._diff(states)
        if self.pending is None and (self.shown is None or int(diff.sum()) > REBAKE):
            self.pending = self._new_base(states, False, playing)
        if self.pending is not None and (
                tabs_have(self.pending.token)
                or time.monotonic() - self.pending.sent_at > PENDING_MAX_S):
            # Shown in this frame; the old base goes with it (both agree off the overlay).
            self.pending.node.visible = True
            if self.shown is not None:
                self.shown.node.remove()
            self.traffic.add("image", 0, messages=2, overhead=UPDATE_OVERHEAD)
            self.shown, self.pending = self.pending, None
            diff = self._diff(states)
        if int(diff.sum()) > HOLD:
            self.holds += 1
            return False
        self._draw_overlay(states, diff)
        return True

    def _diff(self, states: np.ndarray) -> np.ndarray:
        """The cells the overlay must carry: where the state differs from a base a tab may
        draw (every cell while none is decoded yet, on a new grid)."""
        if self.shown is None:
            return np.ones(len(states), bool)
        diff = states != self.shown.states
        if self.pending is not None:
            diff |= states != self.pending.states
        return diff

    def _draw_overlay(self, states: np.ndarray, diff: np.ndarray) -> None:
        idx = np.flatnonzero(diff)
        block = self._block
        keys = states[idx].astype(np.int64) * 1024 + (block[idx] if block is not None else 1)
        want: dict[tuple[int, int], np.ndarray] = {}
        if len(idx):
            order = np.argsort(keys, kind="stable")
            ks, starts = np.unique(keys[order], return_index=True)
            for j, k in enumerate(ks.tolist()):
                end = starts[j + 1] if j + 1 < len(ks) else len(order)
                want[(k // 1024, k % 1024)] = idx[order[starts[j]:end]]
        for key in set(self._cloud_cells) | set(want):
            cells = want.get(key)
            old = self._cloud_cells.get(key)
            if cells is None:
                if old is not None and len(old):
                    self._set_points(key, None)
                continue
            if old is not None and len(old) == len(cells) and (old == cells).all():
                continue
            self._set_points(key, cells)
        self.overlay_cells = len(idx)

    def _set_points(self, key: tuple[int, int], cells: np.ndarray | None) -> None:
        if cells is None or not len(cells):
            pts = FAR
            self._cloud_cells[key] = np.zeros(0, np.int64)
        else:
            pts = self._centres[cells].copy()
            pts[:, 2] = Z_OVERLAY
            self._cloud_cells[key] = cells
        node = self._clouds.get(key)
        if node is None:
            state, b = key
            # A flat square point is 2 x point_size wide in world units; a hair more
            # than a cell, so rounding leaves no seam between two overlay cells.
            size = 0.5 * self._cell * b * 1.03
            rgb = tuple(int(v) for v in self.palette[state])
            self._clouds[key] = self.scene.add_point_cloud(
                f"{self.prefix}/over/{state}_{b}", pts, rgb, point_size=size,
                point_shape="square", point_shading="flat", precision="float32")
            self.traffic.add("cells", pts.nbytes, overhead=MSG_OVERHEAD)
        else:
            node.points = pts  # type: ignore[attr-defined]
            self.traffic.add("cells", pts.nbytes, overhead=UPDATE_OVERHEAD)

"""The scene: draws a controller Snapshot with viser.

The grid always spans ``[0, WORLD] x [0, WORLD]`` on the z = 0 plane, x right, y up, whatever
its side, so the camera and the line widths do not depend on the iteration.  What goes over the
wire is kept proportional to what changed (viser re-sends a whole array on every assignment):

- Cell states (free, blocked-not-yet-detected, detected O, frontier, visited with a revisit heat
  shade) are ONE indexed-colour PNG texture, encoded here (palette PNG, exact colours, "Up"
  filter rows for the upsampling): 1,048,576 cells at iteration 10 are one 1024 x 1024 image.
  At teaching speeds (up to ``TEACHING_SPEED`` steps/s) it is redrawn whenever the state
  changes, so every frame shows the state at its step.  Played faster, a big image is
  refreshed only as often as a byte budget allows (a share of the path bytes, see
  ``_image_due``); any other change redraws it at once.
- The modified path and the detections are append-only layers (``_AppendLayer``): a frame
  overwrites one of a few reusable slot nodes with only its new segments, and full sets of
  slots are merged into final nodes, so a segment is sent about twice and a run never re-sends
  the whole path.  Scrubbing back re-sends only the node it cuts; a new grid starts afresh.
  Beyond 256 x 256 a cell is under 2 px, and the visited cells show the path instead of lines.
  From 128 x 128 only the path's last ``PATH_LIVE_MAX`` segments are lines; the older ones are
  painted into one transparent image (``_PathImage``), so a tab's frame does not grow with it.
- The agent, the start and the target p are single nodes that only move (a pose update); the
  route R is one node whose points change when a new detour starts.
- The original curve is drawn faint where it can be seen (iteration <= 7), with the waypoint
  numbers as labels at iteration <= 4 (in 3D too, lifted over the blocks).
- Compare mode (``snap.compare``): run B's path is a second append-only layer in its own
  colour, thinner and a fifth of a cell up and right of A's (so where both take the same
  step, both lines show side by side), and B's agent a smaller marker on top.  B's path is drawn in unit-square
  coordinates, so a B on another lattice (peano's 3^k) lies over the same square; the cell
  texture (visit heat, frontier, O) is run A's.  Beyond 256 x 256 B's path is not drawn.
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
import struct
import threading
import time
import zlib
from dataclasses import dataclass, field

import numpy as np

from sfc_core.grid import index_grid

WORLD = 10.0  # the grid's side in scene units
CURVE_MAX_ITERATION = 7  # draw the original curve's lines up to here (16,384 cells)
PATH_LINES_MAX_SIDE = 256  # the path as lines up to 256 x 256 (iteration 8); beyond, a cell
#                            is under 2 px and the visited cells (heat) show the path
# From 128 x 128 (iterations 7-8) only the last PATH_LIVE_MAX segments are lines; the older
# path is painted into one image (see _PathImage), so what a tab draws per frame does not
# grow with the path.
PATH_IMAGE_MIN_SIDE = 128
PATH_LIVE_MAX = 1024
LABEL_MAX_ITERATION = 4  # waypoint numbers up to here (256 labels)
MAX_BLOCKS = 20_000  # 3D boxes drawn up to this many obstacles
TEXTURE_TARGET = 512  # small grids are upsampled to about this many texels a side
Z_CURVE, Z_PATH, Z_ROUTE, Z_MARK = 0.004, 0.008, 0.010, 0.014  # x WORLD, 2D layering
# Up to TEACHING_SPEED steps/s every frame shows the state at its step (V, O, the frontier,
# p and R): a class watches each step, and a few images a second cost little.  The throttles
# below apply only above it, where the bytes of a frame-by-frame image really bind.
TEACHING_SPEED = 100.0
IMAGE_BYTES_PER_S = 2_000_000  # ... there a big image lowers the frame rate to stay under this
TEACHING_MIN_FPS = 10.0  # ... but not below this (the loop caps a frame's dt at 0.1 s)
SMALL_IMAGE = 8192  # PNG bytes: images this small are refreshed every frame while playing
IMAGE_SHARE = 0.05  # ... larger ones may cost this share of the path bytes (see _image_due)
DETECT_BATCH_S = 0.5  # while playing fast, new detections are sent at most this often
ROUTE_MIN_S = 0.25  # while playing fast, R is drawn only if walking it takes this long
DISC_SEGMENTS = 96  # the sensing disc's circle
COMPARE_OFFSET = 0.2  # run B's path sits this share of a cell up and right of A's
# Where handover labels sharing a waypoint sit: the first above it, the next below, ...
HANDOVER_ANCHORS = ("bottom-center", "top-center", "center-left", "center-right")


def _mode(snap) -> str:
    return getattr(snap.mode, "value", snap.mode)


def _playing(snap) -> bool:
    return _mode(snap) == "running"


def _fast(snap) -> bool:
    """Playing above teaching speed: only then may the image, the detections, p and R
    trail the agent."""
    return _playing(snap) and float(snap.speed) > TEACHING_SPEED

# -- colours ---------------------------------------------------------------------------------
FREE, TRUTH, DETECTED, FRONTIER, FRONTIER_TRUTH = 0, 1, 2, 3, 4
VISIT0 = 5  # VISIT0 + min(count, HEAT) - 1
HEAT = 6
GRIDLINE = VISIT0 + HEAT
REGION_RGB = (0x1F, 0x3A, 0x93)  # a mosaic's region borders

PALETTE = np.array(
    [
        (0xF6, 0xF5, 0xF0),  # free, unknown
        (0x9A, 0xA3, 0xB5),  # blocked, not yet detected (ground truth)
        (0x1F, 0x1F, 0x24),  # detected obstacle O
        (0xFF, 0xD1, 0x66),  # frontier A(V,G) - O
        (0xC9, 0xA8, 0x5A),  # frontier cell that is blocked (not yet sensed)
        (0xD4, 0xE6, 0xF7),  # visited once
        (0xAC, 0xCB, 0xEC),  # twice
        (0x82, 0xAE, 0xDE),  # 3
        (0x5B, 0x8F, 0xCC),  # 4
        (0x3C, 0x6F, 0xB0),  # 5
        (0x25, 0x4F, 0x8A),  # 6 or more
        (0xD2, 0xD0, 0xC8),  # grid line
    ],
    dtype=np.uint8,
)
PATH_RGB = (0xE6, 0x39, 0x46)
CURVE_RGB = (0x8A, 0x8F, 0x98)
ROUTE_RGB = (0xF7, 0x7F, 0x00)
TARGET_RGB = (0xF7, 0x7F, 0x00)
AGENT_RGB = (0x06, 0xA7, 0x7D)
START_RGB = (0x11, 0x8A, 0xB2)
COMPARE_RGB = (0x7B, 0x2C, 0xBF)  # compare mode's run B: path and agent
HANDOVER_RGB = (0x00, 0x5F, 0x73)  # a mosaic's handover crossings: the B -> C steps
SENSING_RGB = (0x2A, 0x9D, 0x8F)  # the sensing disc around the agent
BLOCK_DETECTED_RGB = (0x2A, 0x2A, 0x30)
BLOCK_TRUTH_RGB = (0x70, 0x7A, 0x90)


def _hex(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(c) for c in rgb)


LEGEND = [
    (_hex(PALETTE[FREE]), "free, not yet known"),
    (_hex(PALETTE[TRUTH]), "blocked, not yet detected (ground truth)"),
    (_hex(PALETTE[DETECTED]), "detected obstacle (O)"),
    (_hex(PALETTE[FRONTIER]), "frontier A(V,G) − O"),
    (_hex(PALETTE[FRONTIER_TRUTH]), "frontier cell that is actually blocked (ground truth)"),
    (_hex(PALETTE[VISIT0]), "visited (V), once"),
    (_hex(PALETTE[VISIT0 + HEAT - 1]), f"visited {HEAT}+ times (revisit heat)"),
    (_hex(PATH_RGB), "modified path (bold; when long, its older part is an image)"),
    (_hex(CURVE_RGB), "original curve (faint)"),
    (_hex(ROUTE_RGB), "target p (box) and route R"),
    (_hex(AGENT_RGB), "agent c"),
    (_hex(START_RGB), "start"),
    (_hex(COMPARE_RGB), "compare: run B's path (thin) and agent"),
    (_hex(SENSING_RGB), "sensing disc of radius s (when shown)"),
]


def legend_html() -> str:
    rows = "".join(
        f'<div style="display:flex;align-items:center;gap:6px;margin:1px 0">'
        f'<span style="display:inline-block;width:14px;height:14px;border-radius:2px;'
        f'border:1px solid #888;background:{colour}"></span>'
        f'<span style="font-size:12px">{text}</span></div>'
        for colour, text in LEGEND
    )
    return f'<div style="padding:2px 8px">{rows}</div>'


# -- PNG -------------------------------------------------------------------------------------
def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def encode_indexed_png(index: np.ndarray, palette: np.ndarray, level: int = 6,
                       alpha: bytes | None = None) -> bytes:
    """An 8-bit palette PNG of ``index`` (H, W) uint8, row 0 first.  Rows equal to the row
    above use the "Up" filter (all zeros), which makes upsampled images nearly free to
    compress.  Exact colours, no smearing, ~10x faster than a generic RGB encoder.
    ``alpha``: one opacity byte per palette entry (a tRNS chunk), for overlays."""
    h, w = index.shape
    raw = np.zeros((h, w + 1), np.uint8)
    same = np.zeros(h, bool)
    if h > 1:
        same[1:] = (index[1:] == index[:-1]).all(axis=1)
    raw[:, 0] = np.where(same, 2, 0)
    raw[~same, 1:] = index[~same]
    header = struct.pack(">IIBBBBB", w, h, 8, 3, 0, 0, 0)
    return b"".join([
        b"\x89PNG\r\n\x1a\n",
        _chunk(b"IHDR", header),
        _chunk(b"PLTE", np.ascontiguousarray(palette, np.uint8).tobytes()),
        _chunk(b"tRNS", alpha) if alpha is not None else b"",
        _chunk(b"IDAT", zlib.compress(raw.tobytes(), level)),
        _chunk(b"IEND", b""),
    ])


def encode_rgba_png(rgba: np.ndarray) -> bytes:
    """A truecolour (RGB or RGBA) PNG, for the canvas picture."""
    img = np.ascontiguousarray(rgba, np.uint8)
    h, w, c = img.shape
    raw = np.zeros((h, w * c + 1), np.uint8)
    raw[:, 1:] = img.reshape(h, w * c)
    colour_type = 6 if c == 4 else 2
    return b"".join([
        b"\x89PNG\r\n\x1a\n",
        _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)),
        _chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)),
        _chunk(b"IEND", b""),
    ])


# -- traffic accounting ----------------------------------------------------------------------
MSG_OVERHEAD = 200  # estimated bytes of a node-creating message besides its arrays
UPDATE_OVERHEAD = 64  # ... of a property update (points, position, visibility, remove)


@dataclass
class Traffic:
    """Bytes this view handed to viser, by layer (array payload + a per-message estimate)."""

    bytes: dict = field(default_factory=dict)
    messages: int = 0

    def add(self, key: str, nbytes: int, messages: int = 1,
            overhead: int = MSG_OVERHEAD) -> None:
        self.bytes[key] = self.bytes.get(key, 0) + int(nbytes) + overhead * messages
        self.messages += messages

    @property
    def total(self) -> int:
        return sum(self.bytes.values())

    def reset(self) -> None:
        self.bytes.clear()
        self.messages = 0


# -- append-only layers ----------------------------------------------------------------------
class _AppendLayer:
    """Append-only geometry (line segments (k, 2, 3) or points (k, 3)) sent in chunks.

    New items go into one of ``fanout`` reusable *slot* nodes: a frame's items overwrite one
    slot's array (a small update message, no node created or removed).  When every slot has
    been used, their items are merged into one *final* node (sent once more) and the slots
    are reused; their stale copies stay drawn until overwritten, which looks the same.
    Final nodes smaller than ``final`` items (slow play: a few items per frame) are merged
    once more, ``fanout1`` at a time.  So an item is sent twice when frames bring at least
    final / fanout items (4 at the defaults), three times below that; appends of ``final``
    items or more go straight into final nodes (sent once).  A run of L items keeps at most
    about fanout + fanout1 + L / final nodes.  ``truncate`` (scrubbing back) re-sends only
    the node it cuts; ``rebuild`` sends everything at once in nodes of up to ``big`` items.
    """

    def __init__(self, view: "SceneView", name: str, kind: str, *, fanout: int = 32,
                 final: int = 128, fanout1: int = 16, big: int = 8192) -> None:
        self.view = view
        self.name = name
        self.kind = kind  # "segments" | "points"
        self.fanout, self.final, self.fanout1, self.big = fanout, final, fanout1, big
        self.slots: list = []  # handles
        self.slot_items: list = []  # (items, start) live in each slot, or None (stale/empty)
        self.next_slot = 0
        self.small: list = []  # final nodes below `final` items, waiting to be merged
        self.done: list = []  # (handle, items, start), never merged again
        self.count = 0  # items drawn
        self._serial = 0
        self.style: dict = {}
        self.visible = True

    # -- nodes
    def _payload(self, items: np.ndarray) -> tuple[np.ndarray, int]:
        if self.kind == "segments":
            pts = np.ascontiguousarray(items, np.float32)
            return pts, pts.nbytes
        prec = self.style.get("precision", "float16")
        pts = np.ascontiguousarray(items, np.float32)
        return pts, items.shape[0] * 3 * (2 if prec == "float16" else 4)

    def _add_node(self, items: np.ndarray, visible: bool | None = None):
        self._serial += 1
        scene = self.view.scene
        name = f"{self.name}/n{self._serial}"
        vis = self.visible if visible is None else visible
        pts, nbytes = self._payload(items)
        if self.kind == "segments":
            handle = scene.add_line_segments(
                name, pts, self.style["color"], thickness=self.style["thickness"],
                thickness_units="screen", visible=vis)
        else:
            handle = scene.add_point_cloud(
                name, pts, self.style["color"], point_size=self.style["size"],
                point_shape=self.style.get("shape", "square"),
                precision=self.style.get("precision", "float16"), point_shading="flat",
                visible=vis)
        self.view.traffic.add(self.name, nbytes + 3, messages=2)  # create + visibility
        return handle

    def _set_items(self, handle, items: np.ndarray) -> None:
        pts, nbytes = self._payload(items)
        handle.points = pts
        self.view.traffic.add(self.name, nbytes, messages=1, overhead=UPDATE_OVERHEAD)

    def _remove(self, handle) -> None:
        handle.remove()
        self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)

    def _set_visible(self, handle, on: bool) -> None:
        if handle.visible != on:
            handle.visible = on
            self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)

    def _all_nodes(self):
        return [n for n in self.done] + [n for n in self.small]

    # -- appending
    def append(self, items: np.ndarray) -> None:
        if len(items) == 0:
            return
        start = self.count
        self.count += len(items)
        if len(items) >= self.final:
            for s in range(0, len(items), self.big):
                part = items[s: s + self.big]
                self.done.append((self._add_node(part), part, start + s))
            return
        if self.next_slot == self.fanout:
            self._merge_slots()
        i = self.next_slot
        self.next_slot += 1
        if i < len(self.slots):
            self._set_items(self.slots[i], items)
            self._set_visible(self.slots[i], self.visible)
            self.slot_items[i] = (items, start)
        else:
            self.slots.append(self._add_node(items))
            self.slot_items.append((items, start))

    def _merge_slots(self) -> None:
        live = [si for si in self.slot_items if si is not None]
        self.next_slot = 0
        if not live:
            return
        live.sort(key=lambda si: si[1])
        merged = np.concatenate([it for it, _ in live])
        node = (self._add_node(merged), merged, live[0][1])
        self.slot_items = [None] * len(self.slot_items)  # stale copies, now in `node`
        if len(merged) >= self.final:
            self.done.append(node)
            return
        self.small.append(node)
        if len(self.small) >= self.fanout1:
            self.small.sort(key=lambda n: n[2])
            items = np.concatenate([it for _, it, _ in self.small])
            for h, _, _ in self.small:
                self._remove(h)
            self.done.append((self._add_node(items), items, self.small[0][2]))
            self.small = []

    # -- going back
    def truncate(self, n: int) -> None:
        """Keep the first ``n`` items: untouched nodes stay, the one cut is re-sent."""
        if n >= self.count:
            return
        kept = []
        for handle, items, start in self._all_nodes():
            if start + len(items) <= n:
                kept.append((handle, items, start))
            else:
                self._remove(handle)
                if start < n:
                    part = items[: n - start].copy()
                    kept.append((self._add_node(part), part, start))
        self.done, self.small = kept, []
        for i, si in enumerate(self.slot_items):
            if si is None:  # stale copies: their items were in merged nodes, maybe cut now
                self._set_visible(self.slots[i], False)
                continue
            items, start = si
            if start + len(items) <= n:
                continue
            if start < n:
                part = items[: n - start].copy()
                self._set_items(self.slots[i], part)
                self.slot_items[i] = (part, start)
            else:
                self._set_visible(self.slots[i], False)
                self.slot_items[i] = None
        # Keep using slots after the live ones only (their order does not matter, but a
        # stale slot must not be mistaken for a live one).
        self.count = n

    def set_visible(self, on: bool) -> None:
        self.visible = bool(on)
        for handle, _, _ in self._all_nodes():
            self._set_visible(handle, self.visible)
        for handle, si in zip(self.slots, self.slot_items):
            self._set_visible(handle, self.visible and si is not None)

    def clear(self) -> None:
        for handle, _, _ in self._all_nodes():
            self._remove(handle)
        for handle in self.slots:
            self._remove(handle)
        self.slots, self.slot_items, self.next_slot = [], [], 0
        self.done, self.small = [], []
        self.count = 0

    def rebuild(self, items: np.ndarray) -> None:
        """Everything at once, in nodes of up to ``big`` items."""
        self.clear()
        self.count = len(items)
        for s in range(0, len(items), self.big):
            part = items[s: s + self.big]
            self.done.append((self._add_node(part), part, s))

    @property
    def nodes(self) -> int:
        return len(self.done) + len(self.small) + len(self.slots)


class _PathImage:
    """The older part of a long modified path, painted into one transparent image.

    In software WebGL every line segment costs every tab every frame (a finished run at
    256 x 256, 99,511 segments, drew at 0.43 frames a second against 16 without them), so on
    grids from PATH_IMAGE_MIN_SIDE the view keeps at most PATH_LIVE_MAX segments as lines and
    paints the rest here: the same line through the same cell centres, one texel (half a
    cell) wide, in an image of two texels a cell shifted a quarter cell down and left, so
    that a texel's centre is each cell's centre.  That keeps the texture small and a power
    of two (512 x 512 at 256 x 256, like the cell image): a tab samples it every frame, and
    in software WebGL a 1024 x 1024 one, or a 513 x 513 one, cost it more.  One
    image node over the whole grid (its centre above the cell image's, so a tab draws them
    in the right order from any camera above the grid), re-sent only when segments are
    painted in or a scrub cuts into it."""

    def __init__(self, view: "SceneView", name: str) -> None:
        self.view = view
        self.name = name
        self.handle = None
        self.raster = np.zeros((0, 0), np.uint8)  # [y, x]: 1 where the path is painted
        self.texel = WORLD  # a texel's side in scene units
        self.baked = 0  # path segments painted
        self.bakes = 0  # images sent
        self.last_png: bytes | None = None
        self.visible = True

    def reset(self, side: int) -> None:
        """A new grid: nothing painted."""
        self.texel = WORLD / (2 * max(side, 1))
        n = 2 * side
        self.raster = np.zeros((n, n), np.uint8)
        self.baked = 0
        if self.handle is not None:
            self.handle.remove()
            self.handle = None
            self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)

    def _paint(self, cen: np.ndarray, cells: np.ndarray) -> None:
        """Paint the segments between consecutive ``cells`` (waypoint indices)."""
        if len(cells) < 2:
            return
        n = self.raster.shape[0]
        # texel k covers [k - 1/2, k + 1/2) texels of the scene: cell x's centre is at 2x + 1.5
        a = cen[cells[:-1], :2].astype(np.float64) / self.texel + 0.5
        b = cen[cells[1:], :2].astype(np.float64) / self.texel + 0.5
        k = np.ceil(np.abs(b - a).max(axis=1)).astype(np.int64) + 1  # a sample a texel
        seg = np.repeat(np.arange(len(a)), k)
        step = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
        t = step / np.repeat(np.maximum(k - 1, 1), k)
        p = a[seg] + (b - a)[seg] * t[:, None]
        k = np.clip(np.floor(p).astype(np.int64), 0, n - 1)
        self.raster[k[:, 1], k[:, 0]] = 1

    def bake(self, cen: np.ndarray, path: np.ndarray, upto: int) -> None:
        """Have exactly the first ``upto`` segments of ``path`` painted, and send the image."""
        if upto == self.baked and self.handle is not None:
            return
        if upto < self.baked:  # scrubbed back into the painted part: paint it again
            self.raster[:] = 0
            self.baked = 0
        self._paint(cen, np.asarray(path[self.baked: upto + 1]))
        self.baked = upto
        png = encode_indexed_png(self.raster, np.array([PATH_RGB, PATH_RGB], np.uint8),
                                 level=1, alpha=b"\x00\xff")
        if self.handle is None:
            size = self.raster.shape[0] * self.texel
            mid = (size - self.texel) / 2  # texel k's centre is at k * texel
            self.handle = self.view.scene.add_image(
                self.name, np.zeros((1, 1, 4), np.uint8), size, size, format="png",
                position=(mid, mid, 0.0), cast_shadow=False,
                receive_shadow=False, visible=self.visible)
            self.view.traffic.add(self.name, 0, messages=2)
        self.handle._data = png  # the props field viser's own image setter writes
        self.view.traffic.add(self.name, len(png), overhead=UPDATE_OVERHEAD)
        self.bakes += 1
        self.last_png = png

    def set_visible(self, on: bool) -> None:
        self.visible = bool(on)
        if self.handle is not None and self.handle.visible != self.visible:
            self.handle.visible = self.visible
            self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)


# -- the view --------------------------------------------------------------------------------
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
        self._block_notice: str | None = None  # e.g. "3D blocks are drawn up to ..."
        self.last_frame_seconds = 0.0
        self.last_build_seconds = 0.0
        self.image_refreshes = 0
        self._snap = None
        self._dirty_style = True
        self._grid_key = None
        self._side = 0
        self._cell = WORLD
        self._order = None
        self._centres = None  # (n, 3) float32 cell centres at z = 0
        self._block = None  # (n,) a mosaic cell's side in finest cells, None on a lattice
        self.region_lines = None  # a mosaic's region borders
        # crossing "handover": (handover j, "A" | "B" | "C" | "BC") -> (key, scene node)
        self.handover_nodes: dict = {}
        self._handover_key = None
        self._curve_nodes: list = []
        self._drawn_path = np.zeros(0, np.int32)
        self._drawn_path_b = np.zeros(0, np.int32)
        self._b_key = None  # (grid key, B's curve, B's iteration) drawn
        self._agent_b_pos = None
        self._centres_b = None
        self._side_b = 0
        self._drawn_detected = None
        self._route_key = None
        self._route_cells: set = set()
        self._det_time = 0.0
        self._marks = None
        self._image_key = None
        self._image_time = 0.0
        self._image_png_len = 0
        self._image_encode_s = 0.0
        self._run_img_bytes = 0
        self._run_path_bytes = 0
        self._blocks_key = None
        self.sensing_disc = None  # the circle node, made when first shown
        self._disc_radius: float | None = None  # share of the region's side, None = hidden
        self._disc_drawn: float | None = None  # radius of the node's points
        self._disc_pos = None
        self._build_static()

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
        self.cells = sc.add_image("/cells", np.zeros((2, 2, 3), np.uint8), WORLD, WORLD,
                                  format="png", position=(WORLD / 2, WORLD / 2, 0.0),
                                  cast_shadow=False, receive_shadow=False)
        self.path = _AppendLayer(self, "/path/seg", "segments")
        self.path_image = _PathImage(self, "/path/image")
        self.path_b = _AppendLayer(self, "/path/b", "segments")
        self.agent_b = None
        self.det = _AppendLayer(self, "/marks/det", "points")
        self.border = sc.add_line_segments(
            "/border", self._square(0, 0, WORLD, WORLD, 0.0), (0x55, 0x55, 0x5C),
            thickness=1.5, thickness_units="screen")
        self.route = None
        self.target = None
        self.agent = None
        self.start = None
        self.blocks = None

    @staticmethod
    def _square(x0, y0, x1, y1, z) -> np.ndarray:
        c = np.array([(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)], np.float32)
        return np.stack([c, np.roll(c, -1, axis=0)], axis=1)

    # ---- public knobs (GUI callbacks call these; the loop redraws)
    def set_show_truth(self, on: bool) -> None:
        with self.lock:
            self.show_truth = bool(on)
            self._image_key = None
            self._blocks_key = None

    def set_show_curve(self, on: bool) -> None:
        with self.lock:
            self.show_curve = bool(on)
            self._dirty_style = True

    def set_3d(self, on: bool) -> None:
        with self.lock:
            self.mode_3d = bool(on)
            self._dirty_style = True
            self._blocks_key = None

    def set_sensing_disc(self, radius: float | None) -> None:
        """Show a circle of ``radius`` (a share of the region's side: s / L, so 1 is the
        whole grid's side) around the agent, or hide it (None)."""
        with self.lock:
            if radius is not None:
                r = float(radius)
                if not (math.isfinite(r) and r > 0):
                    raise ValueError(f"sensing disc: radius {radius!r} must be positive")
                radius = r
            self._disc_radius = radius

    @property
    def sensing_radius(self) -> float | None:
        """The disc's radius in scene units, or None when it is hidden."""
        return None if self._disc_radius is None else self._disc_radius * WORLD

    # ---- geometry helpers
    @property
    def side(self) -> int:
        return self._side

    @property
    def cell_size(self) -> float:
        return self._cell

    def centre(self, v: int) -> tuple[float, float]:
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

    @staticmethod
    def project(camera, world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Screen coordinates (u, v in 0..1, OpenCV image convention) and depth of world
        points (k, 3) as a client's camera (position, wxyz, fov, aspect) sees them."""
        w, x, y, z = np.asarray(camera.wxyz, float)
        rot = np.array([  # camera (OpenCV: +z forward, +y down) to world
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        cam = (np.asarray(world, float) - np.asarray(camera.position, float)) @ rot
        depth = cam[:, 2]
        th = math.tan(float(camera.fov) / 2)
        aspect = float(camera.aspect) if camera.aspect else 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            u = 0.5 + cam[:, 0] / depth / (2 * th * aspect)
            v = 0.5 + cam[:, 1] / depth / (2 * th)
        return u, v, depth

    def cell_centres_world(self, cells) -> np.ndarray:
        cells = np.asarray(cells, float).reshape(-1, 2)
        out = np.zeros((len(cells), 3))
        out[:, :2] = (cells + 0.5) * self._cell
        return out

    def cells_in_screen_rect(self, camera, smin, smax) -> np.ndarray:
        """(k, 2) lattice cells whose centres the client's camera shows inside the screen
        rectangle (OpenCV image coordinates in 0..1).  Works for any camera pose."""
        if self._snap is None:
            return np.zeros((0, 2), np.int64)
        cells = self._snap.cells
        u, v, depth = self.project(camera, self.cell_centres_world(cells))
        u0, v0 = min(smin[0], smax[0]), min(smin[1], smax[1])
        u1, v1 = max(smin[0], smax[0]), max(smin[1], smax[1])
        inside = (depth > 0) & (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)
        return cells[inside].astype(np.int64)

    def camera_pose(self, mode_3d: bool | None = None) -> dict:
        return self.camera_pose_for(self.mode_3d if mode_3d is None else mode_3d)

    @staticmethod
    def camera_pose_for(mode_3d: bool) -> dict:
        """Where a client's camera goes: straight down from far away with a small fov (2D),
        a hair off vertical so "up" on screen is +y; or an oblique view (3D)."""
        c = WORLD / 2
        if mode_3d:
            fov = math.radians(40)
            return dict(position=(c, c - 1.3 * WORLD, 1.2 * WORLD), look_at=(c, 0.47 * WORLD, 0.0),
                        up=(0.0, 0.0, 1.0), fov=fov)
        fov = math.radians(14)
        h = 0.56 * WORLD / math.tan(fov / 2)
        return dict(position=(c, c - 1e-3 * h, h), look_at=(c, c, 0.0), up=(0.0, 0.0, 1.0),
                    fov=fov)

    def apply_camera(self, camera=None) -> None:
        """Point one client's camera (or the initial camera of new clients) at the grid."""
        pose = self.camera_pose()
        target = self.server.initial_camera if camera is None else camera
        target.fov = pose["fov"]
        target.position = pose["position"]
        target.look_at = pose["look_at"]
        if camera is None:
            target.up = pose["up"]
        else:
            target.up_direction = pose["up"]

    # ---- drawing
    def redraw(self) -> None:
        """Draw the last snapshot again (after a style toggle)."""
        with self.lock:
            if self._snap is not None:
                self.draw(self._snap)

    def draw(self, snap) -> None:
        with self.lock:
            t0 = time.perf_counter()
            grid_key = (snap.grid_version, snap.curve, snap.iteration, snap.side,
                        getattr(snap, "regions", None))
            rebuilt = grid_key != self._grid_key
            self._snap = snap
            if rebuilt:
                self._rebuild_grid(snap)
            if self._dirty_style:
                self._apply_style()
            self._update_path(snap)
            self._update_compare(snap)
            self._update_detections(snap)
            self._update_markers(snap)
            self._update_sensing(snap)
            if self._image_due(snap):
                self._update_image(snap)
            self._update_blocks(snap)
            self._update_handover(snap)
            dt = time.perf_counter() - t0
            self.last_frame_seconds = dt
            if rebuilt:
                self.last_build_seconds = dt

    def _rebuild_grid(self, snap) -> None:
        regions = getattr(snap, "regions", None)
        self._grid_key = (snap.grid_version, snap.curve, snap.iteration, snap.side, regions)
        self._side = int(snap.side)
        self._cell = WORLD / self._side
        block = getattr(snap, "cell_block", None)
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
            segs = np.concatenate([self._square(r[0] * WORLD, r[1] * WORLD, r[2] * WORLD,
                                                r[3] * WORLD, Z_ROUTE * WORLD)
                                   for r in regions]).astype(np.float32)
            self.region_lines = self.scene.add_line_segments(
                "/regions", segs, REGION_RGB, thickness=3.0, thickness_units="screen")
            self.traffic.add("regions", segs.nbytes)
        c = self._cell
        px = 900.0 / self._side  # a cell's size on a typical screen
        self.path.style = dict(color=PATH_RGB, thickness=float(np.clip(0.4 * px, 1.6, 6.0)))
        self.det.style = dict(color=tuple(int(v) for v in PALETTE[DETECTED]), size=0.46 * c,
                              shape="square",
                              precision="float32" if self._side >= 256 else "float16")
        # The original curve, faint, where it can be seen.
        for h in self._curve_nodes:
            h.remove()
        self._curve_nodes = []
        k = snap.iteration
        if self._side <= 2 ** CURVE_MAX_ITERATION and len(snap.cells) > 1:
            seg = np.stack([cen[:-1], cen[1:]], axis=1).copy()
            seg[:, :, 2] = Z_CURVE * WORLD
            region = getattr(snap, "cell_region", None)
            if region is not None:
                # A mosaic's curves are one per region: the jump from one region's last
                # waypoint to the next one's first is no part of any curve.
                seg = seg[region[:-1] == region[1:]]
            thick = float(np.clip(0.12 * px, 1.0, 2.5))
            self._curve_nodes.append(self.scene.add_line_segments(
                "/curve/lines", seg, CURVE_RGB, thickness=thick, thickness_units="screen",
                visible=self.show_curve))
            self.traffic.add("curve", seg.nbytes)
        if self._block is None and k <= LABEL_MAX_ITERATION \
                and self._side <= 2 ** LABEL_MAX_ITERATION:
            scale = float(np.clip(px / 70.0, 0.55, 1.0))
            for i, (x, y) in enumerate(snap.cells.tolist()):
                self._curve_nodes.append(self.scene.add_label(
                    f"/curve/labels/{i}", str(i),
                    position=((x + 0.06) * c, (y + 0.94) * c, Z_MARK * WORLD),
                    font_screen_scale=scale, anchor="top-left", visible=self.show_curve))
                self.traffic.add("labels", len(str(i)))
        # Markers sized to the cell, with a floor so they stay visible at iteration 10.
        # (viser draws a point of point_size s about 2 s wide in world units.)
        m = max(0.36 * c, WORLD / 160)
        self._marker_size = m
        sc = self.scene
        self.agent = sc.add_point_cloud(
            "/marks/agent", np.zeros((1, 3), np.float32), AGENT_RGB, point_size=m,
            point_shape="circle", point_shading="flat")
        self.start = sc.add_point_cloud(
            "/marks/start", np.zeros((1, 3), np.float32), START_RGB, point_size=m * 0.8,
            point_shape="diamond", point_shading="flat")
        half = max(0.5 * c, WORLD / 160)
        self.target = sc.add_line_segments(
            "/marks/target", self._square(-half, -half, half, half, 0.0), TARGET_RGB,
            thickness=3.0, thickness_units="screen", visible=False)
        self.route = sc.add_line_segments(
            "/path/route", np.zeros((1, 2, 3), np.float32), ROUTE_RGB,
            thickness=max(2.0, self.path.style["thickness"] * 0.7), thickness_units="screen",
            visible=False)
        self.agent_b = sc.add_point_cloud(
            "/marks/agent_b", np.zeros((1, 3), np.float32), COMPARE_RGB, point_size=m * 0.7,
            point_shape="circle", point_shading="flat", visible=False)
        self.traffic.add("marks", 5 * 64, messages=5)
        # Reset the layers that belong to the old grid.
        self.path.clear()
        self.path_image.reset(self._side)
        self.path_b.clear()
        self._drawn_path_b = np.zeros(0, np.int32)
        self._b_key = None
        self._agent_b_pos = None
        self.det.clear()
        self._drawn_path = np.zeros(0, np.int32)
        self._drawn_detected = np.zeros(len(snap.cells), bool)
        self._route_key = None
        self._marks = None
        self._image_key = None
        self._blocks_key = None
        self._run_img_bytes = self._run_path_bytes = 0
        self._dirty_style = True

    def _apply_style(self) -> None:
        """2D/3D: lift the path and the marks, hide what does not belong to the mode."""
        self._dirty_style = False
        lift = self._block_height() * 0.55 if self.mode_3d else 0.0
        self._frame_path.position = (0.0, 0.0, lift + Z_PATH * WORLD)
        self._frame_marks.position = (0.0, 0.0, lift)
        # In 3D the numbers sit just over the blocks' tops, so none is buried in a block.
        self._frame_labels.position = (0.0, 0.0, self._block_height() * 1.05
                                       if self.mode_3d else 0.0)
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
            parts.append(f"The modified path is long: its last {PATH_LIVE_MAX:,} steps are "
                         "drawn as lines, the earlier ones painted into an image (the same "
                         "red line), so each tab draws it at a cost that does not grow.")
        if self._side > 2 ** CURVE_MAX_ITERATION:
            k = getattr(self._snap, "iteration", None)
            here = f"iteration {k}" if k is not None else f"{self._side}×{self._side}"
            parts.append(f"The original curve is hidden at {here}: its lines are drawn only "
                         f"up to iteration {CURVE_MAX_ITERATION} "
                         f"({2 ** CURVE_MAX_ITERATION}×{2 ** CURVE_MAX_ITERATION}).")
        if self._side_b > PATH_LINES_MAX_SIDE and self._b_key is not None:
            parts.append(f"Compare: run B's path is drawn up to {PATH_LINES_MAX_SIDE}×"
                         f"{PATH_LINES_MAX_SIDE}; at {self._side_b}×{self._side_b} only its "
                         "agent and metrics are shown.")
        if self.mode_3d and self._block_notice:
            parts.append(self._block_notice)
        return " ".join(parts) or None

    def path_lines(self) -> bool:
        return self._side <= PATH_LINES_MAX_SIDE

    def path_image_on(self) -> bool:
        """Whether the older part of a long path is painted into an image (_PathImage)."""
        return PATH_IMAGE_MIN_SIDE <= self._side <= PATH_LINES_MAX_SIDE

    def _update_path(self, snap) -> None:
        if not self.path_lines():
            return
        path = np.asarray(snap.path)
        names = (self.path.name, self.path_image.name)
        before = sum(self.traffic.bytes.get(k, 0) for k in names)
        if self.path_image_on():
            cut = self._sync_long_path(path)
        else:
            cut = self._sync_path(self.path, self._centres, self._drawn_path, path)
        if cut is None:
            return
        if cut:
            self._run_img_bytes = 0
            self._run_path_bytes = 0
        self._run_path_bytes += sum(self.traffic.bytes.get(k, 0) for k in names) - before
        self._drawn_path = path.copy()

    def _sync_long_path(self, path: np.ndarray) -> bool | None:
        """``_sync_path`` for grids where the path image is on: its first
        ``path_image.baked`` segments are painted in the image and the line layer holds the
        ones after; once those would pass PATH_LIVE_MAX, all are painted in."""
        drawn = self._drawn_path
        d = len(drawn)
        if d == len(path) and (d == 0 or (path[-1] == drawn[-1] and np.array_equal(path, drawn))):
            return None
        m = min(d, len(path))
        same = 0  # length of the common prefix
        if m:
            diff = np.flatnonzero(path[:m] != drawn[:m])
            same = m if len(diff) == 0 else int(diff[0])
        cut = same < d
        keep = max((same if cut else d) - 1, 0)  # segments drawn that are still right
        img, total = self.path_image, max(len(path) - 1, 0)
        if keep < img.baked or total - img.baked > PATH_LIVE_MAX:
            self.path.clear()
            img.bake(self._centres, path,
                     total if total - min(keep, img.baked) > PATH_LIVE_MAX else keep)
        else:
            self.path.truncate(keep - img.baked)
        new = path[img.baked + self.path.count:]
        if len(new) > 1:
            self.path.append(np.stack([self._centres[new[:-1]], self._centres[new[1:]]], axis=1))
        return cut

    @staticmethod
    def _sync_path(layer: _AppendLayer, cen: np.ndarray, drawn: np.ndarray,
                   path: np.ndarray) -> bool | None:
        """Bring an append-only path layer from ``drawn`` to ``path``: only the new segments
        are sent; after a scrub back or a new run, the layer is cut back to the common prefix
        first.  Returns None when nothing changed, else whether it was cut."""
        d = len(drawn)
        if d == len(path) and (d == 0 or (path[-1] == drawn[-1] and np.array_equal(path, drawn))):
            return None
        m = min(d, len(path))
        same = 0  # length of the common prefix
        if m:
            diff = np.flatnonzero(path[:m] != drawn[:m])
            same = m if len(diff) == 0 else int(diff[0])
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

    def _update_compare(self, snap) -> None:
        """Run B: its path (own lattice, unit-square coordinates) and its agent."""
        cmp = getattr(snap, "compare", None)
        if cmp is None:
            if self._b_key is not None:
                self.path_b.clear()
                self._drawn_path_b = np.zeros(0, np.int32)
                self._b_key = None
                self._side_b = 0
                self._agent_b_pos = None
                if self.agent_b is not None and self.agent_b.visible:
                    self.agent_b.visible = False
                    self.traffic.add("marks", 0, overhead=UPDATE_OVERHEAD)
            return
        block = getattr(cmp, "cell_block", None)
        key = (self._grid_key, cmp.curve, cmp.iteration, block is None)
        if key != self._b_key:
            self._b_key = key
            self._side_b = int(cmp.side)
            cb = WORLD / self._side_b
            cen = np.zeros((len(cmp.cells), 3), np.float32)
            half = 0.5 if block is None else np.asarray(block)[:, None] / 2.0  # a mosaic
            cen[:, :2] = (np.asarray(cmp.cells) + half) * cb
            # Beside A's path, not over it: where both runs take the same step, B's thinner
            # purple line runs a fifth of a cell up and right of A's red one.
            cen[:, :2] += COMPARE_OFFSET * min(cb, self._cell)
            cen[:, 2] = 0.001 * WORLD  # just above A's path, below the route R
            self._centres_b = cen
            self.path_b.clear()
            self._drawn_path_b = np.zeros(0, np.int32)
            thick = float(self.path.style.get("thickness", 3.0))
            self.path_b.style = dict(color=COMPARE_RGB, thickness=max(1.5, 0.5 * thick))
        if self._side_b <= PATH_LINES_MAX_SIDE:
            path = np.asarray(cmp.path)
            if self._sync_path(self.path_b, self._centres_b, self._drawn_path_b,
                               path) is not None:
                self._drawn_path_b = path.copy()
        x, y, _ = (float(v) for v in self._centres_b[int(cmp.current)])
        pos = (x, y, Z_MARK * WORLD + 0.003 * WORLD)
        if pos != self._agent_b_pos:
            self._agent_b_pos = pos
            self.agent_b.position = pos
            if not self.agent_b.visible:
                self.agent_b.visible = True
            self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)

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
        z = Z_MARK * WORLD
        fast = _fast(snap)
        flicker = fast and snap.speed > 2 * self.frame_rate()
        # p is the target being walked to; between two targets it is the next one, which by
        # Algorithm 1 is min(A(V,G) - O): the first of the (ascending) frontier.  When
        # playing fast, at more than two steps a frame, it would only flicker next to the agent.
        target = snap.target
        if target is None and len(snap.frontier) and _mode(snap) != "finished":
            target = int(snap.frontier[0])
        if flicker:
            target = None
        marks = (snap.current, snap.start, target)
        old = self._marks or (None, None, -1)
        if marks != old:
            self._marks = marks
            if marks[0] != old[0]:
                cx, cy = self.centre(snap.current)
                self.agent.position = (cx, cy, z + 0.002 * WORLD)
                self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
            if marks[1] != old[1]:
                sx, sy = self.centre(snap.start)
                self.start.position = (sx, sy, z)
                self.traffic.add("marks", 12, overhead=UPDATE_OVERHEAD)
            if marks[2] != old[2]:
                if target is None:
                    self.target.visible = False
                else:
                    tx, ty = self.centre(target)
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
                    snap.current in self._route_cells:
                key = self._route_key  # the agent is walking the route already drawn
        if key == self._route_key:
            return
        self._route_key = key
        if key is None:
            if self.route.visible:
                self.route.visible = False
                self.traffic.add("route", 0, overhead=UPDATE_OVERHEAD)
            return
        pts = self._centres[np.asarray(route)].copy()
        pts[:, 2] = (Z_ROUTE - Z_PATH) * WORLD
        seg = np.stack([pts[:-1], pts[1:]], axis=1)
        self._route_cells = set(route)
        self.route.points = seg
        self.route.visible = True
        self.traffic.add("route", seg.nbytes, messages=2, overhead=UPDATE_OVERHEAD)

    def _update_sensing(self, snap) -> None:
        """The sensing disc: made once, its points re-sent when the radius changes, its
        pose when the agent moves (or the grid changes)."""
        r = self._disc_radius
        disc = self.sensing_disc
        if r is None:
            if disc is not None and disc.visible:
                disc.visible = False
                self.traffic.add("sensing", 0, overhead=UPDATE_OVERHEAD)
            return
        if disc is None or r != self._disc_drawn:
            a = np.linspace(0.0, 2 * math.pi, DISC_SEGMENTS + 1)
            ring = np.zeros((DISC_SEGMENTS + 1, 3), np.float32)
            ring[:, 0] = r * WORLD * np.cos(a)
            ring[:, 1] = r * WORLD * np.sin(a)
            seg = np.stack([ring[:-1], ring[1:]], axis=1)
            if disc is None:
                disc = self.sensing_disc = self.scene.add_line_segments(
                    "/marks/sensing", seg, SENSING_RGB, thickness=2.0,
                    thickness_units="screen")
                self._disc_pos = None
                self.traffic.add("sensing", seg.nbytes)
            else:
                disc.points = seg
                self.traffic.add("sensing", seg.nbytes, overhead=UPDATE_OVERHEAD)
            self._disc_drawn = r
        cx, cy = self.centre(snap.current)
        pos = (cx, cy, Z_MARK * WORLD + 0.001 * WORLD)
        if pos != self._disc_pos:
            self._disc_pos = pos
            disc.position = pos
            self.traffic.add("sensing", 12, overhead=UPDATE_OVERHEAD)
        if not disc.visible:
            disc.visible = True
            self.traffic.add("sensing", 0, overhead=UPDATE_OVERHEAD)

    def frame_rate(self, speed: float | None = None) -> float:
        """Frames per second the viewer loop draws at while playing: 60 on grids up to
        128 x 128; from 256 x 256 on, where each frame's message overhead counts, 30, or down
        to 20 when playing under 480 steps/s so that a frame carries at least 16 moves.  At
        teaching speeds every frame carries a new cell image, so a big one (iteration 10:
        about 200 KB) lowers the rate to keep within IMAGE_BYTES_PER_S."""
        if speed is None:
            speed = self._snap.speed if self._snap is not None else 1e9
        fps = 60.0 if self._side <= 128 else float(np.clip(speed / 16.0, 20.0, 30.0))
        if speed <= TEACHING_SPEED and self._image_png_len > 0:
            fps = min(fps, max(TEACHING_MIN_FPS, IMAGE_BYTES_PER_S / self._image_png_len))
        return fps

    # image
    def _image_due(self, snap) -> bool:
        key = (snap.version, self.show_truth)
        if key == self._image_key:
            return False
        if not _fast(snap) or self._image_key is None:
            return True  # paused, stepping or at teaching speed: draw at once
        now = self.clock()
        if now - self._image_time < max(1 / 30, 4 * self._image_encode_s):
            return False
        if self._image_png_len <= SMALL_IMAGE:
            return True
        if not self.path_lines():  # the image is the path: refresh it about once a second
            return now - self._image_time >= max(1.0, 8 * self._image_encode_s)
        # Played fast, the path and the detections show the motion; the cell image (visit
        # heat, frontier) follows as a byte budget allows: IMAGE_SHARE of the path bytes
        # sent in this run plus two images, so big grids do not re-send it every frame.
        return self._run_img_bytes + self._image_png_len <= \
            IMAGE_SHARE * self._run_path_bytes + 2 * self._image_png_len

    def cell_states(self, snap) -> np.ndarray:
        """Palette index of every waypoint."""
        n = len(snap.cells)
        s = np.zeros(n, np.uint8)
        blocked = np.asarray(snap.blocked, bool)
        if self.show_truth:
            s[blocked] = TRUTH
        fr = np.asarray(snap.frontier, np.int64)
        if len(fr):
            s[fr] = np.where(blocked[fr] & self.show_truth, FRONTIER_TRUTH, FRONTIER)
        s[np.asarray(snap.detected, bool)] = DETECTED
        vc = np.asarray(snap.visit_count)
        vis = vc > 0
        s[vis] = (VISIT0 - 1 + np.minimum(vc[vis], HEAT)).astype(np.uint8)
        return s

    def image_index(self, snap) -> np.ndarray:
        """The (H, W) palette-index texture: cell (x, y) at [y, x], upsampled for small grids,
        with grid lines when a cell is at least 8 texels wide."""
        img = self.cell_states(snap)[self._order]
        f = max(1, TEXTURE_TARGET // self._side)
        if f > 1:
            img = np.repeat(np.repeat(img, f, axis=0), f, axis=1)
        if self._block is not None:  # a mosaic: lines where one (maybe coarse) cell ends
            own = self._order
            if f > 1:
                own = np.repeat(np.repeat(own, f, axis=0), f, axis=1)
            edge = np.zeros(own.shape, bool)
            edge[1:, :] |= own[1:, :] != own[:-1, :]
            edge[:, 1:] |= own[:, 1:] != own[:, :-1]
            if f >= 4:
                img[edge] = GRIDLINE
            return img
        if f >= 8:  # thin grid lines on each cell's low edges, and the far border
            w = max(1, f // 32)
            for o in range(w):
                img[o::f, :] = GRIDLINE
                img[:, o::f] = GRIDLINE
            img[-w:, :] = GRIDLINE
            img[:, -w:] = GRIDLINE
        return img

    def _update_image(self, snap) -> None:
        t0 = time.perf_counter()
        img = self.image_index(snap)
        # zlib level: tight when idle, fast while playing (a frame has a few ms).
        level = 6 if img.size <= 1 << 16 or (not _playing(snap) and img.size <= 1 << 18) \
            else (3 if img.size <= 1 << 18 else 1)
        png = encode_indexed_png(img, PALETTE, level=level)
        self.cells._data = png  # the props field viser's own image setter writes
        self._image_encode_s = time.perf_counter() - t0
        self._image_time = self.clock()
        self._image_png_len = len(png)
        self._run_img_bytes += len(png)
        self._image_key = (snap.version, self.show_truth)
        self.image_refreshes += 1
        self.traffic.add("image", len(png))
        self.last_png = png

    # 3D blocks
    def _update_blocks(self, snap) -> None:
        if not self.mode_3d:
            if self.blocks is not None:
                self.blocks.remove()
                self.blocks = None
                self._blocks_key = None
            return
        blocked = np.asarray(snap.blocked, bool)
        det = np.asarray(snap.detected, bool)
        show = (blocked | det) if self.show_truth else det
        # Played fast, the blocks follow the (throttled) image.  At teaching speeds the
        # image changes every step, the blocks only when O (or the map) does: key on those.
        key = (self._grid_key, self.show_truth) + (
            (self._image_key,) if _fast(snap) else
            (zlib.crc32(np.packbits(show).tobytes()), zlib.crc32(np.packbits(det).tobytes())))
        if key == self._blocks_key:
            return
        self._blocks_key = key
        idx = np.flatnonzero(show)
        if len(idx) > MAX_BLOCKS:
            self._block_notice = (f"3D: {len(idx):,} obstacles is more than the "
                                  f"{MAX_BLOCKS:,} drawn as blocks; they are shown flat")
            if self.blocks is not None:
                self.blocks.remove()
                self.blocks = None
            return
        self._block_notice = None
        if len(idx) == 0:
            if self.blocks is not None:
                self.blocks.remove()
                self.blocks = None
            return
        h = self._block_height()
        c = self._cell * 0.96
        verts = np.array([[x, y, z] for z in (0, h) for y in (-c / 2, c / 2)
                          for x in (-c / 2, c / 2)], np.float32)
        faces = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                          [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]],
                         np.uint32)
        pos = self._centres[idx].copy()
        cols = np.where(det[idx, None], np.array(BLOCK_DETECTED_RGB, np.uint8),
                        np.array(BLOCK_TRUTH_RGB, np.uint8)).astype(np.uint8)
        wxyz = np.tile(np.array([1, 0, 0, 0], np.float32), (len(idx), 1))
        scales = None
        if self._block is not None:  # a mosaic: each block as wide as its cell
            scales = np.ones((len(idx), 3), np.float32)
            scales[:, :2] = self._block[idx, None]
        if scales is None and self.blocks is not None \
                and len(self.blocks.batched_positions) == len(idx):
            self.blocks.batched_positions = pos
            self.blocks.batched_colors = cols
            self.traffic.add("blocks", pos.nbytes + cols.nbytes, messages=2)
            return
        if self.blocks is not None:
            self.blocks.remove()
        self.blocks = self.scene.add_batched_meshes_simple(
            "/blocks", verts, faces, batched_wxyzs=wxyz, batched_positions=pos,
            batched_colors=cols, flat_shading=True, cast_shadow=False, receive_shadow=False,
            lod="off", **({} if scales is None else {"batched_scales": scales}))
        self.traffic.add("blocks", verts.nbytes + faces.nbytes + pos.nbytes + cols.nbytes
                         + wxyz.nbytes)

    # ---- a mosaic's handover crossing
    def _update_handover(self, snap) -> None:
        """The handovers A -> B -> C of the run so far, each point labelled from the event
        the agent reached it at (scrubbing back takes them away again), and the B -> C
        step drawn once the agent has crossed."""
        cen = self._centres
        t = int(snap.t)
        want: dict[tuple, tuple] = {}
        handovers = getattr(snap, "handovers", ())
        # Labels on one waypoint (C1 is often A2: the region entered at C is left from
        # there) go on different sides of it instead of on top of each other.
        sharing: dict[int, list] = {}
        for j, (_region, a, b, c, *_t) in enumerate(handovers):
            for name, v in (("A", a), ("B", b), ("C", c)):
                sharing.setdefault(int(v), []).append((j, name))
        if cen is not None:
            for j, (_region, a, b, c, t_a, t_b, t_c) in enumerate(handovers):
                for name, v, at in (("A", a, t_a), ("B", b, t_b), ("C", c, t_c)):
                    if t >= at:
                        side = sharing[int(v)].index((j, name))
                        anchor = HANDOVER_ANCHORS[min(side, len(HANDOVER_ANCHORS) - 1)]
                        want[(j, name)] = (v, anchor if len(sharing[int(v)]) > 1
                                           else "center-center")
                if t >= t_c:
                    want[(j, "BC")] = (b, c)
        key = (self._grid_key, tuple(sorted(want.items())))
        if key == self._handover_key:
            return
        self._handover_key = key
        for k in [k for k in self.handover_nodes if k not in want
                  or self.handover_nodes[k][0] != (self._grid_key, want[k])]:
            self.handover_nodes.pop(k)[1].remove()
        for (j, name), cells in want.items():
            if (j, name) in self.handover_nodes:
                continue
            if name == "BC":
                seg = np.stack([cen[cells[0]], cen[cells[1]]])[None].copy()
                seg[:, :, 2] = Z_ROUTE * WORLD
                node = self.scene.add_line_segments(
                    f"/handover/{j}/BC", seg, HANDOVER_RGB, thickness=4.0,
                    thickness_units="screen")
                self.traffic.add("handover", seg.nbytes)
            else:
                x, y = (float(u) for u in cen[cells[0], :2])
                node = self.scene.add_label(
                    f"/handover/{j}/{name}", f"{name}{j + 1}", position=(x, y, Z_MARK * WORLD),
                    font_screen_scale=0.9, anchor=cells[1])
            self.handover_nodes[(j, name)] = ((self._grid_key, cells), node)

    # ---- stats
    def stats(self) -> dict:
        return {
            "path_nodes": self.path.nodes,
            "path_segments": self.path.count + self.path_image.baked,
            "path_line_segments": self.path.count,
            "path_image_segments": self.path_image.baked,
            "path_image_bakes": self.path_image.bakes,
            "compare_path_segments": self.path_b.count,
            "detection_nodes": self.det.nodes,
            "image_refreshes": self.image_refreshes,
            "image_png_bytes": self._image_png_len,
            "traffic_bytes": dict(self.traffic.bytes),
            "traffic_total": self.traffic.total,
        }

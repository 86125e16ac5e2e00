"""The original curve, drawn faint where it can be seen (iteration <= 7), with the waypoint
numbers as labels at iteration <= 4.

From 64 x 64 (``CURVE_IMAGE_MIN_SIDE``) a lattice's curve is one transparent palette PNG
instead of line segments: Chromium's software GL (SwiftShader) pays per segment, and the
4,096 segments of iteration 6 held a tab to about 5 frames a second while playing
(``benchmarks/bench_fps.py``; docs/performance.md).  The curve never changes during a
run, so the texture decoding frames late (``cells.py``) does not matter here."""

from __future__ import annotations

import numpy as np

from .append import Traffic
from .geometry import WORLD, Z_CURVE, Z_MARK
from .palette import CURVE_RGB
from .png import encode_indexed_png

CURVE_MAX_ITERATION = 7  # draw the original curve's lines up to here (16,384 cells)
LABEL_MAX_ITERATION = 4  # waypoint numbers up to here (256 labels)
CURVE_IMAGE_MIN_SIDE = 64  # from here a lattice's curve is an image, not lines
CURVE_TEXELS = 1024  # the curve image's side in texels
LABELS = "/curve/labels"
LABEL_Z = Z_MARK * WORLD  # 2D: over the path, seen from straight above
FLOOR_Z = 0.001 * WORLD  # 3D: on the floor (lifted as high as the 2D marks, seen from the
# side, a number's corner sat past its cell's far edge)


def draw_curve(scene, traffic: Traffic, snap, cen: np.ndarray, c: float, px: float, *,
               mosaic: bool, visible: bool, label_scale: float = 1.0,
               root: str = "/curve") -> list:
    """The curve's line node and label nodes for the snapshot's grid: cell centres ``cen``,
    cell side ``c`` in scene units, about ``px`` pixels on screen; under ``root`` (run B's
    own grid draws its curve under its own, ``compare_grid.CompareGrid``)."""
    side = int(snap.side)
    nodes: list = []
    k = snap.iteration
    if (side <= 2 ** CURVE_MAX_ITERATION and len(snap.cells) > 1 and not mosaic
            and side >= CURVE_IMAGE_MIN_SIDE):
        png = curve_png(np.asarray(snap.cells), side)
        node = scene.add_image(f"{root}/image", np.zeros((2, 2, 3), np.uint8), WORLD, WORLD,
                               format="png", position=(WORLD / 2, WORLD / 2,
                                                       Z_CURVE * WORLD),
                               cast_shadow=False, receive_shadow=False, visible=visible)
        node._data = png  # the props field viser's own image setter writes (as cells.py)
        nodes.append(node)
        traffic.add("curve", len(png))
    elif side <= 2 ** CURVE_MAX_ITERATION and len(snap.cells) > 1:
        seg = np.stack([cen[:-1], cen[1:]], axis=1).copy()
        seg[:, :, 2] = Z_CURVE * WORLD
        region = snap.cell_region
        if region is not None:
            # A mosaic's curves are one per region: the jump from one region's last
            # waypoint to the next one's first is no part of any curve.
            seg = seg[region[:-1] == region[1:]]
        thick = float(np.clip(0.12 * px, 1.0, 2.5))
        nodes.append(scene.add_line_segments(
            f"{root}/lines", seg, CURVE_RGB, thickness=thick, thickness_units="screen",
            visible=visible))
        traffic.add("curve", seg.nbytes)
    labels = LABELS if root == "/curve" else f"{root}/labels"
    if not mosaic and k <= LABEL_MAX_ITERATION \
            and side <= 2 ** LABEL_MAX_ITERATION:
        scale = float(np.clip(px / 70.0, 0.55, 1.0)) * label_scale
        for i, (x, y) in enumerate(snap.cells.tolist()):
            nodes.append(scene.add_label(
                f"{labels}/{i}", str(i),
                position=((x + 0.06) * c, (y + 0.94) * c, LABEL_Z),
                font_screen_scale=scale, anchor="top-left", visible=visible))
            traffic.add("labels", len(str(i)))
    return nodes


def curve_index(cells: np.ndarray, side: int, texels: int = CURVE_TEXELS) -> np.ndarray:
    """(texels, texels) uint8: 1 on the curve (a line from the centre of each waypoint to
    the next one's, a jump too, about 1/16 of a cell wide), 0 elsewhere; cell (x, y) at rows
    [y*f, (y+1)*f) (an image's row 0 lies at -y)."""
    f = max(1, texels // side)
    n = side * f
    img = np.zeros((n, n), np.uint8)
    w = max(1, f // 16)
    c = np.asarray(cells, np.int64) * f + f // 2 - w // 2  # each cell's centre texel
    a, d = c[:-1], c[1:] - c[:-1]
    length = np.abs(d).max(axis=1) + 1  # texels along each segment
    seg = np.repeat(np.arange(len(a)), length)
    start = np.cumsum(length) - length
    t = (np.arange(len(seg)) - start[seg]) / np.maximum(length[seg] - 1, 1)
    xy = np.rint(a[seg] + t[:, None] * d[seg]).astype(np.int64)
    for ox in range(w):
        for oy in range(w):
            img[np.clip(xy[:, 1] + oy, 0, n - 1), np.clip(xy[:, 0] + ox, 0, n - 1)] = 1
    return img


def curve_png(cells: np.ndarray, side: int) -> bytes:
    """The curve as a palette PNG: transparent, and the curve's grey a little see-through."""
    palette = np.array([(0, 0, 0), CURVE_RGB], np.uint8)
    return encode_indexed_png(curve_index(cells, side), palette, alpha=bytes([0, 230]))


def lift_labels(nodes: list, blocks: np.ndarray | None, top: float) -> None:
    """Put each waypoint number in its own cell in the 3D view of a 2D map: on a block's top
    (height ``top``) where ``blocks`` says the cell is drawn as one, else on the floor; all
    on the floor when ``blocks`` is None (2D).  Its corner stays the cell's far left one,
    so the number reads inside the cell (from the camera, a number lifted over a free cell
    sat about a row up, and the left column's outside the grid)."""
    for h in nodes:
        name = getattr(h, "name", "")
        if not name.startswith(LABELS + "/"):
            continue
        i = int(name.rsplit("/", 1)[1])
        z = LABEL_Z if blocks is None else (top if i < len(blocks) and blocks[i] else
                                            FLOOR_Z)
        x, y, z0 = h.position
        if z0 != z:
            h.position = (x, y, z)

"""The original curve, drawn faint where it can be seen (iteration <= 7), with the waypoint
numbers at iteration <= 4 (one mesh in 2D, ``numbers.py``; labels in 3D).

From 64 x 64 (``CURVE_IMAGE_MIN_SIDE``) a lattice's curve is one unlit mesh of GL lines
(``glb.py``) instead of line segments or an image: Chromium's software GL
(SwiftShader) pays per line segment (the 4,096 segments of iteration 6 held a tab to about
5 frames a second while playing) and for every pixel a whole-grid transparent image covers,
while GL lines cover only the curve's own pixels (``benchmarks/bench_fps.py``;
docs/performance.md).  The curve never changes during a run, so the mesh being parsed
frames after its message (``cells.py``) does not matter here."""

from __future__ import annotations

import numpy as np

from .append import Traffic
from .geometry import PX_WORLD, WORLD, Z_CURVE, Z_MARK
from .glb import segments, unlit_glb
from .numbers import SLOT_H, numbers_glb
from .palette import CURVE_RGB

CURVE_MAX_ITERATION = 7  # draw the original curve's lines up to here (16,384 cells)
LABEL_MAX_ITERATION = 4  # waypoint numbers up to here (256 labels)
CURVE_IMAGE_MIN_SIDE = 64  # from here a lattice's curve is GL lines (glb.py), not segments
LABELS = "/curve/labels"
LABEL_Z = Z_MARK * WORLD  # 2D: over the path, seen from straight above
FLOOR_Z = 0.001 * WORLD  # 3D: on the floor (lifted as high as the 2D marks, seen from the
# side, a number's corner sat past its cell's far edge)


def draw_curve(scene, traffic: Traffic, snap, cen: np.ndarray, c: float, px: float, *,
               mosaic: bool, visible: bool, label_scale: float = 1.0,
               root: str = "/curve", as_labels: bool = False) -> list:
    """The curve's line node and label nodes for the snapshot's grid: cell centres ``cen``,
    cell side ``c`` in scene units, about ``px`` pixels on screen; under ``root`` (run B's
    own grid draws its curve under its own, ``compare_grid.CompareGrid``); the numbers as
    labels with ``as_labels`` (``draw_numbers``)."""
    side = int(snap.side)
    nodes: list = []
    if (side <= 2 ** CURVE_MAX_ITERATION and len(snap.cells) > 1 and not mosaic
            and side >= CURVE_IMAGE_MIN_SIDE):
        glb = curve_glb(np.asarray(snap.cells), side)
        nodes.append(scene.add_glb(f"{root}/mesh", glb, cast_shadow=False,
                                   receive_shadow=False, visible=visible))
        traffic.add("curve", len(glb))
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
    nodes += draw_numbers(scene, traffic, snap, c, px, mosaic=mosaic, visible=visible,
                          label_scale=label_scale, root=root, as_labels=as_labels)
    return nodes


def has_numbers(snap, mosaic: bool) -> bool:
    return (not mosaic and snap.iteration <= LABEL_MAX_ITERATION
            and int(snap.side) <= 2 ** LABEL_MAX_ITERATION)


def draw_numbers(scene, traffic: Traffic, snap, c: float, px: float, *, mosaic: bool,
                 visible: bool, label_scale: float = 1.0, root: str = "/curve",
                 as_labels: bool = False) -> list:
    """The waypoint numbers (iteration <= 4): one mesh (``numbers.py``), or with
    ``as_labels`` (the 3D view, ``lift_labels``) a label per waypoint."""
    if not has_numbers(snap, mosaic):
        return []
    scale = float(np.clip(px / 70.0, 0.55, 1.0)) * label_scale
    if not as_labels:
        # a label's text was about 10 px tall at scale 1 on an 800 px canvas; its box
        # stays under a third of its cell
        font_px = min(scale * PX_WORLD * 10 / 7, 0.3 * c / SLOT_H)
        glb = numbers_glb(np.asarray(snap.cells), c, font_px, LABEL_Z)
        traffic.add("labels", len(glb))
        return [scene.add_glb(f"{root}/numbers", glb, cast_shadow=False,
                              receive_shadow=False, visible=visible)]
    labels = LABELS if root == "/curve" else f"{root}/labels"
    nodes = []
    for i, (x, y) in enumerate(snap.cells.tolist()):
        nodes.append(scene.add_label(
            f"{labels}/{i}", str(i),
            position=((x + 0.06) * c, (y + 0.94) * c, LABEL_Z),
            font_screen_scale=scale, anchor="top-left", visible=visible))
        traffic.add("labels", len(str(i)))
    return nodes


def is_number(node) -> bool:
    """Whether a node of ``draw_curve``'s is a waypoint number (its mesh or a label)."""
    name = str(getattr(node, "name", ""))
    return name.endswith("/numbers") or "/labels/" in name


def curve_glb(cells: np.ndarray, side: int) -> bytes:
    """The curve as GL lines from each waypoint's centre to the next one's (a jump too),
    one pixel wide at any zoom: at zoom 1 as wide as the 1/10 of a cell of the flat quads
    they replace, for half the software GL time a frame (``glb.py``)."""
    c = WORLD / side
    centres = (np.asarray(cells, np.float64) + 0.5) * c
    return unlit_glb([(segments(centres[:-1], centres[1:], Z_CURVE * WORLD), None,
                       CURVE_RGB)])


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

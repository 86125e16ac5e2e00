"""The cell texture: every cell's palette index (its state), laid out as the (H, W) image
the scene shows, upsampled for small grids and with grid lines."""

from __future__ import annotations

import numpy as np

from .palette import (DETECTED, FRONTIER, FRONTIER_TRUTH, GRIDLINE, HEAT, OPENED, SPAN, TINT0,
                      TRUTH, VISIT0)

TEXTURE_TARGET = 512  # small grids are upsampled to about this many texels a side


def cell_states(snap, show_truth: bool, tint=lambda i: TINT0 + i) -> np.ndarray:
    """Palette index of every waypoint; ``tint(i)``: agent i's segment tint (run B's
    agents have their own, ``palette.tint_b``)."""
    n = len(snap.cells)
    s = np.zeros(n, np.uint8)
    # Several agents: each free cell of a segment in its faint tint (one agent, as on a
    # map that changes with time, owns the whole curve: no tint).
    for a in snap.agents if len(snap.agents) > 1 else ():
        if a.segment is not None:
            s[a.segment[0]: a.segment[1] + 1] = tint(a.index)
    blocked = np.asarray(snap.blocked, bool)
    if show_truth:
        s[blocked] = TRUTH
    fr = np.asarray(snap.frontier, np.int64)
    if len(fr):
        s[fr] = np.where(blocked[fr] & show_truth, FRONTIER_TRUTH, FRONTIER)
    detected = np.asarray(snap.detected, bool)
    s[detected] = DETECTED
    if show_truth:
        s[opened_cells(snap)] = OPENED
    vc = np.asarray(snap.visit_count)
    vis = vc > 0
    s[vis] = (VISIT0 - 1 + np.minimum(vc[vis], HEAT)).astype(np.uint8)
    spans = getattr(snap, "spans", None)
    if show_truth and spans is not None:  # the truth at the cursor's step, over the belief
        s[np.asarray(spans, bool)] = SPAN
    return s


def opened_cells(snap) -> np.ndarray:
    """(n,) bool: detected cells that are open at the snapshot's step (``palette.OPENED``):
    free in the truth, no span and no mover on them."""
    open_now = np.asarray(snap.detected, bool) & ~np.asarray(snap.blocked, bool)
    spans = getattr(snap, "spans", None)
    if spans is not None:
        open_now &= ~np.asarray(spans, bool)
    movers = getattr(snap, "movers", None)
    if movers is not None and len(movers):
        m = np.asarray(movers)
        open_now[m[m >= 0]] = False
    return open_now


def image_index(states: np.ndarray, order: np.ndarray, side: int,
            block: np.ndarray | None, lines: bool = True) -> np.ndarray:
    """The (H, W) palette-index texture: cell (x, y) at [y, x], upsampled for small grids,
    with grid lines when a cell is at least 8 texels wide (and ``lines``)."""
    img = states[order]
    f = max(1, TEXTURE_TARGET // side)
    if f > 1:
        img = np.repeat(np.repeat(img, f, axis=0), f, axis=1)
    if block is not None:  # a mosaic: lines where one (maybe coarse) cell ends
        own = order
        if f > 1:
            own = np.repeat(np.repeat(own, f, axis=0), f, axis=1)
        edge = np.zeros(own.shape, bool)
        edge[1:, :] |= own[1:, :] != own[:-1, :]
        edge[:, 1:] |= own[:, 1:] != own[:, :-1]
        if f >= 4:
            img[edge] = GRIDLINE
        return img
    if f >= 8 and lines:  # thin grid lines on each cell's low edges, and the far border
        w = max(1, f // 32)
        for o in range(w):
            img[o::f, :] = GRIDLINE
            img[:, o::f] = GRIDLINE
        img[-w:, :] = GRIDLINE
        img[:, -w:] = GRIDLINE
    return img

"""Presentation mode's cell colours (issue 22 §2: a projector washes pale shades out): the
palette with white free cells, black detected obstacles, a saturated frontier, a darker
ground truth and grid, and a visit ramp from a clear blue to navy.  Every other index (the
agents' tints, a span's brown) is the palette's own, so a change there carries over."""

from __future__ import annotations

import numpy as np

from .palette import (DETECTED, FREE, FRONTIER, FRONTIER_TRUTH, GRIDLINE, HEAT, PALETTE,
                      TRUTH, VISIT0)

PRESENTATION_SCALE = 1.6  # markers, path width and waypoint numbers in presentation mode


def high_contrast(palette: np.ndarray = PALETTE) -> np.ndarray:
    p = np.array(palette, np.uint8, copy=True)
    p[FREE] = (0xFF, 0xFF, 0xFF)
    p[TRUTH] = (0x6B, 0x72, 0x80)
    p[DETECTED] = (0x00, 0x00, 0x00)
    p[FRONTIER] = (0xFF, 0xC2, 0x00)
    p[FRONTIER_TRUTH] = (0xA8, 0x76, 0x00)
    ramp = np.linspace((0x9E, 0xCA, 0xF0), (0x08, 0x30, 0x6B), HEAT)
    p[VISIT0: VISIT0 + HEAT] = np.round(ramp).astype(np.uint8)
    p[GRIDLINE] = (0x55, 0x55, 0x55)
    return p


HIGH_CONTRAST = high_contrast()

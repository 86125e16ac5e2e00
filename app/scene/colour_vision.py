"""How far apart two colours look, to a viewer with normal colour vision and to one with
deuteranopia: the palette's checks (``palette.ROLE_COLOURS``) and its tests.

Deuteranopia is simulated with Machado, Oliveira & Fernandes (2009), "A Physiologically-based
Model for Simulation of Color Vision Deficiency" (IEEE TVCG 15(6)), severity 1.0: one 3x3
matrix on linear sRGB.  Distance is CIE76 Delta E in CIELAB (D65): about 2.3 is the least
difference a viewer notices; markers on a projector need far more (the palette asks for 20
between roles shown together)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

# Machado et al. (2009), Table 1, deuteranomaly at severity 1.0 (deuteranopia).
DEUTERANOPIA = np.array([[0.367322, 0.860646, -0.227968],
                         [0.280085, 0.672501, 0.047413],
                         [-0.011820, 0.042940, 0.968881]])
_SRGB_TO_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375],
                         [0.2126729, 0.7151522, 0.0721750],
                         [0.0193339, 0.1191920, 0.9503041]])
_WHITE = _SRGB_TO_XYZ.sum(axis=1)


def _linear(rgb) -> np.ndarray:
    c = np.asarray(rgb, float).reshape(-1, 3) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def lab(rgb, *, deuteranopia: bool = False) -> np.ndarray:
    """(k, 3) CIELAB of (k, 3) 8-bit sRGB colours, as seen with deuteranopia if asked."""
    lin = _linear(rgb)
    if deuteranopia:
        lin = np.clip(lin @ DEUTERANOPIA.T, 0.0, 1.0)
    t = (lin @ _SRGB_TO_XYZ.T) / _WHITE
    d = 6 / 29
    f = np.where(t > d ** 3, np.cbrt(t), t / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]),
                     200 * (f[:, 1] - f[:, 2])], axis=1)


def delta_e(a, b, *, deuteranopia: bool = False) -> float:
    """CIE76 distance between two 8-bit sRGB colours."""
    la, lb = lab([a, b], deuteranopia=deuteranopia)
    return float(np.linalg.norm(la - lb))


def closest_pair(colours: Sequence, *, deuteranopia: bool = False) -> tuple[float, int, int]:
    """(distance, i, j): the two of ``colours`` that look most alike."""
    pts = lab(colours, deuteranopia=deuteranopia)
    best = (float("inf"), -1, -1)
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            d = float(np.linalg.norm(pts[i] - pts[j]))
            if d < best[0]:
                best = (d, i, j)
    return best

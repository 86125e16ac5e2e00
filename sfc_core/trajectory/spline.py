"""``spline``: placeholder until the smoothing spline lands (next commits)."""

from __future__ import annotations

import numpy as np


def spline_trajectory(centres: np.ndarray, big_r: float, spacing: float):
    raise NotImplementedError("method: spline is not built yet")

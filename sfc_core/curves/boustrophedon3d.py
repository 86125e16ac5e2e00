"""Boustrophedon (lawnmower) path in 3D: the 2D lawnmower layer by layer, the 3D baseline.

Layer z = 0 is the 2D ``boustrophedon`` (rows bottom to top, alternating direction); each
next layer runs the previous one backwards, so it starts right above where that one ended
and consecutive voxels are always face neighbours.
"""

from __future__ import annotations

import numpy as np

from .boustrophedon import boustrophedon_cells


def boustrophedon3d_cells(iteration: int) -> np.ndarray:
    """(8**iteration, 3) int32 array: the (x, y, z) voxel of every waypoint index."""
    side = 1 << iteration
    layer = boustrophedon_cells(iteration)
    out = np.empty((side, side * side, 3), dtype=np.int32)
    out[0::2, :, :2] = layer
    out[1::2, :, :2] = layer[::-1]
    out[:, :, 2] = np.arange(side, dtype=np.int32)[:, None]
    return out.reshape(-1, 3)

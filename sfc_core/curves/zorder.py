"""Z-order (Morton) curve: interleave the bits of x and y.

Not continuous: consecutive waypoints can be far apart.  The planner still only moves between
4-neighbours, so the jumps become shortest routes (Algorithm 1 needs no continuity).
"""

from __future__ import annotations

import numpy as np


def zorder_cells(iteration: int) -> np.ndarray:
    d = np.arange(1 << (2 * iteration), dtype=np.int64)
    x = np.zeros_like(d)
    y = np.zeros_like(d)
    for bit in range(iteration):
        x |= ((d >> (2 * bit)) & 1) << bit
        y |= ((d >> (2 * bit + 1)) & 1) << bit
    return np.stack([x, y], axis=1).astype(np.int32)

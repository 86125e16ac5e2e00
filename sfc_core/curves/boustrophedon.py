"""Boustrophedon (lawnmower) path: rows bottom to top, alternating direction.

The paper's Discussion (Sec. IV-B) contrasts the SFC strategy with the lawnmower path, so it
is here as the baseline order on the same 2^k x 2^k grid.
"""

from __future__ import annotations

import numpy as np


def boustrophedon_cells(iteration: int) -> np.ndarray:
    side = 1 << iteration
    d = np.arange(side * side, dtype=np.int64)
    y = d // side
    x = d % side
    x = np.where(y % 2 == 1, side - 1 - x, x)
    return np.stack([x, y], axis=1).astype(np.int32)

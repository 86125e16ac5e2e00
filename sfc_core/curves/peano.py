"""Peano curve on a 3^k x 3^k grid.

Peano's original construction (G. Peano, "Sur une courbe, qui remplit toute une aire plane",
Math. Ann. 36, 1890): order j + 1 is nine copies of order j visited in serpentine order,
column by column (up the first, down the second, up the third).  A copy is mirrored in x when
its block row is odd and in y when its block column is odd, so each copy starts next to where
the previous one ended.  Index 0 is at (0, 0), the last index at (3^k - 1, 3^k - 1), and
consecutive cells are 4-neighbours.
"""

from __future__ import annotations

import numpy as np

# Block (column, row) of the nine copies, in visiting order.
_BLOCKS = [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0), (2, 0), (2, 1), (2, 2)]


def peano_cells(iteration: int) -> np.ndarray:
    """(9**iteration, 2) int32 array: the (x, y) cell of every waypoint index."""
    if iteration < 0:
        raise ValueError(f"iteration: {iteration} must be >= 0")
    cells = np.zeros((1, 2), dtype=np.int32)
    s = 1
    for _ in range(iteration):
        x, y = cells[:, 0], cells[:, 1]
        fx, fy = s - 1 - x, s - 1 - y
        q = len(cells)
        out = np.empty((9 * q, 2), dtype=np.int32)
        for i, (bx, by) in enumerate(_BLOCKS):
            out[i * q:(i + 1) * q, 0] = (fx if by % 2 else x) + bx * s
            out[i * q:(i + 1) * q, 1] = (fy if bx % 2 else y) + by * s
        cells = out
        s *= 3
    return cells

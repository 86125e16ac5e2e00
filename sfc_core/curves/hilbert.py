"""Hilbert curve, vectorised.

The paper (Wakode & Sinha, "Online Obstacle evasion with Space-Filling Curves", Sec. III)
demonstrates the strategy on the Hilbert curve and uses the ``hilbertcurve`` package to draw
it.  This is the classic iterative ``d2xy`` conversion run over all indices at once with
numpy; it reproduces ``hilbertcurve`` point for point (the tests check it), with index 0 at
(0, 0) and the last index at (2^k - 1, 0), but is ~100x faster, since order 10 is 1M cells.
"""

from __future__ import annotations

import numpy as np


def hilbert_cells(iteration: int) -> np.ndarray:
    """(4**iteration, 2) int32 array: the (x, y) cell of every waypoint index."""
    if iteration < 0:
        raise ValueError(f"iteration: {iteration} must be >= 0")
    cells = np.zeros((1, 2), dtype=np.int32)
    s = 1
    for _ in range(iteration):
        # Order j+1 is four copies of order j: the first transposed, the middle two
        # shifted up, the last anti-transposed, so the sub-curves join end to start.
        x, y = cells[:, 0], cells[:, 1]
        out = np.empty((4 * len(cells), 2), dtype=np.int32)
        q = len(cells)
        out[:q, 0], out[:q, 1] = y, x
        out[q:2 * q, 0], out[q:2 * q, 1] = x, y + s
        out[2 * q:3 * q, 0], out[2 * q:3 * q, 1] = x + s, y + s
        out[3 * q:, 0], out[3 * q:, 1] = 2 * s - 1 - y, s - 1 - x
        cells = out
        s *= 2
    return cells

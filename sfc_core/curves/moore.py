"""Moore curve: the closed variant of the Hilbert curve.

Four Hilbert curves of order k - 1, one per quadrant: the left two turned a quarter
anticlockwise, the right two a quarter clockwise, so the curve climbs the left half, crosses
the top and comes down the right half (Moore 1900; the L-system LFL+F+LFL of the Wikipedia
article "Moore curve").  It starts at (side/2 - 1, 0) and ends at (side/2, 0), a 4-neighbour of
the start, so the tour is a closed loop.
"""

from __future__ import annotations

import numpy as np

from .hilbert import hilbert_cells


def moore_cells(iteration: int) -> np.ndarray:
    """(4**iteration, 2) int32 array: the (x, y) cell of every waypoint index."""
    if iteration < 1:
        raise ValueError(f"iteration: {iteration} must be >= 1")
    h = hilbert_cells(iteration - 1)  # (0, 0) -> (s - 1, 0)
    x, y = h[:, 0], h[:, 1]
    s = 1 << (iteration - 1)
    q = len(h)
    out = np.empty((4 * q, 2), dtype=np.int32)
    # Anticlockwise (x, y) -> (s-1-y, x) runs (s-1, 0) -> (s-1, s-1): up the left column.
    out[:q, 0], out[:q, 1] = s - 1 - y, x
    out[q:2 * q, 0], out[q:2 * q, 1] = s - 1 - y, x + s
    # Clockwise (x, y) -> (y, s-1-x) runs (0, s-1) -> (0, 0): down the right column.
    out[2 * q:3 * q, 0], out[2 * q:3 * q, 1] = y + s, 2 * s - 1 - x
    out[3 * q:, 0], out[3 * q:, 1] = y + s, s - 1 - x
    return out

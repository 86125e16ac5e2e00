"""Hilbert curve in 3D, vectorised.

The paper (Sec. V) notes that the strategy "can be extended to 3D since similar grammar
exists for the construction of SFC in both dimensions".  The grammar is the one used here:
order j+1 is eight copies of order j, one per octant, each an axis permutation with some
axes reversed, joined end to start.  The eight transforms are those of Skilling's transform
("Programming the Hilbert curve", AIP Conf. Proc. 707, 2004), the algorithm the
``hilbertcurve`` package runs point by point; this builds the whole curve at once with numpy
and reproduces ``HilbertCurve(k, 3).points_from_distances`` point for point (the tests check
orders 1-5), with index 0 at (0, 0, 0) and the last at (2^k - 1, 0, 0).  Order 7 (2,097,152
voxels) is eight array copies per order, not Skilling's dozens of bit operations per voxel.
"""

from __future__ import annotations

import numpy as np

# Octant d of order j+1: (source axis, reversed) for output x, y, z, and the octant's corner
# (in units of the order-j side).  The corners, in order, are order 1 itself.
_OCTANTS: tuple[tuple[tuple[tuple[int, bool], ...], tuple[int, int, int]], ...] = (
    (((1, False), (2, False), (0, False)), (0, 0, 0)),
    (((1, False), (0, False), (2, False)), (0, 0, 1)),
    (((0, False), (1, False), (2, False)), (0, 1, 1)),
    (((2, True), (1, False), (0, True)), (0, 1, 0)),
    (((2, False), (1, False), (0, False)), (1, 1, 0)),
    (((0, False), (1, False), (2, False)), (1, 1, 1)),
    (((1, True), (0, True), (2, False)), (1, 0, 1)),
    (((1, True), (2, False), (0, True)), (1, 0, 0)),
)


def hilbert3d_cells(iteration: int) -> np.ndarray:
    """(8**iteration, 3) int32 array: the (x, y, z) voxel of every waypoint index."""
    if iteration < 0:
        raise ValueError(f"iteration: {iteration} must be >= 0")
    cells = np.zeros((1, 3), dtype=np.int32)
    s = 1
    for _ in range(iteration):
        q = len(cells)
        out = np.empty((8 * q, 3), dtype=np.int32)
        for d, (axes, corner) in enumerate(_OCTANTS):
            block = out[d * q : (d + 1) * q]
            for r, (src, rev) in enumerate(axes):
                col = cells[:, src]
                if rev:
                    np.subtract(s - 1 + corner[r] * s, col, out=block[:, r])
                else:
                    np.add(col, corner[r] * s, out=block[:, r])
        cells = out
        s *= 2
    return cells

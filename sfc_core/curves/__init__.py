"""Space-filling curves by name.

Each curve maps an iteration to an (N, 2) int32 array: the cell (x, y) of every waypoint
index, x to the right, y up, (0, 0) the bottom-left cell.  The 3D curves (``dim`` 3) give
(N, 3) voxels (x, y, z), z the layer, drawn up.  The paper's strategy works for
"any SFC" (Sec. IV), so the planner only ever sees the waypoint order; this registry is the
one place that knows the curves by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .boustrophedon import boustrophedon_cells
from .boustrophedon3d import boustrophedon3d_cells
from .gilbert import gilbert_cells
from .gilbert3d import gilbert3d_cells
from .hilbert import hilbert_cells
from .hilbert3d import hilbert3d_cells
from .moore import moore_cells
from .peano import peano_cells
from .zorder import zorder_cells


@dataclass(frozen=True)
class Curve:
    name: str
    build: Callable[[int], np.ndarray]
    base: int  # the grid side is base ** iteration
    min_iteration: int
    max_iteration: int
    continuous: bool
    description: str
    dim: int = 2  # 3: voxels (x, y, z) on a side^3 cube; how every layer tells 2D from 3D

    def side(self, iteration: int) -> int:
        return self.base**iteration


CURVES: dict[str, Curve] = {
    c.name: c
    for c in (
        Curve("hilbert", hilbert_cells, 2, 1, 10, True, "Hilbert curve, as in the paper"),
        Curve("moore", moore_cells, 2, 1, 10, True, "Moore curve, the closed Hilbert variant"),
        Curve("peano", peano_cells, 3, 1, 6, True, "Peano curve on a 3^k grid"),
        Curve("zorder", zorder_cells, 2, 1, 10, False, "Morton (Z) order; jumps between cells"),
        Curve("boustrophedon", boustrophedon_cells, 2, 1, 10, True, "Lawnmower rows"),
        Curve(
            "gilbert",
            lambda k: gilbert_cells(1 << k, 1 << k),
            2,
            1,
            10,
            True,
            "Generalised Hilbert curve (any W x H); square 2^k here",
        ),
        Curve("hilbert3d", hilbert3d_cells, 2, 1, 7, True, "Hilbert curve in 3D (voxels)",
              dim=3),
        Curve(
            "gilbert3d",
            lambda k: gilbert3d_cells(1 << k, 1 << k, 1 << k),
            2,
            1,
            7,
            True,
            "Generalised Hilbert curve in 3D (any W x H x D); cube 2^k here",
            dim=3,
        ),
        Curve("boustrophedon3d", boustrophedon3d_cells, 2, 1, 7, True,
              "Lawnmower rows, layer by layer (voxels)", dim=3),
    )
}


def get_curve(name: str) -> Curve:
    try:
        return CURVES[name]
    except KeyError:
        raise ValueError(f"curve: {name!r} is not one of {', '.join(CURVES)}") from None


def check_iteration(name: str, iteration: int) -> None:
    curve = get_curve(name)
    if not curve.min_iteration <= iteration <= curve.max_iteration:
        raise ValueError(
            f"iteration: {iteration} is outside {curve.min_iteration}..{curve.max_iteration}"
            f" for curve {name!r}"
        )


@lru_cache(maxsize=16)
def _cached(name: str, iteration: int) -> np.ndarray:
    from ..diskcache import cached_arrays  # a big curve is read from disk, keyed by the code

    c = get_curve(name)
    cells = cached_arrays("curve", name, iteration, c.side(iteration) ** c.dim,
                          lambda: {"cells": c.build(iteration)})["cells"]
    cells.setflags(write=False)
    return cells


def curve_cells(name: str, iteration: int) -> np.ndarray:
    """The (N, 2) int32 cell (or (N, 3) voxel, for a 3D curve) of every waypoint index;
    cached and read-only."""
    check_iteration(name, iteration)
    return _cached(name, iteration)


__all__ = ["CURVES", "Curve", "curve_cells", "get_curve", "check_iteration"]

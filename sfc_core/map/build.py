"""The obstacle mask of a scenario: the union of every source its ``obstacles`` object names
(indices, cells, shapes, random clutter, a MovingAI map), as one waypoint mask."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..curves import curve_cells
from ..grid import index_grid
from .clutter import random_mask
from .movingai import place_map, read_movingai
from .raster import grid_to_mask, mask_from_cells, mask_from_indices, rasterize_shape
from .shapes import Obstacles, check_shape


def build_mask_report(
    curve: str,
    iteration: int,
    spec: Obstacles,
    base_dir: str | Path | None = None,
    *,
    start: int = 0,
    field: str = "obstacles",
) -> tuple[np.ndarray, list[str]]:
    """The union of every source in ``spec`` as a waypoint mask, plus placement warnings.

    ``base_dir`` resolves a relative ``map`` path (the scenario file's folder; default the
    working directory).  ``start`` is only used to keep random clutter off the start.
    """
    cells = curve_cells(curve, iteration)
    n = len(cells)
    mask = mask_from_indices(n, spec.indices, field=f"{field}.indices")
    mask |= mask_from_cells(cells, spec.cells, field=f"{field}.cells")
    warnings: list[str] = []
    if spec.shapes:
        height, width = index_grid(cells).shape
        grid = np.zeros((height, width), dtype=bool)
        for i, shape in enumerate(spec.shapes):
            check_shape(shape, field=f"{field}.shapes[{i}]")
            try:
                grid |= rasterize_shape(shape, (height, width))
            except ValueError as e:
                raise ValueError(f"{field}.shapes[{i}]: {e}") from None
        mask |= grid_to_mask(cells, grid)
    if spec.random is not None:
        r = spec.random
        mask |= random_mask(
            n, count=r.count, fraction=r.fraction, clustering=r.clustering, seed=r.seed,
            start=start, cells=cells, field=f"{field}.random",
        )
    if spec.map is not None:
        path = Path(spec.map)
        if not path.is_absolute():
            path = Path(base_dir if base_dir is not None else Path.cwd()) / path
        side = index_grid(cells).shape[0]
        grid, placed = place_map(read_movingai(path, field=f"{field}.map"), side)
        mask |= grid_to_mask(cells, grid)
        warnings += [f"{field}.map: {w}" for w in placed]
    return mask, warnings


def build_mask(
    curve: str,
    iteration: int,
    spec: Obstacles,
    base_dir: str | Path | None = None,
    *,
    start: int = 0,
) -> np.ndarray:
    """The union of every source in ``spec`` as a length-N waypoint mask (see the report form)."""
    return build_mask_report(curve, iteration, spec, base_dir, start=start)[0]

"""The obstacle mask of a scenario: the union of every source its ``obstacles`` object names
(indices, cells, shapes, random clutter, a MovingAI map, or a stack of them as the floors of
a 3D curve), as one waypoint mask."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..curves import curve_cells, get_curve
from ..grid import index_grid
from .clutter import random_mask
from .generate import check_generate, generate_grid
from .movingai import place_map, read_movingai
from .ros import check_unknown, read_ros_map
from .raster import (
    check_shapes,
    grid_to_mask,
    mask_from_cells,
    mask_from_indices,
    paint_shape,
)
from .shapes import SHAPES_3D, Obstacles, check_shape


def _resolve(ref: str, base_dir: str | Path | None) -> Path:
    path = Path(ref)
    if not path.is_absolute():
        path = Path(base_dir if base_dir is not None else Path.cwd()) / path
    return path


def curve_dim(curve: str) -> int:
    """2 or 3: the dimension of the named curve's lattice."""
    return get_curve(curve).dim


def check_dimension(curve: str, spec: Obstacles, field: str = "obstacles") -> None:
    """A 2D source on a 3D curve, or the reverse: ValueError naming the field (cells are
    checked where they are read, each with its index)."""
    dim = curve_dim(curve)
    for i, shape in enumerate(spec.shapes):
        three = isinstance(shape, SHAPES_3D)
        if three != (dim == 3):
            kind = type(shape).__name__.lower()
            use = "box, sphere or cylinder" if dim == 3 else "rect, circle or polygon"
            raise ValueError(f"{field}.shapes[{i}]: a {kind} is {'3D' if three else '2D'}; "
                             f"curve {curve!r} is {dim}D (use {use})")
    if dim == 3 and spec.map is not None:
        raise ValueError(f"{field}.map: a MovingAI map is one 2D layer; curve {curve!r} is 3D "
                         "(stack maps as its layers with \"floors\": [\"a.map\", ...])")
    for key in ("ros_map", "generate"):
        if dim == 3 and getattr(spec, key) is not None:
            raise ValueError(f"{field}.{key}: a {key.replace('_', ' ')} is one 2D layer; "
                             f"curve {curve!r} is 3D")
    if dim != 3 and spec.floors:
        raise ValueError(f"{field}.floors: floors stack maps as the layers of a 3D curve; "
                         f"curve {curve!r} is 2D (use \"map\")")


def place_floors(refs: list[str], shape: tuple[int, int, int], base_dir: str | Path | None,
                 field: str = "obstacles.floors") -> tuple[np.ndarray, list[str]]:
    """``[z, y, x]`` voxel mask of MovingAI maps stacked as layers z = 0, 1, ..., each placed
    as the 2D ``map`` is (bottom-left on (0, 0), a smaller one padded as blocked, with a
    warning); layers above the last floor are free.  A floor larger than a layer, or more
    floors than layers, is a ValueError naming ``field[i]``: cropping would cut walls off a
    building without the user's say."""
    depth, height, width = shape
    grid = np.zeros(shape, dtype=bool)
    warnings: list[str] = []
    if len(refs) > depth:
        raise ValueError(f"{field}[{depth}]: {len(refs)} floors but the grid has {depth} "
                         f"layers (z 0..{depth - 1}); raise the iteration or drop floors")
    for z, ref in enumerate(refs):
        where = f"{field}[{z}]"
        rows = read_movingai(_resolve(ref, base_dir), field=where)
        h, w = rows.shape
        if h > height or w > width:
            raise ValueError(f"{where}: {Path(ref).name} is {w} wide x {h} tall, larger than "
                             f"the {width} x {height} layer; raise the iteration")
        layer, placed = place_map(rows, max(height, width))
        grid[z] = layer[:height, :width]
        warnings += [f"{where}: {m}" for m in placed]
    return grid, warnings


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

    ``base_dir`` resolves a relative ``map`` or ``floors`` path (the scenario file's folder;
    default the working directory).  ``start`` is only used to keep random clutter off the start.
    """
    cells = curve_cells(curve, iteration)
    n = len(cells)
    check_dimension(curve, spec, field)
    mask = mask_from_indices(n, spec.indices, field=f"{field}.indices")
    mask |= mask_from_cells(cells, spec.cells, field=f"{field}.cells", curve=curve)
    warnings: list[str] = []
    shape = index_grid(cells).shape  # (H, W), or (D, H, W) in 3D
    if spec.shapes:
        grid = np.zeros(shape, dtype=bool)
        check_shapes(spec.shapes, (), f"{field}.shapes")  # the count first
        for i, s in enumerate(spec.shapes):
            check_shape(s, field=f"{field}.shapes[{i}]")
        check_shapes(spec.shapes, shape, f"{field}.shapes")
        for i, s in enumerate(spec.shapes):
            try:
                paint_shape(grid, s)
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
        path = _resolve(spec.map, base_dir)
        side = shape[0]
        grid, placed = place_map(read_movingai(path, field=f"{field}.map"), side)
        mask |= grid_to_mask(cells, grid)
        warnings += [f"{field}.map: {w}" for w in placed]
    if spec.unknown is not None and spec.ros_map is None:
        raise ValueError(f"{field}.unknown: says how a ros_map's unknown cells count; there "
                         "is no ros_map")
    if spec.ros_map is not None:
        unknown = check_unknown(spec.unknown, f"{field}.unknown")
        ros = read_ros_map(_resolve(spec.ros_map, base_dir), field=f"{field}.ros_map")
        grid, placed = place_map(ros.rows(unknown), shape[0])
        mask |= grid_to_mask(cells, grid)
        warnings += [f"{field}.ros_map: {w}" for w in placed]
    if spec.generate is not None:
        check_generate(spec.generate, shape[0], f"{field}.generate")
        g = spec.generate
        mask |= grid_to_mask(cells, generate_grid(g.kind, shape[0], g.seed, g.corridor))
    if spec.floors:
        grid, placed = place_floors(list(spec.floors), shape, base_dir, f"{field}.floors")
        mask |= grid_to_mask(cells, grid)
        warnings += placed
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

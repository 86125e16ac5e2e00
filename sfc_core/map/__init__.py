"""The obstacle map: every way of describing obstacles, reduced to one boolean mask over
waypoints, and the layers that carry a map across a change of resolution.

- ``shapes``: the msgspec schemas of the ``obstacles`` object and its shapes;
- ``raster``: waypoint masks from indices, cells and shapes (exact rasterising);
- ``clutter``: seeded random clutter;
- ``movingai``: MovingAI ``.map`` files;
- ``files``: reading a user's file under a size cap;
- ``build``: the union of a scenario's sources as one mask;
- ``layers``: ``MapLayers``, the shapes and a hand layer over them.
"""

from .build import build_mask, build_mask_report
from .clutter import random_mask
from .files import MAX_SCENARIO_BYTES, read_file
from .layers import MapLayers, area_fraction, block_mean
from .movingai import (
                       MAX_MAP_BYTES,
                       MAX_MAP_CELLS,
                       movingai_size,
                       parse_movingai,
                       place_map,
                       read_movingai,
)
from .raster import (
                       MAX_OUTLINE_CELLS,
                       grid_to_mask,
                       mask_from_cells,
                       mask_from_indices,
                       rasterize_circle,
                       rasterize_polygon,
                       rasterize_rect,
                       rasterize_shape,
                       shape_mask,
)
from .shapes import (
                       MAX_COORD,
                       MAX_POLYGON_VERTICES,
                       Circle,
                       Obstacles,
                       Polygon,
                       RandomSpec,
                       Rect,
                       Shape,
                       check_shape,
)

__all__ = [
    "Circle", "MapLayers", "Obstacles", "Polygon", "RandomSpec", "Rect", "Shape",
    "MAX_COORD", "MAX_MAP_BYTES", "MAX_MAP_CELLS", "MAX_OUTLINE_CELLS", "MAX_POLYGON_VERTICES",
    "MAX_SCENARIO_BYTES", "area_fraction", "block_mean", "build_mask", "build_mask_report",
    "check_shape", "grid_to_mask", "mask_from_cells", "mask_from_indices", "movingai_size",
    "parse_movingai", "place_map", "random_mask", "rasterize_circle", "rasterize_polygon",
    "rasterize_rect", "rasterize_shape", "read_file", "read_movingai", "shape_mask",
]

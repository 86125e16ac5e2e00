"""The obstacle spec: the msgspec schemas of a scenario's ``obstacles`` object and its shapes,
and the check that a shape is usable.

2D shapes (rect, circle, polygon) live in the unit square (x right, y up) whatever the grid,
3D shapes (box, sphere, cylinder) in the unit cube (z up, the layer); ``raster`` turns them
into cells or voxels.  Every check raises ``ValueError`` whose message starts with the field it
is about (``field`` arguments name it), so ``scenario.py`` can hand it to the user unchanged.
"""

from __future__ import annotations

import msgspec
import numpy as np

from .generate import GenerateSpec


class Rect(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="rect"):
    """Axis-aligned box ``[x0, y0, x1, y1]`` in the unit square (x right, y up)."""

    rect: tuple[float, float, float, float]


class Circle(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="circle"
):
    """Disc with ``center`` ``[x, y]`` and ``radius``, unit-square coordinates."""

    center: tuple[float, float]
    radius: float


class Polygon(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="polygon"
):
    """Simple polygon through ``points`` (closed implicitly; even-odd rule if it crosses)."""

    points: list[tuple[float, float]]


class Box(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="box"):
    """Axis-aligned box from corner ``min`` ``[x, y, z]`` to corner ``max``, unit cube."""

    min: tuple[float, float, float]
    max: tuple[float, float, float]


class Sphere(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="sphere"
):
    """Ball with ``center`` ``[x, y, z]`` and ``radius``, unit-cube coordinates."""

    center: tuple[float, float, float]
    radius: float


AXES = ("x", "y", "z")


class Cylinder(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type", tag="cylinder"
):
    """Solid cylinder along ``axis`` (default z: a column standing on the floor), centred on
    ``center`` ``[x, y, z]`` (the middle of its axis), ``radius`` across, ``height`` long."""

    center: tuple[float, float, float]
    radius: float
    height: float
    axis: str = "z"


Shape = Rect | Circle | Polygon | Box | Sphere | Cylinder
SHAPES_2D = (Rect, Circle, Polygon)
SHAPES_3D = (Box, Sphere, Cylinder)


class RandomSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """Seeded clutter: exactly ``count`` cells, or ``round(fraction * N)``; see random_mask."""

    count: int | None = None
    fraction: float | None = None
    clustering: float = 0.0
    seed: int = 0


class Obstacles(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """The ``obstacles`` object of a scenario; every source is optional, the result a union."""

    indices: list[int] = []
    cells: list[tuple[int, ...]] = []  # [x, y], or [x, y, z] on a 3D curve
    shapes: list[Shape] = []
    random: RandomSpec | None = None
    map: str | None = None
    floors: list[str] = []  # MovingAI maps stacked as the layers z = 0, 1, ... of a 3D curve
    ros_map: str | None = None  # a ROS map_server .yaml (and its image), placed as ``map`` is
    unknown: str | None = None  # the ros_map's unknown cells: "blocked" (None) or "free"
    generate: GenerateSpec | None = None  # a seeded maze or floor of rooms (map.generate)


MAX_POLYGON_VERTICES = 100_000  # a shape's points; rasterising is O(boundary cells + grid)
MAX_COORD = 1e6  # shape coordinates, in unit-square widths


def check_shape(shape: Shape, *, field: str = "shape") -> None:
    """Reject shapes that have no area or non-finite numbers, naming the offending field.
    Coordinates are kept within +-MAX_COORD (the unit square is [0, 1]): past that they
    would overflow when scaled to the grid."""
    if isinstance(shape, SHAPES_3D):
        _check_shape_3d(shape, field)
        return
    numbers = (shape.rect if isinstance(shape, Rect) else
               (*shape.center, shape.radius) if isinstance(shape, Circle) else
               [v for p in shape.points for v in p] if isinstance(shape, Polygon) else ())
    if any(abs(v) > MAX_COORD for v in numbers if np.isfinite(v)):
        name = {Rect: "rect", Circle: "center", Polygon: "points"}[type(shape)]
        if isinstance(shape, Circle) and abs(shape.radius) > MAX_COORD:
            name = "radius"
        raise ValueError(f"{field}.{name}: coordinates must be within -{MAX_COORD:g}.."
                         f"{MAX_COORD:g} (the unit square is 0..1)")
    if isinstance(shape, Rect):
        x0, y0, x1, y1 = shape.rect
        if not np.all(np.isfinite(shape.rect)):
            raise ValueError(f"{field}.rect: {list(shape.rect)} must be finite numbers")
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"{field}.rect: {list(shape.rect)} needs x0 < x1 and y0 < y1")
    elif isinstance(shape, Circle):
        if not np.all(np.isfinite(shape.center)):
            raise ValueError(f"{field}.center: {list(shape.center)} must be finite numbers")
        if not (np.isfinite(shape.radius) and shape.radius > 0):
            raise ValueError(f"{field}.radius: {shape.radius:g} must be > 0")
    elif isinstance(shape, Polygon):
        if len(shape.points) > MAX_POLYGON_VERTICES:
            raise ValueError(f"{field}.points: {len(shape.points):,} vertices, over the limit "
                             f"of {MAX_POLYGON_VERTICES:,}")
        pts = np.asarray(shape.points, dtype=float).reshape(-1, 2)
        if len(pts) < 3:
            raise ValueError(f"{field}.points: a polygon needs at least 3 points, got {len(pts)}")
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"{field}.points: coordinates must be finite numbers")
        x, y = pts[:, 0], pts[:, 1]
        if abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 1e-12:
            raise ValueError(f"{field}.points: the polygon has zero area")
    else:
        raise ValueError(f"{field}: unknown shape {type(shape).__name__}")


def _check_shape_3d(shape: Box | Sphere | Cylinder, field: str) -> None:
    """check_shape for the unit cube's shapes: finite, within +-MAX_COORD, with volume."""
    parts: dict[str, tuple[float, ...]]
    if isinstance(shape, Box):
        parts = {"min": shape.min, "max": shape.max}
    else:
        parts = {"center": shape.center, "radius": (shape.radius,)}
        if isinstance(shape, Cylinder):
            parts["height"] = (shape.height,)
    for name, values in parts.items():
        shown = list(values) if len(values) > 1 else f"{values[0]:g}"
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{field}.{name}: {shown} must be finite numbers")
        if any(abs(v) > MAX_COORD for v in values):
            raise ValueError(f"{field}.{name}: coordinates must be within -{MAX_COORD:g}.."
                             f"{MAX_COORD:g} (the unit cube is 0..1)")
    if isinstance(shape, Box):
        if not all(a < b for a, b in zip(shape.min, shape.max)):
            raise ValueError(f"{field}: min {list(shape.min)} must be below max "
                             f"{list(shape.max)} in x, y and z")
        return
    if shape.radius <= 0:
        raise ValueError(f"{field}.radius: {shape.radius:g} must be > 0")
    if isinstance(shape, Cylinder):
        if shape.height <= 0:
            raise ValueError(f"{field}.height: {shape.height:g} must be > 0")
        if shape.axis not in AXES:
            raise ValueError(f"{field}.axis: {shape.axis!r} must be one of x, y, z")

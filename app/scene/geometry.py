"""The scene's coordinates: the grid's size in the world, the z layering, where a client's
camera looks and how it projects the grid.  Pure geometry, no scene nodes."""

from __future__ import annotations

import math

import numpy as np

WORLD = 10.0  # the grid's side in scene units
Z_CURVE, Z_PATH, Z_ROUTE, Z_MARK = 0.004, 0.008, 0.010, 0.014  # x WORLD, 2D layering
PX_WORLD = 1.12 * WORLD / 800  # one pixel of an 800 px canvas in the 2D view at zoom 1


def project(camera, world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Screen coordinates (u, v in 0..1, OpenCV image convention) and depth of world
    points (k, 3) as a client's camera (position, wxyz, fov, aspect) sees them."""
    w, x, y, z = np.asarray(camera.wxyz, float)
    rot = np.array([  # camera (OpenCV: +z forward, +y down) to world
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    cam = (np.asarray(world, float) - np.asarray(camera.position, float)) @ rot
    depth = cam[:, 2]
    th = math.tan(float(camera.fov) / 2)
    aspect = float(camera.aspect) if camera.aspect else 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 0.5 + cam[:, 0] / depth / (2 * th * aspect)
        v = 0.5 + cam[:, 1] / depth / (2 * th)
    return u, v, depth


WIDE = 2.12 * WORLD  # two grids side by side (compare): A's, a gap, B's
WIDE_ASPECT = 1.15  # a canvas's width / height beside the panel at 1280 x 800, when unknown


def camera_pose_for(mode_3d: bool, wide: bool = False, aspect: float | None = None) -> dict:
    """Where a client's camera goes: straight down from far away with a small fov (2D),
    a hair off vertical so "up" on screen is +y; or an oblique view (3D).  ``wide``: frame
    two grids side by side (compare), the canvas ``aspect`` (width / height) wide."""
    c = WORLD / 2
    cx, scale = c, 1.0
    if wide:
        a = float(aspect) if aspect and aspect > 0 else WIDE_ASPECT
        cx = WIDE / 2
        # the vertical half-extent that shows the whole width (and the titles over it)
        scale = max(1.0, (0.54 * WIDE / a) / (0.56 * WORLD))
    if mode_3d:
        fov = math.radians(40)
        return dict(position=(cx, c - 1.3 * WORLD * scale, 1.2 * WORLD * scale),
                    look_at=(cx, 0.47 * WORLD, 0.0), up=(0.0, 0.0, 1.0), fov=fov)
    fov = math.radians(14)
    h = 0.56 * WORLD * scale / math.tan(fov / 2)
    cy = c + (0.03 * WORLD if wide else 0.0)  # room for the titles over the grids
    return dict(position=(cx, cy - 1e-3 * h, h), look_at=(cx, cy, 0.0), up=(0.0, 0.0, 1.0),
                fov=fov)


def square(x0, y0, x1, y1, z) -> np.ndarray:
    """The four sides of an axis-aligned square as (4, 2, 3) line segments."""
    c = np.array([(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)], np.float32)
    return np.stack([c, np.roll(c, -1, axis=0)], axis=1)

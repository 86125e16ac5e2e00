"""The 2D camera's zoom and following the agent (issue 22 §5: large grids read well).

At 256 x 256 a cell is about 3 px and at 1024 x 1024 under one: to watch the agent work
the view must come closer and go with it.  ``zoom`` shows 1/zoom of the grid's side; with
``follow`` on, each drawn frame centres the view on the agent, kept inside the grid so no
empty margin shows.  The camera still looks straight down (``geometry.camera_pose_for``);
3D views and Compare's two grids keep their own framing."""

from __future__ import annotations

from .geometry import WORLD

ZOOMS = (1, 2, 4, 8, 16, 32)  # the panel's choices; 1 is the whole grid
HALF_VIEW = 0.56 * WORLD  # the 2D camera's vertical half-extent at zoom 1


def zoom_label(z: int) -> str:
    return "whole grid" if z == 1 else f"{z}×"


def parse_zoom(label: str) -> int:
    """The zoom a panel label names ("whole grid", "4×")."""
    if label == "whole grid":
        return 1
    z = int(label.rstrip("×"))
    if z not in ZOOMS:
        raise ValueError(f"zoom: {label!r} is not one of {', '.join(map(zoom_label, ZOOMS))}")
    return z


def view_centre(zoom: float, agent_xy: tuple[float, float] | None) -> tuple[float, float]:
    """Where the view looks: the grid's middle, or the agent kept far enough from the
    grid's edges that the view stays on the grid (the whole grid at zoom 1)."""
    c = WORLD / 2
    if agent_xy is None:
        return c, c
    half = HALF_VIEW / zoom
    lo, hi = half, WORLD - half
    if lo >= hi:
        return c, c

    def clamp(v: float) -> float:
        return min(max(float(v), lo), hi)

    return clamp(agent_xy[0]), clamp(agent_xy[1])


def zoomed_pose(pose: dict, zoom: float, centre: tuple[float, float]) -> dict:
    """The 2D pose (``camera_pose_for(False)``) moved over ``centre`` and brought ``zoom``
    times closer, still looking straight down a hair off vertical."""
    x0, y0, h = pose["position"]
    lx, ly, _ = pose["look_at"]
    h2 = h / zoom
    cx, cy = centre
    return dict(pose, position=(cx, cy - 1e-3 * h2, h2), look_at=(cx, cy, 0.0))


class CameraFollow:
    """The View tab's zoom and follow switches, and the centre last sent to the tabs."""

    def __init__(self) -> None:
        self.zoom = 1
        self.follow = False
        self.sent: tuple[float, float, float] | None = None  # (cx, cy, zoom) last applied

    @property
    def active(self) -> bool:
        """Whether the camera differs from the whole-grid view."""
        return self.follow or self.zoom != 1

"""A long modified path's older part: no longer drawn as lines, the visit shading carries it
(issue 22 §5); only its recent tail is lines (issue 17, many tabs: a tab's frame must not
grow with the path).

It used to be painted into a transparent image; an image is a texture, which viser's
browser client decodes frames after the lines it replaced were taken away, so the path
flickered and frames mixed two steps (issue 22 §1).  ``PathImage`` keeps its name and its
count of segments left out (``baked``) for the view and its stats."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .palette import PATH_RGB

if TYPE_CHECKING:
    from .view import SceneView

# From 64 x 64 only the path's recent tail is lines: between PATH_LIVE_MAX / 2 and
# PATH_LIVE_MAX segments; the older path is shown by the visited cells' shading.
PATH_IMAGE_MIN_SIDE = 64
PATH_LIVE_MAX = 256  # SwiftShader pays per line segment (docs/performance.md)


class PathImage:
    """How much of a long path is left out of its lines: the first ``baked`` segments."""

    def __init__(self, view: SceneView, name: str, rgb=PATH_RGB) -> None:
        self.view = view
        self.name = name
        self.rgb = tuple(int(v) for v in rgb)
        self.baked = 0  # path segments left out of the lines
        self.bakes = 0  # times the tail was cut back
        self.last_png: bytes | None = None  # (no image is sent any more)
        self.visible = True

    def reset(self, side: int) -> None:
        """A new grid: nothing left out."""
        self.baked = 0

    def bake(self, cen, path, upto: int) -> None:
        """Leave out exactly the first ``upto`` segments of ``path``."""
        if upto != self.baked:
            self.baked = upto
            self.bakes += 1

    def set_visible(self, on: bool) -> None:
        self.visible = bool(on)

"""While a Shift+drag (paint) or Ctrl+drag (erase) box is dragged over the grid, the cells it
will paint are outlined in that tab's scene (issue 22): the same cells the release paints
(``SceneView.cells_in_screen_rect``), so what is shown is what happens.

viser's rectangle select reports only the released box; the drag events of the cell image
node (``on_drag`` with the modifier) report the pointer while it moves.  The callbacks are
``async``, so viser runs them in order on its event loop and an outline never outlives its
drag's end."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..scene.geometry import WORLD, Z_ROUTE
from ..scene.palette import PAINT_BOX_RGB

if TYPE_CHECKING:
    from ..scene.view import SceneView

NODE = "/paint_preview"
OUTLINE_MAX = 4096  # cells outlined one by one; a bigger box is outlined as a whole
PREVIEW_3D_MAX_SIDE = 256


def outline(cells: np.ndarray, cell: float) -> np.ndarray:
    """(k, 2, 3) line segments round each cell (x, y), or round their bounding box when
    there are more than OUTLINE_MAX."""
    z = Z_ROUTE * WORLD
    if len(cells) > OUTLINE_MAX:
        (x0, y0), (x1, y1) = cells.min(axis=0), cells.max(axis=0) + 1
        boxes = np.array([[x0, y0, x1, y1]], float)
    else:
        boxes = np.column_stack([cells, cells + 1]).astype(float)
    boxes *= cell
    a = np.stack([boxes[:, 0], boxes[:, 1]], 1)
    b = np.stack([boxes[:, 2], boxes[:, 1]], 1)
    c = np.stack([boxes[:, 2], boxes[:, 3]], 1)
    d = np.stack([boxes[:, 0], boxes[:, 3]], 1)
    segs = np.stack([np.stack(p, 1) for p in ((a, b), (b, c), (c, d), (d, a))], 1)
    segs = segs.reshape(-1, 2, 2)
    return np.concatenate([segs, np.full((len(segs), 2, 1), z)], axis=2).astype(np.float32)


class PaintPreview:
    """The outline node of each tab with a box being dragged, and its drag callbacks."""

    def __init__(self, view: SceneView) -> None:
        self.view = view
        self.shown: dict[int, object] = {}  # client id -> its outline node
        self.cells: dict[int, np.ndarray] = {}  # client id -> the cells outlined

    def attach(self, node) -> None:
        """Listen to Shift+drag and Ctrl+drag on ``node`` (the cell image)."""
        for modifier in ("shift", "cmd/ctrl"):
            node.on_drag("left", modifier=modifier)(self.on_drag)

    async def on_drag(self, event) -> None:
        client = event.client
        # No outline where working it out would hold viser's loop up (the 3D view of a grid
        # over 256 x 256: about 0.1 s to 0.8 s a move, rectpick.py); the release paints.
        if event.phase == "end" or self.view.voxel_mode or (
                self.view.mode_3d and self.view.side > PREVIEW_3D_MAX_SIDE):
            self.clear(client)
            return
        cells = self.view.cells_in_screen_rect(client.camera, event.start_screen_pos,
                                               event.end_screen_pos)
        self.show(client, cells)

    def show(self, client, cells: np.ndarray) -> None:
        cid = int(client.client_id)
        self.cells[cid] = cells
        if not len(cells):
            self.clear(client)
            self.cells[cid] = cells
            return
        segs = outline(cells, WORLD / max(1, self.view.side))
        node = self.shown.get(cid)
        if node is None:
            self.shown[cid] = client.scene.add_line_segments(
                NODE, segs, PAINT_BOX_RGB, thickness=3.0, thickness_units="screen")
        else:
            node.points = segs  # type: ignore[attr-defined]

    def clear(self, client) -> None:
        cid = int(client.client_id)
        node = self.shown.pop(cid, None)
        self.cells.pop(cid, None)
        if node is not None:
            try:
                node.remove()  # type: ignore[attr-defined]
            except Exception:  # the tab has gone
                pass

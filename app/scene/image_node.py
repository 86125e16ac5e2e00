"""An image node made from PNG bytes we encoded ourselves (``png.py``).

viser's ``add_image`` takes pixels and encodes them itself: with no OpenCV it tries to
import ``cv2`` (a failed import searches the path again every time) and opens imageio's
Pillow plugin, about 3 ms an image, paid by every tab of a class server for every new cell
base (``benchmarks/bench_class.py``).  The public way is a 2 x 2 placeholder and our bytes
set after it (two messages, the placeholder still encoded); the app layer, which may use
viser's internals, installs a maker of the node's one message (``app.image_message``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

PLACEHOLDER = np.zeros((2, 2, 3), np.uint8)
# (scene, name, png, width, height, position, visible) -> the node, or None (not made)
one_message: Callable[..., Any] | None = None


def add_png(scene: Any, name: str, png: bytes, width: float, height: float, *,
            position: tuple[float, float, float], visible: bool = True) -> tuple[Any, int]:
    """The node, and the messages it took (1, or 2 on the public path)."""
    if one_message is not None:
        node = one_message(scene, name, png, width, height, position, visible)
        if node is not None:
            return node, 1
    node = scene.add_image(name, PLACEHOLDER, width, height, format="png",
                           position=position, cast_shadow=False, receive_shadow=False,
                           visible=visible)
    node._data = png  # the props field viser's own image setter writes
    return node, 2

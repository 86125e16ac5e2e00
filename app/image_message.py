"""A scene image node in one message with PNG bytes we encoded (``app.scene.image_node``).

Why: viser 1.1's ``add_image`` encodes the pixels it is given, through a failed ``import
cv2`` and imageio's Pillow plugin (about 3 ms an image), and setting our bytes after it is
a second message.  Here the node's message carries our bytes, made as viser's own
``add_image`` makes it.  A viser whose internals differ gets the public path.

How: ``install`` sets ``app.scene.image_node.one_message`` (idempotent).
"""

from __future__ import annotations

from typing import Any

from .scene import image_node


def _one_message(scene: Any, name: str, png: bytes, width: float, height: float,
                 position: tuple[float, float, float], visible: bool) -> Any:
    try:
        # viser's internals (no public way to hand it encoded bytes): as add_image does
        from viser import _messages
        from viser._scene_handles import ImageHandle  # private: the handle add_image makes

        api = getattr(scene, "wrapped", scene)  # a class tab's (app.foreground.Yielding)
        message = _messages.ImageMessage(
            name=name, props=_messages.ImageProps(
                _format="png", _data=png, render_width=width, render_height=height,
                cast_shadow=False, receive_shadow=False, scale=1.0))
        node = ImageHandle._make(  # private: how add_image sends and registers its node
            api, message, name, (1.0, 0.0, 0.0, 0.0), position, visible)
    except (ImportError, AttributeError, TypeError):
        return None
    # the attributes add_image sets on its handle (viser's, for its image setter)
    node._image = image_node.PLACEHOLDER  # private: add_image's, for its image setter
    node._jpeg_quality = None  # private: add_image's, for its image setter
    node._user_format = "png"  # private: add_image's, for its image setter
    return node


def install() -> None:
    image_node.one_message = _one_message

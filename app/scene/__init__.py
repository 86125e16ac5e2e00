"""The scene: what the viewer draws with viser (the grid's cell texture, the path, the
markers, the 3D blocks), and the PNG encoders and legend it needs."""

from .view import SceneView

__all__ = ["SceneView"]

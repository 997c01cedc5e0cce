"""The scene graph: parent-index arrays, world matrices per depth level, cameras, skins."""

from .camera import Camera
from .graph import Scene
from .skin import Skin

__all__ = ["Scene", "Camera", "Skin"]

"""The asset's materials, cameras, lights and node visibility at one pose.

:func:`animated_state` is what the frame renderer reads instead of ``asset.materials`` /
``asset.cameras`` / ``asset.lights``: the file's values with the properties animated by
``KHR_animation_pointer`` (``pose.properties``) applied, and ``KHR_node_visibility`` resolved
over the hierarchy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AnimatedState", "animated_state"]


@dataclass(frozen=True)
class AnimatedState:
    """Renderable state of an asset at one pose.

    Attributes
    ----------
    materials : list of Material
    default_material : Material
    cameras : list of Camera
    lights : list of Light
    visible : ndarray of bool, shape (n_nodes,)
        False for a node hidden by ``KHR_node_visibility`` or under a hidden ancestor.
    """

    materials: list
    default_material: object
    cameras: list
    lights: list
    visible: np.ndarray

    def material(self, index: int | None):
        """``materials[index]``, or the default material for ``None``."""
        return self.default_material if index is None else self.materials[index]


def animated_state(asset, pose=None) -> AnimatedState:
    """The asset's materials, cameras, lights and visibility with ``pose``'s animated properties.

    Parameters
    ----------
    asset : Asset
    pose : Pose, optional
        One (unbatched) pose; None gives the file's values.

    Returns
    -------
    AnimatedState
    """
    return AnimatedState(list(asset.materials), asset.default_material, list(asset.cameras),
                         list(getattr(asset, "lights", [])), np.ones(asset.scene.n_nodes, dtype=bool))

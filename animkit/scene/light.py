"""Punctual lights (KHR_lights_punctual): directional, point and spot.

A light sits at its node's world position and shines along the node's local -Z axis (the
extension's convention, the same as a camera's view direction).  Intensity is in the
extension's photometric units: lux for directional lights, candela for point and spot lights.
Point and spot lights fall off with the inverse square of the distance, windowed to zero at
``range`` when one is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Light", "LIGHT_TYPES"]

#: The extension's light types.
LIGHT_TYPES = ("directional", "point", "spot")


@dataclass(frozen=True)
class Light:
    """One KHR_lights_punctual light.

    Attributes
    ----------
    type : str
        ``"directional"``, ``"point"`` or ``"spot"``.
    color : ndarray, shape (3,)
        Linear RGB in [0, 1].
    intensity : float
        Lux (directional) or candela (point, spot); >= 0.
    range : float or None
        Distance where the light's influence is cut off (point and spot), None for unlimited.
    inner_cone_angle, outer_cone_angle : float
        Spot cone angles in radians from the -Z axis, ``0 <= inner < outer <= pi/2`` (the
        extension's defaults 0 and pi/4 for the other types).
    name : str or None
    """

    type: str
    color: np.ndarray
    intensity: float
    range: float | None
    inner_cone_angle: float = 0.0
    outer_cone_angle: float = math.pi / 4
    name: str | None = None

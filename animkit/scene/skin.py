"""glTF skins: joint nodes and inverse bind matrices."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Skin"]


@dataclass(frozen=True)
class Skin:
    """A glTF skin.

    Attributes
    ----------
    name : str
    joints : ndarray, shape (J,), int64
        Node index of each joint; ``JOINTS_0`` values index this array.
    inverse_bind_matrices : ndarray, shape (J, 4, 4), float64
        ``M[row, col]``, identity when the file has none.  The joint matrix of joint ``j`` is
        ``W[joints[j]] @ inverse_bind_matrices[j]`` (times the inverse of the mesh node's world
        matrix, per the spec, where the renderer wants mesh-local positions).
    skeleton : int or None
        Node index of the skeleton root, when given.
    """

    name: str
    joints: np.ndarray
    inverse_bind_matrices: np.ndarray
    skeleton: int | None = None

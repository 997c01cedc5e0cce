"""Pure, batched spatial math: quaternions, Euler angles, rotation matrices, 4x4 transforms and
projections.  Imports nothing else from animkit.  Conventions: :mod:`animkit.conventions`."""

from . import euler, mat4, projection, quat, rotmat

__all__ = ["quat", "euler", "rotmat", "mat4", "projection"]

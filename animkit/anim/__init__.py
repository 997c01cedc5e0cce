"""Animation: tracks, samplers, clips, poses, the player, skinning and morphing.

Conventions: quaternions (x, y, z, w), column vectors, seconds (:mod:`animkit.conventions`).
"""

from .clip import Clip, sample_clips
from .morph import morph
from .player import Action, Crowd, Player, wrap_time
from .pose import Pose
from .properties import PropertyTrack
from .rotation import make_kernel
from .sampler import Sampler, locate
from .skinning import joint_matrices, skin_vertices
from .track import Track

__all__ = [
    "Track",
    "PropertyTrack",
    "Pose",
    "Sampler",
    "locate",
    "make_kernel",
    "Clip",
    "sample_clips",
    "Player",
    "Action",
    "Crowd",
    "wrap_time",
    "joint_matrices",
    "skin_vertices",
    "morph",
]

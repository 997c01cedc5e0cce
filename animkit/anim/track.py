"""Tracks: one animated property of one node, as glTF stores it (a channel plus its sampler)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Track"]


@dataclass(frozen=True, init=False)
class Track:
    """Keyframes of one node property.

    Attributes
    ----------
    node : int
        glTF node index of ``channel.target.node``.
    path : str
        ``"translation"``, ``"rotation"``, ``"scale"`` or ``"weights"``.
    times : ndarray, shape (K,)
        Key times in seconds, float64, strictly increasing, finite, >= 0 (checked by the loader).
    values : ndarray
        ``(K, C)`` for STEP and LINEAR, ``(K, 3, C)`` for CUBICSPLINE laid out as glTF's
        ``[in-tangent, value, out-tangent]`` per key.  ``C`` is 3 (translation, scale),
        4 (rotation, x y z w) or the number of morph targets (weights).  float64.
    interpolation : str
        ``"STEP"``, ``"LINEAR"`` or ``"CUBICSPLINE"``.
    pointer : str
        JSON pointer of the glTF channel, for messages (``/animations/0/channels/2``).
    """

    node: int
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str
    pointer: str = ""

    def __init__(self, node: int, path: str, times: np.ndarray, values: np.ndarray, interpolation: str,
                 pointer: str = ""):
        # The fields, stored straight into the instance dict: the generated frozen __init__ sets
        # each through object.__setattr__ (0.76 us a track, against 0.31), and a reduction or
        # an edit makes thousands of tracks.  Subclasses' generated __init__ set theirs as usual.
        fields = self.__dict__
        fields["node"] = node
        fields["path"] = path
        fields["times"] = times
        fields["values"] = values
        fields["interpolation"] = interpolation
        fields["pointer"] = pointer

    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

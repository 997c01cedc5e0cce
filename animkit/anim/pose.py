"""Poses: the local transform of every node (and its morph weights) at one or many times."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Pose"]


@dataclass
class Pose:
    """Local TRS of every node of a scene, indexed by glTF node index.

    Attributes
    ----------
    translation : ndarray, shape (..., n_nodes, 3)
    rotation : ndarray, shape (..., n_nodes, 4)
        Unit quaternions, (x, y, z, w).
    scale : ndarray, shape (..., n_nodes, 3)
    weights : dict[int, ndarray]
        Morph-target weights per node that has a mesh with morph targets, each of shape
        ``(..., n_targets)``.
    properties : dict[str, ndarray]
        Values of the properties animated by KHR_animation_pointer other than node TRS and node
        weights (those go to the arrays above), keyed by the pointer as in the file, each
        ``(..., C)`` (``(...)`` for ``float`` and ``bool`` properties; see
        :mod:`animkit.anim.properties`).  Empty when nothing is animated by pointer.

    The leading axes ``...`` are empty for one pose and ``(T,)`` for a batched pose from
    ``Clip.sample_many``.  Nodes whose glTF ``matrix`` is set keep that matrix in the scene
    graph; their TRS entries here are the matrix's decomposition for information only (glTF
    forbids animating them).
    """

    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    weights: dict[int, np.ndarray] = field(default_factory=dict)
    properties: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading axes: ``()`` for one pose, ``(T,)`` for a batch."""
        return self.translation.shape[:-2]

    @property
    def n_nodes(self) -> int:
        return self.translation.shape[-2]

    def copy(self) -> "Pose":
        """A deep copy whose arrays are writable and share nothing with this pose."""
        return Pose(
            self.translation.copy(),
            self.rotation.copy(),
            self.scale.copy(),
            {k: v.copy() for k, v in self.weights.items()},
            {k: v.copy() for k, v in self.properties.items()},
        )

    def broadcast_to(self, batch_shape: tuple[int, ...]) -> "Pose":
        """This (single) pose repeated over ``batch_shape`` leading axes, as writable copies."""

        def rep(a):
            return np.array(np.broadcast_to(a, tuple(batch_shape) + a.shape[-a.ndim + len(self.batch_shape):]))

        return Pose(
            rep(self.translation),
            rep(self.rotation),
            rep(self.scale),
            {k: rep(v) for k, v in self.weights.items()},
            {k: rep(v) for k, v in self.properties.items()},
        )

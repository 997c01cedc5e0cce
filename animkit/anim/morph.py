"""Morph targets: base attributes plus weighted deltas."""

from __future__ import annotations

import numpy as np

__all__ = ["morph"]


def morph(base: np.ndarray, deltas: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``base + Σ_i w_i · Δ_i`` for one vertex attribute (POSITION, NORMAL, ...).

    Parameters
    ----------
    base : ndarray, shape (N, C)
        The primitive's attribute.
    deltas : ndarray, shape (n_targets, N, C)
        The morph targets' displacements of that attribute (glTF stores deltas, not absolute
        values).
    weights : ndarray, shape (..., n_targets)
        Morph weights, e.g. ``pose.weights[node]``; leading axes batch over poses.

    Returns
    -------
    ndarray, shape (..., N, C)
        Morphed attribute.  Morphed normals are not unit length in general; normalize them
        after skinning (:func:`animkit.anim.skinning.skin_vertices` does).
    """
    base = np.asarray(base, dtype=np.float64)
    deltas = np.asarray(deltas, dtype=np.float64).reshape((-1,) + base.shape)
    weights = np.asarray(weights, dtype=np.float64)
    return base + np.tensordot(weights, deltas, axes=([-1], [0]))

"""Per-vertex and per-face lighting inputs (NumPy): normals, Lambert and Blinn-Phong terms.

The lighting model (one white directional light, no colour management) is

    lit.rgb = base.rgb * (ambient + diffuse * max(n . L, 0)) + specular * max(n . h, 0) ** shininess
    lit.a   = base.a,        base = base_color * vertex colour * texture(uv)

with the specular term only where ``n . L > 0``.  ``L`` is the direction *towards* the light and
``n`` the normal transformed by the normal matrix, both in the same (usually eye) space.  The
viewer is at infinity along +Z of that space (OpenGL's non-local viewer), so the Blinn half
vector ``h = normalize(L + (0, 0, 1))`` is constant.  The per-pixel modes evaluate the same
formula in the tile kernel (:mod:`animkit.render.raster`).
"""

from __future__ import annotations

import numpy as np

from ..errors import RenderError

__all__ = ["unit", "half_vector", "transform_normals", "face_normals", "light_terms"]


def unit(v):
    """Normalize vectors along the last axis; zero vectors stay zero.

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
    """
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def half_vector(light_dir):
    """Blinn half vector for a viewer at infinity along +Z.

    Parameters
    ----------
    light_dir : array_like, shape (3,)
        Direction towards the light.

    Returns
    -------
    numpy.ndarray, shape (3,), float64
        ``normalize(normalize(light_dir) + (0, 0, 1))``.
    """
    return unit(unit(light_dir) + np.array([0.0, 0.0, 1.0]))


def transform_normals(normals, normal_matrix):
    """Apply the normal matrix: ``n' = N @ n`` (column vectors), without normalizing.

    Parameters
    ----------
    normals : array_like, shape (..., 3)
    normal_matrix : array_like, shape (3, 3) or None
        Usually the inverse transpose of the model-view's upper 3x3; None is the identity.

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
    """
    n = np.asarray(normals, dtype=np.float64)
    if n.shape[-1] != 3:
        raise RenderError(f"normals must have shape (N, 3), got {n.shape}")
    if normal_matrix is None:
        return n
    m = np.asarray(normal_matrix, dtype=np.float64)
    if m.shape != (3, 3):
        raise RenderError(f"normal_matrix must have shape (3, 3), got {m.shape}")
    return n @ m.T


def face_normals(positions, tris):
    """Unnormalized face normals ``cross(p1 - p0, p2 - p0)`` (counter-clockwise front).

    Parameters
    ----------
    positions : array_like, shape (N, 3)
    tris : array_like, shape (M, 3), int

    Returns
    -------
    numpy.ndarray, shape (M, 3), float64
    """
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(tris)
    return np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])


def light_terms(normals, light_dir, ambient, diffuse, specular, shininess):
    """Diffuse factor and specular term for (already transformed) normals.

    Parameters
    ----------
    normals : array_like, shape (..., 3)
        Normals in light space; normalized here.
    light_dir : array_like, shape (3,)
        Direction towards the light; normalized here.
    ambient, diffuse, specular, shininess : float
        Coefficients of the model in the module docstring.

    Returns
    -------
    numpy.ndarray, shape (..., 2), float64
        ``(ambient + diffuse * max(n.L, 0), specular * max(n.h, 0) ** shininess [n.L > 0])``.
    """
    n = unit(normals)
    L = unit(light_dir)
    ndl = n @ L
    dif = ambient + diffuse * np.maximum(ndl, 0.0)
    ndh = np.maximum(n @ half_vector(light_dir), 0.0)
    spec = np.where(ndl > 0.0, specular * ndh**shininess, 0.0)
    return np.stack([dif, spec], axis=-1)

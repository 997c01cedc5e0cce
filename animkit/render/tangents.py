"""Tangent frames for normal mapping when a primitive has no TANGENT attribute.

MikkTSpace-compatible in the common case (Mikkelsen 2008, the generator glTF names): each
triangle's tangent and bitangent come from its texture-coordinate gradient, are projected onto
the tangent plane of each corner's normal, and are summed per vertex weighted by the corner
angle; the bitangent sign ``w`` is ``+1`` when ``cross(n, t)`` points along the summed
bitangent.  Vertices are shared as the primitive indexes them (glTF exporters split vertices
at UV seams and handedness changes, where MikkTSpace would split too).
"""

from __future__ import annotations

import numpy as np

__all__ = ["generate_tangents"]


def _unit(v, eps=1e-20):
    n = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    return np.where(n > eps, v / np.maximum(n, eps), 0.0)


def generate_tangents(positions, normals, uv, indices):
    """Per-vertex tangents ``(x, y, z, w)`` of a triangle mesh.

    Parameters
    ----------
    positions, normals : ndarray, shape (N, 3)
    uv : ndarray, shape (N, 2)
        The normal texture's coordinates (glTF convention, v down).
    indices : ndarray, shape (M, 3), int

    Returns
    -------
    ndarray, shape (N, 4), float64
        Unit tangent orthogonal to the normal and the bitangent sign ``w`` (+1 or -1), in the
        glTF convention ``bitangent = cross(normal, tangent.xyz) * w``.  Vertices no triangle
        with a usable UV gradient touches get an arbitrary unit tangent orthogonal to the normal.
    """
    p = np.asarray(positions, dtype=np.float64)
    n = _unit(np.asarray(normals, dtype=np.float64))
    st = np.asarray(uv, dtype=np.float64)
    tri = np.asarray(indices, dtype=np.int64).reshape(-1, 3)
    # Triangle gradient: e1 = t du1 + b dv1, e2 = t du2 + b dv2, in MikkTSpace's texture space
    # whose v runs up the image (glTF's runs down).
    P = p[tri]
    S = st[tri] * np.array([1.0, -1.0])
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    d1, d2 = S[:, 1] - S[:, 0], S[:, 2] - S[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    sign = np.where(det < 0, -1.0, 1.0)[:, None]
    t_face = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * sign
    b_face = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * sign
    usable = np.abs(det) > 0
    # Corner angles (MikkTSpace weights each face's contribution to a vertex by them).
    corners = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]], axis=1)
    a = _unit(corners)
    angle = np.stack([np.arccos(np.clip(-np.einsum("ij,ij->i", a[:, 2], a[:, 0]), -1, 1)),
                      np.arccos(np.clip(-np.einsum("ij,ij->i", a[:, 0], a[:, 1]), -1, 1)),
                      np.arccos(np.clip(-np.einsum("ij,ij->i", a[:, 1], a[:, 2]), -1, 1))], axis=1)
    t_acc = np.zeros_like(p)
    b_acc = np.zeros_like(p)
    for k in range(3):
        v = tri[:, k]
        nk = n[v]
        w = (angle[:, k] * usable)[:, None]
        # Project onto each corner's tangent plane before summing, as MikkTSpace does.
        tk = _unit(t_face - nk * np.einsum("ij,ij->i", nk, t_face)[:, None]) * w
        bk = _unit(b_face - nk * np.einsum("ij,ij->i", nk, b_face)[:, None]) * w
        np.add.at(t_acc, v, tk)
        np.add.at(b_acc, v, bk)
    t = _unit(t_acc - n * np.einsum("ij,ij->i", n, t_acc)[:, None])
    # Vertices without a usable gradient: any direction orthogonal to the normal.
    missing = np.einsum("ij,ij->i", t, t) == 0
    if missing.any():
        helper = np.where(np.abs(n[missing, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        t[missing] = _unit(np.cross(helper, n[missing]))
    # The glTF bitangent is MikkTSpace's: towards increasing flipped v (up the image).
    w = np.where(np.einsum("ij,ij->i", np.cross(n, t), b_acc) < 0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], axis=1)

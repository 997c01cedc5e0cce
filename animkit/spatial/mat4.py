"""4x4 homogeneous transforms: translation, scaling, rotation, TRS compose/decompose, normal
matrix, rigid inverse, change of basis, look-at and homogeneous-coordinate helpers.

Conventions (:mod:`animkit.conventions`): column vectors, ``p' = M @ p``; matrices
``(..., 4, 4)`` float64 indexed ``M[row, col]`` (the DirectX row-vector form is the transpose);
quaternions ``(..., 4)`` in glTF order (x, y, z, w); right-handed, +Y up, the camera looks down
-Z.  Every function broadcasts over leading axes.
"""

from __future__ import annotations

import numpy as np

from . import quat, rotmat

__all__ = [
    "translation",
    "scaling",
    "rotation",
    "trs",
    "decompose",
    "cofactor",
    "normal_matrix",
    "rigid_inverse",
    "change_of_basis",
    "look_at",
    "to_homogeneous",
    "from_homogeneous",
    "transform_points",
    "transform_vectors",
]


def _identity(shape):
    m = np.zeros(shape + (4, 4))
    m[..., 0, 0] = m[..., 1, 1] = m[..., 2, 2] = m[..., 3, 3] = 1.0
    return m


def _vec3(a, name):
    a = np.asarray(a, dtype=np.float64)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name} must have shape (..., 3), got {a.shape}")
    return a


def translation(t):
    """Translation matrix ``T(t)``.

    Parameters
    ----------
    t : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 4, 4)
        Identity with ``t`` in the last column: ``T @ [p, 1] = [p + t, 1]``.
    """
    t = _vec3(t, "t")
    m = _identity(t.shape[:-1])
    m[..., :3, 3] = t
    return m


def scaling(s):
    """Scale matrix ``S(s)`` (per-axis scale factors on the diagonal).

    Parameters
    ----------
    s : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``diag(sx, sy, sz, 1)``.
    """
    s = _vec3(s, "s")
    m = _identity(s.shape[:-1])
    m[..., 0, 0], m[..., 1, 1], m[..., 2, 2] = s[..., 0], s[..., 1], s[..., 2]
    return m


def rotation(q):
    """Rotation matrix of a unit quaternion, as a 4x4 homogeneous transform.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w).

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``quat.to_matrix(q)`` in the upper-left 3x3, ``[0, 0, 0, 1]`` in the last row and column.
    """
    r = quat.to_matrix(q)
    m = _identity(r.shape[:-2])
    m[..., :3, :3] = r
    return m


def trs(t, q, s):
    """Compose ``M = T(t) · R(q) · S(s)`` (glTF's node transform: scale, then rotate, then
    translate).

    Parameters
    ----------
    t : array_like, shape (..., 3)
        Translation.
    q : array_like, shape (..., 4)
        Unit rotation quaternion (x, y, z, w).
    s : array_like, shape (..., 3)
        Per-axis scale.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        Upper 3x3 is ``R`` with its columns scaled by ``s``; last column is ``[t, 1]``.  The
        leading shape is the broadcast of the three inputs' leading shapes.
    """
    t = _vec3(t, "t")
    s = _vec3(s, "s")
    r = quat.to_matrix(q)
    lead = np.broadcast_shapes(t.shape[:-1], r.shape[:-2], s.shape[:-1])
    m = _identity(lead)
    m[..., :3, :3] = r * s[..., None, :]
    m[..., :3, 3] = t
    return m


def decompose(m):
    """Split an affine TRS matrix into translation, rotation and scale (inverse of :func:`trs`).

    ``t`` is the last column, ``s`` the lengths of the upper 3x3's columns and the rotation the
    upper 3x3 with its columns divided by ``s``.  A negative determinant (a mirror) cannot be a
    rotation, so it is returned as ONE negative scale: **the x scale is negated**, and the
    rotation absorbs the rest (``trs(*decompose(m))`` reproduces ``m``).  The rotation is passed
    through :func:`rotmat.orthonormalize` before conversion, so matrices that drifted from
    orthogonality, or have a zero scale (a collapsed column), still give a unit quaternion;
    shear is not representable and is projected away.

    Parameters
    ----------
    m : array_like, shape (..., 4, 4)
        Affine matrices (last row ``[0, 0, 0, 1]``, not checked).

    Returns
    -------
    t : ndarray, shape (..., 3)
    q : ndarray, shape (..., 4)
        Unit quaternions (x, y, z, w), sign as :func:`quat.from_matrix` picks it.
    s : ndarray, shape (..., 3)
    """
    m = np.asarray(m, dtype=np.float64)
    t = m[..., :3, 3].copy()
    a = m[..., :3, :3]
    s = np.linalg.norm(a, axis=-2)
    s[..., 0] = np.where(np.linalg.det(a) < 0.0, -s[..., 0], s[..., 0])
    # a zero column stays zero; orthonormalize then completes it from the other two
    r = a / np.where(s == 0.0, 1.0, s)[..., None, :]
    q = quat.from_matrix(rotmat.orthonormalize(r))
    return t, q, s


#: Cyclic successors of the indices 0, 1, 2: i + 1 and i + 2 (mod 3).
_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])


def cofactor(m):
    """Cofactor matrix ``C = det(A) (A⁻¹)ᵀ`` of the upper-left 3x3 ``A``, and ``det(A)``.

    ``C[i, j] = a[i+1, j+1] a[i+2, j+2] - a[i+1, j+2] a[i+2, j+1]`` (indices mod 3), so its
    columns are ``a₁ × a₂, a₂ × a₀, a₀ × a₁`` for the columns ``aᵢ`` of ``A``; written as four
    cyclic index shuffles of ``A`` instead of ``np.cross`` (a few microseconds, not a hundred,
    for the one matrix per draw of a frame).

    Parameters
    ----------
    m : array_like, shape (..., 4, 4) or (..., 3, 3)
        Only the upper-left 3x3 is used.

    Returns
    -------
    c : ndarray, shape (..., 3, 3)
    det : ndarray, shape (...)
    """
    a = np.asarray(m, dtype=np.float64)[..., :3, :3]
    p, q = a[..., _NEXT, :], a[..., _AFTER, :]  # rows i+1 and i+2
    c = p[..., _NEXT] * q[..., _AFTER] - p[..., _AFTER] * q[..., _NEXT]
    return c, np.sum(a[..., 0, :] * c[..., 0, :], axis=-1)


def normal_matrix(m, return_det=False):
    """Matrix that transforms surface normals: ``(A⁻¹)ᵀ`` of the upper-left 3x3 ``A``.

    Normals must stay perpendicular to tangents: ``(N n) · (A v) = 0`` whenever ``n · v = 0``.
    Computed as the :func:`cofactor` matrix ``C = det(A) (A⁻¹)ᵀ`` divided by ``det(A)``.
    Singular matrices (a zero scale) have no inverse; for them the cofactor matrix itself is
    returned, which is finite and still keeps ``Cᵀ A = det(A) I = 0``, so transformed normals
    remain perpendicular to transformed tangents (re-normalize them, as with any normal
    matrix under scale).

    Parameters
    ----------
    m : array_like, shape (..., 4, 4) or (..., 3, 3)
        Only the upper-left 3x3 is used.
    return_det : bool
        Also return ``det(A)`` (its sign tells a mirroring transform), computed on the way.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``n' = N @ n``.  For a rotation this is the rotation itself; for a mirror the sign
        is kept right (normals stay outward), unlike the bare cofactor matrix.
    det : ndarray, shape (...)
        Only with ``return_det``.
    """
    c, det = cofactor(m)
    n = c / np.where(det == 0.0, 1.0, det)[..., None, None]
    return (n, det) if return_det else n


def rigid_inverse(m):
    """Inverse of a rigid transform ``[R t; 0 1]`` without a general inverse: ``[Rᵀ, -Rᵀ t]``.

    Parameters
    ----------
    m : array_like, shape (..., 4, 4)
        Rigid transforms (orthonormal upper 3x3, last row ``[0, 0, 0, 1]``); not checked —
        any scale or shear gives a wrong result, use ``np.linalg.inv`` for those.

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    m = np.asarray(m, dtype=np.float64)
    rt = np.swapaxes(m[..., :3, :3], -1, -2)
    out = _identity(m.shape[:-2])
    out[..., :3, :3] = rt
    out[..., :3, 3] = -(rt @ m[..., :3, 3, None])[..., 0]
    return out


def change_of_basis(origin, s, t, u, inverse=False):
    """Change-of-basis matrix ``M_stu→xyz`` of a frame with axes ``s, t, u`` at ``origin``.

    ``M = [[s t u origin], [0 0 0 1]]`` (the axes and origin as columns, all given in xyz
    coordinates) maps stu-coordinates to xyz: ``M @ [a, b, c, 1] = origin + a s + b t + c u``.

    Parameters
    ----------
    origin, s, t, u : array_like, shape (..., 3)
        The frame's origin and axes in xyz coordinates, broadcast against each other.
    inverse : bool, optional
        If true return ``M_xyz→stu = M⁻¹`` instead, computed as ``[[sᵀ; tᵀ; uᵀ], -[s·o, t·o,
        u·o]]``: the 3x3 part is the transpose, which is the inverse **only for an orthonormal
        frame** (not checked; for any other frame use ``np.linalg.inv`` of the forward matrix).

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    cols = np.broadcast_arrays(*(_vec3(a, name) for a, name in
                                 ((s, "s"), (t, "t"), (u, "u"), (origin, "origin"))))
    m = _identity(cols[0].shape[:-1])
    m[..., :3, :] = np.stack(cols, axis=-1)
    return rigid_inverse(m) if inverse else m


def look_at(eye, target, up):
    """View matrix of a camera at ``eye`` looking at ``target`` (same as ``gluLookAt``).

    With ``f = normalize(target - eye)``, ``x = normalize(f × up)`` and ``y = x × f``, the
    camera frame is ``(x, y, -f)`` at ``eye`` and the view matrix is its inverse
    ``[[xᵀ; yᵀ; -fᵀ], -[x·eye, y·eye, -f·eye]]``: eye goes to the origin, the target onto
    the -Z axis and ``up`` into the upper half of the YZ plane (right-handed, +Y up).

    Parameters
    ----------
    eye, target, up : array_like, shape (..., 3)
        World-space positions and up direction, broadcast against each other.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        World -> camera (eye space) rigid transforms.

    Raises
    ------
    ValueError
        If ``target == eye`` or ``up`` is parallel to the view direction (no camera frame).
    """
    eye = _vec3(eye, "eye")
    fwd = _vec3(target, "target") - eye
    up = _vec3(up, "up")
    fn = np.linalg.norm(fwd, axis=-1, keepdims=True)
    if np.any(fn == 0.0):
        raise ValueError("look_at: target equals eye, the view direction is undefined")
    fwd = fwd / fn
    side = np.cross(fwd, up)
    sn = np.linalg.norm(side, axis=-1, keepdims=True)
    if np.any(sn <= 1e-12 * np.linalg.norm(up, axis=-1, keepdims=True)):
        raise ValueError("look_at: up is parallel to the view direction (or zero)")
    side = side / sn
    cam_up = np.cross(side, fwd)
    return change_of_basis(eye, side, cam_up, -fwd, inverse=True)


def to_homogeneous(p, w=1.0):
    """Append a homogeneous coordinate: ``[x, y, z] -> [x, y, z, w]``.

    Parameters
    ----------
    p : array_like, shape (..., 3)
    w : float or array_like, shape (...), optional
        1 for points (translation applies), 0 for directions (it does not).

    Returns
    -------
    ndarray, shape (..., 4)
    """
    p = _vec3(p, "p")
    w = np.asarray(w, dtype=np.float64)
    lead = np.broadcast_shapes(p.shape[:-1], w.shape)
    return np.concatenate(
        [np.broadcast_to(p, lead + (3,)), np.broadcast_to(w, lead)[..., None]], axis=-1
    )


def from_homogeneous(ph):
    """Drop the homogeneous coordinate with the perspective divide: ``[x, y, z, w] -> [x, y, z]/w``.

    Rows with ``w == 0`` are directions (points at infinity) and have no Euclidean point: for
    them ``xyz`` is returned **unchanged** (no division, no warning).

    Parameters
    ----------
    ph : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    ph = np.asarray(ph, dtype=np.float64)
    if ph.shape[-1:] != (4,):
        raise ValueError(f"ph must have shape (..., 4), got {ph.shape}")
    w = ph[..., 3:]
    return ph[..., :3] / np.where(w == 0.0, 1.0, w)


def transform_points(m, p):
    """Apply 4x4 transforms to points: ``from_homogeneous(M @ [p, 1])``.

    For affine ``M`` the divide is by exactly 1; for a projective one it is the perspective
    divide (rows landing on ``w == 0`` keep their undivided xyz, as in
    :func:`from_homogeneous`).  For clip coordinates without the divide use
    ``to_homogeneous(p) @ np.swapaxes(M, -1, -2)``.

    Parameters
    ----------
    m : array_like, shape (..., 4, 4)
    p : array_like, shape (..., N, 3)
        Points; ``m``'s leading axes broadcast against ``p``'s axes before ``N``.

    Returns
    -------
    ndarray, shape (..., N, 3)
    """
    m = np.asarray(m, dtype=np.float64)
    p = _vec3(p, "p")
    xyz = p @ np.swapaxes(m[..., :3, :3], -1, -2) + m[..., None, :3, 3]
    w = p @ m[..., 3, :3, None] + m[..., 3, 3, None, None]
    return xyz / np.where(w == 0.0, 1.0, w)


def transform_vectors(m, v):
    """Apply the linear part of 4x4 transforms to direction vectors: ``A @ v`` (no translation).

    Surface normals need :func:`normal_matrix` instead under non-uniform scale.

    Parameters
    ----------
    m : array_like, shape (..., 4, 4) or (..., 3, 3)
        Only the upper-left 3x3 ``A`` is used.
    v : array_like, shape (..., N, 3)
        Vectors; ``m``'s leading axes broadcast against ``v``'s axes before ``N``.

    Returns
    -------
    ndarray, shape (..., N, 3)
    """
    a = np.asarray(m, dtype=np.float64)[..., :3, :3]
    return _vec3(v, "v") @ np.swapaxes(a, -1, -2)

"""Rotation matrices: the exponential map (Rodrigues), its inverse, matrix slerp and
re-orthonormalization.

Conventions (:mod:`animkit.conventions`): column vectors, ``v' = R @ v``; rotation matrices are
``(..., 3, 3)`` float64 indexed ``R[row, col]``; a rotation vector ``w`` (``(..., 3)``) is the
unit axis times the angle in radians, right-handed (counter-clockwise looking down the axis).
Every function broadcasts over leading axes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hat", "exp", "log", "slerp", "orthonormalize"]

# Below this angle the closed forms sin(θ)/θ, (1 - cos θ)/θ² and θ/sin θ lose digits to
# cancellation; their Taylor series, truncated after the θ⁴ term, are exact to float64
# there (the dropped terms are below 3e-21).
_SERIES_ANGLE = 1e-3


def hat(w):
    """Skew-symmetric cross-product matrix of a vector.

    Parameters
    ----------
    w : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``K`` with ``K @ v == np.cross(w, v)``::

            [[  0, -wz,  wy],
             [ wz,   0, -wx],
             [-wy,  wx,   0]]
    """
    w = np.asarray(w, dtype=np.float64)
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    o = np.zeros_like(x)
    return np.stack(
        [np.stack([o, -z, y], -1), np.stack([z, o, -x], -1), np.stack([-y, x, o], -1)], -2
    )


def exp(w):
    """Rotation matrix of a rotation vector (Rodrigues' formula).

    ``R = I + (sin θ / θ) K + ((1 - cos θ) / θ²) K²`` with ``θ = |w|`` and ``K = hat(w)``.
    Below θ = 1e-3 both coefficients come from their Taylor series, so ``exp`` is smooth and
    exact through ``w = 0``.

    Parameters
    ----------
    w : array_like, shape (..., 3)
        Rotation vectors: unit axis times angle in radians.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Proper rotation matrices (column-vector form, ``v' = R @ v``).
    """
    w = np.asarray(w, dtype=np.float64)
    theta2 = np.sum(w * w, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < _SERIES_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0, np.sin(safe) / safe)
    # 2 sin²(θ/2) is 1 - cos θ without the cancellation near 0.
    half = np.sin(0.5 * safe)
    b = np.where(small, 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0, 2.0 * half * half / (safe * safe))
    k = hat(w)
    eye = np.broadcast_to(np.eye(3), k.shape)
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def log(m3):
    """Rotation vector of a rotation matrix (inverse of :func:`exp`).

    The angle is ``θ = atan2(|v|, (tr R - 1) / 2)`` in ``[0, π]``, where
    ``v = (R₃₂ - R₂₃, R₁₃ - R₃₁, R₂₁ - R₁₂) / 2 = sin θ · u`` is the antisymmetric part.
    For θ ≤ π/2 the axis is ``v / sin θ`` (``θ / sin θ`` by its series below 1e-3, so
    ``log`` is exact near the identity).  For θ > π/2 ``v`` shrinks to nothing at π, so the
    axis comes from the symmetric part ``(R + Rᵀ)/2 - cos θ · I = (1 - cos θ) u uᵀ``: its
    column with the largest diagonal entry, normalized, with the sign that makes ``u · v >= 0``.
    This stays accurate to a few ulps within 1e-7 rad of π (and at π exactly, where ``u`` and
    ``-u`` are the same rotation and either may be returned).

    Parameters
    ----------
    m3 : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormal, det +1; use :func:`orthonormalize` on drifted ones).

    Returns
    -------
    ndarray, shape (..., 3)
        Rotation vectors ``θ u`` with ``θ`` in ``[0, π]``.
    """
    m = np.asarray(m3, dtype=np.float64)
    v = 0.5 * np.stack(
        [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1
    )
    cos_t = np.clip(0.5 * (np.trace(m, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    sin_t = np.linalg.norm(v, axis=-1)
    theta = np.arctan2(sin_t, cos_t)

    small = theta < _SERIES_ANGLE
    far = cos_t < 0.0
    theta2 = theta * theta
    safe_sin = np.where(small | far, 1.0, sin_t)
    ratio = np.where(small, 1.0 + theta2 / 6.0 + 7.0 * theta2 * theta2 / 360.0, theta / safe_sin)
    near_axis = v * ratio[..., None]

    sym = 0.5 * (m + np.swapaxes(m, -1, -2)) - cos_t[..., None, None] * np.eye(3)
    k = np.argmax(np.diagonal(sym, axis1=-2, axis2=-1), axis=-1)
    col = np.take_along_axis(sym, k[..., None, None], axis=-1)[..., 0]
    col_norm = np.linalg.norm(col, axis=-1)
    # the largest diagonal of (1 - cos θ) u uᵀ is at least (1 - cos θ)/3 >= 1/3 where used
    u = col / np.where(far, col_norm, 1.0)[..., None]
    sign = np.where(np.sum(u * v, axis=-1) < 0.0, -1.0, 1.0)
    far_axis = u * (sign * theta)[..., None]
    return np.where(far[..., None], far_axis, near_axis)


def slerp(Q, R, t):
    """Matrix slerp: ``Q (Qᵀ R)^t``, the constant-angular-velocity path from ``Q`` to ``R``.

    The power is taken through axis-angle: ``Q @ exp(t * log(Qᵀ R))``.  It follows the
    shorter arc (the relative angle is in ``[0, π]``); at a relative angle of exactly π the
    direction is whichever axis :func:`log` returns.

    Parameters
    ----------
    Q, R : array_like, shape (..., 3, 3)
        Rotation matrices, broadcast against each other.
    t : array_like, shape (...)
        Interpolation parameters (0 gives ``Q``, 1 gives ``R``; values outside extrapolate),
        broadcast against the matrices' leading axes.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rotation matrices; the leading shape is the broadcast of Q's, R's and t's.
    """
    Q = np.asarray(Q, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    w = log(np.swapaxes(Q, -1, -2) @ R)
    return Q @ exp(t[..., None] * w)


def orthonormalize(m):
    """Nearest rotation matrix (Frobenius norm) by SVD polar decomposition.

    With ``m = U Σ Vᵀ`` the result is ``U diag(1, 1, d) Vᵀ``, ``d = sign det(U Vᵀ)``: the
    orthogonal polar factor, with the axis of the smallest singular value flipped when it
    would be a reflection, so the result is always a proper rotation (det +1).  A drifted
    rotation comes back within its drift; a rank-deficient input still gives a rotation
    (for a zero column, the one completing the other two columns right-handedly).

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Orthonormal matrices with determinant +1.
    """
    m = np.asarray(m, dtype=np.float64)
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    # det(U Vᵀ) is ±1 up to rounding, never 0, so sign gives ±1
    u = np.concatenate([u[..., :2], u[..., 2:] * d[..., None, None]], axis=-1)
    return u @ vt

"""Unit quaternions as rotations, batched over leading axes.

Conventions (see :mod:`animkit.conventions`): quaternions are ``(..., 4)`` float64 arrays in glTF
order **(x, y, z, w)**, scalar last.  A unit quaternion ``(u sin φ, cos φ)`` rotates by ``2φ``
about the unit axis ``u``; ``q`` and ``-q`` are the same rotation.  Vectors are column vectors
(``p' = R @ p``), matrices are indexed ``M[row, col]``.  Every function broadcasts over the leading
axes of its arguments.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "mul",
    "conj",
    "inv",
    "normalize",
    "exp",
    "log",
    "pow",
    "rotate",
    "from_axis_angle",
    "to_axis_angle",
    "from_matrix",
    "to_matrix",
    "between",
    "slerp",
    "nlerp",
    "angle",
    "align",
    "continuous",
    "canonical",
]

# Where 1 - |q·r| is below this, sin θ heads to 0 (0/0 for equal keys) while the normalized
# lerp differs from slerp by O(θ³) < 1e-15 rad, so slerp switches to it.
_SLERP_NLERP_GAP = 1e-10

# A vector shorter than this after the half-vector construction means s and t are antiparallel
# to within rounding; the construction's output would be noise there.
_ANTIPARALLEL_NORM = 1e-150

# Samples per block in slerp/nlerp: temporaries of ~0.5 MB stay in the L2/L3 cache.
_BLOCK = 16384


def _f64(x):
    return np.asarray(x, dtype=np.float64)


def _norm(v):
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def _cross(a, b):
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def mul(a, b):
    """Hamilton product ``a ⊗ b``: the rotation ``b`` followed by ``a``.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions (x, y, z, w); leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(a_w b_v + b_w a_v + a_v × b_v,  a_w b_w - a_v · b_v)``.  For unit inputs
        ``to_matrix(mul(a, b)) == to_matrix(a) @ to_matrix(b)``.
    """
    a = _f64(a)
    b = _f64(b)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bx + bw * ax + ay * bz - az * by,
            aw * by + bw * ay + az * bx - ax * bz,
            aw * bz + bw * az + ax * by - ay * bx,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def conj(q):
    """Conjugate ``(-x, -y, -z, w)``; the inverse rotation of a unit quaternion.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (x, y, z, w).

    Returns
    -------
    ndarray, shape (..., 4)
    """
    q = _f64(q)
    out = -q
    out[..., 3] = q[..., 3]
    return out


def inv(q):
    """Multiplicative inverse ``conj(q) / |q|²``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero quaternions (x, y, z, w).

    Returns
    -------
    ndarray, shape (..., 4)
        ``mul(q, inv(q)) == (0, 0, 0, 1)``.

    Raises
    ------
    ValueError
        If any quaternion is zero.
    """
    q = _f64(q)
    n2 = np.einsum("...i,...i->...", q, q)
    if np.any(n2 == 0.0):
        raise ValueError("quat.inv: the zero quaternion has no inverse")
    return conj(q) / n2[..., None]


def normalize(q):
    """Scale quaternions to unit length.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero quaternions (x, y, z, w).

    Returns
    -------
    ndarray, shape (..., 4)
        ``q / |q|``, the same rotation.

    Raises
    ------
    ValueError
        If any quaternion is zero (it is no rotation).
    """
    q = _f64(q)
    n = _norm(q)
    if np.any(n == 0.0):
        raise ValueError("quat.normalize: the zero quaternion cannot be normalized")
    return q / n[..., None]


def exp(v):
    """Exponential of a pure quaternion ``(v, 0)``: ``(u sin φ, cos φ)`` with ``v = φ u``.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Rotation "half" vectors ``φ u``: the quaternion rotates by ``2|v|`` about ``v / |v|``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (x, y, z, w); ``exp(0)`` is the identity.  Inverse of :func:`log`.
    """
    v = _f64(v)
    phi = _norm(v)
    # np.sinc(x) = sin(πx)/(πx) is exact and finite at 0, so small angles need no branch.
    s = np.sinc(phi / np.pi)
    return np.concatenate([v * s[..., None], np.cos(phi)[..., None]], axis=-1)


def log(q):
    """Logarithm of a unit quaternion: ``log((u sin φ, cos φ)) = φ u`` with ``φ`` in [0, π].

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w).  The norm is ignored: ``φ = atan2(|q_v|, q_w)`` and
        ``u = q_v / |q_v|`` depend on the direction only.

    Returns
    -------
    ndarray, shape (..., 3)
        ``φ u``.  Where ``q_v = 0`` the axis is arbitrary: the identity gives ``0`` and
        ``(0, 0, 0, -1)`` gives ``(π, 0, 0)``, so ``exp(log(q)) == q`` everywhere.
    """
    q = _f64(q)
    vec = q[..., :3]
    n = _norm(vec)
    phi = np.arctan2(n, q[..., 3])
    zero = n == 0.0
    # |vec_i| <= n, so vec / n stays finite even for subnormal n.
    axis = vec / np.where(zero, 1.0, n)[..., None]
    axis[..., 0] = np.where(zero, 1.0, axis[..., 0])
    return axis * phi[..., None]


def pow(q, t):
    """Power of a unit quaternion, ``q^t = exp(t log q)``: the rotation scaled to ``t`` times
    its angle about the same axis.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w).
    t : array_like, shape (...)
        Exponents; broadcast against ``q.shape[:-1]``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions.  ``q`` and ``-q`` give different powers (``log`` takes ``φ`` in
        [0, π] of the quaternion as given, not of the shorter rotation).
    """
    t = _f64(t)
    return exp(t[..., None] * log(q))


def rotate(q, v):
    """Rotate vectors by unit quaternions without building a matrix.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w).
    v : array_like, shape (..., 3)
        Vectors; leading axes broadcast with ``q``'s.

    Returns
    -------
    ndarray, shape (..., 3)
        ``v + 2w (u × v) + 2 u × (u × v)`` with ``u = q[..., :3]``, ``w = q[..., 3]``; equal to
        ``to_matrix(q) @ v``.
    """
    q = _f64(q)
    v = _f64(v)
    u = q[..., :3]
    uv = _cross(u, v)
    return v + 2.0 * (q[..., 3:4] * uv + _cross(u, uv))


def from_axis_angle(axis, angle):
    """Quaternion of the rotation by ``angle`` (right-handed) about ``axis``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes; normalized here, so any non-zero length will do.
    angle : array_like, shape (...)
        Angles in radians; broadcast against ``axis.shape[:-1]``.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(u sin(angle/2), cos(angle/2))``.

    Raises
    ------
    ValueError
        If any axis has zero length.
    """
    axis = _f64(axis)
    half = 0.5 * _f64(angle)
    n = _norm(axis)
    if np.any(n == 0.0):
        raise ValueError("quat.from_axis_angle: the rotation axis has zero length")
    u = axis / n[..., None]
    u, half = np.broadcast_arrays(u, half[..., None])
    return np.concatenate([u * np.sin(half), np.cos(half[..., :1])], axis=-1)


def to_axis_angle(q):
    """Axis and angle of the rotation of a quaternion.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (x, y, z, w); only the direction matters.

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit rotation axes; ``(1, 0, 0)`` for the identity, where any axis would do.
    angle : ndarray, shape (...)
        Angles in [0, π]: ``q`` is replaced by ``-q`` where ``w < 0`` so the shorter rotation
        is reported.
    """
    q = _f64(q)
    sign = np.where(q[..., 3] < 0.0, -1.0, 1.0)
    vec = q[..., :3] * sign[..., None]
    n = _norm(vec)
    ang = 2.0 * np.arctan2(n, np.abs(q[..., 3]))
    zero = n == 0.0
    axis = vec / np.where(zero, 1.0, n)[..., None]
    axis[..., 0] = np.where(zero, 1.0, axis[..., 0])
    return axis, ang


def from_matrix(m3):
    """Quaternion of a rotation matrix, robust for every rotation including half turns.

    The symmetric matrix ``K = 4 q qᵀ`` is assembled from sums and differences of the entries
    (its diagonal is ``4x² = 1 + m00 - m11 - m22``, ..., ``4w² = 1 + tr``); the row with the
    largest diagonal entry, i.e. the largest of the trace and the diagonal of ``m3``, is
    ``4 q_i q`` with ``|q_i| >= 1/2`` and is normalized.  No square root of a cancelling
    difference is taken, so a rotation by exactly π (trace = -1) is as exact as any other.

    Parameters
    ----------
    m3 : array_like, shape (..., 3, 3)
        Rotation matrices (column-vector convention, ``m3[row, col]``).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (x, y, z, w) with ``w >= 0``.
    """
    m = _f64(m3)
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    k01, k02, k12 = m01 + m10, m02 + m20, m12 + m21
    k03, k13, k23 = m21 - m12, m02 - m20, m10 - m01
    rows = np.stack(
        [
            np.stack([1.0 + 2.0 * m00 - tr, k01, k02, k03], axis=-1),
            np.stack([k01, 1.0 + 2.0 * m11 - tr, k12, k13], axis=-1),
            np.stack([k02, k12, 1.0 + 2.0 * m22 - tr, k23], axis=-1),
            np.stack([k03, k13, k23, 1.0 + tr], axis=-1),
        ],
        axis=-2,
    )
    best = np.argmax(np.stack([m00, m11, m22, tr], axis=-1), axis=-1)
    q = np.take_along_axis(rows, best[..., None, None], axis=-2)[..., 0, :]
    q = q / _norm(q)[..., None]
    return q * np.where(q[..., 3] < 0.0, -1.0, 1.0)[..., None]


def to_matrix(q):
    """Rotation matrix of a unit quaternion (column vectors: ``p' = R @ p``).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w); normalize first, the formula assumes ``|q| = 1``.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``[[1-2(y²+z²), 2(xy-wz), 2(xz+wy)],
        [2(xy+wz), 1-2(x²+z²), 2(yz-wx)],
        [2(xz-wy), 2(yz+wx), 1-2(x²+y²)]]``.
    """
    q = _f64(q)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    x2, y2, z2 = 2.0 * x, 2.0 * y, 2.0 * z
    xx, yy, zz = x * x2, y * y2, z * z2
    xy, xz, yz = x * y2, x * z2, y * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1.0 - (yy + zz)
    out[..., 0, 1] = xy - wz
    out[..., 0, 2] = xz + wy
    out[..., 1, 0] = xy + wz
    out[..., 1, 1] = 1.0 - (xx + zz)
    out[..., 1, 2] = yz - wx
    out[..., 2, 0] = xz - wy
    out[..., 2, 1] = yz + wx
    out[..., 2, 2] = 1.0 - (xx + yy)
    return out


def between(s, t):
    """Shortest rotation taking direction ``s`` to direction ``t``, without trigonometry.

    The course's closed form on ``ŝ = s/|s|``, ``t̂ = t/|t|``:
    ``q = normalize(ŝ × t̂, 1 + ŝ · t̂)``.  It is evaluated as the half-vector form
    ``(ŝ × h, |h|²/2)`` with ``h = ŝ + t̂`` — the same quaternion, since ``ŝ × ŝ = 0`` and
    ``|ŝ + t̂|² = 2 + 2 ŝ·t̂`` for unit vectors — because near antiparallel inputs ``ŝ + t̂`` is
    computed without cancellation while ``1 + ŝ·t̂`` and ``ŝ × t̂`` are not.

    Parameters
    ----------
    s, t : array_like, shape (..., 3)
        Directions, any non-zero lengths; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (x, y, z, w) with ``rotate(q, ŝ) == t̂``.  Parallel directions give the
        identity; antiparallel ones a half turn about an axis perpendicular to ``s`` (``s``
        crossed with the coordinate axis least aligned with it).

    Raises
    ------
    ValueError
        If ``s`` or ``t`` has zero length anywhere.
    """
    s = _f64(s)
    t = _f64(t)
    ns = _norm(s)
    nt = _norm(t)
    if np.any(ns == 0.0):
        raise ValueError("quat.between: the source direction s has zero length")
    if np.any(nt == 0.0):
        raise ValueError("quat.between: the target direction t has zero length")
    s = s / ns[..., None]
    t = t / nt[..., None]
    s, t = np.broadcast_arrays(s, t)
    h = s + t
    q = np.concatenate([_cross(s, h), 0.5 * np.einsum("...i,...i->...", h, h)[..., None]], axis=-1)
    n = _norm(q)
    anti = n < _ANTIPARALLEL_NORM
    if not np.any(anti):
        return q / n[..., None]
    # s × e with e the coordinate axis least aligned with s is never shorter than sqrt(2/3).
    least = np.argmin(np.abs(s), axis=-1)
    axis = _cross(s, (np.arange(3) == least[..., None]).astype(np.float64))
    half_turn = np.concatenate([axis / _norm(axis)[..., None], np.zeros(axis.shape[:-1] + (1,))], axis=-1)
    return np.where(anti[..., None], half_turn, q / np.where(anti, 1.0, n)[..., None])


def _interpolate(kernel, q, r, t):
    """Run ``kernel(q, r, t, out)`` over the broadcast of its inputs, block by block.

    NumPy evaluates an expression one whole temporary at a time; in blocks of ``_BLOCK``
    samples those temporaries stay in the CPU cache, which makes a million-sample call about
    1.7x faster than one pass over everything.
    """
    q = _f64(q)
    r = _f64(r)
    t = _f64(t)
    shape = np.broadcast_shapes(q.shape[:-1], r.shape[:-1], t.shape)
    n = math.prod(shape)
    q = np.broadcast_to(q, shape + (4,)).reshape(n, 4)
    r = np.broadcast_to(r, shape + (4,)).reshape(n, 4)
    t = np.broadcast_to(t, shape).reshape(n)
    out = np.empty((n, 4))
    for k in range(0, n, _BLOCK):
        block = slice(k, k + _BLOCK)
        kernel(q[block], r[block], t[block], out[block])
    return out.reshape(shape + (4,))


def _dot4(q, r):
    # Four column products beat einsum's length-4 reduction loop.
    d = q[:, 0] * r[:, 0]
    d += q[:, 1] * r[:, 1]
    d += q[:, 2] * r[:, 2]
    d += q[:, 3] * r[:, 3]
    return d


def _slerp_block(q, r, t, out):
    d = _dot4(q, r)
    # Plain `< 0`: keys 4e-8 on the far side must flip too (glTF viewers and three.js do).
    neg = d < 0.0
    np.abs(d, out=d)
    near = d > 1.0 - _SLERP_NLERP_GAP
    # Clamping keeps sin θ away from 0 for the near pairs, whose weights are replaced below.
    half = np.minimum(d, 1.0 - _SLERP_NLERP_GAP)
    np.arccos(half, out=half)
    half *= 0.5
    # sin x = 2τ/(1+τ²) with τ = tan(x/2): NumPy's float64 tan is vectorized, its sin is not
    # (3-5x slower).  tan(θ/2) comes from the two others by the addition formula, so at t = 0
    # (t = 1) it is bitwise tan((1-t)θ/2) (tan(tθ/2)) and the weights are exactly 1 and 0.
    tau = np.empty((2, len(t)))
    np.multiply(t, half, out=tau[1])
    np.subtract(half, tau[1], out=tau[0])
    np.tan(tau, out=tau)
    tau_sum = (tau[0] + tau[1]) / (1.0 - tau[0] * tau[1])
    sin_full = tau_sum / (1.0 + tau_sum * tau_sum)
    sines = tau * tau
    sines += 1.0
    np.divide(tau, sines, out=sines)
    a = np.divide(sines[0], sin_full, out=sines[0])
    b = np.divide(sines[1], sin_full, out=sines[1])
    if np.any(near):
        # |(1-t) q + t r'|² = 1 - 2t(1-t)(1 - q·r') for unit inputs: exactly 1 at t = 0 and 1,
        # so the endpoints stay exact without a second pass over the quaternions.
        tn = t[near]
        inv_n = 1.0 / np.sqrt(1.0 - 2.0 * tn * (1.0 - tn) * (1.0 - d[near]))
        a[near] = (1.0 - tn) * inv_n
        b[near] = tn * inv_n
    np.negative(b, out=b, where=neg)
    np.multiply(q, a[:, None], out=out)
    out += r * b[:, None]


def _nlerp_block(q, r, t, out):
    b = t * np.where(_dot4(q, r) < 0.0, -1.0, 1.0)
    np.multiply(q, (1.0 - t)[:, None], out=out)
    out += r * b[:, None]
    out /= np.sqrt(_dot4(out, out))[:, None]


def slerp(q, r, t):
    """Spherical linear interpolation along the shorter arc.

    ``slerp(q, r, t) = q sin((1-t)θ)/sin θ + r' sin(tθ)/sin θ`` with ``r' = ±r`` chosen so that
    ``q·r' >= 0`` (``r`` is negated when ``q·r < 0``) and ``cos θ = q·r'``.  Equal to
    ``q ⊗ (q* ⊗ r')^t``; the rotation turns at constant angular velocity.

    Parameters
    ----------
    q, r : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w); leading axes broadcast.
    t : array_like, shape (...)
        Interpolation parameters, broadcast against ``q.shape[:-1]`` and ``r.shape[:-1]``.
        Values outside [0, 1] extrapolate along the same great circle.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions; the leading shape is the broadcast of q's, r's and t's.  ``t = 0``
        gives ``q`` and ``t = 1`` gives ``r'`` exactly.  Where ``1 - |q·r| < 1e-10`` (angles
        below ~3e-5 rad) the normalized lerp is used instead; it agrees with slerp to 1e-15 rad
        there and avoids dividing by ``sin θ ≈ 0``.
    """
    return _interpolate(_slerp_block, q, r, t)


def nlerp(q, r, t):
    """Normalized linear interpolation along the shorter arc.

    ``normalize((1-t) q + t r')`` with ``r' = ±r`` chosen so that ``q·r' >= 0``.  Cheaper than
    :func:`slerp`, same endpoints and path, but the angular velocity is not constant.

    Parameters
    ----------
    q, r : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w); leading axes broadcast.
    t : array_like, shape (...)
        Blend parameters, broadcast against ``q.shape[:-1]`` and ``r.shape[:-1]``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions; the leading shape is the broadcast of q's, r's and t's.
    """
    return _interpolate(_nlerp_block, q, r, t)


# Floor on a slerp segment's angle (radians) in slerp_segments: below it sin(uθ)/sin θ equals u
# to within θ², so the floor removes the division by zero without a branch in the kernels.
_SEGMENT_SMALL_ANGLE = 1e-9


def slerp_segments(q0, q1, shortest=True):
    """Per-segment slerp tables: the end keys as blended and each segment's angle terms.

    Everything of ``slerp(q0[i], q1[i], u)`` that does not depend on ``u``, computed once per
    segment for samplers that evaluate many ``u`` per segment (clips, :func:`sample_slerp`).

    Parameters
    ----------
    q0, q1 : array_like, shape (S, 4)
        Unit quaternions at the start and end of each segment.
    shortest : bool
        Negate ``q1`` where ``q0 · q1 < 0`` (plain test, no epsilon: keys 4e-8 on the far side
        flip too).  False keeps it as given (squad's inner path must not flip).

    Returns
    -------
    q1 : ndarray, shape (S, 4)
        The end keys as blended.
    angle : ndarray, shape (S, 2)
        ``θ / 2`` and ``2 / sin θ`` side by side, ``θ`` the angle between the 4-vectors
        ``q0`` and ``q1`` (``2 atan2(|q1 - q0|, |q1 + q0|)``, accurate near 0 too), floored at
        1e-9 rad.  The slerp is then ``w0 q0 + w1 q1`` with ``w = sin(2x) (2 / sin θ) / 2``,
        ``x = (1 - u) θ/2`` and ``u θ/2``.
    """
    q0 = _f64(q0)
    q1 = _f64(q1)
    if shortest:
        q1 = align(q1, q0)
    theta = 2.0 * np.arctan2(np.linalg.norm(q1 - q0, axis=-1), np.linalg.norm(q1 + q0, axis=-1))
    theta = np.maximum(theta, _SEGMENT_SMALL_ANGLE)
    return q1, np.stack([theta / 2.0, 2.0 / np.sin(theta)], axis=-1)


def sample_slerp(times, keys, t):
    """Piecewise slerp through keyframes at times ``t``, in one compiled pass.

    The curve a LINEAR glTF rotation channel describes: at ``times[k] <= t <= times[k + 1]``
    the shortest-arc slerp of ``keys[k]`` and ``keys[k + 1]`` at ``u = (t - times[k]) /
    (times[k + 1] - times[k])``.  Each sample's segment search, key gather and slerp run
    together in a numba kernel (:mod:`animkit.spatial.keyframes`); the search uses a bucket
    table over the key range, so random sample order costs about what sorted order does.

    Parameters
    ----------
    times : array_like, shape (K,)
        Strictly increasing key times, ``K >= 1``.
    keys : array_like, shape (K, 4)
        Unit quaternions (x, y, z, w).
    t : array_like, shape (...)
        Sample times in any order, clamped to ``[times[0], times[-1]]``.  NaN gives NaN.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions on the hemisphere of each segment's first key, ``keys[k]`` to rounding
        at a key time; equal to ``slerp(keys[k], keys[k + 1], u)`` to within 1e-15.
    """
    from .keyframes import sample_slerp_kernel

    times = np.ascontiguousarray(times, dtype=np.float64)
    keys = np.ascontiguousarray(keys, dtype=np.float64)
    t = _f64(t)
    if times.ndim != 1 or keys.shape != times.shape + (4,) or times.shape[0] == 0:
        raise ValueError(f"expected times (K,) and keys (K, 4) with K >= 1, got {times.shape} and {keys.shape}")
    if times.shape[0] == 1:
        return np.where(np.isnan(t)[..., None], np.nan, np.broadcast_to(keys[0], t.shape + (4,)))
    q1, angle = slerp_segments(keys[:-1], keys[1:])
    out = np.empty(t.shape + (4,))
    sample_slerp_kernel(times, keys[:-1], q1, angle, np.ascontiguousarray(t).reshape(-1), out.reshape(-1, 4))
    return out


def angle(q, r):
    """Geodesic angle of the rotation taking ``q`` to ``r``.

    Parameters
    ----------
    q, r : array_like, shape (..., 4)
        Quaternions (x, y, z, w); only their directions matter.  Leading axes broadcast.

    Returns
    -------
    ndarray, shape (...)
        ``2 atan2(|vec(q* ⊗ r)|, |w(q* ⊗ r)|)`` in [0, π]; the same for ``r`` and ``-r``.
        Accurate for tiny and for near-π angles, unlike ``2 acos |q·r|``.
    """
    q = _f64(q)
    r = _f64(r)
    rel = mul(conj(q), r)
    return 2.0 * np.arctan2(_norm(rel[..., :3]), np.abs(rel[..., 3]))


def align(q, ref):
    """``q`` or ``-q``, whichever lies on ``ref``'s hemisphere (the same rotation as ``q``).

    Parameters
    ----------
    q, ref : array_like, shape (..., 4)
        Quaternions (x, y, z, w); leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
        ``-q`` where ``q · ref < 0`` (plain test, no epsilon: a dot product of -4e-8 still
        flips, which is what decides the spin direction of a shortest-arc half turn), else
        ``q``; the leading shape is the broadcast of q's and ref's.
    """
    q = _f64(q)
    return np.where((np.einsum("...i,...i->...", q, _f64(ref)) < 0.0)[..., None], -q, q)


def continuous(q):
    """A sequence of quaternions with signs chosen so consecutive ones share a hemisphere.

    Parameters
    ----------
    q : array_like, shape (..., K, 4)
        Sequences of K quaternions (x, y, z, w) along the second-to-last axis.

    Returns
    -------
    ndarray, shape (..., K, 4)
        The same rotations, each ``q[k]`` negated or not so that the dot product with the
        (possibly negated) ``q[k - 1]`` is >= 0; ``q[0]`` is kept.  Interpolating consecutive
        pairs then never needs a flip.
    """
    q = _f64(q)
    flips = np.einsum("...i,...i->...", q[..., :-1, :], q[..., 1:, :]) < 0.0
    parity = np.cumsum(flips, axis=-1) % 2 == 1
    sign = np.where(parity, -1.0, 1.0)
    out = q.copy()
    out[..., 1:, :] *= sign[..., None]
    return out


def canonical(q):
    """The sign of each quaternion that makes its first non-zero component of (w, x, y, z) positive.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (x, y, z, w).

    Returns
    -------
    ndarray, shape (..., 4)
        ``q`` or ``-q``: ``w > 0``, or ``w == 0`` and ``x > 0``, and so on down to ``z``; the
        same rule as scipy's ``Rotation.as_quat(canonical=True)``, so equal rotations give
        equal arrays (the zero quaternion is returned as is).
    """
    q = _f64(q)
    # Components in the order the rule reads them; the first non-zero one decides the sign.
    ordered = q[..., [3, 0, 1, 2]]
    nonzero = ordered != 0.0
    first = np.take_along_axis(ordered, np.argmax(nonzero, axis=-1)[..., None], axis=-1)
    return np.where(first < 0.0, -q, q)

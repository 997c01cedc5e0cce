"""Euler angles in all 24 conventions, and the course's head-pitch-roll transform.

Sequences follow scipy's grammar: three letters from ``xyz`` with no letter repeated next to
itself; **uppercase is intrinsic** (``'XYZ'``: rotate about x, then about the *new* y, then the
new z, so ``R = Rx(a) @ Ry(b) @ Rz(c)``), **lowercase is extrinsic** (``'xyz'``: about the fixed
x, then fixed y, then fixed z, so ``R = Rz(c) @ Ry(b) @ Rx(a)``).  Six Tait-Bryan sequences
(``xyz``, ``xzy``, ``yxz``, ``yzx``, ``zxy``, ``zyx``) and six proper Euler ones (``xyx``,
``xzx``, ``yxy``, ``yzy``, ``zxz``, ``zyz``), each intrinsic or extrinsic.

Conventions (see :mod:`animkit.conventions`): angles in radians, ``(..., 3)`` in the order of the
sequence's letters; quaternions ``(..., 4)`` as (x, y, z, w); column vectors, ``p' = R @ p``;
elementary rotations are right-handed: ``Rx(a) = [[1, 0, 0], [0, cos a, -sin a],
[0, sin a, cos a]]``.  Everything broadcasts over leading axes.

Decomposition returns the first and third angles in [-π, π] and the second in [0, π] (proper
Euler) or [-π/2, π/2] (Tait-Bryan).  At gimbal lock (the second angle within 1e-7 rad of 0 or π
for proper Euler, of ±π/2 for Tait-Bryan) only the sum or difference of the other two is
defined: the third angle is set to 0, the first carries the whole rotation, and an
:class:`~animkit.errors.AnimkitWarning` is emitted once per call.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import AnimkitWarning
from . import quat

__all__ = ["to_matrix", "from_matrix", "to_quat", "from_quat", "head_pitch_roll", "to_head_pitch_roll"]

# The same threshold as scipy: float32 glTF keys put a locked rotation this far from the lock.
_GIMBAL_TOL = 1e-7

_AXES = "xyz"


def _parse(seq):
    """``seq`` -> (axis indices in the order of application to the fixed frame, intrinsic)."""
    if not isinstance(seq, str) or len(seq) != 3:
        raise ValueError(f"Euler sequence must be a 3-letter string like 'XYZ' or 'zxz', got {seq!r}")
    if seq.isupper():
        intrinsic = True
    elif seq.islower():
        intrinsic = False
    else:
        raise ValueError(
            f"Euler sequence {seq!r} mixes cases: use uppercase for intrinsic, lowercase for extrinsic"
        )
    low = seq.lower()
    if any(c not in _AXES for c in low):
        raise ValueError(f"Euler sequence {seq!r} may only use the letters x, y, z")
    if low[0] == low[1] or low[1] == low[2]:
        raise ValueError(f"Euler sequence {seq!r} repeats an axis back to back")
    return tuple(_AXES.index(c) for c in low), intrinsic


def _elementary(axis, angle):
    """Quaternions ``(..., 4)`` of rotations by ``angle`` ``(...)`` about basis axis ``axis``."""
    half = 0.5 * angle
    out = np.zeros(half.shape + (4,))
    out[..., axis] = np.sin(half)
    out[..., 3] = np.cos(half)
    return out


def to_quat(angles, seq):
    """Quaternion of Euler angles.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        Angles in radians, in the order of ``seq``'s letters.
    seq : str
        Axis sequence, e.g. ``'XYZ'`` (intrinsic) or ``'zxz'`` (extrinsic); see the module
        docstring.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (x, y, z, w): ``e_i(a) ⊗ e_j(b) ⊗ e_k(c)`` for intrinsic ``'IJK'``,
        ``e_k(c) ⊗ e_j(b) ⊗ e_i(a)`` for extrinsic ``'ijk'``, with ``e_n(θ)`` the rotation by
        ``θ`` about basis axis ``n``.

    Raises
    ------
    ValueError
        If ``seq`` is not one of the 24 sequences.
    """
    axes, intrinsic = _parse(seq)
    angles = np.asarray(angles, dtype=np.float64)
    if angles.shape[-1:] != (3,):
        raise ValueError(f"Euler angles must have shape (..., 3), got {angles.shape}")
    e = [_elementary(axes[n], angles[..., n]) for n in range(3)]
    if intrinsic:
        return quat.mul(quat.mul(e[0], e[1]), e[2])
    return quat.mul(e[2], quat.mul(e[1], e[0]))


def to_matrix(angles, seq):
    """Rotation matrix of Euler angles.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        Angles in radians, in the order of ``seq``'s letters.
    seq : str
        Axis sequence; see the module docstring.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``Ri(a) @ Rj(b) @ Rk(c)`` for intrinsic ``'IJK'``, ``Rk(c) @ Rj(b) @ Ri(a)`` for
        extrinsic ``'ijk'`` (column vectors).
    """
    return quat.to_matrix(to_quat(angles, seq))


def _decompose(q, seq):
    """Euler angles ``(..., 3)`` of quaternions and the gimbal-lock mask ``(...)``.

    Works in the extrinsic form ``q = e_k(γ) ⊗ e_j(β) ⊗ e_i(α)`` (an intrinsic sequence is the
    extrinsic one read backwards).  For a proper sequence (i, j, i) with k the remaining axis and
    s the parity of (i, j, k), multiplying out gives
    ``(w, q_i, q_j, s q_k) = (cos(β/2) cos σ, cos(β/2) sin σ, sin(β/2) cos δ, sin(β/2) sin δ)``
    with ``σ = (α+γ)/2`` and ``δ = (γ-α)/2``, so β, σ, δ follow from three atan2.  A Tait-Bryan
    quaternion, composed with a quarter turn about j, has the same form for (i, j, i) with
    ``β + π/2`` and ``s γ`` in place of β and γ (Bernardes & Viollet, PLOS ONE 2022).
    """
    axes, intrinsic = _parse(seq)
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4), got {q.shape}")
    i, j, k = axes[::-1] if intrinsic else axes
    proper = i == k
    if proper:
        k = 3 - i - j
    s = (i - j) * (j - k) * (k - i) // 2
    w, qi, qj, qk = q[..., 3], q[..., i], q[..., j], q[..., k] * s
    if proper:
        a, b, c, d = w, qi, qj, qk
    else:
        a, b, c, d = w - qj, qi + qk, qj + w, qk - qi
    beta = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    sigma = np.arctan2(b, a)
    delta = np.arctan2(d, c)
    at_zero = beta <= _GIMBAL_TOL
    at_pi = beta >= np.pi - _GIMBAL_TOL
    # The angle applied last to the fixed frame (γ) is the user's third for an extrinsic
    # sequence; for an intrinsic one the user's third is α.  That one is zeroed at the lock.
    if intrinsic:
        alpha = np.where(at_zero | at_pi, 0.0, sigma - delta)
        gamma = np.where(at_zero, 2.0 * sigma, np.where(at_pi, 2.0 * delta, sigma + delta))
    else:
        alpha = np.where(at_zero, 2.0 * sigma, np.where(at_pi, -2.0 * delta, sigma - delta))
        gamma = np.where(at_zero | at_pi, 0.0, sigma + delta)
    if not proper:
        gamma = s * gamma
        beta = beta - 0.5 * np.pi
    out = np.stack([gamma, beta, alpha] if intrinsic else [alpha, beta, gamma], axis=-1)
    out = np.where(out > np.pi, out - 2.0 * np.pi, np.where(out < -np.pi, out + 2.0 * np.pi, out))
    return out, at_zero | at_pi


def _warn_lock(locked, seq, where):
    if np.any(locked):
        warnings.warn(
            f"euler.{where}: gimbal lock in sequence {seq!r} for {int(np.count_nonzero(locked))} "
            "rotation(s); only the sum or difference of the first and third angles is defined, "
            "so the third angle was set to 0",
            AnimkitWarning,
            stacklevel=3,
        )


def from_quat(q, seq):
    """Euler angles of quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (x, y, z, w); only the direction matters.
    seq : str
        Axis sequence; see the module docstring.

    Returns
    -------
    ndarray, shape (..., 3)
        Angles in the order of ``seq``'s letters, with ``to_quat(angles, seq) == ±q``.  First
        and third in [-π, π], second in [0, π] (proper) or [-π/2, π/2] (Tait-Bryan).

    Warns
    -----
    AnimkitWarning
        Once per call if any rotation is at gimbal lock; its third angle is then 0.
    """
    angles, locked = _decompose(q, seq)
    _warn_lock(locked, seq, "from_quat")
    return angles


def from_matrix(m3, seq):
    """Euler angles of rotation matrices.

    Parameters
    ----------
    m3 : array_like, shape (..., 3, 3)
        Rotation matrices (column vectors).
    seq : str
        Axis sequence; see the module docstring.

    Returns
    -------
    ndarray, shape (..., 3)
        Angles in the order of ``seq``'s letters, with ``to_matrix(angles, seq) == m3``; ranges
        as in :func:`from_quat`.

    Warns
    -----
    AnimkitWarning
        Once per call if any rotation is at gimbal lock; its third angle is then 0.
    """
    angles, locked = _decompose(quat.from_matrix(m3), seq)
    _warn_lock(locked, seq, "from_matrix")
    return angles


def head_pitch_roll(h, p, r):
    """The course's Euler transform ``E(h, p, r)`` in column-vector form.

    The course works with row vectors (``v' = v E``) and writes
    ``E(h, p, r) = Ry(h) Rx(p) Rz(r)`` with row-vector elementary matrices (each the transpose
    of the column-vector one): head about y first, then pitch about x, then roll about z, all
    about the fixed axes.  This returns its transpose, the column-vector matrix

    ``M = Rz(r) @ Rx(p) @ Ry(h)`` (column-vector elementary rotations, ``p' = M @ p``)

    ``= [[cr ch - sr sp sh, -sr cp, cr sh + sr sp ch],
    [sr ch + cr sp sh, cr cp, sr sh - cr sp ch],
    [-cp sh, sp, cp ch]]``

    with ``ch = cos h``, ``sp = sin p``, etc.  It equals ``to_matrix([h, p, r], 'yxz')``.  The
    course's 1-based row-vector entry ``e_ab`` is ``M[b-1, a-1]``.

    Parameters
    ----------
    h, p, r : array_like, shape (...)
        Head (yaw, about +y), pitch (about +x) and roll (about +z) in radians; broadcast
        together.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    h, p, r = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (h, p, r)))
    ch, sh = np.cos(h), np.sin(h)
    cp, sp = np.cos(p), np.sin(p)
    cr, sr = np.cos(r), np.sin(r)
    out = np.empty(h.shape + (3, 3))
    out[..., 0, 0] = cr * ch - sr * sp * sh
    out[..., 0, 1] = -sr * cp
    out[..., 0, 2] = cr * sh + sr * sp * ch
    out[..., 1, 0] = sr * ch + cr * sp * sh
    out[..., 1, 1] = cr * cp
    out[..., 1, 2] = sr * sh - cr * sp * ch
    out[..., 2, 0] = -cp * sh
    out[..., 2, 1] = sp
    out[..., 2, 2] = cp * ch
    return out


def to_head_pitch_roll(m3):
    """Invert :func:`head_pitch_roll`: the course's extraction from the matrix entries.

    In the course's 1-based row-vector indexing (``e_ab = M[b-1, a-1]`` of the column-vector
    matrix ``M``): ``e23 = sin p``, ``(e21, e22) = cos p (-sin r, cos r)`` and
    ``(e13, e33) = cos p (-sin h, cos h)``, so ``p = atan2(e23, hypot(e13, e33))``,
    ``r = atan2(-e21, e22)`` and ``h = atan2(-e13, e33)``.  At gimbal lock (``|p|`` within
    1e-7 rad of π/2) only ``h ± r`` is defined: ``r`` is set to 0 and
    ``h = atan2(e31, e11)``, with an :class:`~animkit.errors.AnimkitWarning`.

    Parameters
    ----------
    m3 : array_like, shape (..., 3, 3)
        Rotation matrices (column vectors).

    Returns
    -------
    h, p, r : ndarray, shape (...)
        Head and roll in [-π, π], pitch in [-π/2, π/2], with ``head_pitch_roll(h, p, r) == m3``.

    Warns
    -----
    AnimkitWarning
        Once per call if any matrix is at gimbal lock.
    """
    m = np.asarray(m3, dtype=np.float64)
    cos_p = np.hypot(m[..., 2, 0], m[..., 2, 2])
    p = np.arctan2(m[..., 2, 1], cos_p)
    locked = np.abs(p) >= 0.5 * np.pi - _GIMBAL_TOL
    h = np.where(locked, np.arctan2(m[..., 0, 2], m[..., 0, 0]), np.arctan2(-m[..., 2, 0], m[..., 2, 2]))
    r = np.where(locked, 0.0, np.arctan2(-m[..., 0, 1], m[..., 1, 1]))
    if np.any(locked):
        warnings.warn(
            f"euler.to_head_pitch_roll: gimbal lock (pitch ±π/2) for {int(np.count_nonzero(locked))} "
            "matrix(es); only head ± roll is defined, so roll was set to 0",
            AnimkitWarning,
            stacklevel=2,
        )
    return h, p, r

"""The five rotation methods for LINEAR rotation channels.

Each method is a kernel built once from a track's key times ``(K,)`` and unit key quaternions
``(K, 4)`` (x, y, z, w), then called with segment indices and normalized segment positions
``u`` in [0, 1] from :func:`animkit.anim.sampler.locate`:

``"slerp"``
    glTF's spherical linear interpolation.  The end key of each segment is negated when
    ``q_k · q_{k+1} < 0`` (plain test, no epsilon: AnimatedCube's half turns have a dot product
    of -4e-8 and the shortest-arc rule is what decides their spin direction).  Constant angular
    velocity within each segment.
``"nlerp"``
    Normalized linear interpolation of the sign-aligned keys.  Equal to slerp at segment ends
    and midpoints, faster, with non-constant angular velocity elsewhere.
``"matrix-slerp"``
    ``Q (Qᵀ R)^u`` on rotation matrices (:func:`animkit.spatial.rotmat.slerp`); the same curve
    as slerp, computed the expensive way.
``"euler"``
    The naive method: keys converted to Euler angles (``seq``, default intrinsic ``'XYZ'``),
    unwrapped so consecutive keys never jump by 2π, interpolated linearly and converted back.
    Passes through every key; between keys the path depends on the sequence.
``"squad"``
    Shoemake's spherical quadrangle ``squad(q_i, q_{i+1}, s_i, s_{i+1}, h) =
    slerp(slerp(q_i, q_{i+1}, h), slerp(s_i, s_{i+1}, h), 2h(1 - h))``.  Passes through the
    keys and, unlike slerp, has continuous angular velocity at interior keys (see
    :class:`Squad` for the control points and the time scaling of non-uniform keys).
"""

from __future__ import annotations

import numpy as np

from ..conventions import ROTATION_METHODS
from ..errors import AnimationError
from ..spatial import euler, quat, rotmat

__all__ = ["check_method", "make_kernel", "Slerp", "Nlerp", "MatrixSlerp", "EulerLerp", "Squad"]

# Below this sin θ (squad's outer blend) the blend falls back to the linear weights.
_SMALL_ANGLE = 1e-9


def check_method(method: str) -> None:
    """Raise :class:`~animkit.errors.AnimationError` listing the valid methods unless ``method`` is one of them."""
    if not isinstance(method, str) or method not in ROTATION_METHODS:
        raise AnimationError(f"rotation method must be one of {ROTATION_METHODS}, got {method!r}")


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


class _SegmentSlerp:
    """Shortest-arc slerp over fixed segment end pairs, with angle and ``1 / sin`` precomputed
    (:func:`animkit.spatial.quat.slerp_segments`), evaluated by the compiled
    :func:`animkit.spatial.keyframes.segment_slerp_kernel` (the clip tables' slerp too).

    Parameters
    ----------
    q0, q1 : ndarray, shape (S, 4)
        Unit quaternions at the start and end of each segment.  ``q1`` is negated where
        ``q0 · q1 < 0`` (plain test, no epsilon).
    shortest : bool
        False keeps ``q1`` as given: squad's inner path between control points must not flip,
        or its end would sit on the far hemisphere from the key it blends into.
    """

    def __init__(self, q0: np.ndarray, q1: np.ndarray, shortest: bool = True):
        self.q0 = np.ascontiguousarray(q0, dtype=np.float64)
        # θ/2 and 2/sin θ side by side: one gather for both (the kernel works with half angles).
        self.q1, self.angle = quat.slerp_segments(q0, q1, shortest)

    def __call__(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Interpolated quaternions, shape ``seg.shape + (4,)``."""
        from ..spatial.keyframes import segment_slerp_kernel  # compiled: numba on first sample

        seg = np.asarray(seg, dtype=np.intp)
        out = np.empty(seg.shape + (4,))
        segment_slerp_kernel(self.q0, self.q1, self.angle, seg.reshape(-1),
                             np.ascontiguousarray(u, dtype=np.float64).reshape(-1), out.reshape(-1, 4))
        return out


class Slerp(_SegmentSlerp):
    """glTF slerp between consecutive keys (shortest arc, constant angular velocity).

    Parameters
    ----------
    times : ndarray, shape (K,)
    keys : ndarray, shape (K, 4)
        Unit quaternions (x, y, z, w).
    """

    def __init__(self, times: np.ndarray, keys: np.ndarray):
        super().__init__(keys[:-1], keys[1:])


class Nlerp:
    """Normalized linear interpolation of sign-aligned keys (shortest arc, like slerp).

    Parameters
    ----------
    times : ndarray, shape (K,)
    keys : ndarray, shape (K, 4)
        Unit quaternions (x, y, z, w).
    """

    def __init__(self, times: np.ndarray, keys: np.ndarray):
        q0 = keys[:-1]
        q1 = keys[1:]
        self.q0 = q0
        self.dq = quat.align(q1, q0) - q0

    def __call__(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Interpolated unit quaternions, shape ``seg.shape + (4,)``."""
        return quat.normalize(self.q0[seg] + u[..., None] * self.dq[seg])


class MatrixSlerp:
    """Matrix slerp ``Q (Qᵀ R)^u`` of the keys' rotation matrices, returned as quaternions.

    Parameters
    ----------
    times : ndarray, shape (K,)
    keys : ndarray, shape (K, 4)
        Unit quaternions (x, y, z, w).

    Notes
    -----
    The matrix path takes the shorter rotation by construction (the matrix logarithm's angle is
    in [0, π]), so it traces the same curve as quaternion slerp.  Each result's sign is chosen
    on the hemisphere of the segment's first key so that consecutive samples stay continuous.
    """

    def __init__(self, times: np.ndarray, keys: np.ndarray):
        self.keys = keys
        self.mats = quat.to_matrix(keys)

    def __call__(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Interpolated unit quaternions, shape ``seg.shape + (4,)``."""
        q = quat.from_matrix(rotmat.slerp(self.mats[seg], self.mats[seg + 1], u))
        return quat.align(q, self.keys[seg])


class EulerLerp:
    """Linear interpolation of unwrapped Euler angles (the naive method).

    Parameters
    ----------
    times : ndarray, shape (K,)
    keys : ndarray, shape (K, 4)
        Unit quaternions (x, y, z, w).
    seq : str
        Euler sequence in scipy's notation (``'XYZ'`` intrinsic, ``'xyz'`` extrinsic).
    """

    def __init__(self, times: np.ndarray, keys: np.ndarray, seq: str = "XYZ"):
        self.seq = seq
        # Per-angle unwrap: the conversion returns angles in (-π, π], so a key sequence that
        # turns steadily would otherwise interpolate the long way round at each wrap.
        self.angles = np.unwrap(euler.from_quat(keys, seq), axis=0)

    def __call__(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Interpolated unit quaternions, shape ``seg.shape + (4,)``."""
        a0 = self.angles[seg]
        return euler.to_quat(a0 + u[..., None] * (self.angles[seg + 1] - a0), self.seq)


class Squad:
    """Shoemake's squad with control points scaled for non-uniform key times.

    Parameters
    ----------
    times : ndarray, shape (K,)
    keys : ndarray, shape (K, 4)
        Unit quaternions (x, y, z, w).

    Notes
    -----
    Keys are first put on a common hemisphere (each key's sign chosen against the previous
    key).  With ``L⁺_i = log(q_i⁻¹ q_{i+1})`` and ``L⁻_i = log(q_i⁻¹ q_{i-1})``, Shoemake's control
    point ``s_i = q_i exp(-(L⁺_i + L⁻_i) / 4)`` makes the derivative in the segment parameter
    ``h`` equal to ``q_i (L⁺_i - L⁻_i) / 2`` on both sides of key ``i``.  That is continuous in
    ``h``, not in time: with key intervals ``Δ_{i-1} ≠ Δ_i`` the angular velocity jumps by the
    ratio of the intervals.  Here each key gets an incoming and an outgoing control point
    chosen so that both sides have the time derivative ``q_i T_i`` with
    ``T_i = (L⁺_i - L⁻_i) / (Δ_{i-1} + Δ_i)`` (the Catmull-Rom tangent in the log map)::

        s_i_out = q_i exp((Δ_i T_i - L⁺_i) / 2)       used by segment i
        s_i_in  = q_i exp(-(Δ_{i-1} T_i + L⁻_i) / 2)  used by segment i - 1

    (from ``d/dh squad = q_i (L⁺_i + 2 log(q_i⁻¹ s_i_out))`` at ``h = 0`` and
    ``q_i (-L⁻_i - 2 log(q_i⁻¹ s_i_in))`` at ``h = 1``).  For uniform keys both reduce to
    Shoemake's ``s_i``.  The end keys are their own control points.
    """

    def __init__(self, times: np.ndarray, keys: np.ndarray):
        q = quat.continuous(keys)
        n = q.shape[0]
        s_out = q.copy()
        s_in = q.copy()
        if n > 2:
            qi = q[1:-1]
            qi_inv = quat.conj(qi)
            l_next = quat.log(quat.mul(qi_inv, q[2:]))
            l_prev = quat.log(quat.mul(qi_inv, q[:-2]))
            d_prev = (times[1:-1] - times[:-2])[:, None]
            d_next = (times[2:] - times[1:-1])[:, None]
            tangent = (l_next - l_prev) / (d_prev + d_next)
            s_out[1:-1] = quat.mul(qi, quat.exp((d_next * tangent - l_next) / 2.0))
            s_in[1:-1] = quat.mul(qi, quat.exp(-(d_prev * tangent + l_prev) / 2.0))
        self.outer = _SegmentSlerp(q[:-1], q[1:])
        self.inner = _SegmentSlerp(s_out[:-1], s_in[1:], shortest=False)

    def __call__(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Interpolated unit quaternions, shape ``seg.shape + (4,)``."""
        return _arc_blend(self.outer(seg, u), self.inner(seg, u), 2.0 * u * (1.0 - u))


def _arc_blend(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Slerp along the arc through ``a`` and ``b`` as given, without the shortest-arc flip.

    Squad's outer blend must not flip: with keys 120° or more apart, its two paths can drift
    more than 90° apart on S³ mid-segment, and a flip there would turn the rotation by almost a
    full turn within one sample.  Both paths are continuous in ``u``, so the blend is too.
    """
    theta = np.arccos(np.clip(_dot(a, b), -1.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, sin_theta)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(small, t, np.sin(t * theta) / safe)
    out = wa[..., None] * a + wb[..., None] * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


_KERNELS = {
    "slerp": Slerp,
    "nlerp": Nlerp,
    "matrix-slerp": MatrixSlerp,
    "squad": Squad,
}


def make_kernel(method: str, times: np.ndarray, keys: np.ndarray, *, euler_seq: str = "XYZ"):
    """Build the kernel of ``method`` for one LINEAR rotation track.

    Parameters
    ----------
    method : str
        One of ``"slerp"``, ``"nlerp"``, ``"matrix-slerp"``, ``"euler"``, ``"squad"``.
    times : ndarray, shape (K,), K >= 2
    keys : ndarray, shape (K, 4)
        Unit quaternions (x, y, z, w).
    euler_seq : str
        Euler sequence of the ``"euler"`` method (scipy notation, default intrinsic ``'XYZ'``).

    Returns
    -------
    callable
        ``kernel(seg, u) -> (..., 4)`` for segment indices and positions of the same shape.
    """
    check_method(method)
    if method == "euler":
        return EulerLerp(times, keys, euler_seq)
    return _KERNELS[method](times, keys)

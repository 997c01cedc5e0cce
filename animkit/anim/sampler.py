"""Samplers: one interval search over all requested times, then a batched kernel per interpolation.

glTF 2.0 defines three interpolations (spec section 3.11 and Appendix C):

* ``STEP``: the value of the key at or before ``t``.
* ``LINEAR``: ``(1 - u) v_k + u v_{k+1}``; rotations use spherical linear interpolation (or
  another method of :mod:`animkit.anim.rotation`).
* ``CUBICSPLINE``: the cubic Hermite spline of Appendix C, keys stored as
  ``[in-tangent a, value v, out-tangent b]`` and tangents scaled by the key interval
  ``td = t_{k+1} - t_k``::

      p(u) = (2u³ - 3u² + 1) v_k + td (u³ - 2u² + u) b_k + (-2u³ + 3u²) v_{k+1} + td (u³ - u²) a_{k+1}

  rotations are renormalized after the blend.

Times before the first key give the first value, times after the last key the last value, and a
single-key track is constant.  Everything per segment that does not depend on ``t`` (durations,
tangents scaled by ``td``, slerp angles) is computed once when the :class:`Sampler` is built.
"""

from __future__ import annotations

import numpy as np

from ..conventions import INTERPOLATIONS
from .rotation import check_method, make_kernel
from .track import Track

__all__ = ["Sampler", "locate"]


def locate(times: np.ndarray, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Find the key interval of every requested time with one ``searchsorted``.

    Parameters
    ----------
    times : ndarray, shape (K,)
        Strictly increasing key times in seconds, ``K >= 1``.
    t : array_like, shape (...)
        Requested times in seconds; clamped to ``[times[0], times[-1]]``.

    Returns
    -------
    key : ndarray of intp, shape (...)
        Index of the last key at or before the clamped time, in ``[0, K - 1]`` (the STEP key).
    seg : ndarray of intp, shape (...)
        Segment index in ``[0, K - 2]`` (``0`` when ``K == 1``): the clamped time lies in
        ``[times[seg], times[seg + 1]]``.
    u : ndarray of float64, shape (...)
        Normalized position in that segment, in ``[0, 1]``: exactly 0 on ``times[seg]`` and
        exactly 1 on the last key.
    """
    times = np.asarray(times, dtype=np.float64)
    tc = np.clip(np.asarray(t, dtype=np.float64), times[0], times[-1])
    key = np.searchsorted(times, tc, side="right") - 1
    if times.shape[0] == 1:
        return key, key, np.zeros(tc.shape)
    seg = np.minimum(key, times.shape[0] - 2)
    # Division rather than a precomputed reciprocal so that u is exactly 1 on the last key.
    u = (tc - times[seg]) / (times[seg + 1] - times[seg])
    return key, seg, u


class Sampler:
    """Evaluate one :class:`~animkit.anim.track.Track` at many times at once.

    Parameters
    ----------
    track : Track
        Keys as glTF stores them.  STEP and LINEAR rotation keys are normalized once here (glTF
        allows slightly non-unit quaternion keys, e.g. normalized integer components).

    Notes
    -----
    Construction precomputes per-segment data; :meth:`sample` then costs one ``searchsorted``
    and one gather-and-blend over all requested times.  Rotation kernels of LINEAR tracks are
    built on first use of each method and kept.
    """

    def __init__(self, track: Track):
        if track.interpolation not in INTERPOLATIONS:
            raise ValueError(
                f"interpolation must be one of {INTERPOLATIONS}, got {track.interpolation!r}"
            )
        self.track = track
        self.times = np.asarray(track.times, dtype=np.float64)
        values = np.asarray(track.values, dtype=np.float64)
        self.is_rotation = track.path == "rotation"
        self.interpolation = track.interpolation
        dt = np.diff(self.times)
        if self.interpolation == "CUBICSPLINE":
            # Appendix C blends the stored values and tangents as they are and normalizes after.
            self._v = values[:, 1]
            self._m0 = values[:-1, 2] * dt[:, None]  # out-tangent of key k, times td
            self._m1 = values[1:, 0] * dt[:, None]  # in-tangent of key k+1, times td
            values = values[:, 1]
        if self.is_rotation:
            values = values / np.linalg.norm(values, axis=-1, keepdims=True)
        #: Key values, ``(K, C)``; unit quaternions for rotation tracks.
        self.keys = values
        self._rotation_kernels: dict[str, object] = {}

    @property
    def n_components(self) -> int:
        return self.keys.shape[-1]

    def _rotation_kernel(self, method: str):
        kernel = self._rotation_kernels.get(method)
        if kernel is None:
            kernel = make_kernel(method, self.times, self.keys)
            self._rotation_kernels[method] = kernel
        return kernel

    def sample(self, t, method: str = "slerp") -> np.ndarray:
        """Values of the track at times ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Times in seconds, clamped to the track's key range.
        method : str
            Rotation method of LINEAR rotation tracks (see :mod:`animkit.anim.rotation`);
            ignored by every other track.

        Returns
        -------
        ndarray, shape (..., C)
            ``C`` = 3 (translation, scale), 4 (rotation quaternion x, y, z, w, unit length) or
            the number of morph targets (weights).
        """
        check_method(method)
        key, seg, u = locate(self.times, t)
        if self.keys.shape[0] == 1 or self.interpolation == "STEP":
            return self.keys[key]
        if self.interpolation == "LINEAR":
            if self.is_rotation:
                return self._rotation_kernel(method)(seg, u)
            v0 = self.keys[seg]
            return v0 + u[..., None] * (self.keys[seg + 1] - v0)
        return self._hermite(seg, u)

    def _hermite(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        u2 = u * u
        u3 = u2 * u
        h00 = (2.0 * u3 - 3.0 * u2 + 1.0)[..., None]
        h10 = (u3 - 2.0 * u2 + u)[..., None]
        h01 = (-2.0 * u3 + 3.0 * u2)[..., None]
        h11 = (u3 - u2)[..., None]
        p = h00 * self._v[seg] + h10 * self._m0[seg] + h01 * self._v[seg + 1] + h11 * self._m1[seg]
        if self.is_rotation:
            p = p / np.linalg.norm(p, axis=-1, keepdims=True)
        return p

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
from ..errors import AnimationError
from .rotation import check_method, make_kernel
from .track import Track

__all__ = ["Sampler", "build_samplers", "check_interpolation", "locate", "seconds", "seconds_array"]


def check_interpolation(track: Track) -> None:
    """:class:`~animkit.errors.AnimationError` unless ``track.interpolation`` is a glTF one
    (``"STEP"``, ``"LINEAR"``, ``"CUBICSPLINE"``)."""
    if track.interpolation not in INTERPOLATIONS:
        raise AnimationError(
            f"interpolation must be one of {INTERPOLATIONS}, got {track.interpolation!r}"
        )


def locate(times: np.ndarray, t) -> tuple[np.ndarray, np.ndarray]:
    """Find the key segment of every requested time with one ``searchsorted``.

    Parameters
    ----------
    times : ndarray, shape (K,)
        Strictly increasing key times in seconds, ``K >= 1``.
    t : array_like, shape (...)
        Requested times in seconds; clamped to ``[times[0], times[-1]]``.

    Returns
    -------
    seg : ndarray of intp, shape (...)
        Segment index in ``[0, K - 2]`` (``0`` when ``K == 1``): the clamped time lies in
        ``[times[seg], times[seg + 1]]``, and a time exactly on an interior key starts the
        segment after it.
    u : ndarray of float64, shape (...)
        Normalized position in that segment, in ``[0, 1]``: exactly 0 on ``times[seg]`` and
        exactly 1 on the last key (0 everywhere when ``K == 1``).
    """
    times = np.asarray(times, dtype=np.float64)
    tc = np.clip(np.asarray(t, dtype=np.float64), times[0], times[-1])
    if times.shape[0] == 1:
        return np.zeros(tc.shape, dtype=np.intp), np.zeros(tc.shape)
    # Searching the interior keys only gives the segment directly, already clamped to [0, K-2].
    seg = np.searchsorted(times[1:-1], tc, side="right")
    t0 = times.take(seg)
    # Division rather than a precomputed reciprocal so that u is exactly 1 on the last key.
    return seg, (tc - t0) / (times.take(seg + 1) - t0)


def seconds(t) -> float:
    """``t`` as float seconds; :class:`~animkit.errors.AnimationError` for NaN or a non-number."""
    try:
        value = float(t)
    except (TypeError, ValueError):
        raise AnimationError(f"time must be a number of seconds, got {t!r}") from None
    if value != value:
        raise AnimationError("time is NaN; expected a number of seconds")
    return value


def seconds_array(times) -> np.ndarray:
    """``times`` as a float64 array of seconds; :class:`~animkit.errors.AnimationError` for NaN
    or non-numbers."""
    try:
        times = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError):
        raise AnimationError(f"times must be numbers of seconds, got {times!r}") from None
    if np.isnan(times).any():
        raise AnimationError(f"times contain NaN at index {np.flatnonzero(np.isnan(times))[0]}; "
                             "expected numbers of seconds")
    return times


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
        check_interpolation(track)
        self.track = track
        self.times = times = np.asarray(track.times, dtype=np.float64)
        values = np.asarray(track.values, dtype=np.float64)
        self.is_rotation = track.path == "rotation"
        self.interpolation = track.interpolation
        # a[1:] - a[:-1] is what np.diff computes, without its Python-level overhead
        if self.interpolation == "CUBICSPLINE":
            # Appendix C blends the stored values and tangents as they are and normalizes after;
            # per segment: v_k, td·b_k (out-tangent), v_{k+1}, td·a_{k+1} (in-tangent).
            dt = (times[1:] - times[:-1])[:, None]
            v = values[:, 1]
            self._segments = np.concatenate(
                [v[:-1], values[:-1, 2] * dt, v[1:], values[1:, 0] * dt], axis=1
            )
            values = v
        if self.is_rotation:
            # np.linalg.norm(values, axis=-1, keepdims=True), spelled out (same operations)
            values = values / np.sqrt(np.add.reduce(values * values, axis=-1, keepdims=True))
        #: Key values, ``(K, C)``; unit quaternions for STEP and LINEAR rotation tracks.
        self.keys = values
        if self.interpolation == "LINEAR" and not self.is_rotation:
            # One gather per sample: start value and difference side by side.
            self._segments = np.concatenate([values[:-1], values[1:] - values[:-1]], axis=1)
        self._rotation_kernels: dict[tuple[str, str], object] = {}

    @classmethod
    def _prepared(cls, track: Track, times: np.ndarray, keys: np.ndarray, segments) -> "Sampler":
        """A Sampler whose per-key tables :func:`build_samplers` computed (what ``__init__`` would)."""
        self = cls.__new__(cls)
        self.track = track
        self.times = times
        self.is_rotation = track.path == "rotation"
        self.interpolation = track.interpolation
        self.keys = keys
        if segments is not None:
            self._segments = segments
        self._rotation_kernels = {}
        return self

    @property
    def n_components(self) -> int:
        return self.keys.shape[-1]

    def _rotation_kernel(self, method: str, euler_seq: str):
        key = (method, euler_seq if method == "euler" else "")
        kernel = self._rotation_kernels.get(key)
        if kernel is None:
            kernel = make_kernel(method, self.times, self.keys, euler_seq=euler_seq)
            self._rotation_kernels[key] = kernel
        return kernel

    def sample(self, t, method: str = "slerp", *, euler_seq: str = "XYZ") -> np.ndarray:
        """Values of the track at times ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Times in seconds, clamped to the track's key range.
        method : str
            Rotation method of LINEAR rotation tracks (see :mod:`animkit.anim.rotation`);
            ignored by every other track.
        euler_seq : str
            Euler sequence of the ``"euler"`` method (scipy notation, default intrinsic ``'XYZ'``).

        Returns
        -------
        ndarray, shape (..., C)
            ``C`` = 3 (translation, scale), 4 (rotation quaternion x, y, z, w, unit length) or
            the number of morph targets (weights).
        """
        check_method(method)
        t = seconds_array(t)
        seg, u = locate(self.times, t)
        return self.evaluate(t, seg, u, method, euler_seq=euler_seq)

    def evaluate(self, t: np.ndarray, seg: np.ndarray, u: np.ndarray, method: str = "slerp", *,
                 euler_seq: str = "XYZ") -> np.ndarray:
        """:meth:`sample` with the segment search already done: ``seg, u = locate(times, t)``.

        Lets tracks that share key times (one glTF input accessor) share one search.
        """
        if self.keys.shape[0] == 1:
            return self.keys.take(np.zeros(t.shape, dtype=np.intp), axis=0)
        if self.interpolation == "STEP":
            tc = np.clip(t, self.times[0], self.times[-1])
            return self.keys.take(np.searchsorted(self.times, tc, side="right") - 1, axis=0)
        if self.is_rotation and self.interpolation == "LINEAR":
            return self._rotation_kernel(method, euler_seq)(seg, u)
        c = self.keys.shape[-1]
        row = self._segments.take(seg, axis=0)
        u = u[..., None]
        if self.interpolation == "LINEAR":
            return row[..., :c] + u * row[..., c:]
        u2 = u * u
        u3 = u2 * u
        p = ((2.0 * u3 - 3.0 * u2 + 1.0) * row[..., :c] + (u3 - 2.0 * u2 + u) * row[..., c:2 * c]
             + (3.0 * u2 - 2.0 * u3) * row[..., 2 * c:3 * c] + (u3 - u2) * row[..., 3 * c:])
        if self.is_rotation:
            p = p / np.linalg.norm(p, axis=-1, keepdims=True)
        return p


def build_samplers(tracks) -> list:
    """``[Sampler(track) for track in tracks]``, with the per-key set-up batched.

    STEP and LINEAR tracks of the same path kind and component count are set up together: one
    concatenation, one rotation normalization or one difference over all their keys, then a
    view per track.  Each row is computed by exactly the operations :class:`Sampler` applies
    to one track, so the tables are identical; CUBICSPLINE tracks and anything unusual
    (non-float64 or oddly shaped arrays) go through :class:`Sampler` itself.

    Parameters
    ----------
    tracks : sequence of Track

    Returns
    -------
    list of Sampler
    """
    out: list = [None] * len(tracks)
    groups: dict[tuple, list] = {}
    for i, track in enumerate(tracks):
        values, times = track.values, track.times
        interpolation = track.interpolation
        if (interpolation == "CUBICSPLINE" or interpolation not in INTERPOLATIONS
                or type(values) is not np.ndarray or values.dtype != np.float64 or values.ndim != 2
                or not values.flags.c_contiguous or values.shape[0] == 0
                or type(times) is not np.ndarray or times.dtype != np.float64):
            out[i] = Sampler(track)
            continue
        if track.path == "rotation":
            groups.setdefault(("rotation", values.shape[1]), []).append(i)
        elif interpolation == "LINEAR":
            groups.setdefault(("linear", values.shape[1]), []).append(i)
        else:  # STEP, not a rotation: nothing to precompute
            out[i] = Sampler._prepared(track, times, values, None)
    for (kind, _), members in groups.items():
        if len(members) == 1:
            out[members[0]] = Sampler(tracks[members[0]])
            continue
        arrays = [tracks[i].values for i in members]
        starts = [0]
        for a in arrays:
            starts.append(starts[-1] + a.shape[0])
        v = np.concatenate(arrays)
        if kind == "rotation":
            keys = v / np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))
            for i, a, b in zip(members, starts, starts[1:]):
                out[i] = Sampler._prepared(tracks[i], tracks[i].times, keys[a:b], None)
        else:
            # rows that straddle two tracks are never part of any track's view
            segments = np.concatenate([v[:-1], v[1:] - v[:-1]], axis=1)
            for i, a, b in zip(members, starts, starts[1:]):
                out[i] = Sampler._prepared(tracks[i], tracks[i].times, tracks[i].values,
                                           segments[a:b - 1])
    return out

"""Compiled keyframe primitives: segment search and per-segment slerp, one sample at a time.

The batched samplers (:mod:`animkit.anim.sampler`, :func:`animkit.spatial.quat.slerp`) pay a
NumPy call per stage over whole arrays; these numba helpers do the same stages for one sample
inside a compiled loop, so that a single pose or a randomly ordered stream of samples costs
arithmetic rather than call overhead or cache misses.  They follow the batched definitions
exactly:

* segment search (:func:`find_segment`) is :func:`animkit.anim.sampler.locate`: the clamped
  time lies in ``[times[seg], times[seg + 1]]``, a time exactly on an interior key starts the
  segment after it, and ``u = (t - times[seg]) / (times[seg + 1] - times[seg])`` (a division,
  so ``u`` is exactly 1 on the last key);
* the STEP key (:func:`step_key`) is ``searchsorted(times, t, side="right") - 1``;
* segment slerp (:func:`slerp_weights`) uses the tables of :func:`animkit.spatial.quat.slerp_segments`
  (the half angle ``θ/2`` and ``2 / sin θ`` per segment) with the batched kernel's tangent
  half-angle form ``sin x = 2τ / (1 + τ²)``, ``τ = tan(x / 2)``.

:func:`segment_slerp_kernel` is the slerp of the clips' batched samplers
(:mod:`animkit.anim.rotation`) and :func:`sample_slerp_kernel` fuses search and slerp for
:func:`animkit.spatial.quat.sample_slerp`: a bucket table over the key range finds each sample's
segment in O(1) whatever the sample order.

numba's on-disk cache checks only the file of the compiled function: after editing a helper
here, clear the caches of the kernels that call it (``animkit/anim/__pycache__/tables.*.nb*``).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import helper, kernel

__all__ = ["find_segment", "step_key", "slerp_weights", "segment_slerp_kernel", "bucket_table",
           "sample_slerp_kernel"]

# Buckets per key of the search table of sample_slerp_kernel: with roughly even key times most
# samples land in a bucket that holds no key, so the table gives the segment directly.
_BUCKETS_PER_KEY = 2


@helper
def count_at_or_before(times, start, count, x):
    """How many of ``times[start:start + count]`` (ascending) are ``<= x`` (binary search)."""
    lo = 0
    hi = count
    while lo < hi:
        mid = (lo + hi) >> 1
        if times[start + mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@helper
def find_segment(times, start, n_keys, x):
    """Segment and position of time ``x`` in the keys ``times[start:start + n_keys]``.

    Returns ``(seg, u)`` as :func:`animkit.anim.sampler.locate` does: ``x`` clamped to the key
    range, ``seg`` in ``[0, n_keys - 2]`` counted from ``start``, ``u`` in [0, 1]; ``(0, 0.0)``
    for a single key.
    """
    last = start + n_keys - 1
    if n_keys == 1:
        return 0, 0.0
    x = min(max(x, times[start]), times[last])
    # Counting the interior keys at or before x gives the segment, already in [0, n_keys - 2].
    seg = count_at_or_before(times, start + 1, n_keys - 2, x)
    t0 = times[start + seg]
    return seg, (x - t0) / (times[start + seg + 1] - t0)


@helper
def step_key(times, start, n_keys, x):
    """Index (from ``start``) of the STEP key shown at time ``x``: the last key at or before it."""
    x = min(max(x, times[start]), times[start + n_keys - 1])
    return count_at_or_before(times, start, n_keys, x) - 1


@helper
def slerp_weights(half, two_over_sin, u):
    """Weights ``(sin((1-u)θ) / sin θ, sin(uθ) / sin θ)`` of a segment's two (aligned) ends."""
    tau0 = math.tan((1.0 - u) * half)
    tau1 = math.tan(u * half)
    return (tau0 / (tau0 * tau0 + 1.0) * two_over_sin,
            tau1 / (tau1 * tau1 + 1.0) * two_over_sin)


@kernel
def segment_slerp_kernel(q0, q1, angle, seg, u, out):
    """Slerp of segment ``seg[i]`` at ``u[i]`` for every ``i``: ``out[i] = a q0[seg] + b q1[seg]``.

    Parameters
    ----------
    q0, q1, angle : ndarray, shapes (S, 4), (S, 4), (S, 2)
        Per-segment tables of :func:`animkit.spatial.quat.slerp_segments`.
    seg : ndarray of intp, shape (N,)
    u : ndarray, shape (N,)
        Segment indices in ``[0, S)`` and positions in them.
    out : ndarray, shape (N, 4)
    """
    for i in range(seg.shape[0]):
        k = seg[i]
        a, b = slerp_weights(angle[k, 0], angle[k, 1], u[i])
        for c in range(4):
            out[i, c] = q0[k, c] * a + q1[k, c] * b


@helper
def bucket_table(times):
    """First segment of each of ``_BUCKETS_PER_KEY · K`` equal buckets over the key range.

    Returns ``(first, scale)``: a time ``x`` falls in bucket ``int((x - times[0]) * scale)``,
    whose start lies in segment ``first[bucket]``.
    """
    n = times.shape[0]
    n_buckets = _BUCKETS_PER_KEY * n
    span = times[n - 1] - times[0]
    scale = n_buckets / span if span > 0.0 else 0.0
    first = np.empty(n_buckets + 1, np.int64)
    seg = 0
    for b in range(n_buckets + 1):
        edge = times[0] + b * (span / n_buckets)
        while seg < n - 2 and times[seg + 1] <= edge:
            seg += 1
        first[b] = seg
    return first, scale


@kernel
def sample_slerp_kernel(times, q0, q1, angle, t, out):
    """Piecewise slerp at every time of ``t``: search, gather and slerp in one pass.

    Parameters
    ----------
    times : ndarray, shape (K,), K >= 2
        Strictly increasing key times.
    q0, q1, angle : ndarray, shapes (K - 1, 4), (K - 1, 4), (K - 1, 2)
        Per-segment tables of :func:`animkit.spatial.quat.slerp_segments`.
    t : ndarray, shape (N,)
        Sample times, any order; clamped to the key range.  NaN gives a NaN quaternion.
    out : ndarray, shape (N, 4)
        Written with the unit quaternions.
    """
    first, scale = bucket_table(times)
    n = times.shape[0]
    lo = times[0]
    hi = times[n - 1]
    last_bucket = first.shape[0] - 1
    for i in range(t.shape[0]):
        x = t[i]
        if x != x:
            for c in range(4):
                out[i, c] = np.nan
            continue
        # Stage 1: search (what find_segment gives), via the bucket of the clamped time.  The
        # bucket edges are rounded, so walk to the exact segment (rarely more than one step).
        x = min(max(x, lo), hi)
        seg = first[min(int((x - lo) * scale), last_bucket)]
        while seg > 0 and times[seg] > x:
            seg -= 1
        while seg < n - 2 and times[seg + 1] <= x:
            seg += 1
        u = (x - times[seg]) / (times[seg + 1] - times[seg])
        # Stage 2: gather the segment's tables and slerp.
        a, b = slerp_weights(angle[seg, 0], angle[seg, 1], u)
        for c in range(4):
            out[i, c] = a * q0[seg, c] + b * q1[seg, c]

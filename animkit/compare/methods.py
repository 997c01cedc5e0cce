"""Rotation-method metrics: how the five interpolation methods differ on a clip's channels.

For every LINEAR rotation track of a clip (the only tracks whose curve ``method`` changes) and
every method, :func:`rotation_methods` samples each key segment at ``S + 1`` evenly spaced
positions ``u_j = j / S`` with the method's kernel (:func:`animkit.anim.rotation.make_kernel`)
and measures:

angular velocity (rad/s)
    ``|ω| = angle(q_j, q_{j+1}) / (Δt / S)`` on every sub-interval, placed at its midpoint
    time: the mean rotation speed over ``Δt / S`` seconds.  Slerp's is constant per segment.
velocity jump at interior keys (rad/s)
    ``|ω⁺ - ω⁻|`` of the one-sided world-frame angular velocity vectors leaving the key and
    arriving at it, each a Richardson-extrapolated difference quotient
    ``2 ω(ε) - ω(2ε)`` of ``ω(h) = 2 log(q(u ± h) q(u)*) / (h Δt)`` (``ε = 1e-6``): zero where
    the curve is C1 at the key.
deviation from slerp (degrees)
    ``angle(q_method(u_j), q_slerp(u_j))``, max and mean over all sample points.
arc length (rad)
    Sum of the sub-interval rotation angles: the length of the path on the rotation sphere
    (angles of rotation, i.e. twice the arc on S³), against the geodesic length, the sum of
    ``angle(q_k, q_{k+1})`` over the key segments, which slerp attains.
norm error before renormalization
    ``max | |q_raw| - 1 |`` where ``q_raw`` is the kernel's value before any explicit
    normalization: nlerp's ``q_k + u (q_{k+1} - q_k)``, the others' output as computed.
cost (ns/sample)
    Best of a few timed ``Sampler.sample(times, method)`` calls over the dense sample times,
    measured when the table is built (so it includes the segment search, as in clip sampling).

>>> from animkit import load                                   # doctest: +SKIP
>>> table = rotation_methods(load("clips/tumbling_die.glb").clips[0])  # doctest: +SKIP
>>> table.rows()[0]["max_deviation_deg"]                       # doctest: +SKIP
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..anim.rotation import check_method, make_kernel, Nlerp
from ..anim.sampler import Sampler
from ..conventions import ROTATION_METHODS
from ..spatial import quat

__all__ = ["MethodMetrics", "ChannelMetrics", "RotationMethodsTable", "rotation_methods",
           "rotation_channels", "angular_velocity_vector"]

# The w >= 0 hemisphere is the identity's: relative rotations there have angles in [0, pi].
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])

# Step in the segment parameter of the one-sided velocity estimates at keys: the extrapolated
# estimate's truncation error is O(ε²) and its rounding error ~1e-16 / ε, both far below any
# jump worth reporting.
_EPS_U = 1e-6
# Timed repetitions of the sampling call; the minimum is the least noisy estimate.
_TIMING_REPEATS = 5
# Minimum number of samples in a timed call, so that per-call overhead does not dominate.
_TIMING_SAMPLES = 4096


def angular_velocity_vector(q0, q1, dt):
    """World-frame angular velocity that turns ``q0`` into ``q1`` in ``dt`` seconds.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        Unit quaternions (x, y, z, w); ``q1`` and ``-q1`` give the same result.
    dt : array_like, shape (...)
        Seconds, > 0.

    Returns
    -------
    ndarray, shape (..., 3)
        ``2 log(q1 q0*) / dt`` with the relative rotation taken on the ``w >= 0`` hemisphere
        (its angle in [0, π]): axis times rad/s, the axis in world (parent) coordinates.
    """
    rel = quat.align(quat.mul(q1, quat.conj(q0)), _IDENTITY)
    return 2.0 * quat.log(rel) / np.asarray(dt, dtype=np.float64)[..., None]


@dataclass
class MethodMetrics:
    """One method on one rotation channel (units in the field names or below).

    Attributes
    ----------
    method : str
    velocity : ndarray, shape (M,)
        Angular speed (rad/s) per sub-interval, at :attr:`ChannelMetrics.velocity_times`.
    deviation_deg : ndarray, shape (P,)
        Angle from slerp (degrees) at :attr:`ChannelMetrics.sample_times`.
    velocity_jumps : ndarray, shape (K - 2,)
        ``|ω⁺ - ω⁻|`` (rad/s) at each interior key.
    max_velocity_jump : float
        rad/s (0 without interior keys).
    max_velocity_spread : float
        Largest relative spread ``(max - min) / mean`` of the speed within one segment
        (segments that do not move are skipped); 0 means constant speed per segment.
    max_deviation_deg, mean_deviation_deg : float
    arc_length : float
        Radians of rotation travelled along the sampled path.
    arc_ratio : float
        ``arc_length / geodesic_length`` (1 for a geodesic path; NaN for a channel that does
        not move).
    max_norm_error : float
        ``max | |q_raw| - 1 |`` before renormalization (dimensionless).
    ns_per_sample : float
        Nanoseconds per sampled quaternion, measured on this machine (NaN if not timed).
    """

    method: str
    velocity: np.ndarray
    deviation_deg: np.ndarray
    velocity_jumps: np.ndarray
    max_velocity_jump: float
    max_velocity_spread: float
    max_deviation_deg: float
    mean_deviation_deg: float
    arc_length: float
    arc_ratio: float
    max_norm_error: float
    ns_per_sample: float

    def summary(self) -> dict:
        """The scalar metrics as a JSON-ready dict (no series)."""
        return {
            "method": self.method,
            "max_velocity_jump": self.max_velocity_jump,
            "max_velocity_spread": self.max_velocity_spread,
            "max_deviation_deg": self.max_deviation_deg,
            "mean_deviation_deg": self.mean_deviation_deg,
            "arc_length": self.arc_length,
            "arc_ratio": self.arc_ratio,
            "max_norm_error": self.max_norm_error,
            "ns_per_sample": self.ns_per_sample,
        }

    def to_dict(self, series: bool = True) -> dict:
        """Metrics as plain Python floats and lists (JSON-ready: NaN is None).

        ``series=False`` leaves out the per-sample ``velocity`` and ``deviation_deg`` lists.
        """
        out = {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in self.summary().items()}
        out["velocity_jumps"] = self.velocity_jumps.tolist()
        if series:
            out["velocity"] = self.velocity.tolist()
            out["deviation_deg"] = self.deviation_deg.tolist()
        return out


@dataclass
class ChannelMetrics:
    """One LINEAR rotation track and its metrics per method.

    Attributes
    ----------
    node : int
        glTF node index.
    node_name : str
    pointer : str
        JSON pointer of the glTF channel.
    key_times : ndarray, shape (K,)
        Seconds.
    geodesic_length : float
        Radians: sum of the shortest-arc rotation angles between consecutive keys.
    sample_times : ndarray, shape (P,)
        Seconds, ``P = (K - 1)(S + 1)``: each segment's ``S + 1`` sample points (interior key
        times appear twice, once per segment).
    velocity_times : ndarray, shape (M,)
        Midpoints of the sub-intervals, ``M = (K - 1) S``.
    methods : dict[str, MethodMetrics]
    """

    node: int
    node_name: str
    pointer: str
    key_times: np.ndarray
    geodesic_length: float
    sample_times: np.ndarray
    velocity_times: np.ndarray
    methods: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``name (node i)``, for tables and plot titles."""
        return f"{self.node_name} (node {self.node})" if self.node_name else f"node {self.node}"

    def to_dict(self, series: bool = True) -> dict:
        """JSON-ready dict; ``series=False`` leaves out the per-sample lists."""
        out = {
            "node": self.node,
            "node_name": self.node_name,
            "pointer": self.pointer,
            "key_times": self.key_times.tolist(),
            "geodesic_length": self.geodesic_length,
            "methods": {name: m.to_dict(series) for name, m in self.methods.items()},
        }
        if series:
            out["sample_times"] = self.sample_times.tolist()
            out["velocity_times"] = self.velocity_times.tolist()
        return out


@dataclass
class RotationMethodsTable:
    """What :func:`rotation_methods` returns: every LINEAR rotation channel of a clip, per method.

    Attributes
    ----------
    clip : str
        Clip name.
    methods : tuple of str
    samples_per_segment : int
    channels : list of ChannelMetrics
    """

    clip: str
    methods: tuple
    samples_per_segment: int
    channels: list

    def rows(self) -> list[dict]:
        """The flat table: one dict per (channel, method) with the scalar metrics."""
        return [
            {"node": ch.node, "node_name": ch.node_name, "geodesic_length": ch.geodesic_length,
             **m.summary()}
            for ch in self.channels for m in ch.methods.values()
        ]

    def to_dict(self, series: bool = True) -> dict:
        """Everything as plain dicts, lists and floats (JSON-ready, no pandas needed).

        ``series=False`` keeps the scalar metrics and per-key velocity jumps and leaves out the
        per-sample velocity and deviation curves (what ``metrics.json`` holds).
        """
        return {
            "clip": self.clip,
            "methods": list(self.methods),
            "samples_per_segment": self.samples_per_segment,
            "channels": [ch.to_dict(series) for ch in self.channels],
        }


def rotation_channels(clip, nodes=None) -> list:
    """The tracks whose curve depends on the rotation method: LINEAR rotations with >= 2 keys.

    Parameters
    ----------
    clip : Clip
    nodes : iterable of int, optional
        Keep only tracks targeting these glTF node indices.

    Returns
    -------
    list of Track
        In the clip's order.
    """
    keep = None if nodes is None else {int(n) for n in nodes}
    return [t for t in clip.tracks
            if t.path == "rotation" and t.interpolation == "LINEAR" and len(t.times) >= 2
            and (keep is None or t.node in keep)]


def _one_sided(q0, q1, q2, h):
    """Angular velocity at ``q0`` towards ``q1 = q(h)``, ``q2 = q(2h)`` (Richardson: O(h²))."""
    return 2.0 * angular_velocity_vector(q0, q1, h) - angular_velocity_vector(q0, q2, 2.0 * h)


def _raw(kernel, seg, u):
    """Kernel value before explicit normalization (only nlerp normalizes explicitly)."""
    if isinstance(kernel, Nlerp):
        return kernel.q0[seg] + u[..., None] * kernel.dq[seg]
    return kernel(seg, u)


def _ns_per_sample(sampler: Sampler, times: np.ndarray, method: str) -> float:
    reps = max(1, -(-_TIMING_SAMPLES // times.size))
    t = np.tile(times, reps)
    sampler.sample(t[:8], method)  # builds the method's kernel outside the timed calls
    best = np.inf
    for _ in range(_TIMING_REPEATS):
        start = time.perf_counter_ns()
        sampler.sample(t, method)
        best = min(best, time.perf_counter_ns() - start)
    return float(best / t.size)


def _channel(track, methods, s: int, name: str, timing: bool) -> ChannelMetrics:
    times = np.asarray(track.times, dtype=np.float64)
    sampler = Sampler(track)
    keys = sampler.keys
    n_seg = times.size - 1
    dt = np.diff(times)
    u = np.arange(s + 1) / s
    seg = np.repeat(np.arange(n_seg), s + 1).reshape(n_seg, s + 1)
    uu = np.broadcast_to(u, seg.shape)
    sample_times = times[:-1, None] + dt[:, None] * u
    velocity_times = times[:-1, None] + dt[:, None] * (u[:-1] + u[1:]) / 2.0
    sub_dt = np.broadcast_to((dt / s)[:, None], (n_seg, s))
    geodesic = float(np.sum(quat.angle(keys[:-1], keys[1:])))

    # One-sided velocity probes at every interior key: leaving it (segment k at u = 0, ε, 2ε)
    # and arriving at it (segment k - 1 at u = 1, 1 - ε, 1 - 2ε).
    inner = np.arange(1, n_seg)
    probe_seg = np.concatenate([np.tile(inner, 3), np.tile(inner - 1, 3)])
    probe_u = np.repeat([0.0, _EPS_U, 2.0 * _EPS_U, 1.0, 1.0 - _EPS_U, 1.0 - 2.0 * _EPS_U], inner.size)

    ch = ChannelMetrics(track.node, name, track.pointer, times, geodesic,
                        sample_times.reshape(-1), velocity_times.reshape(-1))
    slerp_q = make_kernel("slerp", times, keys)(seg, uu)
    for method in methods:
        kernel = make_kernel(method, times, keys)
        raw = _raw(kernel, seg, uu)
        q = raw / np.linalg.norm(raw, axis=-1, keepdims=True)
        sub_angle = quat.angle(q[:, :-1], q[:, 1:])
        speed = sub_angle / sub_dt
        mean = speed.mean(axis=1)
        moving = mean > 0
        spread = (speed.max(axis=1) - speed.min(axis=1))[moving] / mean[moving]
        deviation = np.degrees(quat.angle(q, slerp_q))
        if inner.size:
            p = kernel(probe_seg, probe_u).reshape(6, inner.size, 4)
            w_out = _one_sided(p[0], p[1], p[2], _EPS_U * dt[inner])
            w_in = -_one_sided(p[3], p[4], p[5], _EPS_U * dt[inner - 1])
            jumps = np.linalg.norm(w_out - w_in, axis=-1)
        else:
            jumps = np.zeros(0)
        arc = float(sub_angle.sum())
        ch.methods[method] = MethodMetrics(
            method=method,
            velocity=speed.reshape(-1),
            deviation_deg=deviation.reshape(-1),
            velocity_jumps=jumps,
            max_velocity_jump=float(jumps.max()) if jumps.size else 0.0,
            max_velocity_spread=float(spread.max()) if spread.size else 0.0,
            max_deviation_deg=float(deviation.max()),
            mean_deviation_deg=float(deviation.mean()),
            arc_length=arc,
            arc_ratio=arc / geodesic if geodesic > 0 else float("nan"),
            max_norm_error=float(np.max(np.abs(np.linalg.norm(raw, axis=-1) - 1.0))),
            ns_per_sample=_ns_per_sample(sampler, sample_times.reshape(-1), method) if timing
            else float("nan"),
        )
    return ch


def rotation_methods(clip, methods=ROTATION_METHODS, samples_per_segment: int = 32, *, nodes=None,
                     names=None, timing: bool = True) -> RotationMethodsTable:
    """Compare rotation interpolation methods on every LINEAR rotation channel of a clip.

    Parameters
    ----------
    clip : Clip
        E.g. ``animkit.load(path).clips[0]``.
    methods : sequence of str
        Any of ``"slerp"``, ``"nlerp"``, ``"matrix-slerp"``, ``"euler"``, ``"squad"``.  Slerp is
        the reference of the deviation metric whether or not it is listed.
    samples_per_segment : int
        ``S >= 1`` sub-intervals per key segment.
    nodes : iterable of int, optional
        Restrict to channels of these glTF node indices.
    names : sequence of str, optional
        Node names indexed by node (``asset.scene.names``), for labels.
    timing : bool
        Measure ``ns_per_sample`` (NaN when False, e.g. for reproducible comparisons).

    Returns
    -------
    RotationMethodsTable
        ``.channels[i].methods[name]`` holds the metrics (module docstring for definitions and
        units); ``.rows()`` the flat table; ``.to_dict()`` JSON-ready data.
    """
    methods = tuple(methods)
    if not methods:
        raise ValueError("methods must name at least one rotation method")
    for method in methods:
        check_method(method)
    s = int(samples_per_segment)
    if s < 1:
        raise ValueError(f"samples_per_segment must be >= 1, got {samples_per_segment!r}")
    channels = []
    for track in rotation_channels(clip, nodes):
        name = names[track.node] if names is not None and track.node < len(names) else ""
        channels.append(_channel(track, methods, s, name or "", timing))
    return RotationMethodsTable(clip.name, methods, s, channels)

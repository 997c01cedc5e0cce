"""The player: wall-clock time to clip time, several weighted actions, crossfades, additive clips.

In the spirit of three.js's ``AnimationMixer`` / ``AnimationAction``: a :class:`Player` owns a
rest pose and a list of :class:`Action` objects, each playing one :class:`Clip` with its own loop
mode, speed, time origin, weight and fade envelope.  :meth:`Player.pose` maps a wall time (or an
array of them) to one blended pose.

Blending rule (per node, per channel):

* Normal actions are averaged with their effective weights ``w_a``.  When ``Σ w_a < 1`` the rest
  pose fills the remainder with weight ``1 - Σ w_a`` (so a half-faded-in clip is half-way
  between rest and the clip, as in three.js); when ``Σ w_a > 1`` the weights are normalized.
  Translation, scale and morph weights are weighted sums.  Rotations are a normalized weighted
  sum of quaternions after putting each on the hemisphere of the most heavily weighted one
  (``q`` and ``-q`` are the same rotation but do not average to it).  This is the usual
  real-time blend: exact for two rotations at the halfway weight, and close to successive slerp
  otherwise.
* Additive actions are then applied in order, relative to their clip's first frame (``ref``):
  ``t += w (t_a - t_ref)``, ``s += w (s_a - s_ref)``, ``weights += w (w_a - w_ref)`` and
  ``q = q · slerp(1, q_ref⁻¹ q_a, w)`` (local-space delta applied after the base rotation, as
  three.js does).

:class:`Crowd` is the other end: many independent instances (each its own clip, time and
speed), no blending, all posed in one call per frame through the clips' compiled tables.
"""

from __future__ import annotations

import numpy as np

from ..errors import AnimationError
from ..spatial import quat
from .clip import Clip
from .pose import Pose
from .rotation import check_method
from .sampler import seconds

__all__ = ["LOOP_MODES", "wrap_time", "Action", "Player", "Crowd"]

#: Loop modes of an :class:`Action`.
LOOP_MODES = ("once", "repeat", "pingpong")


def wrap_time(local, duration: float, loop: str) -> np.ndarray:
    """Map seconds since the clip's start onto ``[0, duration]`` by a loop mode.

    Parameters
    ----------
    local : array_like, shape (...)
        Seconds of clip playback since the clip's start; negative for backwards playback
        before the origin.
    duration : float
        Clip duration in seconds (>= 0).
    loop : str
        ``"once"``: clamp to ``[0, duration]`` (hold the last frame).  ``"repeat"``: modulo
        ``duration``, so the end time itself is the start of the next loop (0).
        ``"pingpong"``: forwards then backwards with period ``2 duration``; the end time is
        ``duration`` and ``2 duration`` is back at 0.

    Returns
    -------
    ndarray, shape (...)
    """
    if loop not in LOOP_MODES:
        raise AnimationError(f"loop must be one of {LOOP_MODES}, got {loop!r}")
    local = np.asarray(local, dtype=np.float64)
    if duration <= 0.0:
        return np.zeros_like(local)
    if loop == "once":
        return np.clip(local, 0.0, duration)
    if loop == "repeat":
        return np.mod(local, duration)
    phase = np.mod(local, 2.0 * duration)
    return np.where(phase <= duration, phase, 2.0 * duration - phase)


class Action:
    """One clip being played.

    Parameters
    ----------
    clip : Clip
    loop : str
        ``"once"``, ``"repeat"`` (default) or ``"pingpong"``; see :func:`wrap_time`.
    speed : float
        Clip seconds per wall second; negative plays backwards.
    offset : float
        Clip seconds (from ``clip.start``) shown at wall time ``start``.
    start : float
        Wall time (seconds) at which playback time is ``offset``.
    weight : float
        Base weight, multiplied by the fade envelope.
    additive : bool
        Apply as a delta relative to the clip's first frame instead of blending.
    """

    def __init__(
        self,
        clip: Clip,
        *,
        loop: str = "repeat",
        speed: float = 1.0,
        offset: float = 0.0,
        start: float = 0.0,
        weight: float = 1.0,
        additive: bool = False,
    ):
        if loop not in LOOP_MODES:
            raise AnimationError(f"loop must be one of {LOOP_MODES}, got {loop!r}")
        self.clip = clip
        self.loop = loop
        self.speed = float(speed)
        self.offset = float(offset)
        self.start = float(start)
        self.weight = float(weight)
        self.additive = bool(additive)
        # Fade envelope (t0, t1, e0, e1): e0 before t0, e1 after t1, linear in between.
        self.fade = (0.0, 0.0, 1.0, 1.0)
        self.reference = clip.sample(clip.start) if additive else None

    def clip_time(self, wall) -> np.ndarray:
        """Clip time (seconds, in ``[clip.start, clip.end]``) at wall time(s) ``wall`` (...)."""
        local = self.offset + self.speed * (np.asarray(wall, dtype=np.float64) - self.start)
        return self.clip.start + wrap_time(local, self.clip.duration, self.loop)

    def envelope(self, wall) -> np.ndarray:
        """Fade envelope at wall time(s) ``wall``, shape of ``wall``."""
        t0, t1, e0, e1 = self.fade
        wall = np.asarray(wall, dtype=np.float64)
        if t1 <= t0:
            return np.where(wall < t0, e0, e1)
        return e0 + (e1 - e0) * np.clip((wall - t0) / (t1 - t0), 0.0, 1.0)

    def effective_weight(self, wall) -> np.ndarray:
        """``weight × envelope`` at wall time(s) ``wall``, shape of ``wall``."""
        return self.weight * self.envelope(wall)

    def fade_between(self, at: float, seconds: float, begin: float, end: float) -> "Action":
        """Ramp the envelope linearly from ``begin`` to ``end`` over ``[at, at + seconds]``."""
        self.fade = (float(at), float(at) + max(float(seconds), 0.0), float(begin), float(end))
        return self


class Player:
    """Blend several actions over a rest pose.

    Parameters
    ----------
    rest : Pose
        The scene's rest pose (batch shape ``()``), e.g. ``asset.scene.rest_pose()``.
    """

    def __init__(self, rest: Pose):
        self.rest = rest.copy()
        self.actions: list[Action] = []

    def play(self, clip: Clip, **options) -> Action:
        """Add an :class:`Action` for ``clip`` (keyword options as for :class:`Action`)."""
        action = Action(clip, **options)
        self.actions.append(action)
        return action

    def stop(self, action: Action) -> None:
        """Remove ``action``."""
        self.actions.remove(action)

    def crossfade(self, a: Action, b: Action, seconds: float, at: float = 0.0) -> None:
        """Fade ``a`` out and ``b`` in over ``[at, at + seconds]``.

        ``a``'s envelope goes 1 -> 0 and ``b``'s 0 -> 1 linearly, so with equal base weights
        the two weights sum to one at every moment.
        """
        a.fade_between(at, seconds, 1.0, 0.0)
        b.fade_between(at, seconds, 0.0, 1.0)

    def pose(self, wall, method: str = "slerp", *, euler_seq: str = "XYZ") -> Pose:
        """The blended pose at wall time(s) ``wall``.

        Parameters
        ----------
        wall : float or ndarray, shape (T,)
            Wall-clock seconds.
        method, euler_seq : str
            Rotation method for LINEAR rotation tracks and Euler sequence (see
            :meth:`Clip.sample`).

        Returns
        -------
        Pose
            Batch shape ``np.shape(wall)``.
        """
        check_method(method)
        wall = np.asarray(wall, dtype=np.float64)
        shape = wall.shape
        base = self.rest.broadcast_to(shape)
        normal = [a for a in self.actions if not a.additive]
        poses = [base] + [self._sample(a, wall, method, euler_seq) for a in normal]
        weights = [np.asarray(a.effective_weight(wall)) for a in normal]
        total = sum(weights, np.zeros(shape))
        weights = [np.maximum(1.0 - total, 0.0)] + weights
        out = _blend(poses, np.stack(weights))
        for action in self.actions:
            if action.additive:
                _add(out, self._sample(action, wall, method, euler_seq), action.reference,
                     action.effective_weight(wall))
        return out

    @staticmethod
    def _sample(action: Action, wall: np.ndarray, method: str, euler_seq: str) -> Pose:
        t = action.clip_time(wall)
        if t.ndim:
            return action.clip.sample_many(t, method, euler_seq=euler_seq)
        return action.clip.sample(float(t), method, euler_seq=euler_seq)


class Crowd:
    """Many instances of clips over one scene, each with its own clip, time and speed, advanced
    and posed together: a crowd of characters in one call per frame.

    Parameters
    ----------
    clips : Clip or sequence of Clip
        Clips of one scene (they share its rest pose).
    n : int
        Number of instances.
    clip : array_like of int, shape (n,), optional
        Index into ``clips`` of each instance's clip (default: all play the first).
    time : array_like, shape (n,), optional
        Each instance's playback time in clip seconds since its clip's start (default 0).
    speed : array_like, shape (n,), optional
        Clip seconds per wall second of each instance (default 1; negative plays backwards).
    loop : str
        Loop mode of every instance (see :func:`wrap_time`), default ``"repeat"``.

    Notes
    -----
    :meth:`tick` samples all instances of a clip with one call of the clip's compiled tables
    (:meth:`Clip.sample_each`; slerp rotations, as :meth:`Clip.sample`), so the cost per
    instance is arithmetic; ``scene.world_matrices(pose)`` and :func:`~animkit.anim.skinning.
    joint_matrices` then take the batched pose in one compiled pass each.  With several clips,
    a KHR_animation_pointer property is NaN (False) for the instances whose clip does not
    animate it.
    """

    def __init__(self, clips, n: int, *, clip=None, time=None, speed=None, loop: str = "repeat"):
        self.clips = [clips] if isinstance(clips, Clip) else list(clips)
        if not self.clips:
            raise AnimationError("a Crowd needs at least one clip")
        if loop not in LOOP_MODES:
            raise AnimationError(f"loop must be one of {LOOP_MODES}, got {loop!r}")
        n = int(n)
        self.loop = loop
        self.clip = _per_instance(clip, n, 0, np.int64, "clip")
        if n and (self.clip.min() < 0 or self.clip.max() >= len(self.clips)):
            raise AnimationError(f"clip indices must be in [0, {len(self.clips) - 1}]")
        self.time = _per_instance(time, n, 0.0, np.float64, "time")
        self.speed = _per_instance(speed, n, 1.0, np.float64, "speed")
        self._members = [np.flatnonzero(self.clip == c) for c in range(len(self.clips))]

    @property
    def n(self) -> int:
        """Number of instances."""
        return self.time.shape[0]

    def clip_times(self) -> np.ndarray:
        """Each instance's time in its clip (seconds, in ``[clip.start, clip.end]``), shape (n,)."""
        out = np.empty(self.n)
        for clip, members in zip(self.clips, self._members):
            out[members] = clip.start + wrap_time(self.time[members], clip.duration, self.loop)
        return out

    def advance(self, dt: float) -> None:
        """Move every instance ``speed × dt`` clip seconds on (``dt`` in wall seconds)."""
        self.time += self.speed * seconds(dt)

    def poses(self) -> Pose:
        """Every instance's pose at its current time, batch shape ``(n,)``."""
        times = self.clip_times()
        if len(self.clips) == 1:
            return self.clips[0].sample_each(times)
        out = self.clips[0].rest.broadcast_to((self.n,))
        for clip, members in zip(self.clips, self._members):
            if members.size:
                part = clip.sample_each(times[members])
                out.translation[members] = part.translation
                out.rotation[members] = part.rotation
                out.scale[members] = part.scale
                for node, w in part.weights.items():
                    out.weights.setdefault(node, np.zeros((self.n,) + w.shape[1:]))[members] = w
                for key, value in part.properties.items():
                    # NaN (False) for the instances whose clip does not animate the property
                    fill = np.full((self.n,) + value.shape[1:], np.nan if value.dtype.kind == "f" else 0, value.dtype)
                    out.properties.setdefault(key, fill)[members] = value
        return out

    def tick(self, dt: float) -> Pose:
        """:meth:`advance` by ``dt`` wall seconds, then :meth:`poses`."""
        self.advance(dt)
        return self.poses()


def _per_instance(values, n: int, default, dtype, name: str) -> np.ndarray:
    """``values`` broadcast to ``(n,)`` as a fresh array of ``dtype`` (``default`` when None)."""
    try:
        out = np.array(np.broadcast_to(np.asarray(default if values is None else values, dtype=dtype), (n,)))
    except (TypeError, ValueError):
        raise AnimationError(f"{name} must be one number or {n} numbers, got {values!r}") from None
    if dtype == np.float64 and not np.isfinite(out).all():
        raise AnimationError(f"{name} must be finite numbers")
    return out


def _blend(poses: list[Pose], weights: np.ndarray) -> Pose:
    """Weighted blend of poses with weights (P, ...) that sum to a positive number."""
    w = weights / weights.sum(axis=0)
    wv = w[..., None, None]
    translation = (wv * np.stack([p.translation for p in poses])).sum(axis=0)
    scale = (wv * np.stack([p.scale for p in poses])).sum(axis=0)
    rot = np.stack([p.rotation for p in poses])
    heaviest = np.argmax(w, axis=0)
    ref = np.take_along_axis(rot, np.broadcast_to(heaviest[None, ..., None, None], (1,) + rot.shape[1:]), axis=0)
    rotation = quat.normalize((wv * quat.align(rot, ref)).sum(axis=0))
    morph = {}
    for node in set().union(*(p.weights for p in poses)):
        like = next(p.weights[node] for p in poses if node in p.weights)
        stacked = np.stack([p.weights.get(node, np.zeros_like(like)) for p in poses])
        morph[node] = (w[..., None] * stacked).sum(axis=0)
    return Pose(translation, rotation, scale, morph, _blend_properties(poses, w, heaviest))


def _blend_properties(poses: list[Pose], w: np.ndarray, heaviest: np.ndarray) -> dict:
    """Pointer-animated properties of a blend: float values weighted like translations, other
    values (booleans such as KHR_node_visibility) taken from the heaviest pose; a property
    animated by some poses only keeps their values."""
    out = {}
    for key in set().union(*(p.properties for p in poses)):
        have = [k for k, p in enumerate(poses) if key in p.properties]
        stacked = np.stack([poses[k].properties[key] for k in have])
        if np.issubdtype(stacked.dtype, np.floating):
            wk = w[have]
            wk = (wk / wk.sum(axis=0)).reshape(wk.shape + (1,) * (stacked.ndim - wk.ndim))
            out[key] = (wk * stacked).sum(axis=0)
        else:
            pick = np.searchsorted(have, heaviest).clip(0, len(have) - 1)
            pick = pick.reshape((1,) + pick.shape + (1,) * (stacked.ndim - 1 - pick.ndim))
            out[key] = np.take_along_axis(stacked, np.broadcast_to(pick, (1,) + stacked.shape[1:]), axis=0)[0]
    return out


def _add(out: Pose, pose: Pose, ref: Pose, weight) -> None:
    """Apply ``weight ×`` (pose relative to ref) onto ``out`` in place (additive blending)."""
    w = np.asarray(weight, dtype=np.float64)
    out.translation += w[..., None, None] * (pose.translation - ref.translation)
    out.scale += w[..., None, None] * (pose.scale - ref.scale)
    delta = quat.mul(quat.conj(ref.rotation), pose.rotation)
    identity = np.broadcast_to(np.array([0.0, 0.0, 0.0, 1.0]), delta.shape)
    out.rotation[...] = quat.normalize(
        quat.mul(out.rotation, quat.slerp(identity, delta, np.broadcast_to(w[..., None], delta.shape[:-1])))
    )
    for node, value in pose.weights.items():
        delta_w = w[..., None] * (value - ref.weights.get(node, np.zeros_like(value)))
        out.weights[node] = out.weights.get(node, np.zeros_like(value)) + delta_w

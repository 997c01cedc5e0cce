"""Pure edits of tracks and clips, in the style of three.js ``KeyframeTrack`` / ``AnimationUtils``.

>>> from animkit.anim import edit
>>> walk = edit.subclip(asset.clips[1], 0.5, 1.5)           # doctest: +SKIP
>>> baked = edit.resample(walk, 30)                          # doctest: +SKIP
>>> small = edit.reduce(baked, asset.scene, tolerance=2e-4)  # doctest: +SKIP

Every function returns new :class:`~animkit.anim.track.Track` / :class:`~animkit.anim.clip.Clip`
objects (built through their constructors, with ``dataclasses.replace`` so subclasses such as
``PropertyTrack`` keep their extra fields) and never writes to its input.  Clip-level edits work
on all tracks at once where the work is numerical (:func:`resample` samples the clip once at
every new time).  Times are seconds; CUBICSPLINE tangents are per second, so they scale with
time (:func:`scale_time`).

``reduce`` (error-bounded keyframe reduction in world space) lives in
:mod:`animkit.anim.reduce` and is re-exported here.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..conventions import TARGET_PATHS
from ..errors import AnimationError, finite_number
from ..spatial import quat
from .clip import Clip
from .reduce import reduce, skeleton_height
from .track import Track

__all__ = ["shift", "scale_time", "trim", "subclip", "resample", "merge_repeated", "drop_constant",
           "make_additive", "reduce", "skeleton_height"]


def _clip(clip: Clip, tracks, name: str | None = None) -> Clip:
    return Clip(clip.name if name is None else name, tracks, clip.rest)


def _finite(value, what: str) -> float:
    return finite_number(value, what, AnimationError)


# --- time ---------------------------------------------------------------------------------------


def shift(clip: Clip, seconds: float) -> Clip:
    """Every key ``seconds`` later (earlier when negative); key times must stay >= 0.

    Parameters
    ----------
    clip : Clip
    seconds : float

    Returns
    -------
    Clip
    """
    seconds = _finite(seconds, "shift")
    if clip.tracks and clip.start + seconds < 0:
        raise AnimationError(f"shifting by {seconds} s moves the first key ({clip.start} s) before 0")
    return _clip(clip, [replace(t, times=t.times + seconds) for t in clip.tracks])


def scale_time(clip: Clip, factor: float) -> Clip:
    """Times multiplied by ``factor > 0`` (2 plays at half speed); CUBICSPLINE tangents divided by it.

    Parameters
    ----------
    clip : Clip
    factor : float

    Returns
    -------
    Clip
    """
    factor = _finite(factor, "factor")
    if factor <= 0:
        raise AnimationError(f"factor must be > 0, got {factor}")
    tracks = []
    for t in clip.tracks:
        values = t.values
        if t.interpolation == "CUBICSPLINE":
            values = values * np.array([1.0 / factor, 1.0, 1.0 / factor])[:, None]
        tracks.append(replace(t, times=t.times * factor, values=values))
    return _clip(clip, tracks)


def _cubic_at(track: Track, t: np.ndarray):
    """Value and time derivative of a CUBICSPLINE track at times ``t`` (Appendix C's Hermite)."""
    times, values = track.times, track.values
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    td = (times[seg + 1] - times[seg])[:, None]
    u = ((t - times[seg]) / td[:, 0])[:, None]
    v0, b0, v1, a1 = values[seg, 1], values[seg, 2] * td, values[seg + 1, 1], values[seg + 1, 0] * td
    u2, u3 = u * u, u * u * u
    p = (2 * u3 - 3 * u2 + 1) * v0 + (u3 - 2 * u2 + u) * b0 + (3 * u2 - 2 * u3) * v1 + (u3 - u2) * a1
    dp = ((6 * u2 - 6 * u) * v0 + (3 * u2 - 4 * u + 1) * b0 + (6 * u - 6 * u2) * v1 + (3 * u2 - 2 * u) * a1) / td
    return p, dp


def _trim_track(track: Track, sampler, start: float, end: float) -> Track:
    """The part of ``track`` in ``[start, end]``, with keys at the cut points that play the same."""
    times = track.times
    inside = (times >= start) & (times <= end)
    cut = [c for c in (start, end) if times[0] < c < times[-1] and not np.any(times == c)]
    if not cut:
        if not inside.any():  # constant over the range: one key with its value there
            t0 = np.array([min(max(start, times[0]), times[-1])])
            return replace(track, times=t0, values=_values_at(track, sampler, t0))
        return replace(track, times=times[inside], values=track.values[inside])
    cut = np.array(cut)
    new_times = np.concatenate([times[inside], cut])
    order = np.argsort(new_times, kind="stable")
    if track.interpolation == "CUBICSPLINE":
        # Splitting a Hermite segment: the new key's value and slope are the curve's own there,
        # so the part kept plays exactly as before.
        p, dp = _cubic_at(track, cut)
        extra = np.stack([dp, p, dp], axis=1)
    else:
        extra = _values_at(track, sampler, cut)
    values = np.concatenate([track.values[inside], extra])[order]
    return replace(track, times=new_times[order], values=values)


def _values_at(track: Track, sampler, t: np.ndarray) -> np.ndarray:
    """What ``track`` plays at ``t`` (``sampler`` is its sampler), as keys of its interpolation."""
    value = sampler.sample(t)
    if track.interpolation == "CUBICSPLINE":
        return np.stack([np.zeros_like(value), value, np.zeros_like(value)], axis=1)
    return value


def trim(clip: Clip, start: float, end: float) -> Clip:
    """Keep ``[start, end]`` (seconds, same clock): keys outside dropped, keys added at the cuts.

    A track that has keys on both sides of a cut gets a key there with the value it plays
    (LINEAR/STEP), or the curve's value and slope (CUBICSPLINE, which keeps the curve exact),
    so the trimmed clip plays exactly like the original inside the range.

    Parameters
    ----------
    clip : Clip
    start, end : float
        ``start <= end``.

    Returns
    -------
    Clip
    """
    start, end = _finite(start, "start"), _finite(end, "end")
    if end < start:
        raise AnimationError(f"trim needs start <= end, got {start} > {end}")
    return _clip(clip, [_trim_track(t, s, start, end) for t, s in zip(clip.tracks, clip.samplers)])


def subclip(clip: Clip, start: float, end: float, name: str | None = None) -> Clip:
    """:func:`trim` to ``[start, end]`` and shift so the result starts at 0 (three.js ``subclip``)."""
    trimmed = trim(clip, start, end)
    moved = shift(trimmed, -min(max(start, clip.start), clip.end)) if trimmed.tracks else trimmed
    return _clip(moved, moved.tracks, name if name is not None else f"{clip.name}_{start:g}-{end:g}")


def resample(clip: Clip, fps: float) -> Clip:
    """Bake every LINEAR and CUBICSPLINE node track to LINEAR keys at ``fps`` (plus the clip's end).

    The clip is sampled once at all new times (``Clip.sample_many``, slerp for rotations);
    rotation keys are made sign-continuous (:func:`~animkit.spatial.quat.continuous`) so every
    LINEAR span takes the same arc.  STEP tracks and KHR_animation_pointer property tracks are
    kept as they are (STEP switch times are exact; resampling would move them).

    Parameters
    ----------
    clip : Clip
    fps : float
        Keys per second, > 0.

    Returns
    -------
    Clip
        Each baked track has keys at ``clip.start + k / fps`` for ``k = 0 ..`` inside its own
        range, and at its first and last key time.
    """
    fps = _finite(fps, "fps")
    if fps <= 0:
        raise AnimationError(f"fps must be > 0, got {fps}")
    n = int(np.floor(clip.duration * fps + 1e-9)) + 1
    grid = clip.start + np.arange(n) / fps
    baked = [t for t in clip.tracks if t.interpolation != "STEP" and t.path in TARGET_PATHS]
    if not baked:
        return _clip(clip, clip.tracks)
    ends = np.array([[t.start, t.end] for t in baked])
    times = np.unique(np.concatenate([grid, ends.ravel()]))
    on_grid = np.isin(times, grid)
    pose = clip.sample_many(times)  # one sampling of every track at every new time
    tracks = []
    for t in clip.tracks:
        if t.interpolation == "STEP" or t.path not in TARGET_PATHS:
            tracks.append(t)
            continue
        rows = np.flatnonzero((on_grid & (times > t.start) & (times < t.end)) | (times == t.start) | (times == t.end))
        values = _pose_values(pose, t, rows)
        if t.path == "rotation":
            values = quat.continuous(values)
        tracks.append(replace(t, times=times[rows], values=values, interpolation="LINEAR"))
    return _clip(clip, tracks)


def _pose_values(pose, track: Track, rows: np.ndarray) -> np.ndarray:
    if track.path == "weights":
        return pose.weights[track.node][rows]
    return getattr(pose, track.path)[rows, track.node]


# --- keys ---------------------------------------------------------------------------------------


def _same(a: np.ndarray, b: np.ndarray, path: str, atol: float) -> np.ndarray:
    """Per key pair: equal values (rotations: equal rotations, ``q ~ -q``)."""
    if path == "rotation":
        a = quat.align(a, b)
    return np.all(np.abs(a - b) <= atol, axis=tuple(range(1, a.ndim)))


def merge_repeated(clip: Clip, atol: float = 0.0) -> Clip:
    """Drop keys that change nothing (three.js ``KeyframeTrack.optimize``).

    A LINEAR or CUBICSPLINE key whose value (and tangents) equal both neighbours', or a STEP key
    equal to the one before it, is removed; first and last keys stay.

    Parameters
    ----------
    clip : Clip
    atol : float
        Largest per-component difference that counts as equal (default exact).

    Returns
    -------
    Clip
    """
    tracks = []
    for t in clip.tracks:
        if t.times.size <= 2:
            tracks.append(t)
            continue
        prev_same = _same(t.values[1:-1], t.values[:-2], t.path, atol)
        if t.interpolation == "STEP":
            drop = prev_same
        else:
            drop = prev_same & _same(t.values[1:-1], t.values[2:], t.path, atol)
        keep = np.concatenate([[True], ~drop, [True]])
        tracks.append(replace(t, times=t.times[keep], values=t.values[keep]) if not keep.all() else t)
    return _clip(clip, tracks)


def drop_constant(clip: Clip, atol: float = 0.0) -> Clip:
    """Remove node tracks that hold the rest pose's value all along (they change nothing).

    Parameters
    ----------
    clip : Clip
    atol : float
        Largest per-component difference from the rest value that counts as equal.

    Returns
    -------
    Clip
    """
    kept = []
    for t in clip.tracks:
        if t.path not in TARGET_PATHS:
            kept.append(t)
            continue
        rest = clip.rest.weights.get(t.node) if t.path == "weights" else getattr(clip.rest, t.path)[t.node]
        values = t.values[:, 1] if t.interpolation == "CUBICSPLINE" else t.values
        still = rest is not None and _same(values, np.broadcast_to(rest, values.shape), t.path, atol).all()
        if t.interpolation == "CUBICSPLINE":
            still = still and not np.any(np.abs(t.values[:, [0, 2]]) > atol)
        if not still:
            kept.append(t)
    return _clip(clip, kept)


def make_additive(clip: Clip, reference: Clip | None = None, time: float = 0.0) -> Clip:
    """Keys relative to a reference pose (three.js ``makeClipAdditive``).

    Translations and weights become differences ``v - ref``, scales ratios ``v / ref``,
    rotations ``ref⁻¹ · q`` (so that ``ref · additive`` restores the key), for LINEAR and STEP
    node tracks; CUBICSPLINE tracks have their values (not tangents, which are derivatives and
    stay as they are for translation and weights) made relative the same way.

    Parameters
    ----------
    clip : Clip
    reference : Clip, optional
        Clip whose pose at ``time`` is the reference (default ``clip`` itself).
    time : float
        Seconds.

    Returns
    -------
    Clip
    """
    ref = (clip if reference is None else reference).sample(_finite(time, "time"))
    tracks = []
    for t in clip.tracks:
        if t.path not in TARGET_PATHS:
            tracks.append(t)
            continue
        r = ref.weights[t.node] if t.path == "weights" else getattr(ref, t.path)[t.node]
        values = np.array(t.values, dtype=np.float64)
        keys = values[:, 1] if t.interpolation == "CUBICSPLINE" else values
        if t.path == "rotation":
            keys[...] = quat.mul(quat.conj(r), keys)
            if t.interpolation == "CUBICSPLINE":
                values[:, [0, 2]] = quat.mul(quat.conj(r), values[:, [0, 2]])
        elif t.path == "scale":
            keys[...] = keys / np.where(r == 0, 1.0, r)
            if t.interpolation == "CUBICSPLINE":
                values[:, [0, 2]] /= np.where(r == 0, 1.0, r)
        else:
            keys[...] = keys - r
        tracks.append(replace(t, values=values))
    return _clip(clip, tracks, f"{clip.name}_additive")


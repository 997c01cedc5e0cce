"""Clips: the tracks of one glTF animation, sampled into poses over a rest pose."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from ..errors import AnimationError
from .pose import Pose
from .properties import PropertyTable, write_property
from .rotation import check_method
from .sampler import Sampler, build_samplers, check_interpolation, locate, seconds, seconds_array
from .track import Track

__all__ = ["Clip", "clips_of", "sample_clips"]


class Clip:
    """One animation: a set of tracks played over a rest pose.

    Parameters
    ----------
    name : str
        The glTF animation's name (the loader makes one up where the file has none).
    tracks : list of Track
        One per glTF channel: node channels, and KHR_animation_pointer channels as
        :class:`~animkit.anim.properties.PropertyTrack` (``path == "pointer"`` ones are sampled
        into ``pose.properties``).
    rest : Pose
        The scene's rest pose (single, batch shape ``()``).  Kept as a private copy and never
        written to: every sample starts from a fresh copy of it.

    samplers : list of Sampler, optional
        The tracks' samplers, already built (by :func:`build_samplers` over ``tracks``, as
        :func:`clips_of` does for several clips at once); built on first need when omitted.

    Attributes
    ----------
    start, end : float
        Seconds: the earliest first key and the latest last key over all tracks (0 for a clip
        without tracks).  glTF clips usually start at 0, but they need not (asset-generator's
        Animation_NodeMisc_01 starts at 1 s).
    duration : float
        ``end - start``.
    samplers : list of Sampler
        One per track, in track order; built on first use.

    Raises
    ------
    AnimationError
        For a track whose interpolation is not a glTF one (checked here, not when sampled).

    Notes
    -----
    The samplers' tables are built on the first sample (or :attr:`samplers` read), not here:
    a clip that is only written (a reduced or edited one) never needs them, and for thousands
    of tracks they are most of a clip's set-up.  What could refuse a track is checked here.
    """

    def __init__(self, name: str, tracks: Sequence[Track], rest: Pose, *, samplers=None):
        self.name = name
        self.tracks = list(tracks)
        self.rest = rest.copy()
        for track in self.tracks:
            check_interpolation(track)
        # samplers and key-time groups as one pair, built by _setup on first need; where two
        # threads race, each builds an equal pair and one of them stays
        self._built = None if samplers is None else (list(samplers), None)
        self._tables = None  # (ClipTables or None, PropertyTable), built by `tables` on first use
        if self.tracks:
            # min and max over the arrays' scalars, one float() each (track.start per track is
            # twice the time: 2,053 tracks in the bench's reductions)
            self.start = float(min([track.times[0] for track in self.tracks]))
            self.end = float(max([track.times[-1] for track in self.tracks]))
        else:
            self.start = self.end = 0.0

    def _setup(self) -> tuple[list, list]:
        """The samplers (track order) and, per distinct key-time array, ``(times, samplers)``.

        Channels of one glTF sampler input share their key times: one search per distinct
        key-time array instead of one per track.
        """
        built = self._built
        if built is None or built[1] is None:
            # samplers: from build_samplers over these tracks (clips_of batches several clips' set-up)
            samplers = build_samplers(self.tracks) if built is None else built[0]
            groups: dict[bytes, list[Sampler]] = {}
            for sampler in samplers:
                groups.setdefault(sampler.times.tobytes(), []).append(sampler)
            built = self._built = (samplers, [(members[0].times, members) for members in groups.values()])
        return built

    @property
    def samplers(self) -> list:
        """The tracks' samplers (list of Sampler, track order), built on first use."""
        return self._setup()[0]

    @property
    def duration(self) -> float:
        return self.end - self.start

    def __repr__(self) -> str:
        return (
            f"Clip({self.name!r}, {len(self.tracks)} tracks, "
            f"{self.start:g}..{self.end:g} s)"
        )

    def write(self, pose: Pose, t, method: str = "slerp", *, euler_seq: str = "XYZ") -> Pose:
        """Write this clip's animated channels at times ``t`` over ``pose``, in place.

        Parameters
        ----------
        pose : Pose
            Writable pose whose batch shape equals ``np.shape(t)``.
        t : float or ndarray, shape (...)
            Seconds, clamped to ``[start, end]``.
        method : str
            Rotation method for LINEAR rotation tracks: ``"slerp"``, ``"nlerp"``,
            ``"matrix-slerp"``, ``"euler"`` or ``"squad"``.
        euler_seq : str
            Euler sequence of the ``"euler"`` method (scipy notation, default intrinsic ``'XYZ'``).

        Returns
        -------
        Pose
            ``pose`` itself.
        """
        check_method(method)
        t = np.clip(np.asarray(t, dtype=np.float64), self.start, self.end)
        for times, members in self._setup()[1]:
            seg, u = locate(times, t)
            for sampler in members:
                track = sampler.track
                value = sampler.evaluate(t, seg, u, method, euler_seq=euler_seq)
                if track.path == "weights":
                    pose.weights[track.node] = value
                elif track.path == "pointer":  # KHR_animation_pointer property (anim.properties)
                    write_property(pose, track, value)
                else:
                    getattr(pose, track.path)[..., track.node, :] = value
        return pose

    def sample(self, t: float, method: str = "slerp", *, euler_seq: str = "XYZ") -> Pose:
        """The pose at ``t`` seconds: the rest pose with every animated channel written over it.

        Parameters
        ----------
        t : float
            Seconds, clamped to ``[start, end]``.
        method : str
            Rotation method for LINEAR rotation tracks (STEP and CUBICSPLINE follow the spec):
            ``"slerp"`` (default), ``"nlerp"``, ``"matrix-slerp"``, ``"euler"``, ``"squad"``.
        euler_seq : str
            Euler sequence of the ``"euler"`` method (scipy notation, default intrinsic ``'XYZ'``).

        Returns
        -------
        Pose
            Batch shape ``()``; rotations are unit quaternions (x, y, z, w).
        """
        t = min(max(seconds(t), self.start), self.end)
        check_method(method)
        tables = self.tables if method == "slerp" else None
        if tables is None:
            return self.write(self.rest.copy(), t, method, euler_seq=euler_seq)
        return self._with_properties(tables.pose(t), t)

    def sample_each(self, times) -> Pose:
        """Poses at many times by the single-pose path: what :meth:`sample` gives at each.

        For many instances of the clip at unrelated times (a crowd, see
        :class:`~animkit.anim.player.Crowd`): one compiled call over all of them, slerp
        rotations.  Equal to :meth:`sample_many` (to rounding), which is the faster of the two
        for long runs of times per track.

        Parameters
        ----------
        times : array_like, shape (N,)
            Seconds, each clamped to ``[start, end]``.

        Returns
        -------
        Pose
            Batch shape ``(N,)``.
        """
        times = np.clip(seconds_array(times), self.start, self.end)
        tables = self.tables
        if tables is None or times.ndim != 1:
            return self.sample_many(times)
        return self._with_properties(tables.poses(times), times)

    def _with_properties(self, pose: Pose, t) -> Pose:
        """``pose`` (from the tables, at clamped time(s) ``t``: float or (N,)) with the
        KHR_animation_pointer properties written by their samplers.

        The callers pick the tables' single or batched call themselves: ``np.ndim`` of a
        Python float costs 0.7 us, an eighth of a single pose.
        """
        properties = self._tables[1]
        if properties.samplers:
            properties.write(pose, t)
        return pose

    @property
    def tables(self):
        """The clip's node tracks as :class:`~animkit.anim.tables.ClipTables` (slerp rotations),
        built on first use; None where the batched path must do the job (morph weights also
        driven by KHR_animation_pointer, or weights that do not match the node's)."""
        built = self._tables
        if built is None:
            from .tables import ClipTables  # compiled kernels: numba only when a pose is sampled

            samplers, groups = self._setup()
            properties = PropertyTable([s for s in samplers if s.track.path not in _NODE_PATHS])
            tables = None
            if not any(getattr(s.track, "weight_nodes", ()) for s in properties.samplers):
                try:
                    tables = ClipTables(groups, self.rest)
                except ValueError:
                    # Weight tracks wider than the node's morph targets: the batched path
                    # handles (and reports) those, so single poses take it too.
                    pass
            # assigned whole, once built: a thread that reads it meanwhile builds an equal pair
            built = self._tables = (tables, properties)
        return built[0]

    def sample_many(self, times, method: str = "slerp", *, euler_seq: str = "XYZ") -> Pose:
        """Poses at many times in one call (one interval search per track over all times).

        Parameters
        ----------
        times : array_like, shape (T,)
            Seconds, each clamped to ``[start, end]``.
        method, euler_seq : str
            As for :meth:`sample`.

        Returns
        -------
        Pose
            Batch shape ``(T,)``: ``translation (T, n_nodes, 3)``, ``rotation (T, n_nodes, 4)``,
            ``scale (T, n_nodes, 3)``, ``weights[node] (T, n_targets)``.
        """
        times = seconds_array(times)
        return self.write(self.rest.broadcast_to(times.shape), times, method, euler_seq=euler_seq)


_NODE_PATHS = ("translation", "rotation", "scale", "weights")


def clips_of(animations: Iterable[tuple[str, Sequence[Track]]], rest: Pose) -> list:
    """One :class:`Clip` per ``(name, tracks)`` over ``rest``, the samplers' set-up batched over all.

    The same clips as ``[Clip(name, tracks, rest) for name, tracks in animations]``.
    """
    animations = [(name, list(tracks)) for name, tracks in animations]
    samplers = build_samplers([track for _, tracks in animations for track in tracks])
    clips, start = [], 0
    for name, tracks in animations:
        clips.append(Clip(name, tracks, rest, samplers=samplers[start:start + len(tracks)]))
        start += len(tracks)
    return clips


def sample_clips(items: Iterable[tuple[Clip, float]], method: str = "slerp", *, euler_seq: str = "XYZ") -> Pose:
    """Sample several clips into one pose; later clips override earlier ones per channel.

    Parameters
    ----------
    items : iterable of (Clip, float)
        Clips over the same scene and the time (seconds) to sample each at.  The first clip's
        rest pose is the base.
    method, euler_seq : str
        Rotation method for LINEAR rotation tracks and Euler sequence, as for
        :meth:`Clip.sample`.

    Returns
    -------
    Pose
        Batch shape ``()``.

    Notes
    -----
    This is "last writer wins", for clips that animate different parts of a scene (glTF files
    often split a character's animation into several).  Weighted blends and crossfades are
    :class:`animkit.anim.player.Player`'s job.
    """
    items = list(items)
    if not items:
        raise AnimationError("sample_clips needs at least one (clip, time) pair")
    pose = items[0][0].rest.copy()
    for clip, t in items:
        clip.write(pose, seconds(t), method, euler_seq=euler_seq)
    return pose

"""Clip construction: what is checked when a clip is built, and the samplers built on first need.

A clip builds its samplers (and their key-time groups) on the first sample, not when it is
made; these tests pin down that this changes nothing a caller can see: the same poses bit for
bit as a clip handed its samplers ready-made and as each track's own sampler, the same errors
at the same moment, and one consistent set-up when threads race to build it.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

import animkit
import animkit.anim.clip as clip_module
from animkit.anim.clip import Clip, clips_of
from animkit.anim.pose import Pose
from animkit.anim.sampler import Sampler, build_samplers
from animkit.anim.track import Track
from animkit.errors import AnimationError

DATA = Path(__file__).resolve().parents[1] / "data"
METHODS = ("slerp", "nlerp", "matrix-slerp", "euler", "squad")


def fox():
    return animkit.load(DATA / "Fox" / "glTF" / "Fox.gltf")


def same_bits(a: Pose, b: Pose) -> bool:
    arrays = [(a.translation, b.translation), (a.rotation, b.rotation), (a.scale, b.scale)]
    if a.weights.keys() != b.weights.keys() or a.properties.keys() != b.properties.keys():
        return False
    arrays += [(a.weights[k], b.weights[k]) for k in a.weights]
    arrays += [(a.properties[k], b.properties[k]) for k in a.properties]
    return all(x.shape == y.shape and x.dtype == y.dtype
               and np.ascontiguousarray(x).tobytes() == np.ascontiguousarray(y).tobytes() for x, y in arrays)


def by_own_samplers(clip: Clip, t: float, method: str) -> Pose:
    """The oracle: the rest pose with each track's own Sampler written over it, in track order."""
    pose = clip.rest.copy()
    for track in clip.tracks:
        value = Sampler(track).sample(np.array([t]), method)[0]
        if track.path == "weights":
            pose.weights[track.node][...] = value
        else:
            getattr(pose, track.path)[track.node] = value
    return pose


def counting(monkeypatch) -> list:
    """Count the calls of the build_samplers that Clip uses."""
    calls = []

    def build(tracks):
        calls.append(len(tracks))
        return build_samplers(tracks)

    monkeypatch.setattr(clip_module, "build_samplers", build)
    return calls


def test_construction_builds_no_samplers_and_the_first_sample_builds_them_once(monkeypatch):
    source = fox().clips[1]
    calls = counting(monkeypatch)
    clip = Clip(source.name, source.tracks, source.rest)
    assert calls == []
    assert (clip.start, clip.end) == (source.start, source.end)  # known without the samplers
    clip.sample(0.3)
    clip.sample(0.4, "nlerp")
    clip.sample_many([0.1, 0.2])
    assert len(clip.samplers) == len(source.tracks)
    assert calls == [len(source.tracks)]


def test_lazily_built_clip_samples_as_an_eager_one_and_as_each_tracks_sampler():
    for source in fox().clips:
        lazy = Clip(source.name, source.tracks, source.rest)
        eager = Clip(source.name, source.tracks, source.rest, samplers=build_samplers(source.tracks))
        times = np.concatenate([[source.start - 1.0, source.end + 1.0],
                                np.linspace(source.start, source.end, 9) + 0.013 * source.duration])
        for method in METHODS:
            for t in times:
                one = lazy.sample(float(t), method)
                assert same_bits(one, eager.sample(float(t), method)), (source.name, method, t)
                oracle = by_own_samplers(source, min(max(t, source.start), source.end), method)
                for name in ("translation", "rotation", "scale"):
                    np.testing.assert_allclose(getattr(one, name), getattr(oracle, name), rtol=0, atol=1e-12)
            assert same_bits(lazy.sample_many(times, method), eager.sample_many(times, method))
        assert same_bits(lazy.sample_each(times), eager.sample_each(times))


def test_clips_of_hands_each_clip_its_samplers():
    asset = fox()
    clips = clips_of([(c.name, c.tracks) for c in asset.clips], asset.clips[0].rest)
    for clip, source in zip(clips, asset.clips):
        assert [s.track for s in clip.samplers] == list(source.tracks)
        t = 0.37 * source.duration
        assert same_bits(clip.sample(t), Clip(source.name, source.tracks, source.rest).sample(t))


def test_a_bad_interpolation_is_refused_when_the_clip_is_built(monkeypatch):
    source = fox().clips[0]
    tracks = list(source.tracks)
    bad = tracks[3]
    tracks[3] = Track(bad.node, bad.path, bad.times, bad.values, "CUBIC", bad.pointer)
    calls = counting(monkeypatch)
    with pytest.raises(AnimationError, match=r"interpolation must be one of .*got 'CUBIC'"):
        Clip(source.name, tracks, source.rest)
    assert calls == []  # refused by the check itself, before any sampler is built
    with pytest.raises(AnimationError, match="interpolation must be one of"):
        Sampler(tracks[3])  # the same check, the same message


def test_threads_racing_to_build_get_the_same_poses():
    source = fox().clips[2]
    times = np.linspace(source.start, source.end, 7)
    expected = [Clip(source.name, source.tracks, source.rest).sample(float(t)) for t in times]
    for _ in range(5):
        clip = Clip(source.name, source.tracks, source.rest)
        barrier = threading.Barrier(6)
        results, errors = [None] * 6, []

        def work(k, clip=clip, barrier=barrier, results=results):
            try:
                barrier.wait()
                if k % 2:
                    results[k] = [clip.sample(float(t)) for t in times]
                else:  # the batched path's set-up (samplers, groups) raced against the tables'
                    many = clip.sample_many(times)
                    results[k] = [clip.sample(float(t)) for t in times] + [many]
            except Exception as exc:  # reported below, in the test's thread
                errors.append(exc)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert errors == []
        for got in results:
            assert all(same_bits(a, b) for a, b in zip(got, expected))
        assert clip.tables is not None  # the compiled path stays taken after the race


def test_start_and_end_span_every_track_as_floats():
    rest = Pose(np.zeros((3, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)), np.ones((3, 3)))
    tracks = [Track(0, "translation", np.array([1.5, 2.0]), np.zeros((2, 3)), "LINEAR"),
              Track(1, "scale", np.array([0.25]), np.ones((1, 3)), "STEP"),
              Track(2, "translation", np.array([0.5, 1.0, 4.75]), np.zeros((3, 3)), "LINEAR")]
    clip = Clip("spans", tracks, rest)
    assert (clip.start, clip.end, clip.duration) == (0.25, 4.75, 4.5)
    assert type(clip.start) is float and type(clip.end) is float
    assert (Clip("none", [], rest).start, Clip("none", [], rest).end) == (0.0, 0.0)

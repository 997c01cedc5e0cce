"""anim.edit: every edit plays as the original says it should (the original clip is the oracle)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import animkit
from animkit.anim import edit
from animkit.anim.clip import Clip
from animkit.anim.track import Track
from animkit.errors import AnimationError, AnimkitError, AnimkitWarning
from animkit.spatial import quat

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data"


def load(rel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(DATA / rel)


@pytest.fixture(scope="module")
def fox():
    return load("Fox/glTF/Fox.gltf")


@pytest.fixture(scope="module")
def interp():
    return load("InterpolationTest/glTF/InterpolationTest.gltf")


def same_pose(p, q, atol=1e-12):
    np.testing.assert_allclose(p.translation, q.translation, atol=atol)
    np.testing.assert_allclose(np.abs(np.einsum("...i,...i->...", p.rotation, q.rotation)), 1.0, atol=atol)
    np.testing.assert_allclose(p.scale, q.scale, atol=atol)
    for k in p.weights:
        np.testing.assert_allclose(p.weights[k], q.weights[k], atol=atol)


def times_in(clip, n=97, seed=0):
    return np.sort(np.random.default_rng(seed).uniform(clip.start, clip.end, n))


def test_shift_and_scale_time(fox, interp):
    for clip in (fox.clips[1], interp.clips[2], interp.clips[4]):  # LINEAR, CUBICSPLINE scale and rotation
        t = times_in(clip)
        same_pose(edit.shift(clip, 0.75).sample_many(t + 0.75), clip.sample_many(t))
        slow = edit.scale_time(clip, 2.5)
        same_pose(slow.sample_many(t * 2.5), clip.sample_many(t), atol=1e-9)
        assert slow.end == pytest.approx(clip.end * 2.5)
    with pytest.raises(AnimationError):
        edit.shift(fox.clips[1], -10.0)
    with pytest.raises(AnimationError):
        edit.scale_time(fox.clips[1], 0.0)


@pytest.mark.parametrize("which", [1, 2, 4, 6])  # LINEAR, CUBICSPLINE scale, CUBICSPLINE rotation, STEP
def test_trim_plays_the_same_inside(interp, which):
    clip = interp.clips[which] if which != 1 else interp.clips[1]
    a, b = clip.start + 0.31 * clip.duration, clip.start + 0.77 * clip.duration
    cut = edit.trim(clip, a, b)
    assert cut.start == pytest.approx(a) and cut.end == pytest.approx(b)
    t = np.linspace(a, b, 61)
    # the cut CUBICSPLINE rotation renormalizes a different polynomial: equal to rounding only
    same_pose(cut.sample_many(t), clip.sample_many(t), atol=1e-9 if which != 4 else 2e-3)
    sub = edit.subclip(clip, a, b)
    assert sub.start == 0.0
    same_pose(sub.sample_many(t - a), clip.sample_many(t), atol=1e-9 if which != 4 else 2e-3)


def test_trim_linear_character(fox):
    clip = fox.clips[0]
    cut = edit.trim(clip, 1.0, 2.0)
    t = np.linspace(1.0, 2.0, 41)
    same_pose(cut.sample_many(t), clip.sample_many(t), atol=1e-9)
    with pytest.raises(AnimationError):
        edit.trim(clip, 2.0, 1.0)


def test_resample_keys_are_the_clip_and_rotations_continuous(fox, interp):
    for clip in (fox.clips[0], interp.clips[4], interp.clips[7]):
        baked = edit.resample(clip, 30)
        for track in baked.tracks:
            assert track.interpolation in ("LINEAR", "STEP")
            if track.interpolation == "LINEAR" and track.times.size > 2:
                assert np.allclose(np.diff(track.times)[:-1], 1 / 30)
            if track.path == "rotation":
                assert np.all(np.einsum("ij,ij->i", track.values[:-1], track.values[1:]) >= 0)
        # at every key of the bake the bake plays the clip exactly
        keys = np.unique(np.concatenate([t.times for t in baked.tracks]))
        same_pose(baked.sample_many(keys), clip.sample_many(keys), atol=1e-9)
        assert baked.start == clip.start and baked.end == clip.end
    with pytest.raises(AnimationError):
        edit.resample(fox.clips[0], -1)


def test_merge_repeated_and_drop_constant(fox):
    clip = fox.clips[1]
    rest = clip.rest
    node = clip.tracks[0].node
    flat = Track(node, "translation", np.array([0.0, 0.2, 0.4, 0.6]), np.repeat(rest.translation[node][None], 4, 0),
                 "LINEAR")
    step = Track(node, "scale", np.array([0.0, 0.3, 0.5, 0.7]), np.array([[1, 1, 1], [1, 1, 1], [2, 2, 2], [2, 2, 2.0]]),
                 "STEP")
    rot = clip.tracks[[t.path for t in clip.tracks].index("rotation")]
    doubled = Track(rot.node, "rotation", rot.times, np.where(np.arange(rot.times.size)[:, None] % 2, -1, 1) * rot.values,
                    "LINEAR")
    test = Clip("t", [flat, step, doubled], rest)
    merged = edit.merge_repeated(test)
    assert merged.tracks[0].times.size == 2 and merged.tracks[1].times.tolist() == [0.0, 0.5, 0.7]
    t = times_in(test)
    same_pose(merged.sample_many(t), test.sample_many(t))
    dropped = edit.drop_constant(test)
    assert [tr.path for tr in dropped.tracks] == ["scale", "rotation"]
    same_pose(dropped.sample_many(t), test.sample_many(t))


def test_make_additive_restores_with_the_reference(fox):
    clip = fox.clips[2]
    add = edit.make_additive(clip, time=0.0)
    ref = clip.sample(0.0)
    t = times_in(clip, 23)
    a, p = add.sample_many(t), clip.sample_many(t)
    nodes = [tr.node for tr in clip.tracks if tr.path == "rotation"]
    restored = quat.mul(ref.rotation[nodes], a.rotation[:, nodes])
    np.testing.assert_allclose(np.abs(np.einsum("...i,...i->...", restored, p.rotation[:, nodes])), 1.0, atol=1e-9)
    nodes = [tr.node for tr in clip.tracks if tr.path == "translation"]
    np.testing.assert_allclose(a.translation[:, nodes] + ref.translation[nodes], p.translation[:, nodes], atol=1e-9)


def test_errors_are_animkit_errors(fox):
    for bad in (lambda: edit.shift(fox.clips[0], float("nan")), lambda: edit.resample(fox.clips[0], float("inf"))):
        with pytest.raises(AnimkitError):
            bad()

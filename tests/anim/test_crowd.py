"""Crowd: many clip instances advanced and posed in one call, against one Clip.sample per
instance at times worked out here (loop modes written out with np.mod)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.anim.player import Crowd
from animkit.anim.skinning import joint_matrices
from animkit.errors import AnimationError, AnimkitWarning

DATA = Path(__file__).resolve().parents[1] / "data"
TOL = 1e-12


@pytest.fixture(scope="module")
def cesium():
    return animkit.load(DATA / "CesiumMan" / "glTF" / "CesiumMan.gltf")


@pytest.fixture(scope="module")
def fox():
    return animkit.load(DATA / "Fox" / "glTF" / "Fox.gltf")


def assert_instance(pose, i, one):
    for name in ("translation", "rotation", "scale"):
        np.testing.assert_allclose(getattr(pose, name)[i], getattr(one, name), rtol=0, atol=TOL)
    for node, w in one.weights.items():
        np.testing.assert_allclose(pose.weights[node][i], w, rtol=0, atol=TOL)


def test_crowd_of_one_clip_matches_each_instance(cesium):
    clip, scene, skin = cesium.clips[0], cesium.scene, cesium.skins[0]
    rng = np.random.default_rng(1)
    n = 9
    start = rng.uniform(-1.0, 3.0 * clip.duration, n)
    speed = rng.uniform(-1.5, 2.0, n)
    crowd = Crowd(clip, n, time=start, speed=speed)
    local = start.copy()
    for dt in (0.0, 1 / 60, 0.25, 1.7):
        pose = crowd.tick(dt)
        local += speed * dt
        expect = clip.start + np.mod(local, clip.duration)
        np.testing.assert_allclose(crowd.clip_times(), expect, rtol=0, atol=1e-12)
        assert pose.batch_shape == (n,)
        world = scene.world_matrices(pose)
        joints = joint_matrices(world, skin)
        for i in range(n):
            one = clip.sample(expect[i])
            assert_instance(pose, i, one)
            w1 = scene.world_matrices(one)
            np.testing.assert_allclose(world[i], w1, rtol=0, atol=TOL)
            np.testing.assert_allclose(joints[i], joint_matrices(w1, skin), rtol=0, atol=TOL)


@pytest.mark.parametrize("loop", ["once", "pingpong"])
def test_crowd_of_several_clips_and_loop_modes(fox, loop):
    clips = fox.clips
    n = 12
    which = np.arange(n) % len(clips)
    start = np.linspace(-0.5, 7.0, n)
    crowd = Crowd(clips, n, clip=which, time=start, speed=0.5, loop=loop)
    pose = crowd.tick(2.0)
    local = start + 1.0
    for i in range(n):
        clip = clips[which[i]]
        d = clip.duration
        if loop == "once":
            t = np.clip(local[i], 0.0, d)
        else:
            phase = np.mod(local[i], 2 * d)
            t = phase if phase <= d else 2 * d - phase
        assert_instance(pose, i, clip.sample(clip.start + t))


@pytest.mark.parametrize("rel", ["Fox/glTF/Fox.gltf", "pointer/light_ramp.gltf", "pointer/rotation_pointer.gltf"])
def test_sample_each_equals_sample_many(rel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        asset = animkit.load(DATA / rel)
    for clip in asset.clips:
        times = np.random.default_rng(4).uniform(clip.start - 1.0, clip.end + 1.0, 40)
        each, many = clip.sample_each(times), clip.sample_many(times)
        assert each.batch_shape == (40,)
        for i in range(times.size):
            assert_instance(each, i, type(many)(many.translation[i], many.rotation[i], many.scale[i],
                                                {k: v[i] for k, v in many.weights.items()}))
        assert each.properties.keys() == many.properties.keys()
        for key, value in many.properties.items():
            np.testing.assert_allclose(each.properties[key], value, rtol=0, atol=TOL, err_msg=key)


@pytest.mark.parametrize("kwargs", [
    {"clip": [0, 5]},
    {"speed": [1.0, np.nan]},
    {"time": "soon"},
    {"loop": "bounce"},
])
def test_bad_arguments_raise_animation_error(fox, kwargs):
    with pytest.raises(AnimationError):
        Crowd(fox.clips, 2, **kwargs)
    with pytest.raises(AnimationError):
        Crowd(fox.clips, 2).tick(float("nan"))

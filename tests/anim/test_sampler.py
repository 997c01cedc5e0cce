"""Samplers and clips against the glTF 2.0 formulas evaluated in the test (gltf_raw.spec_sample)."""

from __future__ import annotations

import glob

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import animkit
from animkit.anim.clip import Clip, sample_clips
from animkit.anim.sampler import Sampler, locate
from animkit.anim.track import Track
from gltf_raw import DATA, Raw, same_rotation, spec_sample


def probe_times(tracks, extra=()):
    """Key times, midpoints, quarter points, and times before the first / after the last key."""
    ts = set(extra)
    for tr in tracks:
        k = [float(x) for x in tr.times]
        ts.update(k)
        ts.update(a + f * (b - a) for a, b in zip(k[:-1], k[1:]) for f in (0.25, 0.5, 0.9))
        ts.update([k[0] - 0.5, k[-1] + 0.5, k[0] - 1e-9])
    return np.array(sorted(ts))


def check_clip_against_spec(raw: Raw, animation: int, atol=1e-6):
    tracks = raw.tracks(animation)
    clip = Clip(f"anim{animation}", tracks, raw.rest_pose())
    times = probe_times(tracks)
    poses = clip.sample_many(times)
    for tr in tracks:
        for i, t in enumerate(times):
            expect = spec_sample(tr, float(np.clip(t, clip.start, clip.end)))
            if tr.path == "weights":
                got = poses.weights[tr.node][i]
            else:
                got = getattr(poses, tr.path)[i, tr.node]
            if tr.path == "rotation":
                assert same_rotation(got, expect) == pytest.approx(1.0, abs=atol), (tr.pointer, t)
                assert np.linalg.norm(got) == pytest.approx(1.0, abs=1e-12)
            else:
                np.testing.assert_allclose(got, expect, atol=atol, err_msg=f"{tr.pointer} t={t}")
    return clip, times, poses


# --- InterpolationTest: every STEP / LINEAR / CUBICSPLINE x translation / rotation / scale ---

INTERP = DATA / "InterpolationTest" / "glTF" / "InterpolationTest.gltf"


def test_interpolation_test_covers_every_combination():
    raw = Raw(INTERP)
    combos = set()
    for a in range(len(raw.gltf.animations)):
        for tr in raw.tracks(a):
            combos.add((tr.interpolation, tr.path))
    assert combos == {(i, p) for i in ("STEP", "LINEAR", "CUBICSPLINE") for p in ("translation", "rotation", "scale")}


@pytest.mark.parametrize("animation", range(9))
def test_interpolation_test_matches_spec(animation):
    raw = Raw(INTERP)
    clip, times, poses = check_clip_against_spec(raw, animation)
    # The single-time API gives the same poses as the batched one.
    for i in (0, len(times) // 2, len(times) - 1):
        one = clip.sample(times[i])
        np.testing.assert_array_equal(one.translation, poses.translation[i])
        np.testing.assert_array_equal(one.rotation, poses.rotation[i])
        np.testing.assert_array_equal(one.scale, poses.scale[i])


def test_interpolation_test_cubic_hand_values():
    # At a key the spline equals the stored value, between keys the Hermite blend of Appendix C.
    raw = Raw(INTERP)
    tr = next(tr for a in range(9) for tr in raw.tracks(a)
              if tr.interpolation == "CUBICSPLINE" and tr.path == "translation")
    s = Sampler(tr)
    np.testing.assert_allclose(s.sample(tr.times), tr.values[:, 1], atol=1e-12)
    k, td = 0, tr.times[1] - tr.times[0]
    u = 0.3
    h = np.array([2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2])
    expect = h[0] * tr.values[k, 1] + h[1] * td * tr.values[k, 2] + h[2] * tr.values[k + 1, 1] + h[3] * td * tr.values[k + 1, 0]
    np.testing.assert_allclose(s.sample(tr.times[0] + u * td), expect, atol=1e-12)


# --- sample files with known behaviour ---

def test_animated_cube_spin_direction_follows_plain_sign_rule():
    raw = Raw(DATA / "AnimatedCube" / "glTF" / "AnimatedCube.gltf")
    (tr,) = raw.tracks(0)
    q1, q2 = tr.values[0], tr.values[1]
    assert -1e-6 < np.dot(q1, q2) < 0  # the half-turn keys the sign rule decides
    clip = Clip("cube", [tr], raw.rest_pose())
    expect = [0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5)]
    assert same_rotation(clip.sample(0.5).rotation[0], expect) == pytest.approx(1.0, abs=1e-7)
    loaded = animkit.load(DATA / "AnimatedCube" / "glTF" / "AnimatedCube.gltf").clips[0]
    assert same_rotation(loaded.sample(0.5).rotation[0], expect) == pytest.approx(1.0, abs=1e-7)


def test_box_animated_clamps_before_first_and_after_last_key():
    raw = Raw(DATA / "BoxAnimated" / "glTF" / "BoxAnimated.gltf")
    clip, _, _ = check_clip_against_spec(raw, 0)
    rot = next(tr for tr in clip.tracks if tr.path == "rotation")
    assert rot.times[0] == pytest.approx(1.25) and rot.times[-1] == pytest.approx(2.5)
    early, late = clip.sample(0.0), clip.sample(clip.end)
    assert same_rotation(early.rotation[rot.node], rot.values[0] / np.linalg.norm(rot.values[0])) == pytest.approx(1.0)
    assert same_rotation(late.rotation[rot.node], rot.values[-1] / np.linalg.norm(rot.values[-1])) == pytest.approx(1.0)
    # sample() clamps to the clip range: far outside gives the end values.
    np.testing.assert_array_equal(clip.sample(1e6).translation, late.translation)
    np.testing.assert_array_equal(clip.sample(-1e6).translation, clip.sample(clip.start).translation)


def test_animated_triangle_non_unit_keys_sample_unit():
    raw = Raw(DATA / "AnimatedTriangle" / "glTF" / "AnimatedTriangle.gltf")
    clip, _, poses = check_clip_against_spec(raw, 0)
    np.testing.assert_allclose(np.linalg.norm(poses.rotation, axis=-1), 1.0, atol=1e-12)


@pytest.mark.parametrize("model", ["AnimatedMorphCube", "SimpleMorph"])
def test_morph_weight_animations(model):
    raw = Raw(DATA / model / "glTF" / f"{model}.gltf")
    clip, times, poses = check_clip_against_spec(raw, 0)
    (tr,) = clip.tracks
    assert tr.path == "weights"
    assert poses.weights[tr.node].shape == (times.size, tr.values.shape[-1])


AG = sorted(glob.glob(str(DATA / "asset-generator" / "Animation_*" / "*.gltf")))


@pytest.mark.parametrize("path", AG, ids=lambda p: p.rsplit("/", 1)[-1])
def test_asset_generator_animations(path):
    raw = Raw(path)
    for a in range(len(raw.gltf.animations or [])):
        check_clip_against_spec(raw, a)


def test_asset_generator_clip_starting_at_one_second():
    raw = Raw(DATA / "asset-generator" / "Animation_NodeMisc" / "Animation_NodeMisc_01.gltf")
    clip = Clip("misc01", raw.tracks(0), raw.rest_pose())
    assert clip.start == pytest.approx(1.0)
    assert clip.duration == pytest.approx(clip.end - 1.0)
    (tr,) = clip.tracks
    before = clip.sample(0.0).rotation[0]
    assert same_rotation(before, spec_sample(tr, 1.0)) == pytest.approx(1.0)


def test_channel_without_target_node_is_left_out():
    raw = Raw(DATA / "asset-generator" / "Animation_NodeMisc" / "Animation_NodeMisc_08.gltf")
    assert len(raw.gltf.animations[0].channels) == 2
    check_clip_against_spec(raw, 0)


# --- synthetic tracks: properties for every interpolation x path ---

def random_track(rng, interpolation, path, n_keys, start=0.0):
    times = start + np.cumsum(rng.uniform(0.05, 1.0, n_keys))
    c = {"translation": 3, "scale": 3, "rotation": 4, "weights": 5}[path]
    shape = (n_keys, 3, c) if interpolation == "CUBICSPLINE" else (n_keys, c)
    values = rng.normal(size=shape)
    if path == "rotation" and interpolation != "CUBICSPLINE":
        values /= np.linalg.norm(values, axis=-1, keepdims=True)
    return Track(0, path, times, values, interpolation)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31),
    interpolation=st.sampled_from(["STEP", "LINEAR", "CUBICSPLINE"]),
    path=st.sampled_from(["translation", "rotation", "scale", "weights"]),
    n_keys=st.integers(1, 6),
)
def test_random_tracks_match_spec(seed, interpolation, path, n_keys):
    rng = np.random.default_rng(seed)
    tr = random_track(rng, interpolation, path, n_keys, start=rng.uniform(0, 2))
    s = Sampler(tr)
    times = np.concatenate([probe_times([tr]), rng.uniform(tr.start - 1, tr.end + 1, 20)])
    got = s.sample(times)
    assert got.shape == times.shape + (s.n_components,)
    for t, g in zip(times, got):
        e = spec_sample(tr, float(t))
        if path == "rotation":
            assert same_rotation(g, e) == pytest.approx(1.0, abs=1e-9)
        else:
            np.testing.assert_allclose(g, e, atol=1e-9, rtol=1e-9)


def test_single_key_track_is_constant():
    rng = np.random.default_rng(1)
    for interpolation in ("STEP", "LINEAR", "CUBICSPLINE"):
        tr = random_track(rng, interpolation, "translation", 1, start=0.5)
        key = tr.values[0, 1] if interpolation == "CUBICSPLINE" else tr.values[0]
        np.testing.assert_array_equal(Sampler(tr).sample([-1.0, 0.0, 1.0, 10.0]), np.tile(key, (4, 1)))


def test_step_holds_key_until_next_key_exactly():
    tr = Track(0, "translation", np.array([0.0, 1.0, 2.0]), np.array([[0.0] * 3, [1.0] * 3, [2.0] * 3]), "STEP")
    got = Sampler(tr).sample([0.0, 0.999999, 1.0, 1.5, np.nextafter(2.0, 0.0), 2.0, 3.0])[:, 0]
    np.testing.assert_array_equal(got, [0, 0, 1, 1, 1, 2, 2])


def test_locate_uses_keys_exactly():
    times = np.array([0.0, 0.1, 0.3, 0.7])
    seg, u = locate(times, times)
    np.testing.assert_array_equal(seg, [0, 1, 2, 2])
    np.testing.assert_array_equal(u, [0.0, 0.0, 0.0, 1.0])


def test_sample_clips_later_clip_overrides_per_channel():
    raw = Raw(INTERP)
    rest = raw.rest_pose()
    a = Clip("a", raw.tracks(0), rest)
    b = Clip("b", raw.tracks(1), rest)
    pose = sample_clips([(a, 0.7), (b, 0.3)])
    pa, pb = a.sample(0.7), b.sample(0.3)
    for tr in a.tracks:
        np.testing.assert_array_equal(getattr(pose, tr.path)[tr.node], getattr(pa, tr.path)[tr.node])
    for tr in b.tracks:
        np.testing.assert_array_equal(getattr(pose, tr.path)[tr.node], getattr(pb, tr.path)[tr.node])


def test_sampling_never_mutates_the_rest_pose():
    raw = Raw(INTERP)
    rest = raw.rest_pose()
    before = rest.copy()
    clip = Clip("a", raw.tracks(1), rest)
    clip.sample(0.5).rotation[:] = 0.0
    clip.sample_many([0.1, 0.2]).translation[:] = 7.0
    for name in ("translation", "rotation", "scale"):
        np.testing.assert_array_equal(getattr(rest, name), getattr(before, name))
        np.testing.assert_array_equal(getattr(clip.rest, name), getattr(before, name))


def test_unknown_method_lists_valid_ones():
    raw = Raw(INTERP)
    clip = Clip("a", raw.tracks(0), raw.rest_pose())
    with pytest.raises(ValueError, match="slerp.*nlerp.*matrix-slerp.*euler.*squad"):
        clip.sample(0.5, method="bezier")


# --- the loader's clips (animkit.load) sample like the raw tracks do ---

LOADED = [INTERP] + [DATA / m / "glTF" / f"{m}.gltf" for m in (
    "BoxAnimated", "AnimatedTriangle", "AnimatedCube", "AnimatedMorphCube", "SimpleMorph", "Fox")] + AG


@pytest.mark.filterwarnings("ignore::animkit.AnimkitWarning")  # non-unit keys, channel without node
@pytest.mark.parametrize("path", LOADED, ids=lambda p: str(p).rsplit("/", 1)[-1])
def test_loaded_clips_match_spec(path):
    raw = Raw(path)
    asset = animkit.load(path)
    assert len(asset.clips) == len(raw.gltf.animations or [])
    for a, clip in enumerate(asset.clips):
        tracks = raw.tracks(a)
        times = probe_times(tracks)
        poses = clip.sample_many(times)
        assert poses.batch_shape == times.shape
        for tr in tracks:
            expect = np.array([spec_sample(tr, float(np.clip(t, clip.start, clip.end))) for t in times])
            if tr.path == "weights":
                np.testing.assert_allclose(poses.weights[tr.node], expect, atol=1e-6)
            elif tr.path == "rotation":
                np.testing.assert_allclose(same_rotation(poses.rotation[:, tr.node], expect), 1.0, atol=1e-6)
            else:
                np.testing.assert_allclose(getattr(poses, tr.path)[:, tr.node], expect, atol=1e-6)
        # Non-animated nodes keep the scene's rest values, and the scene is never mutated.
        rest = asset.scene.rest_pose()
        animated = {(tr.node, tr.path) for tr in tracks}
        for n in range(asset.scene.n_nodes):
            if (n, "translation") not in animated:
                np.testing.assert_array_equal(poses.translation[:, n], np.broadcast_to(rest.translation[n], (times.size, 3)))


@pytest.mark.parametrize("method", ["nlerp", "matrix-slerp", "euler", "squad"])
def test_clip_passes_method_and_euler_sequence_to_rotation_tracks(method):
    raw = Raw(INTERP)
    tracks = [tr for a in range(9) for tr in raw.tracks(a)]
    clip = Clip("all", tracks, raw.rest_pose())
    times = np.linspace(clip.start, clip.end, 17)
    poses = clip.sample_many(times, method, euler_seq="ZXY")
    for tr in tracks:
        expect = Sampler(tr).sample(times, method, euler_seq="ZXY")
        np.testing.assert_array_equal(getattr(poses, tr.path)[:, tr.node], expect)

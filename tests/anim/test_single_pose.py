"""The single-pose path (compiled clip tables) against the batched path (NumPy samplers).

``Clip.sample(t)`` runs :mod:`animkit.anim.tables`' kernel; ``Clip.sample_many`` the per-track
NumPy samplers.  On every animated sample file (tests/data, and ../shared/gltf-samples when it
is there) both must give the same pose, world matrices and joint matrices at 20 times.
"""

from __future__ import annotations

import json
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.anim.clip import Clip
from animkit.anim.pose import Pose
from animkit.anim.skinning import joint_matrices
from animkit.anim.track import Track
from animkit.errors import AnimationError, AnimkitError, AnimkitWarning

DATA = Path(__file__).resolve().parents[1] / "data"
SHARED = Path(__file__).resolve().parents[3] / "shared" / "gltf-samples"
TOL = 1e-12


def _json_of(path: Path) -> dict:
    if path.suffix == ".glb":
        raw = path.read_bytes()
        (length,) = struct.unpack_from("<I", raw, 12)
        return json.loads(raw[20:20 + length])
    return json.loads(path.read_text())


def animated_files() -> list:
    """One file per animated sample: tests/data's, then the shared samples tests/data lacks."""
    found = {}
    for root in (DATA, SHARED):
        if not root.is_dir():
            continue
        for path in sorted(root.rglob("*.gl*")):
            if path.suffix not in (".gltf", ".glb") or path.name in found:
                continue
            if path.parent.name in ("glTF-Embedded", "glTF-Draco", "glTF-Meshopt", "glTF-KTX-BasisU"):
                continue
            try:
                doc = _json_of(path)
            except (ValueError, OSError, struct.error):
                continue
            if doc.get("animations"):
                found[path.name] = path
    return list(found.values())


FILES = animated_files()


def load_quietly(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        try:
            return animkit.load(path)
        except AnimkitError as exc:  # the invalid-input samples are the loader's business
            pytest.skip(f"{path.name} does not load: {exc}")


def times_of(clip: Clip) -> np.ndarray:
    """20 times: before, after and across the clip, and exactly on keys (segment boundaries)."""
    keys = np.unique(np.concatenate([track.times for track in clip.tracks])) if clip.tracks else np.zeros(1)
    pick = keys[np.linspace(0, keys.size - 1, 6).astype(int)]
    span = max(clip.duration, 1e-3)
    inner = np.linspace(clip.start, clip.end, 12) + span * 0.0137
    return np.concatenate([[clip.start - 0.5, clip.end + 0.5], pick, inner])


def assert_same_pose(one: Pose, many: Pose, i: int, where: str) -> None:
    for name in ("translation", "rotation", "scale"):
        np.testing.assert_allclose(getattr(one, name), getattr(many, name)[i], rtol=0, atol=TOL,
                                   err_msg=f"{where} {name}")
    assert one.weights.keys() == many.weights.keys(), where
    for node, w in many.weights.items():
        np.testing.assert_allclose(one.weights[node], w[i], rtol=0, atol=TOL, err_msg=f"{where} weights {node}")
    assert one.properties.keys() == many.properties.keys(), where
    for key, value in many.properties.items():
        np.testing.assert_allclose(one.properties[key], value[i], rtol=0, atol=TOL, err_msg=f"{where} {key}")


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_single_pose_equals_batched(path):
    asset = load_quietly(path)
    scene = asset.scene
    for clip in asset.clips:
        times = times_of(clip)
        assert times.size == 20
        many = clip.sample_many(times)
        world_many = scene.world_matrices(many)
        for i, t in enumerate(times):
            where = f"{path.name} clip {clip.name!r} t={t!r}"
            one = clip.sample(t)
            assert one.batch_shape == ()
            assert_same_pose(one, many, i, where)
            world = scene.world_matrices(one)
            np.testing.assert_allclose(world, world_many[i], rtol=0, atol=TOL * max(1.0, np.abs(world).max()),
                                       err_msg=where)
            for skin in asset.skins:
                np.testing.assert_allclose(joint_matrices(world, skin), joint_matrices(world_many[i], skin),
                                           rtol=0, atol=TOL * max(1.0, np.abs(world).max()), err_msg=where)


def test_the_compiled_path_is_taken():
    asset = animkit.load(DATA / "CesiumMan" / "glTF" / "CesiumMan.gltf")
    clip = asset.clips[0]
    clip.sample(0.5)
    assert clip.tables is not None
    assert clip.tables.channels.shape[0] == len(clip.tracks)


def two_track_clip():
    rest = Pose(np.zeros((2, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)), np.ones((2, 3)), {1: np.array([0.25, 0.5])})
    return Clip("c", [
        Track(0, "translation", np.array([0.0, 1.0, 3.0]), np.array([[0.0, 0, 0], [1.0, 2, 3], [0.0, 0, 0]]), "STEP"),
        Track(1, "weights", np.array([1.0, 2.0]), np.array([[0.0, 1.0], [1.0, 0.0]]), "LINEAR"),
        # a later track of the same channel wins, in both paths
        Track(0, "translation", np.array([2.0, 4.0]), np.array([[5.0, 5, 5], [7.0, 7, 7]]), "LINEAR"),
    ], rest)


def test_hand_checked_step_weights_and_override():
    clip = two_track_clip()
    one = clip.sample(1.5)
    np.testing.assert_array_equal(one.translation[0], [5.0, 5, 5])  # clamped second track wins
    np.testing.assert_array_equal(one.translation[1], [0.0, 0, 0])
    np.testing.assert_allclose(one.weights[1], [0.5, 0.5], atol=1e-15)
    assert_same_pose(one, clip.sample_many([1.5]), 0, "override")


def test_poses_are_independent_and_rest_untouched():
    clip = two_track_clip()
    a = clip.sample(1.5)
    a.translation[:] = 99.0
    a.weights[1][:] = 99.0
    b = clip.sample(1.5)
    assert b.translation[0, 0] == 5.0 and b.weights[1][0] == 0.5
    assert clip.rest.weights[1][0] == 0.25


@pytest.mark.parametrize("method", ["nlerp", "matrix-slerp", "euler", "squad"])
def test_other_methods_agree_with_batched(method):
    asset = animkit.load(DATA / "Fox" / "glTF" / "Fox.gltf")
    clip = asset.clips[1]
    times = np.linspace(clip.start, clip.end, 5)
    many = clip.sample_many(times, method)
    for i, t in enumerate(times):
        assert_same_pose(clip.sample(t, method), many, i, method)


@pytest.mark.parametrize("bad", [np.nan, "soon", None, [0.1, 0.2]])
def test_bad_times_raise_animation_error(bad):
    clip = two_track_clip()
    with pytest.raises(AnimationError):
        clip.sample(bad)


def test_bad_method_and_nan_batches_raise_animation_error():
    clip = two_track_clip()
    with pytest.raises(AnimkitError, match="rotation method"):
        clip.sample(0.5, method="bogus")
    with pytest.raises(AnimkitError, match="NaN"):
        clip.sample_many([0.0, np.nan])
    with pytest.raises(AnimkitError, match="NaN"):
        clip.samplers[0].sample(np.array([0.5, np.nan]))
    assert issubclass(AnimationError, ValueError)  # what these raised before


@pytest.mark.parametrize("seed", range(6))
def test_random_clips_of_every_kind(seed):
    """Seeded random clips: every path and interpolation, one- and two-key tracks, shared and
    separate key times, channels driven twice; single poses equal the batched ones."""
    rng = np.random.default_rng(seed)
    n_nodes = 6
    rest = Pose(rng.normal(size=(n_nodes, 3)), _unit(rng.normal(size=(n_nodes, 4))), rng.uniform(0.5, 2, (n_nodes, 3)),
                {2: rng.uniform(size=3), 4: rng.uniform(size=2)})
    shared = np.sort(rng.uniform(0.0, 3.0, 7))
    tracks = []
    for _ in range(14):
        path = str(rng.choice(["translation", "rotation", "scale", "weights"]))
        interpolation = str(rng.choice(["STEP", "LINEAR", "CUBICSPLINE"]))
        node = int(rng.choice([2, 4])) if path == "weights" else int(rng.integers(n_nodes))
        times = shared if rng.random() < 0.5 else np.sort(rng.uniform(-0.5, 3.5, int(rng.choice([1, 2, 5]))))
        width = {"translation": 3, "rotation": 4, "scale": 3, "weights": rest.weights.get(node, np.zeros(0)).size}[path]
        shape = (times.size, 3, width) if interpolation == "CUBICSPLINE" else (times.size, width)
        values = rng.normal(size=shape)
        if path == "rotation" and interpolation != "CUBICSPLINE":
            values = _unit(values)
        tracks.append(Track(node, path, times, values, interpolation))
    clip = Clip("random", tracks, rest)
    assert clip.tables is not None and clip.tables.channels.shape[0] == len(tracks)
    times = np.concatenate([rng.uniform(-1.0, 4.0, 12), shared[:4], [clip.start, clip.end]])
    many = clip.sample_many(times)
    for i, t in enumerate(times):
        assert_same_pose(clip.sample(t), many, i, f"seed {seed} t={t!r}")


def _unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@pytest.mark.parametrize("seed", range(8))
def test_rest_runs_are_exactly_what_no_channel_writes(seed):
    """The kernel copies the rest pose only where no channel writes: ``_unwritten``'s runs against
    a mask marked channel by channel (overlapping, repeated and block-edge channels)."""
    from animkit.anim.tables import _unwritten

    rng = np.random.default_rng(seed)
    n, n_weights = int(rng.integers(0, 5)), int(rng.integers(0, 6))
    sizes = [3 * n, 4 * n, 3 * n, n_weights]
    blocks = np.array([(sum(sizes[:p]), sizes[p]) for p in range(4)], dtype=np.int64)
    channels = []
    for _ in range(int(rng.integers(0, 9))):
        path = int(rng.choice([p for p in range(4) if sizes[p]])) if any(sizes) else None
        if path is None:
            break
        width = (3, 4, 3)[path] if path < 3 else int(rng.integers(1, n_weights + 1))
        offset = width * int(rng.integers(n)) if path < 3 else int(rng.integers(n_weights - width + 1))
        channels.append((path, 0, 0, 0, width, offset))
    channels = np.array(channels, dtype=np.int64).reshape(-1, 6)
    written = np.zeros(sum(sizes), dtype=bool)
    for path, _, _, _, width, offset in channels:
        written[blocks[path, 0] + offset:blocks[path, 0] + offset + width] = True
    runs = _unwritten(channels, blocks)
    assert runs.dtype == np.int64 and runs.shape[1] == 3
    copied = np.zeros(sum(sizes), dtype=int)
    for block, start, length in runs:
        assert length > 0 and 0 <= start and start + length <= blocks[block, 1]  # within one block
        copied[blocks[block, 0] + start:blocks[block, 0] + start + length] += 1
    np.testing.assert_array_equal(copied, ~written)  # every unwritten value once, no written one
    ends = {(b, s + k) for b, s, k in runs.tolist()}
    assert not any((b, s) in ends for b, s, _ in runs.tolist())  # maximal: no run starts where another ends

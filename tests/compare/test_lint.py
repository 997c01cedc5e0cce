"""animkit lint: findings on raw keys read here with struct, and --fix copies that sample equal poses."""

from __future__ import annotations

import argparse
import base64
import json
import shutil
import struct
import warnings
from pathlib import Path

import numpy as np
import pygltflib
import pytest

import animkit
from animkit.compare import lint

DATA = Path(__file__).resolve().parents[1] / "data"
CUBE = DATA / "AnimatedCube" / "glTF" / "AnimatedCube.gltf"
INVARIANT_METHODS = ("slerp", "nlerp", "matrix-slerp", "squad")


def raw_rotation_keys(gltf_path):
    """The rotation sampler output of a .gltf with an external .bin, decoded with struct."""
    doc = json.loads(Path(gltf_path).read_text())
    sampler = doc["animations"][0]["samplers"][doc["animations"][0]["channels"][0]["sampler"]]
    acc = doc["accessors"][sampler["output"]]
    view = doc["bufferViews"][acc["bufferView"]]
    data = (Path(gltf_path).parent / doc["buffers"][view["buffer"]]["uri"]).read_bytes()
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    flat = struct.unpack_from(f"<{4 * acc['count']}f", data, start)
    return np.array(flat).reshape(-1, 4)


def run_lint(argv):
    parser = argparse.ArgumentParser()
    lint.add_arguments(parser)
    return lint.run(parser.parse_args(argv))


def test_finds_the_flipped_signs_of_animated_cube():
    keys = raw_rotation_keys(CUBE)
    dots = np.einsum("ij,ij->i", keys[:-1], keys[1:])
    expected = (np.flatnonzero(dots < 0) + 1).tolist()
    assert expected == [1, 2]
    _, findings = lint.lint(CUBE)
    flips = [f for f in findings if f.code == "KEY_SIGN_FLIP"]
    assert [f.key for f in flips] == expected
    assert all(f.fixable and f.pointer == "/animations/0/channels/0" for f in flips)
    # Key 1 is a half turn about +y stored a hair past 180°: slerp goes the other way round.
    assert "about (0, 1, 0)" in flips[0].message and "about (0, -1, 0)" in flips[0].message
    assert [f.key for f in findings if f.code == "HALF_TURN_SPAN"] == [1, 2]


def sample_all(asset, methods=INVARIANT_METHODS):
    clip = asset.clips[0]
    times = np.linspace(clip.start, clip.end, 97)
    return {m: clip.sample_many(times, m).rotation for m in methods}


def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", animkit.AnimkitWarning)
        return animkit.load(path)


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_fix_writes_a_self_contained_copy_with_equal_poses(tmp_path, suffix):
    out = tmp_path / f"fixed{suffix}"
    assert run_lint([str(CUBE), "--fix", "-o", str(out)]) == 0
    original, fixed = load_quiet(CUBE), load_quiet(out)
    a, b = sample_all(original), sample_all(fixed)
    for m in INVARIANT_METHODS:
        # Equal rotations up to quaternion sign: |q·r| = 1.
        np.testing.assert_allclose(np.abs(np.einsum("...i,...i->...", a[m], b[m])), 1.0, atol=1e-12, err_msg=m)
    # The copy stands alone (buffers merged, images embedded) and its keys are sign-aligned,
    # as pygltflib reads them.
    assert len(fixed.images) == len(original.images)
    for x, y in zip(fixed.images, original.images):
        np.testing.assert_array_equal(x, y)
    g = pygltflib.GLTF2().load(str(out))
    acc = g.accessors[g.animations[0].samplers[0].output]
    view = g.bufferViews[acc.bufferView]
    blob = g.binary_blob() if suffix == ".glb" else base64.b64decode(g.buffers[0].uri.split(",", 1)[1])
    keys = np.frombuffer(blob, "<f4", acc.count * 4, view.byteOffset + (acc.byteOffset or 0)).reshape(-1, 4)
    assert np.all(np.einsum("ij,ij->i", keys[:-1], keys[1:]) >= 0)
    _, findings = lint.lint(out)
    assert not [f for f in findings if f.code == "KEY_SIGN_FLIP"]


def write_gltf(path, rotations, interpolation="LINEAR"):
    """One node with one rotation channel; keys (K, 4) or, for CUBICSPLINE, (K, 3, 4)."""
    values = np.asarray(rotations, np.float32).reshape(-1, 4)
    k = values.shape[0] // (3 if interpolation == "CUBICSPLINE" else 1)
    times = np.arange(k, dtype=np.float32)
    blob = times.tobytes() + values.tobytes()
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "n"}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteLength": times.nbytes},
                        {"buffer": 0, "byteOffset": times.nbytes, "byteLength": values.nbytes}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": k, "type": "SCALAR",
                       "min": [0.0], "max": [float(k - 1)]},
                      {"bufferView": 1, "componentType": 5126, "count": values.shape[0], "type": "VEC4"}],
        "animations": [{"samplers": [{"input": 0, "output": 1, "interpolation": interpolation}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}],
    }
    Path(path).write_text(json.dumps(doc))
    return path


def axis_angle(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    h = np.radians(degrees) / 2
    return np.append(axis * np.sin(h), np.cos(h))


def test_non_unit_keys_and_sign_flip_fixed_and_normalized(tmp_path):
    q0 = axis_angle([0, 0, 1], 0)
    q1 = -axis_angle([0, 0, 1], 100) * 1.01  # stored negated and 1 % long
    q2 = axis_angle([0, 1, 0], 60)
    src = write_gltf(tmp_path / "bad.gltf", [q0, q1, q2])
    _, findings = lint.lint(src)
    codes = sorted((f.code, f.key) for f in findings)
    assert codes == [("KEY_SIGN_FLIP", 1), ("KEY_SIGN_FLIP", 2), ("NON_UNIT_KEY", 1)]
    assert run_lint([str(src)]) == 1
    out = tmp_path / "good.glb"
    assert run_lint([str(src), "--fix", "-o", str(out)]) == 0
    assert lint.lint(out)[1] == []
    a, b = sample_all(load_quiet(src)), sample_all(load_quiet(out))
    for m in INVARIANT_METHODS:
        np.testing.assert_allclose(np.abs(np.einsum("...i,...i->...", a[m], b[m])), 1.0, atol=1e-6, err_msg=m)


def test_cubic_tangents_off_the_sphere(tmp_path):
    q0, q1 = axis_angle([1, 0, 0], 0), axis_angle([1, 0, 0], 90)
    # On-sphere tangents: the derivative of q(t) = (sin(θt/2) x, cos(θt/2)) is orthogonal to q.
    good = lambda q, theta: theta / 2 * np.array([q[3], 0, 0, -q[0]])  # noqa: E731
    t0, t1 = good(q0, np.pi / 2), good(q1, np.pi / 2)
    bad_out = t0 + 0.3 * q0  # a radial component: the curve swells off the sphere
    src = write_gltf(tmp_path / "cubic.gltf", [[t0, q0, bad_out], [t1, q1, t1]], "CUBICSPLINE")
    _, findings = lint.lint(src)
    off = [(f.key, "out-tangent" in f.message) for f in findings if f.code == "TANGENT_OFF_SPHERE"]
    assert off == [(0, True)]
    assert all(not f.fixable for f in findings)


def test_json_output_and_refusals(tmp_path, capsys):
    assert run_lint([str(CUBE), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["rotation_channels"] == 1
    assert {f["code"] for f in data["findings"]} == {"KEY_SIGN_FLIP", "HALF_TURN_SPAN"}
    assert run_lint(["robot_arm"]) == 0
    with pytest.raises(ValueError):
        run_lint([str(CUBE), "--fix"])
    copy = tmp_path / "AnimatedCube.gltf"
    shutil.copytree(CUBE.parent, tmp_path, dirs_exist_ok=True)
    with pytest.raises(ValueError):
        run_lint([str(copy), "--fix", "-o", str(copy)])

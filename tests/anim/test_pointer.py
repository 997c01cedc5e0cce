"""KHR_animation_pointer: resolution, sampling and warnings, against the raw files.

The oracle reads the generated files in tests/data/pointer with json + base64 + numpy (not
animkit; tests/anim/pointer_raw.py) and evaluates the spec's interpolation one time at a time
(tests/anim/gltf_raw.py's ``spec_sample``).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.anim.properties import (OBJECT_MODEL, TYPES, WARNING_CODES, PointerProblem, resolve, split_pointer,
                                     template_of)
from animkit.errors import AnimkitWarning

from gltf_raw import same_rotation, spec_sample
from pointer_raw import POINTER_DIR, RawDoc, gen

FILES = ["color_step.gltf", "texture_transform.gltf", "camera_zoom.gltf", "light_ramp.gltf",
         "visibility.gltf", "rotation_pointer.gltf", "invalid_pointers.gltf"]


def load(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(POINTER_DIR / name)


def times_for(raw_tracks, n=23):
    """Key times, midpoints and a grid past both ends."""
    keys = np.unique(np.concatenate([t.times for t in raw_tracks]))
    mids = (keys[1:] + keys[:-1]) / 2
    return np.unique(np.concatenate([keys, mids, np.linspace(keys[0] - 0.5, keys[-1] + 0.5, n)]))


def test_committed_files_equal_the_generator():
    for name, data in gen.files().items():
        assert (POINTER_DIR / name).read_bytes() == data, name


@pytest.mark.parametrize("name", FILES[:-1])
def test_pointer_values_equal_the_spec_on_raw_data(name):
    asset = load(name)
    raw = RawDoc(POINTER_DIR / name)
    _check_against_raw(name, asset, raw)


def test_pointer_values_from_glb_equal_the_spec(tmp_path):
    path = tmp_path / "color_step.glb"
    path.write_bytes(gen.color_step().glb())
    _check_against_raw("color_step.glb", load(path), RawDoc(path))


def _check_against_raw(name, asset, raw):
    assert not [w for w in asset.warnings if "POINTER" in (w.code or "")]
    checked = 0
    for a, clip in enumerate(asset.clips):
        channels = [ch for ch in raw.channels(a) if ch[1] is not None]
        ts = times_for([ch[4] for ch in raw.channels(a)])
        batch = clip.sample_many(ts)
        for k, t in enumerate(ts):
            pose = clip.sample(float(t))
            tc = min(max(float(t), clip.start), clip.end)
            for c, pointer, path, _, track in channels:
                expected = spec_sample(track, tc)
                tokens = pointer.split("/")
                if tokens[1] == "nodes" and tokens[3] in ("translation", "rotation", "scale"):
                    got = getattr(pose, tokens[3])[int(tokens[2])]
                    got_batch = getattr(batch, tokens[3])[k, int(tokens[2])]
                else:
                    got, got_batch = pose.properties[pointer], batch.properties[pointer][k]
                    if track.values.shape[-1] == 1 and "weights" not in pointer:
                        assert np.shape(got) == ()  # scalar properties are scalars
                        expected = expected[0]
                    if pointer.endswith("/visible"):
                        assert got.dtype == bool
                        expected = expected != 0
                if path == "rotation":
                    np.testing.assert_allclose(same_rotation(got, expected), 1.0, atol=1e-6)
                else:
                    np.testing.assert_allclose(got, expected, atol=1e-6, err_msg=f"{name} {pointer} t={t}")
                np.testing.assert_allclose(got_batch, got, atol=1e-12)
                checked += 1
    assert checked > 20


def test_rotation_by_pointer_equals_rotation_by_path_for_every_method():
    asset = load("rotation_pointer.gltf")
    by_path, by_pointer = asset.clips[0], asset.clips[1]
    assert [t.path for t in by_pointer.tracks] == ["rotation", "translation"]
    assert [t.target for t in by_pointer.tracks] == ["/nodes/0/rotation", "/nodes/0/translation"]
    ts = np.linspace(-0.2, 3.2, 61)
    for method in ("slerp", "nlerp", "matrix-slerp", "euler", "squad"):
        a, b = by_path.sample_many(ts, method=method), by_pointer.sample_many(ts, method=method)
        np.testing.assert_array_equal(a.rotation, b.rotation)
        np.testing.assert_array_equal(a.translation, b.translation)
        assert b.properties == {}  # node TRS by pointer feed the pose's arrays only
        np.testing.assert_array_equal(by_pointer.sample(1.1, method=method).rotation,
                                      by_path.sample(1.1, method=method).rotation)


def test_morph_weight_pointers_drive_the_nodes_weights():
    asset = load("rotation_pointer.gltf")
    raw = RawDoc(POINTER_DIR / "rotation_pointer.gltf")
    clip = asset.clips[2]
    (_, _, _, _, mesh_w), (_, _, _, _, elem), _ = list(raw.channels(2))
    mesh_w.values = mesh_w.values.reshape(-1, 3)
    own = np.array(raw.json["nodes"][2]["weights"])
    for t in np.linspace(-0.5, 3.5, 17):
        pose = clip.sample(t)
        tc = min(max(t, clip.start), clip.end)
        expected = spec_sample(mesh_w, tc)
        np.testing.assert_allclose(pose.weights[1], expected, atol=1e-6)  # node 1 has no weights: the mesh's
        np.testing.assert_allclose(pose.properties["/meshes/1/weights"], expected, atol=1e-6)
        want = own.copy()
        want[1] = spec_sample(elem, tc)[0]  # node 2 keeps its own weights, element 1 animated
        np.testing.assert_allclose(pose.weights[2], want, atol=1e-6)
    batch = clip.sample_many(np.linspace(0, 3, 7))
    assert batch.weights[1].shape == (7, 3) and batch.weights[2].shape == (7, 3)
    assert batch.properties["/nodes/2/weights/1"].shape == (7,)


def test_clip_of_only_pointer_channels_lasts_its_longest_sampler_input():
    for name in ("color_step.gltf", "texture_transform.gltf", "light_ramp.gltf"):
        asset = load(name)
        raw = RawDoc(POINTER_DIR / name)
        ends = [tr.times[-1] for *_, tr in raw.channels(0)]
        starts = [tr.times[0] for *_, tr in raw.channels(0)]
        clip = asset.clips[0]
        assert all(t.path == "pointer" for t in clip.tracks)
        assert clip.end == pytest.approx(max(ends), abs=1e-7)
        assert clip.start == pytest.approx(min(starts), abs=1e-7)
        assert asset.summary()["animations"][0]["end"] == pytest.approx(max(ends), abs=1e-7)
    assert load("color_step.gltf").clips[0].duration == pytest.approx(4.0)


def test_invalid_pointers_warn_with_their_codes_and_the_rest_plays():
    with pytest.warns(AnimkitWarning) as record:
        asset = animkit.load(POINTER_DIR / "invalid_pointers.gltf")
    found = [(w.pointer, w.code) for w in asset.warnings]
    expected = [(f"/animations/0/channels/{k + 1}", code) for k, (_, code) in enumerate(gen.INVALID)]
    assert found == expected
    assert {w.message.code for w in record} >= {code for _, code in gen.INVALID}
    assert set(code for _, code in gen.INVALID) <= set(WARNING_CODES)
    for w, (pointer, _) in zip(asset.warnings, gen.INVALID):
        assert w.startswith(f"{w.pointer}: ") and (pointer is None or repr(pointer) in w)
    clip = asset.clips[0]
    assert [t.target for t in clip.tracks] == ["/materials/0/pbrMetallicRoughness/baseColorFactor"]
    assert clip.duration == pytest.approx(2.0)
    raw = RawDoc(POINTER_DIR / "invalid_pointers.gltf")
    (_, _, _, _, track), *_ = raw.channels(0)
    for t in (0.0, 0.5, 1.7, 2.0):
        np.testing.assert_allclose(clip.sample(t).properties[clip.tracks[0].target], spec_sample(track, t),
                                   atol=1e-6)


def test_strict_load_keeps_invalid_pointers_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        try:
            asset = animkit.load(POINTER_DIR / "invalid_pointers.gltf", strict=True)
        except TypeError:
            pytest.skip("load has no strict= yet")
    assert len(asset.warnings) == len(gen.INVALID)


def test_rfc6901_tokens_and_templates():
    assert split_pointer("/a~1b/c~0d/~01") == ("a/b", "c~d", "~1")
    assert split_pointer("/materials/10/alphaCutoff") == ("materials", "10", "alphaCutoff")
    assert template_of(split_pointer("/materials/10/alphaCutoff")) == "/materials/{}/alphaCutoff"
    assert template_of(("nodes", "01", "scale")) == "/nodes/01/scale"  # leading zero: not an index
    for bad in ("materials/0", "", "/a~2", "/a~", 7):
        with pytest.raises(PointerProblem) as info:
            split_pointer(bad)
        assert info.value.code == "ANIMATION_POINTER_SYNTAX"


def test_object_model_table_shapes():
    assert all(kind in TYPES for kind, _ in OBJECT_MODEL.values())
    # The core table of the Object Model spec: 22 templates (8 camera, 7 material, 2+2 weights, TRS).
    core = [t for t in OBJECT_MODEL if t.split("/")[1] in ("cameras", "materials", "meshes", "nodes")
            and "extensions" not in t]
    assert len(core) == 22
    # KHR_texture_transform on all 5 core texture slots and every extension texture (3 each)
    tt = [t for t in OBJECT_MODEL if "KHR_texture_transform" in t]
    assert len(tt) % 3 == 0 and len([t for t in tt if "/extensions/KHR_materials" not in t
                                     and "/extensions/ADOBE" not in t]) == 15


def _doc_scene():
    asset = load("camera_zoom.gltf")
    return asset.scene, asset.meshes


@pytest.mark.parametrize("doc, pointer, code", [
    ({"materials": [{}]}, "/materials/0/pbrMetallicRoughness/metallicFactor", "ANIMATION_POINTER_UNDEFINED_PROPERTY"),
    ({"materials": [{"pbrMetallicRoughness": {}}]}, "/materials/0/pbrMetallicRoughness/metallicFactor", None),
    ({"materials": [{}]}, "/materials/0/alphaCutoff", None),
    ({"materials": [{}]}, "/materials/1/alphaCutoff", "ANIMATION_POINTER_INDEX_OUT_OF_RANGE"),
    ({}, "/materials/0/alphaCutoff", "ANIMATION_POINTER_UNKNOWN_OBJECT"),
    ({"materials": [{}]}, "/materials/0/doubleSided", "ANIMATION_POINTER_NOT_ANIMATABLE"),
    ({"materials": [{"extensions": {"KHR_materials_emissive_strength": {}}}]},
     "/materials/0/extensions/KHR_materials_emissive_strength/emissiveStrength", None),
    ({"materials": [{"emissiveTexture": {"index": 0}}]},
     "/materials/0/emissiveTexture/extensions/KHR_texture_transform/offset", "ANIMATION_POINTER_UNDEFINED_PROPERTY"),
    ({"cameras": [{"perspective": {"yfov": 1, "znear": 0.1, "zfar": 9}}]}, "/cameras/0/perspective/zfar", None),
    ({"cameras": [{"perspective": {"yfov": 1, "znear": 0.1}}]}, "/cameras/0/perspective/aspectRatio",
     "ANIMATION_POINTER_UNDEFINED_PROPERTY"),
    ({"extensions": {"KHR_lights_punctual": {"lights": [{"type": "point"}]}}},
     "/extensions/KHR_lights_punctual/lights/0/range", "ANIMATION_POINTER_UNDEFINED_PROPERTY"),
    ({"extensions": {"KHR_lights_punctual": {"lights": [{"type": "point"}]}}},
     "/extensions/KHR_lights_punctual/lights/0/type", "ANIMATION_POINTER_NOT_ANIMATABLE"),
    ({"extensions": {"KHR_lights_punctual": {"lights": [{"type": "point"}]}}},
     "/extensions/KHR_lights_punctual/lights/3/color", "ANIMATION_POINTER_INDEX_OUT_OF_RANGE"),
    ({"nodes": [{}]}, "/nodes/0/extensions/KHR_node_visibility/visible", "ANIMATION_POINTER_UNDEFINED_PROPERTY"),
    ({"nodes": [{"extensions": {"KHR_node_visibility": {}}}]}, "/nodes/0/extensions/KHR_node_visibility/visible",
     None),
    ({"nodes": [{}]}, "/nodes/0/children", "ANIMATION_POINTER_NOT_ANIMATABLE"),
    ({"nodes": [{}]}, "/nodes/9/translation", "ANIMATION_POINTER_INDEX_OUT_OF_RANGE"),
    ({"materials": [{}]}, "/materials/0/extras/x", "ANIMATION_POINTER_NOT_ANIMATABLE"),
])
def test_resolve_defaults_indices_and_codes(doc, pointer, code):
    scene, meshes = _doc_scene()
    if code is None:
        target = resolve(doc, pointer, scene, meshes)
        assert target.target == pointer and target.kind == OBJECT_MODEL[template_of(split_pointer(pointer))][0]
    else:
        with pytest.raises(PointerProblem) as info:
            resolve(doc, pointer, scene, meshes)
        assert info.value.code == code


def test_array_and_element_claims_conflict_elements_do_not():
    asset = load("rotation_pointer.gltf")
    doc = RawDoc(POINTER_DIR / "rotation_pointer.gltf").json

    def claims(p):
        return resolve(doc, p, asset.scene, asset.meshes).claims()

    whole_conflicts, whole_taken = claims("/meshes/1/weights")
    e0_conflicts, e0_taken = claims("/meshes/1/weights/0")
    e1_conflicts, e1_taken = claims("/meshes/1/weights/1")
    assert e0_conflicts & whole_taken and whole_conflicts & e0_taken  # array vs element, either order
    assert not e0_conflicts & e1_taken and not e1_conflicts & e0_taken  # two elements are fine
    n_conflicts, n_taken = claims("/nodes/2/weights/1")
    assert n_conflicts & {(2, "weights")}  # vs a plain `path: weights` channel of node 2
    assert claims("/nodes/0/rotation")[1] == {(0, "rotation")}
    with pytest.raises(PointerProblem) as info:
        resolve(doc, "/meshes/1/weights/3", asset.scene, asset.meshes)
    assert info.value.code == "ANIMATION_POINTER_INDEX_OUT_OF_RANGE"


def test_info_lists_pointer_channels():
    info = load("rotation_pointer.gltf").summary()
    by_name = {a["name"]: a for a in info["animations"]}
    assert by_name["by_path"]["pointers"] == []
    assert [(p["channel"], p["pointer"], p["type"], p["interpolation"], p["keys"])
            for p in by_name["weights"]["pointers"]] == [
        ("/animations/2/channels/0", "/meshes/1/weights", "float[]", "LINEAR", 4),
        ("/animations/2/channels/1", "/nodes/2/weights/1", "float", "LINEAR", 2)]
    assert [p["pointer"] for p in by_name["by_pointer"]["pointers"]] == ["/nodes/0/rotation", "/nodes/0/translation"]
    from animkit.io.summary import format_summary

    text = format_summary(info)
    assert "    pointer /meshes/1/weights (float[], LINEAR, 4 keys)" in text.splitlines()


def test_lint_reports_invalid_pointers_and_checks_rotation_pointers():
    from animkit.compare.lint import lint

    channels, findings = lint(POINTER_DIR / "invalid_pointers.gltf")
    assert [(f.code, f.pointer) for f in findings] == [(code, f"/animations/0/channels/{k + 1}")
                                                       for k, (_, code) in enumerate(gen.INVALID)]
    channels, findings = lint(POINTER_DIR / "rotation_pointer.gltf")
    # the same keys by path and by pointer: the same findings (the sign flip before the last key)
    assert [ch.pointer for ch in channels] == ["/animations/0/channels/0", "/animations/1/channels/0"]
    assert [(f.code, f.key) for f in findings if f.pointer.startswith("/animations/0/")] == \
        [(f.code, f.key) for f in findings if f.pointer.startswith("/animations/1/")] == [("KEY_SIGN_FLIP", 3)]


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_writer_round_trip_keeps_pointer_channels(tmp_path, suffix):
    from animkit.io.writer import write

    for name in FILES:
        asset = load(name)
        out = tmp_path / (Path(name).stem + suffix)
        write(asset, out, clips=asset.clips)  # the re-serializing path: every track written again
        back = load(out)
        before = [[ch["target"] for ch in a["channels"]] for a in RawDoc(POINTER_DIR / name).json["animations"]]
        after = [[ch["target"] for ch in a["channels"]] for a in RawDoc(out).json["animations"]]
        if name != "invalid_pointers.gltf":
            assert after == before, name  # pointer targets written back unchanged
        for a, b in zip(asset.clips, back.clips):
            assert [(t.path, getattr(t, "target", None)) for t in a.tracks] == \
                [(t.path, getattr(t, "target", None)) for t in b.tracks]
            ts = np.linspace(a.start - 0.3, a.end + 0.3, 29)
            pa, pb = a.sample_many(ts), b.sample_many(ts)
            assert pa.properties.keys() == pb.properties.keys()
            for key in pa.properties:
                np.testing.assert_array_equal(pa.properties[key], pb.properties[key])
            np.testing.assert_array_equal(pa.rotation, pb.rotation)


def test_mutated_pointer_channels_only_warn(tmp_path):
    """Seeded mutations of the pointer strings, targets and samplers: warnings or GltfErrors, never INTERNAL."""
    rng = np.random.default_rng(7)
    doc = RawDoc(POINTER_DIR / "rotation_pointer.gltf").json
    base = json.dumps(doc)
    pieces = ["nodes", "meshes", "materials", "cameras", "weights", "rotation", "extensions", "0", "1", "2", "3",
              "99", "-1", "01", "~0", "~1", "~", "", "KHR_node_visibility", "visible", "translation", "x"]
    outcomes = set()
    for k in range(60):
        d = json.loads(base)
        ch = d["animations"][1 + k % 2]["channels"][int(rng.integers(2))]
        choice = k % 4
        if choice < 2:
            pointer = "/" + "/".join(rng.choice(pieces, size=int(rng.integers(1, 5))))
            ch["target"] = {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": pointer}}}
        elif choice == 2:
            odd = [None, 5, [], {"KHR_animation_pointer": 3}, {"KHR_animation_pointer": {"pointer": 7}}]
            ch["target"]["extensions"] = odd[int(rng.integers(len(odd)))]
        else:
            ch["target"]["node"] = int(rng.integers(-1, 5))
        path = tmp_path / f"m{k}.gltf"
        path.write_text(json.dumps(d))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AnimkitWarning)
                asset = animkit.load(path)
            for clip in asset.clips:
                clip.sample_many(np.linspace(-1, 4, 5))
            outcomes.add("loaded")
        except animkit.AnimkitError as err:
            assert getattr(err, "code", None) != "INTERNAL", err
            outcomes.add(getattr(err, "code", "error"))
    assert "loaded" in outcomes, outcomes


@pytest.mark.parametrize("name", FILES)
def test_single_pose_property_table_equals_the_batched_path_exactly(name):
    from animkit.anim.properties import PropertyTable

    for clip in load(name).clips:
        samplers = [s for s in clip.samplers if s.track.path == "pointer"]
        if not samplers:
            continue
        table = PropertyTable(samplers)
        keys = np.concatenate([s.times for s in samplers])
        ts = np.concatenate([keys, np.nextafter(keys, -np.inf), np.nextafter(keys, np.inf),
                             np.linspace(clip.start - 0.5, clip.end + 0.5, 41)])
        batch = clip.sample_many(ts)
        for k, t in enumerate(ts):
            pose = clip.rest.copy()
            table.write(pose, float(t))
            single = clip.sample(float(t))
            assert pose.properties.keys() == batch.properties.keys() == single.properties.keys()
            for key, value in pose.properties.items():
                np.testing.assert_array_equal(value, batch.properties[key][k])
                np.testing.assert_array_equal(single.properties[key], batch.properties[key][k])
            for node, w in pose.weights.items():
                np.testing.assert_array_equal(w, batch.weights[node][k])


NODE_DIR = Path(__file__).resolve().parents[1] / "node"


@pytest.mark.skipif(shutil.which("node") is None or not (NODE_DIR / "node_modules" / "gltf-validator").is_dir(),
                    reason="node or tests/node/node_modules missing")
def test_pointer_files_pass_the_khronos_validator():
    paths = [str(POINTER_DIR / name) for name in FILES]
    run = subprocess.run(["node", str(NODE_DIR / "validate.mjs"), *paths], capture_output=True, text=True,
                         timeout=300, check=True)
    report = json.loads(run.stdout)
    for path in paths[:-1]:
        assert report[path] == {"errors": 0, "codes": [], "warnings": 0}, path
    # of the invalid pointers the validator checks the JSON pointer syntax only
    syntax = next(k for k, (_, code) in enumerate(gen.INVALID) if code == "ANIMATION_POINTER_SYNTAX") + 1
    assert report[paths[-1]]["codes"] == [
        f"PATTERN_MISMATCH /animations/0/channels/{syntax}/target/extensions/KHR_animation_pointer/pointer"]

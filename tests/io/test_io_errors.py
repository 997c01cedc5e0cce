"""One test per bad-input rule: the error code and the JSON pointer of the offending field."""

from __future__ import annotations

import base64
import io
import json
import os
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

import animkit
from animkit.errors import AnimkitWarning, GltfError

from gltf_files import data_uri, embedded, glb_bytes, sample, write_gltf


def load_error(path, **kw) -> GltfError:
    with pytest.raises(GltfError) as err:
        animkit.load(path, **kw)
    return err.value


def check(tmp_path, doc, code, pointer, **kw):
    err = load_error(write_gltf(tmp_path, doc), **kw)
    assert (err.code, err.pointer) == (code, pointer), str(err)
    return err


def buffer_of(doc, i=0) -> bytearray:
    return bytearray(base64.b64decode(doc["buffers"][i]["uri"].split(",", 1)[1]))


def set_buffer(doc, data, i=0):
    doc["buffers"][i]["uri"] = data_uri(bytes(data))
    doc["buffers"][i]["byteLength"] = len(data)


def anim_doc(times, values, path="rotation", interpolation="LINEAR", n_comp=4, out_type="VEC4", targets=0):
    """One node (with a morph-target mesh when ``targets``) and one animation channel."""
    t = np.asarray(times, dtype=np.float32).tobytes()
    v = np.asarray(values, dtype=np.float32).tobytes()
    blob = t + v
    doc = {
        "asset": {"version": "2.0"},
        "nodes": [{}],
        "buffers": [{"byteLength": len(blob), "uri": data_uri(blob)}],
        "bufferViews": [{"buffer": 0, "byteLength": len(t)}, {"buffer": 0, "byteOffset": len(t), "byteLength": len(v)}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "type": "SCALAR", "count": len(times)},
            {"bufferView": 1, "componentType": 5126, "type": out_type, "count": len(v) // 4 // n_comp},
        ],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": path}}],
                        "samplers": [{"input": 0, "output": 1, "interpolation": interpolation}]}],
    }
    if targets:
        pos = np.zeros((3, 3), dtype=np.float32).tobytes()
        off = len(blob)
        blob += pos
        doc["buffers"][0] = {"byteLength": len(blob), "uri": data_uri(blob)}
        doc["bufferViews"].append({"buffer": 0, "byteOffset": off, "byteLength": len(pos)})
        doc["accessors"].append({"bufferView": 2, "componentType": 5126, "type": "VEC3", "count": 3})
        doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": 2}, "targets": [{"POSITION": 2}] * targets}]}]
        doc["nodes"][0]["mesh"] = 0
    return doc


# --- JSON -----------------------------------------------------------------------------------

@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_json_nan_infinity_literals(tmp_path, literal):
    path = tmp_path / "a.gltf"
    path.write_text('{"asset": {"version": "2.0"}, "nodes": [{"translation": [%s, 0, 0]}]}' % literal)
    err = load_error(path)
    assert (err.code, err.pointer) == ("INVALID_JSON", "")


def test_json_nested_100000_deep(tmp_path):
    path = tmp_path / "deep.gltf"
    path.write_text('{"asset": {"version": "2.0"}, "extras": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert load_error(path).code == "INVALID_JSON"


def test_not_json(tmp_path):
    path = tmp_path / "a.gltf"
    path.write_text("{ nope")
    assert load_error(path).code == "INVALID_JSON"


def test_top_level_must_be_object(tmp_path):
    path = tmp_path / "a.gltf"
    path.write_text("[1, 2]")
    assert (load_error(path).code, load_error(path).pointer) == ("TYPE_MISMATCH", "")


@pytest.mark.parametrize("mutate, pointer", [
    (lambda d: d.__setitem__("nodes", {}), "/nodes"),
    (lambda d: d["accessors"][0].__setitem__("count", "3"), "/accessors/0/count"),
    (lambda d: d["nodes"][1].__setitem__("translation", [0, 0]), "/nodes/1/translation"),
    (lambda d: d["meshes"][0].__setitem__("primitives", [7]), "/meshes/0/primitives/0"),
    (lambda d: d["asset"].__setitem__("version", 2), "/asset/version"),
    (lambda d: d["accessors"][0].__setitem__("normalized", 1), "/accessors/0/normalized"),
])
def test_wrong_types(tmp_path, mutate, pointer):
    doc = embedded("Box")
    mutate(doc)
    err = load_error(write_gltf(tmp_path, doc))
    assert err.pointer == pointer and err.code in ("TYPE_MISMATCH", "ARRAY_LENGTH_NOT_IN_LIST"), str(err)


def test_missing_asset(tmp_path):
    doc = embedded("Box")
    del doc["asset"]
    check(tmp_path, doc, "UNDEFINED_PROPERTY", "/asset")


def test_unknown_enum(tmp_path):
    doc = embedded("Box")
    doc["accessors"][0]["componentType"] = 5124
    check(tmp_path, doc, "VALUE_NOT_IN_LIST", "/accessors/0/componentType")


# --- indices --------------------------------------------------------------------------------

@pytest.mark.parametrize("mutate, pointer", [
    (lambda d: d["meshes"][0]["primitives"][0]["attributes"].__setitem__("POSITION", 99),
     "/meshes/0/primitives/0/attributes/POSITION"),
    (lambda d: d["meshes"][0]["primitives"][0].__setitem__("indices", -1), "/meshes/0/primitives/0/indices"),
    (lambda d: d["meshes"][0]["primitives"][0].__setitem__("material", 1), "/meshes/0/primitives/0/material"),
    (lambda d: d["nodes"][1].__setitem__("mesh", 5), "/nodes/1/mesh"),
    (lambda d: d["nodes"][0].__setitem__("children", [1, 2]), "/nodes/0/children/1"),
    (lambda d: d["nodes"][0].__setitem__("camera", 0), "/nodes/0/camera"),
    (lambda d: d["scenes"][0].__setitem__("nodes", [0, 9]), "/scenes/0/nodes/1"),
    (lambda d: d.__setitem__("scene", 1), "/scene"),
    (lambda d: d["bufferViews"][0].__setitem__("buffer", 1), "/bufferViews/0/buffer"),
    (lambda d: d["accessors"][0].__setitem__("bufferView", 2), "/accessors/0/bufferView"),
])
def test_index_out_of_range(tmp_path, mutate, pointer):
    doc = embedded("Box")
    mutate(doc)
    check(tmp_path, doc, "INVALID_INDEX", pointer)


@pytest.mark.parametrize("mutate, pointer", [
    (lambda d: d["skins"][0]["joints"].__setitem__(1, 40), "/skins/0/joints/1"),
    (lambda d: d["skins"][0].__setitem__("inverseBindMatrices", 40), "/skins/0/inverseBindMatrices"),
    (lambda d: d["animations"][0]["channels"][0].__setitem__("sampler", 9), "/animations/0/channels/0/sampler"),
    (lambda d: d["animations"][0]["channels"][0]["target"].__setitem__("node", 9),
     "/animations/0/channels/0/target/node"),
    (lambda d: d["animations"][0]["samplers"][0].__setitem__("output", 99), "/animations/0/samplers/0/output"),
])
def test_index_out_of_range_in_skins_and_animations(tmp_path, mutate, pointer):
    doc = embedded("SimpleSkin")
    mutate(doc)
    check(tmp_path, doc, "INVALID_INDEX", pointer)


def test_texture_indices_out_of_range(tmp_path):
    doc = embedded("BoxTextured")
    doc["textures"][0]["source"] = 3
    check(tmp_path, doc, "INVALID_INDEX", "/textures/0/source")
    doc = embedded("BoxTextured")
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 1
    check(tmp_path, doc, "INVALID_INDEX", "/materials/0/pbrMetallicRoughness/baseColorTexture/index")


# --- buffers, views, accessors --------------------------------------------------------------

def test_accessor_runs_past_its_view(tmp_path):
    doc = embedded("Box")
    pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    doc["accessors"][pos]["byteOffset"] = 288 + 12  # the second of two accessors sharing a 576-byte view
    check(tmp_path, doc, "ACCESSOR_TOO_LONG", f"/accessors/{pos}")


def test_view_runs_past_its_buffer(tmp_path):
    doc = embedded("Box")
    doc["bufferViews"][0]["byteLength"] = doc["buffers"][0]["byteLength"] + 1
    check(tmp_path, doc, "BUFFER_VIEW_TOO_LONG", "/bufferViews/0/byteLength")


def test_misaligned_accessor(tmp_path):
    doc = embedded("Box")
    pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    doc["accessors"][pos]["byteOffset"] += 2  # float accessor, offset not a multiple of 4
    check(tmp_path, doc, "ACCESSOR_TOTAL_OFFSET_ALIGNMENT", f"/accessors/{pos}/byteOffset")


def test_stride_smaller_than_element(tmp_path):
    doc = embedded("Box")
    pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    doc["bufferViews"][doc["accessors"][pos]["bufferView"]]["byteStride"] = 8  # VEC3 float needs 12
    check(tmp_path, doc, "ACCESSOR_TOO_LONG", f"/accessors/{pos}/bufferView")


def test_declared_byte_length_larger_than_data(tmp_path):
    doc = embedded("Box")
    doc["buffers"][0]["byteLength"] += 4
    check(tmp_path, doc, "BUFFER_BYTE_LENGTH_MISMATCH", "/buffers/0/byteLength")


def test_external_buffer_shorter_than_declared(tmp_path):
    doc = embedded("Box")
    data = buffer_of(doc)
    (tmp_path / "b.bin").write_bytes(bytes(data[:-8]))
    doc["buffers"][0]["uri"] = "b.bin"
    check(tmp_path, doc, "BUFFER_BYTE_LENGTH_MISMATCH", "/buffers/0/byteLength")


def test_nan_in_float_accessor(tmp_path):
    doc = embedded("Triangle")
    data = buffer_of(doc)
    pos = doc["accessors"][1]
    view = doc["bufferViews"][pos["bufferView"]]
    struct.pack_into("<f", data, view.get("byteOffset", 0) + pos.get("byteOffset", 0) + 4, float("nan"))
    set_buffer(doc, data)
    check(tmp_path, doc, "ACCESSOR_INVALID_FLOAT", "/accessors/1")


def test_index_value_not_below_vertex_count(tmp_path):
    doc = embedded("Triangle")
    data = buffer_of(doc)
    idx = doc["accessors"][0]
    assert idx["componentType"] == 5123
    struct.pack_into("<H", data, doc["bufferViews"][idx["bufferView"]].get("byteOffset", 0) + 2, 3)  # 3 vertices
    set_buffer(doc, data)
    check(tmp_path, doc, "ACCESSOR_INDEX_OOB", "/meshes/0/primitives/0/indices")


def test_size_budget_checked_before_reading(tmp_path):
    path = sample("Box", "glTF-Binary")
    err = load_error(path, max_bytes=100)
    assert (err.code, err.pointer) == ("SIZE_LIMIT_EXCEEDED", "")


def test_size_budget_for_zero_filled_accessor(tmp_path):
    doc = embedded("SimpleSkin")
    ibm = doc["skins"][0]["inverseBindMatrices"]
    doc["accessors"][ibm] = {"componentType": 5126, "type": "MAT4", "count": 10**9}  # no bufferView: zeros
    check(tmp_path, doc, "SIZE_LIMIT_EXCEEDED", f"/accessors/{ibm}")


# --- URIs -----------------------------------------------------------------------------------

@pytest.mark.parametrize("uri", ["/etc/passwd", "file:///etc/passwd", "http://example.com/a.bin",
                                 "../outside.bin", "sub/../../outside.bin", "%2E%2E/outside.bin", "C:/x.bin",
                                 "//host/share/a.bin"])
def test_unsafe_uris_refused(tmp_path, uri):
    inner = tmp_path / "inner"
    inner.mkdir()
    doc = embedded("Box")
    (tmp_path / "outside.bin").write_bytes(bytes(buffer_of(doc)))
    doc["buffers"][0]["uri"] = uri
    err = load_error(write_gltf(inner, doc))
    assert (err.code, err.pointer) == ("INVALID_URI", "/buffers/0/uri")


def test_symlink_escaping_the_folder_refused(tmp_path):
    inner = tmp_path / "inner"
    inner.mkdir()
    doc = embedded("Box")
    (tmp_path / "outside.bin").write_bytes(bytes(buffer_of(doc)))
    os.symlink(tmp_path / "outside.bin", inner / "link.bin")
    doc["buffers"][0]["uri"] = "link.bin"
    check(inner, doc, "INVALID_URI", "/buffers/0/uri")


def test_percent_encoded_and_subfolder_uris_resolve(tmp_path):
    doc = embedded("Box")
    (tmp_path / "sub dir").mkdir()
    (tmp_path / "sub dir" / "a b.bin").write_bytes(bytes(buffer_of(doc)))
    doc["buffers"][0]["uri"] = "sub%20dir/a%20b.bin"
    assert animkit.load(write_gltf(tmp_path, doc)).meshes[0].primitives[0].indices.shape == (12, 3)


@pytest.mark.parametrize("uri", ["data:application/octet-stream;base64,AAA*", "data:text/plain;base64,AAAA",
                                 "data:application/octet-stream;base64,AAA"])  # no ;base64: test_io_lenient.py
def test_bad_data_uris(tmp_path, uri):
    doc = embedded("Box")
    doc["buffers"][0]["uri"] = uri
    check(tmp_path, doc, "INVALID_URI", "/buffers/0/uri")


def test_gltf_buffer_mime_type_decodes(tmp_path):
    doc = embedded("Box")
    doc["buffers"][0]["uri"] = data_uri(bytes(buffer_of(doc)), "application/gltf-buffer")
    assert animkit.load(write_gltf(tmp_path, doc)).meshes[0].primitives[0].positions.shape == (24, 3)


def test_missing_buffer_file(tmp_path):
    doc = embedded("Box")
    doc["buffers"][0]["uri"] = "nothere.bin"
    check(tmp_path, doc, "FILE_NOT_FOUND", "/buffers/0/uri")


# --- GLB ------------------------------------------------------------------------------------

def _glb_parts():
    data = sample("Box", "glTF-Binary").read_bytes()
    js_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + js_len])
    binary = data[28 + js_len:]
    return doc, binary


def test_glb_roundtrip_by_magic_not_extension(tmp_path):
    doc, binary = _glb_parts()
    path = tmp_path / "box.gltf"  # wrong extension: the magic decides
    path.write_bytes(glb_bytes(doc, binary))
    assert animkit.load(path).meshes[0].primitives[0].indices.shape == (12, 3)


def test_glb_bad_magic(tmp_path):
    data = bytearray(sample("Box", "glTF-Binary").read_bytes())
    data[0:4] = b"glTX"
    (tmp_path / "a.glb").write_bytes(bytes(data))
    assert (load_error(tmp_path / "a.glb").code, load_error(tmp_path / "a.glb").pointer) == ("GLB_INVALID_MAGIC", "")


def test_glb_length_mismatch(tmp_path):
    data = sample("Box", "glTF-Binary").read_bytes()
    (tmp_path / "a.glb").write_bytes(data[:-4])
    assert load_error(tmp_path / "a.glb").code == "GLB_LENGTH_MISMATCH"


def test_glb_chunk_too_big(tmp_path):
    data = bytearray(sample("Box", "glTF-Binary").read_bytes())
    struct.pack_into("<I", data, 12, len(data))
    (tmp_path / "a.glb").write_bytes(bytes(data))
    assert load_error(tmp_path / "a.glb").code == "GLB_CHUNK_TOO_BIG"


def test_glb_missing_bin_chunk(tmp_path):
    doc, _ = _glb_parts()
    (tmp_path / "a.glb").write_bytes(glb_bytes(doc, None))
    err = load_error(tmp_path / "a.glb")
    assert (err.code, err.pointer) == ("BUFFER_MISSING_GLB_DATA", "/buffers/0")


def test_glb_version(tmp_path):
    data = bytearray(sample("Box", "glTF-Binary").read_bytes())
    struct.pack_into("<I", data, 4, 1)
    (tmp_path / "a.glb").write_bytes(bytes(data))
    assert load_error(tmp_path / "a.glb").code == "GLB_UNSUPPORTED_VERSION"


# --- extensions -----------------------------------------------------------------------------

@pytest.mark.parametrize("ext", ["KHR_texture_basisu", "VENDOR_required"])  # no KTX2 decoder; unknown
def test_unsupported_required_extension(tmp_path, ext):
    doc = embedded("Box")
    doc["extensionsUsed"] = [ext]
    doc["extensionsRequired"] = [ext]
    err = check(tmp_path, doc, "UNSUPPORTED_EXTENSION", "/extensionsRequired/0")
    assert ext in err.message


def test_unknown_optional_extension_ignored_and_listed(tmp_path):
    doc = embedded("Box")
    doc["extensionsUsed"] = ["VENDOR_fancy", "KHR_materials_unlit"]
    doc["materials"][0]["extensions"] = {"KHR_materials_unlit": {}}
    asset = animkit.load(write_gltf(tmp_path, doc))
    assert asset.extensions_ignored == ["VENDOR_fancy"] and asset.materials[0].unlit
    assert "VENDOR_fancy" in asset.summary()["extensions_ignored"]


# --- nodes ----------------------------------------------------------------------------------

def test_node_cycle(tmp_path):
    doc = embedded("Box")
    doc["nodes"][1]["children"] = [0]
    del doc["scenes"]
    del doc["scene"]
    check(tmp_path, doc, "NODE_LOOP", "/nodes/1/children/0")


def test_node_own_child(tmp_path):
    doc = embedded("Box")
    doc["nodes"][1]["children"] = [1]
    check(tmp_path, doc, "NODE_LOOP", "/nodes/1/children/0")


def test_two_parents(tmp_path):
    doc = embedded("Box")
    doc["nodes"].append({"children": [1]})
    check(tmp_path, doc, "NODE_PARENT_OVERRIDE", "/nodes/2/children/0")


def test_scene_lists_a_child_node(tmp_path):
    doc = embedded("Box")
    doc["scenes"][0]["nodes"] = [0, 1]
    check(tmp_path, doc, "SCENE_NON_ROOT_NODE", "/scenes/0/nodes/1")


def test_matrix_and_trs_together(tmp_path):
    doc = embedded("Box")
    doc["nodes"][0]["translation"] = [1, 2, 3]
    check(tmp_path, doc, "NODE_MATRIX_TRS", "/nodes/0/matrix")


def test_zero_node_rotation(tmp_path):
    doc = embedded("Box")
    doc["nodes"][1]["rotation"] = [0, 0, 0, 0]
    check(tmp_path, doc, "ROTATION_ZERO_QUATERNION", "/nodes/1/rotation")


def test_node_weights_count(tmp_path):
    doc = embedded("SimpleMorph")
    doc["nodes"][0]["weights"] = [0.5]
    check(tmp_path, doc, "NODE_WEIGHTS_INVALID", "/nodes/0/weights")


# --- animations -----------------------------------------------------------------------------

Q = [[0, 0, 0, 1], [0, 0, 0, 1]]


def test_times_not_increasing(tmp_path):
    # repeated times are a lenient repair (tests/io/test_io_lenient.py); under strict=True they fail
    check(tmp_path, anim_doc([0.0, 0.0], Q), "ANIMATION_INPUT_REPEATED_TIMES", "/animations/0/samplers/0/input",
          strict=True)
    check(tmp_path, anim_doc([1.0, 0.5], Q), "ACCESSOR_ANIMATION_INPUT_NON_INCREASING", "/animations/0/samplers/0/input")


def test_times_negative(tmp_path):
    check(tmp_path, anim_doc([-1.0, 0.5], Q), "ACCESSOR_ANIMATION_INPUT_NEGATIVE", "/animations/0/samplers/0/input")


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_times_not_finite(tmp_path, bad):
    check(tmp_path, anim_doc([0.0, bad], Q), "ACCESSOR_INVALID_FLOAT", "/accessors/0")


def test_output_count_linear(tmp_path):
    check(tmp_path, anim_doc([0.0, 1.0, 2.0], Q), "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT",
          "/animations/0/samplers/0/output")


def test_output_count_cubicspline_needs_three_per_key(tmp_path):
    check(tmp_path, anim_doc([0.0, 1.0], Q, interpolation="CUBICSPLINE"),
          "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT", "/animations/0/samplers/0/output")
    doc = anim_doc([0.0, 1.0], [[0, 0, 0, 1]] * 6, interpolation="CUBICSPLINE")
    track = animkit.load(write_gltf(tmp_path, doc)).animations[0][1][0]
    assert track.values.shape == (2, 3, 4)


def test_output_count_weights_times_targets(tmp_path):
    doc = anim_doc([0.0, 1.0], [0.0, 1.0], path="weights", n_comp=1, out_type="SCALAR", targets=2)
    check(tmp_path, doc, "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT", "/animations/0/samplers/0/output")
    doc = anim_doc([0.0, 1.0], [0.0, 1.0, 0.5, 0.25], path="weights", n_comp=1, out_type="SCALAR", targets=2)
    track = animkit.load(write_gltf(tmp_path, doc)).animations[0][1][0]
    np.testing.assert_array_equal(track.values, [[0.0, 1.0], [0.5, 0.25]])


def test_output_format(tmp_path):
    doc = anim_doc([0.0, 1.0], [[0, 0, 0]] * 2, n_comp=3, out_type="VEC3")
    check(tmp_path, doc, "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_FORMAT", "/animations/0/samplers/0/output")


def test_zero_quaternion_key(tmp_path):
    check(tmp_path, anim_doc([0.0, 1.0], [[0, 0, 0, 1], [0, 0, 0, 0]]), "ROTATION_ZERO_QUATERNION",
          "/animations/0/samplers/0/output")


def test_non_unit_keys_renormalized_with_warning(tmp_path):
    doc = anim_doc([0.0, 1.0], [[0, 0, 0, 2], [0, 3, 0, 4]])
    with pytest.warns(AnimkitWarning, match="renormalized"):
        asset = animkit.load(write_gltf(tmp_path, doc))
    np.testing.assert_allclose(asset.animations[0][1][0].values, [[0, 0, 0, 1], [0, 0.6, 0, 0.8]])
    assert len(asset.warnings) == 1


def test_cubicspline_renormalizes_values_not_tangents(tmp_path):
    keys = [[0, 0, 0, 5], [0, 0, 0, 2], [0, 0, 0, 7], [1, 1, 1, 1], [0, 3, 0, 4], [2, 2, 2, 2]]
    doc = anim_doc([0.0, 1.0], keys, interpolation="CUBICSPLINE")
    with pytest.warns(AnimkitWarning):
        values = animkit.load(write_gltf(tmp_path, doc)).animations[0][1][0].values
    np.testing.assert_allclose(values[:, 1], [[0, 0, 0, 1], [0, 0.6, 0, 0.8]])
    np.testing.assert_array_equal(values[:, 0], [[0, 0, 0, 5], [1, 1, 1, 1]])
    np.testing.assert_array_equal(values[:, 2], [[0, 0, 0, 7], [2, 2, 2, 2]])


def test_normalized_integer_rotation_keys_decoded(tmp_path):
    doc = anim_doc([0.0, 1.0], Q)
    doc["accessors"][1] = {"bufferView": 1, "componentType": 5122, "normalized": True, "type": "VEC4", "count": 2}
    shorts = np.array([[0, 0, 0, 32767], [-32768, 0, 0, 0]], dtype="<i2").tobytes()
    t = np.array([0.0, 1.0], dtype="<f4").tobytes()
    doc["buffers"][0] = {"byteLength": 24, "uri": data_uri(t + shorts)}
    doc["bufferViews"][1] = {"buffer": 0, "byteOffset": 8, "byteLength": 16}
    values = animkit.load(write_gltf(tmp_path, doc)).animations[0][1][0].values
    np.testing.assert_array_equal(values, [[0, 0, 0, 1], [-1, 0, 0, 0]])  # max(-32768/32767, -1) = -1


def test_channel_without_node_skipped_with_warning(tmp_path):
    doc = anim_doc([0.0, 1.0], Q)
    del doc["animations"][0]["channels"][0]["target"]["node"]
    with pytest.warns(AnimkitWarning, match="target.node"):
        asset = animkit.load(write_gltf(tmp_path, doc))
    assert asset.animations[0][1] == [] and len(asset.clips) == 1


def test_animating_a_matrix_node(tmp_path):
    doc = anim_doc([0.0, 1.0], Q)
    doc["nodes"][0]["matrix"] = np.eye(4).ravel().tolist()
    check(tmp_path, doc, "ANIMATION_CHANNEL_TARGET_NODE_MATRIX", "/animations/0/channels/0/target/node")


# --- images ---------------------------------------------------------------------------------

def _png_header(width, height) -> bytes:
    """A PNG whose IHDR claims width x height (the pixel data is a stub)."""
    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 16)) + chunk(b"IEND", b"")


def test_decompression_bomb_refused(tmp_path):
    doc = embedded("BoxTextured")
    doc["images"][0]["uri"] = data_uri(_png_header(100_000, 100_000), "image/png")
    check(tmp_path, doc, "IMAGE_TOO_LARGE", "/images/0")


def test_image_over_budget(tmp_path):
    doc = embedded("BoxTextured")
    doc["images"][0]["uri"] = data_uri(_png_header(4000, 4000), "image/png")
    check(tmp_path, doc, "SIZE_LIMIT_EXCEEDED", "/images/0", max_bytes=10_000_000)


@pytest.mark.parametrize("payload", [b"not an image", b"GIF89a" + b"\0" * 40])
def test_image_data_invalid(tmp_path, payload):
    doc = embedded("BoxTextured")
    doc["images"][0]["uri"] = data_uri(payload, "image/png")
    check(tmp_path, doc, "IMAGE_DATA_INVALID", "/images/0")


def test_truncated_png(tmp_path):
    buf = io.BytesIO()
    Image.fromarray(np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)).save(buf, "PNG")
    doc = embedded("BoxTextured")
    doc["images"][0]["uri"] = data_uri(buf.getvalue()[:200], "image/png")
    asset = animkit.load(write_gltf(tmp_path, doc))  # the header is fine: pixels decode on first use
    with pytest.raises(GltfError) as err:
        asset.textures[0].image
    assert (err.value.code, err.value.pointer) == ("IMAGE_DATA_INVALID", "/images/0")


def test_missing_image_is_a_warning_and_white(tmp_path):
    doc = embedded("BoxTextured")
    doc["images"][0]["uri"] = "missing.png"
    with pytest.warns(AnimkitWarning, match="missing"):
        asset = animkit.load(write_gltf(tmp_path, doc))
    np.testing.assert_array_equal(asset.textures[0].image, np.full((1, 1, 4), 255))
    assert any("missing" in w for w in asset.warnings)


def test_non_unit_node_rotation_renormalized_with_warning(tmp_path):
    doc = embedded("Box")
    doc["nodes"][1]["rotation"] = [0, 0.6, 0, 0.6]
    with pytest.warns(AnimkitWarning, match="renormalized"):
        asset = animkit.load(write_gltf(tmp_path, doc))
    np.testing.assert_allclose(asset.scene.rotation[1], [0, np.sqrt(0.5), 0, np.sqrt(0.5)], rtol=1e-12)

"""Mesh attributes (KHR_mesh_quantization), morph targets, materials and texture transforms."""

from __future__ import annotations

import numpy as np
import pytest

import animkit
from animkit.errors import GltfError

from gltf_files import data_uri, embedded, read_json, sample, write_gltf


def quantized_doc(ctype: int, normalized: bool, use_extension: bool) -> dict:
    raw = np.array([[0, 0, 0], [100, 0, 0], [0, -100, 32767 if ctype == 5122 else 127]],
                   dtype={5122: "<i2", 5120: "<i1"}[ctype])
    stride = -(-raw.itemsize * 3 // 4) * 4
    padded = np.zeros((3, stride), dtype=np.uint8)
    padded[:, : raw.itemsize * 3] = np.frombuffer(raw.tobytes(), dtype=np.uint8).reshape(3, -1)
    blob = padded.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob), "uri": data_uri(blob)}],
        "bufferViews": [{"buffer": 0, "byteLength": len(blob), "byteStride": stride}],
        "accessors": [{"bufferView": 0, "componentType": ctype, "type": "VEC3", "count": 3,
                       "normalized": normalized}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}],
    }
    if use_extension:
        doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    return doc, raw.astype(np.float64)


@pytest.mark.parametrize("ctype, divisor", [(5122, 32767.0), (5120, 127.0)])
@pytest.mark.parametrize("normalized", [False, True])
def test_quantized_positions(tmp_path, ctype, divisor, normalized):
    doc, raw = quantized_doc(ctype, normalized, True)
    pos = animkit.load(write_gltf(tmp_path, doc)).meshes[0].primitives[0].positions
    np.testing.assert_array_equal(pos, np.maximum(raw / divisor, -1.0) if normalized else raw)


def test_quantized_positions_need_the_extension(tmp_path):
    doc, _ = quantized_doc(5122, False, False)
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc))
    assert (err.value.code, err.value.pointer) == ("MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT",
                                                   "/meshes/0/primitives/0/attributes/POSITION")


def test_morph_targets_and_default_weights():
    path = sample("SimpleMorph")
    doc = read_json(path)
    asset = animkit.load(path)
    mesh = asset.meshes[0]
    np.testing.assert_array_equal(mesh.weights, doc["meshes"][0]["weights"])
    prim = mesh.primitives[0]
    assert len(prim.targets) == len(doc["meshes"][0]["primitives"][0]["targets"])
    for target, spec in zip(prim.targets, doc["meshes"][0]["primitives"][0]["targets"]):
        acc = doc["accessors"][spec["POSITION"]]
        assert target["POSITION"].shape == prim.positions.shape
        np.testing.assert_allclose(target["POSITION"].min(axis=0), acc["min"], rtol=1e-6)
        np.testing.assert_allclose(target["POSITION"].max(axis=0), acc["max"], rtol=1e-6)
    np.testing.assert_array_equal(asset.scene.weights[0], doc["meshes"][0]["weights"])


def test_node_weights_override_mesh_weights(tmp_path):
    doc = embedded("SimpleMorph")
    doc["nodes"][0]["weights"] = [0.25, 0.75]
    asset = animkit.load(write_gltf(tmp_path, doc))
    np.testing.assert_array_equal(asset.scene.weights[0], [0.25, 0.75])
    np.testing.assert_array_equal(asset.scene.rest_pose().weights[0], [0.25, 0.75])


def test_materials_defaults_and_unlit(tmp_path):
    doc = embedded("BoxTextured")
    mat = doc["materials"][0]
    mat["alphaMode"] = "MASK"
    mat["doubleSided"] = True
    mat["emissiveFactor"] = [0.1, 0.2, 0.3]
    mat["extensions"] = {"KHR_materials_unlit": {}}
    doc["extensionsUsed"] = ["KHR_materials_unlit", "KHR_texture_transform"]
    tex = mat["pbrMetallicRoughness"]["baseColorTexture"]
    tex["extensions"] = {"KHR_texture_transform": {"offset": [0.5, 0.25], "rotation": 0.3, "scale": [2, 3],
                                                   "texCoord": 1}}
    asset = animkit.load(write_gltf(tmp_path, doc))
    m = asset.materials[0]
    assert (m.alpha_mode, m.alpha_cutoff, m.double_sided, m.unlit) == ("MASK", 0.5, True, True)
    np.testing.assert_array_equal(m.emissive_factor, [0.1, 0.2, 0.3])
    ref = m.base_color_texture
    assert (ref.index, ref.texcoord) == (0, 1)
    # KHR_texture_transform spec: uv' = T * R * S * uv with R = [[cos, sin], [-sin, cos]]
    c, s = np.cos(0.3), np.sin(0.3)
    uv = np.array([0.2, 0.7])
    expected = np.array([[c, s], [-s, c]]) @ (np.array([2, 3]) * uv) + [0.5, 0.25]
    np.testing.assert_allclose((ref.transform.matrix() @ [*uv, 1])[:2], expected, rtol=1e-12)
    assert asset.material(None).base_color_factor.tolist() == [1, 1, 1, 1]


def test_materials_sheen(tmp_path):
    doc = embedded("BoxTextured")
    mat = doc["materials"][0]
    mat["extensions"] = {"KHR_materials_sheen": {"sheenColorFactor": [1.0, 0.5, 0.25], "sheenRoughnessFactor": 0.3,
                                                 "sheenColorTexture": {"index": 0, "texCoord": 1},
                                                 "sheenRoughnessTexture": {"index": 0}}}
    doc["extensionsUsed"] = ["KHR_materials_sheen"]
    m = animkit.load(write_gltf(tmp_path, doc)).materials[0]
    np.testing.assert_array_equal(m.sheen_color_factor, [1.0, 0.5, 0.25])
    assert m.sheen_roughness_factor == 0.3
    assert (m.sheen_color_texture.index, m.sheen_color_texture.texcoord) == (0, 1)
    assert (m.sheen_roughness_texture.index, m.sheen_roughness_texture.texcoord) == (0, 0)
    # Without the extension (and by default): no sheen colour, so no sheen layer.
    plain = animkit.load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert plain.sheen_color_factor.tolist() == [0, 0, 0] and plain.sheen_roughness_factor == 0.0
    assert plain.sheen_color_texture is None and plain.sheen_roughness_texture is None
    # Out-of-range factors are refused with the pointer of the offending member.
    mat["extensions"]["KHR_materials_sheen"]["sheenRoughnessFactor"] = 1.5
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc, "bad.gltf"))
    assert err.value.pointer == "/materials/0/extensions/KHR_materials_sheen/sheenRoughnessFactor"


def test_texture_sampler_enums():
    path = sample("TextureSettingsTest")
    doc = read_json(path)
    asset = animkit.load(path)
    for tex, spec in zip(asset.textures, doc["textures"]):
        sampler = doc["samplers"][spec["sampler"]] if "sampler" in spec else {}
        assert tex.wrap_s == sampler.get("wrapS", 10497) and tex.wrap_t == sampler.get("wrapT", 10497)
        assert tex.mag_filter == sampler.get("magFilter") and tex.min_filter == sampler.get("minFilter")

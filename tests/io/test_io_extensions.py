"""Extensions the loader implements, checked against three.js r187's GLTFLoader as the oracle:
EXT_mesh_gpu_instancing (asset.instances) and KHR_lights_punctual (asset.lights, scene.light)."""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np
import pytest

import animkit
from animkit.errors import AnimkitWarning, GltfError

from gltf_files import embedded, needs_three, sample, self_contained, three_sample, write_gltf


def quiet_load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path, **kw)


@needs_three
def test_instances_match_three(tmp_path):
    path = write_gltf(tmp_path, self_contained(sample("SimpleInstancing")))
    asset = quiet_load(path)
    oracle = three_sample(path)["instances"]
    assert sorted(int(k) for k in oracle) == sorted(asset.instances) and asset.instances
    for node, matrices in oracle.items():
        # three keeps instance matrices in a Float32Array, column-major
        expected = np.array(matrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        np.testing.assert_allclose(asset.instances[int(node)], expected, rtol=1e-6, atol=1e-6)
    assert asset.extensions_ignored == []


def test_instance_rotation_normalized_integers(tmp_path):
    """ROTATION as normalized shorts decodes by the spec's formula max(c / 32767, -1)."""
    import base64
    import struct

    doc = embedded("Triangle")
    q = [0, 0, 23170, 23170]  # ~ 90 degrees about z
    t = [1.0, 2.0, 3.0]
    blob = struct.pack("<4h", *q) + struct.pack("<3f", *t)
    doc["buffers"].append({"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                           + base64.b64encode(blob).decode()})
    b = len(doc["buffers"]) - 1
    doc["bufferViews"] += [{"buffer": b, "byteLength": 8}, {"buffer": b, "byteOffset": 8, "byteLength": 12}]
    v = len(doc["bufferViews"])
    doc["accessors"] += [{"bufferView": v - 2, "componentType": 5122, "normalized": True, "count": 1, "type": "VEC4"},
                         {"bufferView": v - 1, "componentType": 5126, "count": 1, "type": "VEC3"}]
    a = len(doc["accessors"])
    doc["nodes"][0]["extensions"] = {"EXT_mesh_gpu_instancing": {"attributes": {"ROTATION": a - 2, "TRANSLATION": a - 1}}}
    doc["extensionsUsed"] = ["EXT_mesh_gpu_instancing"]
    m = quiet_load(write_gltf(tmp_path, doc)).instances[0]
    c = 23170 / 32767 / math.hypot(23170 / 32767, 23170 / 32767)
    expected = np.array([[2 * c * c - 1, -2 * c * c, 0, 1], [2 * c * c, 2 * c * c - 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])
    np.testing.assert_allclose(m, expected[None], atol=1e-12)

    doc["accessors"][a - 1]["count"] = 2
    doc["bufferViews"][v - 1]["byteLength"] = 12
    with pytest.raises(GltfError) as err:
        quiet_load(write_gltf(tmp_path, doc))
    assert err.value.code in ("MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT", "ACCESSOR_TOO_LONG")


LIGHTS = [
    {"type": "directional", "color": [1.0, 0.5, 0.25], "intensity": 3.0, "name": "sun"},
    {"type": "point", "intensity": 20.0, "range": 7.5},
    {"type": "spot", "color": [0.2, 0.4, 0.6], "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}},
]


def lights_doc() -> dict:
    doc = embedded("Triangle")
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_lights_punctual"]
    doc["extensions"] = {"KHR_lights_punctual": {"lights": copy.deepcopy(LIGHTS)}}
    doc["nodes"] += [{"extensions": {"KHR_lights_punctual": {"light": k}}, "translation": [k, 1.0, 2.0]}
                     for k in range(3)]
    doc["scenes"][0]["nodes"] += [1, 2, 3]
    return doc


def test_lights_follow_the_extension(tmp_path):
    asset = quiet_load(write_gltf(tmp_path, lights_doc()))
    assert [light.type for light in asset.lights] == ["directional", "point", "spot"]
    np.testing.assert_array_equal(asset.scene.light, [-1, 0, 1, 2])
    sun, point, spot = asset.lights
    np.testing.assert_array_equal(sun.color, [1.0, 0.5, 0.25])
    assert (sun.intensity, sun.range, sun.name) == (3.0, None, "sun")
    np.testing.assert_array_equal(point.color, [1.0, 1.0, 1.0])  # the extension's defaults
    assert (point.intensity, point.range, point.inner_cone_angle, point.outer_cone_angle) == (20.0, 7.5, 0.0,
                                                                                             math.pi / 4)
    assert (spot.inner_cone_angle, spot.outer_cone_angle, spot.intensity) == (0.2, 0.6, 1.0)
    assert quiet_load(sample("Triangle")).lights == []
    assert quiet_load(sample("Triangle")).scene.light.tolist() == [-1]


@needs_three
def test_lights_match_three(tmp_path):
    path = write_gltf(tmp_path, lights_doc())
    asset = quiet_load(path)
    oracle = three_sample(path)["lights"]
    assert sorted(int(k) for k in oracle) == np.flatnonzero(asset.scene.light >= 0).tolist()
    for node, seen in oracle.items():
        light = asset.lights[asset.scene.light[int(node)]]
        assert seen["type"] == {"directional": "DirectionalLight", "point": "PointLight", "spot": "SpotLight"}[light.type]
        np.testing.assert_allclose(seen["color"], light.color, rtol=1e-6)
        assert seen["intensity"] == pytest.approx(light.intensity)
        if light.type != "directional":
            assert seen["distance"] == pytest.approx(light.range or 0.0)  # three: 0 = unlimited
        if light.type == "spot":
            assert seen["angle"] == pytest.approx(light.outer_cone_angle)
            assert seen["penumbra"] == pytest.approx(1.0 - light.inner_cone_angle / light.outer_cone_angle)


@pytest.mark.parametrize("edit, code, pointer", [
    (lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][2]["spot"].update(innerConeAngle=0.7),
     "VALUE_NOT_IN_RANGE", "/extensions/KHR_lights_punctual/lights/2/spot/innerConeAngle"),
    (lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][1].update(range=0),
     "VALUE_NOT_IN_RANGE", "/extensions/KHR_lights_punctual/lights/1/range"),
    (lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][0].update(type="area"),
     "VALUE_NOT_IN_LIST", "/extensions/KHR_lights_punctual/lights/0/type"),
    (lambda d: d["nodes"][1]["extensions"]["KHR_lights_punctual"].update(light=3),
     "INVALID_INDEX", "/nodes/1/extensions/KHR_lights_punctual/light"),
])
def test_bad_lights(tmp_path, edit, code, pointer):
    doc = lights_doc()
    edit(doc)
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc))
    assert (err.value.code, err.value.pointer) == (code, pointer)


def test_unimplemented_appearance_extension_warns(tmp_path):
    doc = embedded("Box")
    doc["extensionsUsed"] = ["KHR_materials_diffuse_transmission", "KHR_xmp_json_ld"]
    doc["materials"][0]["extensions"] = {"KHR_materials_diffuse_transmission": {"diffuseTransmissionFactor": 1.0}}
    with pytest.warns(AnimkitWarning, match="KHR_materials_diffuse_transmission") as caught:
        asset = animkit.load(write_gltf(tmp_path, doc))
    codes = [(w.message.code, w.message.pointer) for w in caught if isinstance(w.message, AnimkitWarning)]
    assert codes == [("EXTENSION_NOT_IMPLEMENTED", "/extensionsUsed/0")]  # metadata changes nothing shown
    assert asset.extensions_ignored == ["KHR_materials_diffuse_transmission", "KHR_xmp_json_ld"]
    with pytest.warns(AnimkitWarning, match="KHR_materials_diffuse_transmission"):
        animkit.load(write_gltf(tmp_path, doc), strict=True)  # an ignored extension is no repair


def test_clear_coat_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_clearcoat"]
    doc["materials"][0]["extensions"] = {"KHR_materials_clearcoat": {
        "clearcoatFactor": 0.5, "clearcoatRoughnessFactor": 0.25, "clearcoatTexture": {"index": 0},
        "clearcoatRoughnessTexture": {"index": 0, "texCoord": 1}, "clearcoatNormalTexture": {"index": 0, "scale": 0.5}}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", AnimkitWarning)  # every part of it is shaded: no warning
        m = animkit.load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.clearcoat_factor, m.clearcoat_roughness_factor) == (0.5, 0.25)
    assert (m.clearcoat_texture.index, m.clearcoat_roughness_texture.texcoord) == (0, 1)
    assert (m.clearcoat_normal_texture.index, m.clearcoat_normal_texture.scale) == (0, 0.5)
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.clearcoat_factor, plain.clearcoat_texture, plain.clearcoat_roughness_texture,
            plain.clearcoat_normal_texture) == (0.0, None, None, None)


def test_transmission_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_transmission"]
    doc["materials"][0]["extensions"] = {"KHR_materials_transmission": {
        "transmissionFactor": 0.75, "transmissionTexture": {"index": 0, "texCoord": 1}}}
    m = quiet_load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.transmission_factor, m.transmission_texture.index, m.transmission_texture.texcoord) == (0.75, 0, 1)
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.transmission_factor, plain.transmission_texture) == (0.0, None)
    doc["materials"][0]["extensions"]["KHR_materials_transmission"]["transmissionFactor"] = 1.5
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc, "bad.gltf"))
    assert err.value.pointer == "/materials/0/extensions/KHR_materials_transmission/transmissionFactor"


def test_ior_and_specular_are_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_ior", "KHR_materials_specular"]
    doc["materials"][0]["extensions"] = {"KHR_materials_ior": {"ior": 1.33}, "KHR_materials_specular": {
        "specularFactor": 0.5, "specularColorFactor": [2.0, 1.0, 0.25], "specularTexture": {"index": 0},
        "specularColorTexture": {"index": 0, "texCoord": 1}}}
    m = quiet_load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.ior, m.specular_factor, m.specular_color_factor.tolist()) == (1.33, 0.5, [2.0, 1.0, 0.25])
    assert (m.specular_texture.index, m.specular_color_texture.texcoord) == (0, 1)
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.ior, plain.specular_factor, plain.specular_color_factor.tolist()) == (1.5, 1.0, [1.0, 1.0, 1.0])
    assert (plain.specular_texture, plain.specular_color_texture) == (None, None)
    for ext, field, value in (("KHR_materials_ior", "ior", 0.5), ("KHR_materials_specular", "specularFactor", 1.5)):
        bad = copy.deepcopy(doc)
        bad["materials"][0]["extensions"][ext][field] = value
        with pytest.raises(GltfError) as err:
            animkit.load(write_gltf(tmp_path, bad, "bad.gltf"))
        assert (err.value.code, err.value.pointer) == ("VALUE_NOT_IN_RANGE", f"/materials/0/extensions/{ext}/{field}")
    doc["materials"][0]["extensions"]["KHR_materials_ior"]["ior"] = 0  # the spec's special value
    assert quiet_load(write_gltf(tmp_path, doc, "zero.gltf")).materials[0].ior == 0.0


def test_volume_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_volume"]
    doc["materials"][0]["extensions"] = {"KHR_materials_volume": {
        "thicknessFactor": 0.25, "thicknessTexture": {"index": 0}, "attenuationDistance": 2.0,
        "attenuationColor": [0.5, 0.25, 1.0]}}
    m = quiet_load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.thickness_factor, m.thickness_texture.index, m.attenuation_distance) == (0.25, 0, 2.0)
    assert m.attenuation_color.tolist() == [0.5, 0.25, 1.0]
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.thickness_factor, plain.thickness_texture, plain.attenuation_distance) == (0.0, None, math.inf)
    doc["materials"][0]["extensions"]["KHR_materials_volume"]["attenuationDistance"] = 0.0  # must be > 0
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc, "bad.gltf"))
    assert err.value.pointer == "/materials/0/extensions/KHR_materials_volume/attenuationDistance"


def test_dispersion_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_volume", "KHR_materials_dispersion"]
    doc["materials"][0]["extensions"] = {"KHR_materials_volume": {"thicknessFactor": 0.25},
                                         "KHR_materials_dispersion": {"dispersion": 0.4}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", AnimkitWarning)  # shaded: no warning
        assert animkit.load(write_gltf(tmp_path, doc)).materials[0].dispersion == 0.4
    assert quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0].dispersion == 0.0
    doc["materials"][0]["extensions"]["KHR_materials_dispersion"]["dispersion"] = -1.0
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc, "bad.gltf"))
    assert (err.value.code, err.value.pointer) == (
        "VALUE_NOT_IN_RANGE", "/materials/0/extensions/KHR_materials_dispersion/dispersion")


def test_anisotropy_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_anisotropy"]
    doc["materials"][0]["extensions"] = {"KHR_materials_anisotropy": {
        "anisotropyStrength": 0.6, "anisotropyRotation": -1.25, "anisotropyTexture": {"index": 0, "texCoord": 1}}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", AnimkitWarning)  # shaded: no warning
        m = animkit.load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.anisotropy_strength, m.anisotropy_rotation, m.anisotropy_texture.texcoord) == (0.6, -1.25, 1)
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.anisotropy_strength, plain.anisotropy_rotation, plain.anisotropy_texture) == (0.0, 0.0, None)
    doc["materials"][0]["extensions"]["KHR_materials_anisotropy"]["anisotropyStrength"] = 1.5
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc, "bad.gltf"))
    assert (err.value.code, err.value.pointer) == (
        "VALUE_NOT_IN_RANGE", "/materials/0/extensions/KHR_materials_anisotropy/anisotropyStrength")


def test_bump_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["EXT_materials_bump"]
    doc["materials"][0]["extensions"] = {"EXT_materials_bump": {"bumpFactor": 2.5,
                                                                "bumpTexture": {"index": 0, "texCoord": 1}}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", AnimkitWarning)  # shaded: no warning
        m = animkit.load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.bump_factor, m.bump_texture.index, m.bump_texture.texcoord) == (2.5, 0, 1)
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.bump_factor, plain.bump_texture) == (1.0, None)  # the extension's default factor
    doc["materials"][0]["extensions"]["EXT_materials_bump"]["bumpTexture"]["index"] = 7
    with pytest.raises(GltfError) as err:
        animkit.load(write_gltf(tmp_path, doc, "bad.gltf"))
    assert err.value.pointer.startswith("/materials/0/extensions/EXT_materials_bump/bumpTexture")


def test_texture_sources_webp_and_basisu_fallback(tmp_path):
    """EXT_texture_webp's source is the one shown; KHR_texture_basisu (not required) shows its
    PNG fallback ``source`` and never reads the KTX2 image."""
    from PIL import Image

    doc = embedded("BoxTextured")
    png = doc["images"][0]
    pixels = np.zeros((2, 3, 4), np.uint8)
    pixels[..., 0] = 200
    pixels[..., 3] = 255
    Image.fromarray(pixels).save(tmp_path / "red.webp", lossless=True)
    doc["images"] = [png, {"uri": "red.webp"}, {"uri": "absent.ktx2", "mimeType": "image/ktx2"}]
    doc["textures"] = [{"source": 0, "extensions": {"EXT_texture_webp": {"source": 1}}},
                       {"source": 0, "extensions": {"KHR_texture_basisu": {"source": 2}}}]
    doc["extensionsUsed"] = ["EXT_texture_webp", "KHR_texture_basisu"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", AnimkitWarning)  # nothing to warn about: both have what they need
        asset = animkit.load(write_gltf(tmp_path, doc))
    assert [t.source for t in asset.textures] == [1, 0]
    np.testing.assert_array_equal(asset.textures[0].image, pixels)
    assert asset.textures[1].image.shape[:2] == (256, 256)  # BoxTextured's PNG


def test_iridescence_is_read(tmp_path):
    doc = embedded("BoxTextured")
    doc["extensionsUsed"] = ["KHR_materials_iridescence"]
    doc["materials"][0]["extensions"] = {"KHR_materials_iridescence": {
        "iridescenceFactor": 0.7, "iridescenceIor": 1.8, "iridescenceThicknessMinimum": 50.0,
        "iridescenceThicknessMaximum": 800.0, "iridescenceTexture": {"index": 0},
        "iridescenceThicknessTexture": {"index": 0, "texCoord": 1}}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", AnimkitWarning)  # shaded: no warning
        m = animkit.load(write_gltf(tmp_path, doc)).materials[0]
    assert (m.iridescence_factor, m.iridescence_ior, m.iridescence_thickness_minimum,
            m.iridescence_thickness_maximum) == (0.7, 1.8, 50.0, 800.0)
    assert (m.iridescence_texture.index, m.iridescence_thickness_texture.texcoord) == (0, 1)
    plain = quiet_load(write_gltf(tmp_path, embedded("BoxTextured"), "plain.gltf")).materials[0]
    assert (plain.iridescence_factor, plain.iridescence_ior, plain.iridescence_thickness_minimum,
            plain.iridescence_thickness_maximum, plain.iridescence_texture) == (0.0, 1.3, 100.0, 400.0, None)
    for field, value in (("iridescenceFactor", 1.5), ("iridescenceIor", 0.9), ("iridescenceThicknessMaximum", -1.0)):
        bad = copy.deepcopy(doc)
        bad["materials"][0]["extensions"]["KHR_materials_iridescence"][field] = value
        with pytest.raises(GltfError) as err:
            animkit.load(write_gltf(tmp_path, bad, "bad.gltf"))
        assert (err.value.code, err.value.pointer) == (
            "VALUE_NOT_IN_RANGE", f"/materials/0/extensions/KHR_materials_iridescence/{field}")

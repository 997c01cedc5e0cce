"""KHR_materials_anisotropy: the direction texture against the factor's rotation, in key mode
(three's derivative tangent frame) and studio mode (generated MikkTSpace tangents).  The lobe
itself is checked against its formulas in test_brdf and against three.js in test_threeview
(Duck-anisotropy)."""

import base64
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import animkit

BOX = Path(__file__).parents[1] / "data" / "BoxTextured" / "glTF-Embedded" / "BoxTextured.gltf"


def _png_uri(rgb):
    out = io.BytesIO()
    Image.new("RGB", (2, 2), rgb).save(out, format="PNG")
    return "data:image/png;base64," + base64.b64encode(out.getvalue()).decode()


def _box(tmp_path, name, anisotropy, texture=None):
    """BoxTextured as a smooth metal (roughness 0.3) with ``anisotropy`` (the extension's JSON)
    and, given ``texture`` (an RGB colour), a 2x2 anisotropy texture of that colour."""
    doc = json.loads(BOX.read_text())
    if texture is not None:
        doc["images"].append({"uri": _png_uri(texture)})
        doc.setdefault("samplers", []).append({})
        doc["textures"].append({"sampler": len(doc["samplers"]) - 1, "source": len(doc["images"]) - 1})
        anisotropy = dict(anisotropy, anisotropyTexture={"index": len(doc["textures"]) - 1})
    mat = doc["materials"][0]
    mat["pbrMetallicRoughness"].update(metallicFactor=1.0, roughnessFactor=0.3)
    mat.setdefault("extensions", {})["KHR_materials_anisotropy"] = anisotropy
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"KHR_materials_anisotropy"})
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def _frame(path, lighting):
    asset = animkit.load(path)
    return np.asarray(animkit.render_frame(asset, 0.0, size=(96, 72), lighting=lighting, aa=1,
                                           background=(0, 0, 0))).astype(int)


@pytest.mark.parametrize("lighting", ["key", "studio"])
def test_the_texture_turns_and_scales_the_factor(tmp_path, lighting):
    # A texel (1, 1) in RG is the direction at 45 degrees, B = 128/255 scales the strength: the
    # frame of the factor turned by pi/4 at 128/255 of its strength.
    textured = _frame(_box(tmp_path, "t.gltf", {"anisotropyStrength": 0.9, "anisotropyRotation": 0.3},
                           (255, 255, 128)), lighting)
    turned = _frame(_box(tmp_path, "f.gltf", {"anisotropyStrength": 0.9 * 128 / 255,
                                              "anisotropyRotation": 0.3 + math.pi / 4}), lighting)
    isotropic = _frame(_box(tmp_path, "i.gltf", {"anisotropyStrength": 0.0}), lighting)
    assert np.abs(textured - turned).max() <= 1
    assert np.abs(textured - isotropic).max() > 20  # the anisotropy shows

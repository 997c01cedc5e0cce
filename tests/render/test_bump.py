"""EXT_materials_bump as three r187 shades it: the bumps tilt the normal, a normal map takes
precedence over them (normal_fragment_maps), and a factor of 0 is no bump.  The shading itself is
checked against three.js in test_threeview (Duck-bump)."""

import base64
import io
import json
from pathlib import Path

import numpy as np
from PIL import Image

import animkit

BOX = Path(__file__).parents[1] / "data" / "BoxTextured" / "glTF-Embedded" / "BoxTextured.gltf"


def _png_uri(pixels):
    out = io.BytesIO()
    Image.fromarray(pixels, "RGB").save(out, format="PNG")
    return "data:image/png;base64," + base64.b64encode(out.getvalue()).decode()


def _bumps(size=64, periods=4):
    x = (np.arange(size) + 0.5) / size
    h = 0.5 + 0.5 * np.outer(np.sin(2 * np.pi * periods * x), np.sin(2 * np.pi * periods * x))
    return np.repeat(np.round(255 * h).astype(np.uint8)[..., None], 3, axis=-1)


def _texture(doc, pixels):
    doc["images"].append({"uri": _png_uri(pixels)})
    doc.setdefault("samplers", []).append({})
    doc["textures"].append({"sampler": len(doc["samplers"]) - 1, "source": len(doc["images"]) - 1})
    return len(doc["textures"]) - 1


def _box(tmp_path, name, bump_factor=None, flat_normal_map=False):
    doc = json.loads(BOX.read_text())
    mat = doc["materials"][0]
    if bump_factor is not None:
        mat.setdefault("extensions", {})["EXT_materials_bump"] = {
            "bumpFactor": bump_factor, "bumpTexture": {"index": _texture(doc, _bumps())}}
        doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"EXT_materials_bump"})
    if flat_normal_map:  # (0.5, 0.5, 1): the normal itself
        mat["normalTexture"] = {"index": _texture(doc, np.full((2, 2, 3), (128, 128, 255), np.uint8))}
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def _frame(path, lighting="key"):
    asset = animkit.load(path)
    return np.asarray(animkit.render_frame(asset, 0.0, size=(96, 72), lighting=lighting, aa=1,
                                           background=(0, 0, 0))).astype(int)


def test_the_bumps_tilt_the_normal(tmp_path):
    for lighting in ("key", "studio"):
        plain = _frame(_box(tmp_path, "plain.gltf"), lighting)
        bumped = _frame(_box(tmp_path, "bumped.gltf", 4.0), lighting)
        box = plain[..., :3].max(axis=-1) > 0  # (the background is black)
        changed = np.abs(bumped - plain).max(axis=-1) > 2
        assert changed[box].mean() > 0.3 and not changed[~box].any()


def test_a_normal_map_takes_precedence_and_a_zero_factor_is_no_bump(tmp_path):
    mapped = _frame(_box(tmp_path, "mapped.gltf", flat_normal_map=True))
    assert (_frame(_box(tmp_path, "both.gltf", 4.0, flat_normal_map=True)) == mapped).all()
    assert (_frame(_box(tmp_path, "zero.gltf", 0.0)) == _frame(_box(tmp_path, "plain.gltf"))).all()

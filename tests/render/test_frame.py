"""render_frame: camera choice, automatic framing, the linear workflow, golden images."""

import base64
import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import animkit
from animkit.bundled import clip_path
from animkit.errors import RenderError
from animkit.render.frame import DEFAULT_BACKGROUND

DATA = Path(__file__).parents[1] / "data"
GOLDEN = DATA / "golden"
#: Set to regenerate the golden images after a deliberate change (then look at them).
REGEN = os.environ.get("ANIMKIT_REGEN_GOLDEN") == "1"


def srgb_encode(c):
    """IEC 61966-2-1, written out here as the oracle."""
    c = np.asarray(c, float)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def quad_gltf(tmp_path, factor, unlit=True, camera=True):
    """A unit quad at z = 0 facing +Z, one material, optionally a camera at z = 2."""
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    blob = pos.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                       "min": [-1, -1, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": list(factor)},
                       **({"extensions": {"KHR_materials_unlit": {}}} if unlit else {})}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    if unlit:
        doc["extensionsUsed"] = ["KHR_materials_unlit"]
    if camera:
        doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 1.2, "znear": 0.1}}]
        doc["nodes"].append({"camera": 0, "translation": [0, 0, 2]})
        doc["scenes"][0]["nodes"].append(1)
    path = tmp_path / "quad.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_linear_workflow_encodes_srgb_at_output(tmp_path):
    # An unlit linear base colour of 0.2 must come out as its sRGB encoding, like a GL sRGB
    # framebuffer would store it; the background is given in sRGB and passes unchanged.
    factor = (0.2, 0.5, 0.05, 1.0)
    img = np.asarray(animkit.render_frame(animkit.load(quad_gltf(tmp_path, factor)), 0.0, size=(64, 48)))
    centre = img[24, 32, :3].astype(int)
    expected = np.floor(srgb_encode(factor[:3]) * 255 + 0.5).astype(int)
    assert np.abs(centre - expected).max() <= 1
    corner = img[0, 0, :3].astype(int)  # yfov 1.2 at distance 2 leaves the corners empty
    assert np.abs(corner - np.round(np.array(DEFAULT_BACKGROUND[:3]) * 255)).max() <= 1


def test_lit_surface_facing_the_light_is_brighter_than_unlit_ambient(tmp_path):
    lit = np.asarray(animkit.render_frame(animkit.load(quad_gltf(tmp_path, (1, 1, 1, 1), unlit=False)),
                                          0.0, size=(32, 24)))
    value = lit[12, 16, 0] / 255.0
    # Flat Lambert with the default light: ambient + diffuse * n.L, n = +Z in eye space.
    from animkit.render.frame import _AMBIENT, _DIFFUSE, LIGHT_DIR

    n_dot_l = (LIGHT_DIR / np.linalg.norm(LIGHT_DIR))[2]
    assert value == pytest.approx(srgb_encode(min(_AMBIENT + _DIFFUSE * n_dot_l, 1.0)), abs=2 / 255)


def test_camera_selection_and_errors(tmp_path):
    asset = animkit.load(DATA / "Cameras" / "glTF" / "Cameras.gltf")
    first = np.asarray(animkit.render_frame(asset, 0, size=(48, 32)))
    explicit = np.asarray(animkit.render_frame(asset, 0, size=(48, 32), camera=0))
    ortho = np.asarray(animkit.render_frame(asset, 0, size=(48, 32), camera=1))
    auto = np.asarray(animkit.render_frame(asset, 0, size=(48, 32), camera="auto"))
    assert np.array_equal(first, explicit)
    assert not np.array_equal(first, ortho) and not np.array_equal(first, auto)
    with pytest.raises(RenderError, match="camera 7"):
        animkit.render_frame(asset, 0, size=(8, 8), camera=7)
    with pytest.raises(RenderError, match="no animation named"):
        animkit.render_frame(animkit.load(clip_path("robot_arm")), 0, size=(8, 8), animation="dance")
    with pytest.raises(RenderError, match="size"):
        animkit.render_frame(asset, 0, size=(0, 8))


def test_automatic_camera_keeps_the_whole_clip_in_view():
    asset = animkit.load(clip_path("robot_arm"))
    clip = asset.clips[0]
    bg = np.round(np.array(DEFAULT_BACKGROUND[:3]) * 255)
    for t in np.linspace(clip.start, clip.end, 7):
        img = np.asarray(animkit.render_frame(asset, t, size=(96, 54), camera="auto"))[..., :3]
        drawn = np.abs(img.astype(int) - bg).max(axis=-1) > 2
        border = np.concatenate([drawn[0], drawn[-1], drawn[:, 0], drawn[:, -1]])
        assert drawn.any() and not border.any(), f"arm leaves the frame at t={t}"


def test_skinned_and_morphed_meshes_move():
    man = animkit.load(clip_path("CesiumMan"))
    a, b = (np.asarray(animkit.render_frame(man, t, size=(48, 48))) for t in (0.2, 0.9))
    assert (np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 8).mean() > 0.01
    cube = animkit.load(DATA / "AnimatedMorphCube" / "glTF-Binary" / "AnimatedMorphCube.glb")
    a, b = (np.asarray(animkit.render_frame(cube, t, size=(48, 48))) for t in (0.0, 1.0))
    assert not np.array_equal(a, b)


GOLDEN_CASES = {
    # name: (file under tests/data, time, size)
    "BoxTextured": ("BoxTextured/glTF-Binary/BoxTextured.glb", 0.0, (96, 72)),
    "CesiumMan": (None, 0.5, (96, 96)),
    "BoxAnimated": ("BoxAnimated/glTF-Binary/BoxAnimated.glb", 1.8, (96, 72)),
    "robot_arm": (None, 1.3, (128, 72)),
}


@pytest.mark.parametrize("name", sorted(GOLDEN_CASES))
def test_golden_images(name):
    # Regression anchors: rendered once, inspected by eye, committed.  A real change to the
    # renderer regenerates them with ANIMKIT_REGEN_GOLDEN=1 and a look at the new pictures.
    rel, t, size = GOLDEN_CASES[name]
    path = clip_path(name) if rel is None else DATA / rel
    img = np.asarray(animkit.render_frame(animkit.load(path), t, size=size))
    golden_path = GOLDEN / f"frame_{name}.png"
    if REGEN:
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(img).save(golden_path)
    golden = np.asarray(Image.open(golden_path))
    assert golden.shape == img.shape
    close = np.abs(golden.astype(int) - img.astype(int)).max(axis=-1) <= 1
    assert close.mean() >= 0.999


def test_select_clip_by_index_name_or_digit_string():
    from animkit.render.frame import select_clip

    fox = animkit.load(clip_path("Fox"))
    names = [c.name for c in fox.clips]
    assert select_clip(fox, None) is fox.clips[0]
    assert select_clip(fox, 2) is fox.clips[2]
    assert select_clip(fox, "1") is fox.clips[1]          # command-line values pass as they are
    assert select_clip(fox, names[2]) is fox.clips[2]
    with pytest.raises(RenderError, match="does not exist"):
        select_clip(fox, "9")

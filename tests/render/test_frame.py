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


def quad_gltf(tmp_path, factor, unlit=True, camera=True, material=None, name="quad.gltf", normals=None):
    """A unit quad at z = 0 facing +Z, one material, optionally a camera at z = 2.

    ``material`` updates the material's JSON (e.g. metallic/roughness factors, alphaMode);
    ``normals`` (4, 3) replaces the +Z vertex normals.
    """
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    nrm = np.array([[0, 0, 1]] * 4 if normals is None else normals, np.float32)
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    blob = pos.tobytes() + nrm.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                       "min": [-1, -1, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": list(factor)},
                       **({"extensions": {"KHR_materials_unlit": {}}} if unlit else {}), **(material or {})}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]}],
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
    path = tmp_path / name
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


def three_key(c, metallic, roughness, n, v, l=(-0.4, 0.6, 0.7), e_direct=3.0, e_ambient=0.6, three=True):
    """threeview README, ``key`` mode, written out independently: direct GGX (three's Fresnel)
    with multi-scattering compensation + Lambert (1 - F) + ambient diffuse, per channel.
    ``l``, ``e_direct``, ``e_ambient`` and ``three`` (Fresnel approximation or the spec's
    (1 - x)^5) describe other lights the same way."""
    from animkit.render.brdf import DFG

    l = np.asarray(l, float) / np.linalg.norm(l)
    h = (l + v) / np.linalg.norm(l + v)
    nl, nv, nh, vh = (float(np.clip(np.dot(a, b), 0, 1)) for a, b in ((n, l), (n, v), (n, h), (v, h)))
    rho = min(max(roughness, 0.045), 1.0)
    # The DFG table is bilinear in (rho, n.v) at texel centres, clamped at the edges.
    s_, t_ = np.clip(rho * 16 - 0.5, 0, 15), np.clip(nv * 16 - 0.5, 0, 15)
    i0, j0 = int(s_), int(t_)
    i1, j1 = min(i0 + 1, 15), min(j0 + 1, 15)
    fs, ft = s_ - i0, t_ - j0
    A, B = ((1 - fs) * (1 - ft) * DFG[j0, i0] + fs * (1 - ft) * DFG[j0, i1] + (1 - fs) * ft * DFG[j1, i0]
            + fs * ft * DFG[j1, i1]).astype(float)
    weight = (lambda x: 2 ** ((-5.55473 * x - 6.98316) * x)) if three else (lambda x: (1 - x) ** 5)
    fresnel = lambda f0, x: f0 * (1 - weight(x)) + weight(x)  # noqa: E731
    a = rho ** 2
    D = a ** 2 / (np.pi * (nh ** 2 * (a ** 2 - 1) + 1) ** 2)
    V = 0.5 / max(nl * np.sqrt(a ** 2 + (1 - a ** 2) * nv ** 2) + nv * np.sqrt(a ** 2 + (1 - a ** 2) * nl ** 2), 1e-6)
    c = np.asarray(c, float)
    f0m = 0.04 * (1 - metallic) + c * metallic
    k_ms = 1 + f0m * (1 / (A + B) - 1)
    direct = e_direct * nl * (fresnel(f0m, vh) * V * D * k_ms + c * (1 - metallic) / np.pi * (1 - fresnel(0.04, vh)))
    fss_ess = 0.04 * A + B
    ems = 1 - (A + B)
    favg = 0.04 + 0.96 / 21
    ambient = e_ambient * c * (1 - metallic) / np.pi * (1 - fss_ess - favg * fss_ess / (1 - ems * favg) * ems)
    return direct + ambient


@pytest.mark.parametrize("metallic,roughness", [(0.0, 1.0), (0.0, 0.3), (1.0, 0.5)])
def test_key_lighting_is_three_r187s_standard_material(tmp_path, metallic, roughness):
    # A flat quad facing the camera head-on: at the centre pixel n = v = +Z in view space.
    base = (0.8, 0.5, 0.2, 1.0)
    path = quad_gltf(tmp_path, base, unlit=False,
                     material={"pbrMetallicRoughness": {"baseColorFactor": list(base), "metallicFactor": metallic,
                                                        "roughnessFactor": roughness}})
    img = np.asarray(animkit.render_frame(animkit.load(path), 0.0, size=(64, 48), lighting="key"))
    # The view vector at pixel (31, 23): its ray from the camera (z = 2, yfov 1.2) meets z = 0.
    x, y = 2 * 31.5 / 64 - 1, 1 - 2 * 23.5 / 48
    p = 2.0 * np.array([x * np.tan(0.6) * 64 / 48, y * np.tan(0.6), -1.0])
    want = np.floor(srgb_encode(np.clip(three_key(base[:3], metallic, roughness, np.array([0, 0, 1.0]),
                                                  -p / np.linalg.norm(p)), 0, 1)) * 255 + 0.5)
    assert np.abs(img[23, 31, :3].astype(int) - want).max() <= 1


@pytest.mark.parametrize("lighting", ["key", "studio"])
def test_flat_triangles_shade_like_interpolated_normals(tmp_path, lighting):
    # Three equal vertex normals take the shade's flat-triangle path (the normal as it is, no
    # geometric roughness); one normal off by a float32 step takes the interpolating path.
    # The surface is the same, so the frames must be too.
    material = {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.2, 1], "metallicFactor": 0.7,
                                         "roughnessFactor": 0.35}}
    tilted = np.array([[0.3, -0.2, 1.0]] * 4, np.float32) / np.float32(np.sqrt(1.13))
    nearly = tilted.copy()
    nearly[2, 0] += np.float32(1e-6)
    frames = [np.asarray(animkit.render_frame(animkit.load(quad_gltf(tmp_path, (0.8, 0.5, 0.2, 1), unlit=False,
                                                                     material=material, normals=n, name=f"{k}.gltf")),
                                              0.0, size=(96, 64), lighting=lighting, aa=4)).astype(int)
              for k, n in enumerate((tilted, nearly))]
    assert frames[0][32, 48, 3] == 255  # the quad covers the centre
    assert np.abs(frames[0] - frames[1]).max() <= 1


def test_emissive_strength_and_unlit_modes(tmp_path):
    # emissive x KHR_materials_emissive_strength adds to the lit colour; "unlit" shows the base
    # colour only (three's MeshBasicMaterial: no emission).
    base = (0.1, 0.1, 0.1, 1.0)
    ext = {"emissiveFactor": [0.05, 0.1, 0.0], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}},
           "pbrMetallicRoughness": {"baseColorFactor": list(base), "metallicFactor": 0.0}}
    asset = animkit.load(quad_gltf(tmp_path, base, unlit=False, material=ext))
    assert asset.materials[0].emissive_strength == 4.0
    lit = np.asarray(animkit.render_frame(asset, 0.0, size=(32, 24), lighting="key"))[11, 15, :3]
    want = three_key(base[:3], 0.0, 1.0, np.array([0, 0, 1.0]), np.array([0, 0, 1.0])) + 4.0 * np.array([0.05, 0.1, 0.0])
    assert np.abs(lit.astype(int) - np.floor(srgb_encode(np.clip(want, 0, 1)) * 255 + 0.5)).max() <= 1
    unlit = np.asarray(animkit.render_frame(asset, 0.0, size=(32, 24), lighting="unlit"))[11, 15, :3]
    assert np.abs(unlit.astype(int) - np.floor(srgb_encode(base[:3]) * 255 + 0.5)).max() <= 1


def test_alpha_modes(tmp_path):
    # Over a white background: OPAQUE ignores alpha, MASK drops fragments below the cutoff and
    # keeps the others opaque, BLEND mixes the encoded colours like three (src a + dst (1 - a)).
    base = (0.2, 0.4, 0.6, 0.3)
    def centre(material):
        path = quad_gltf(tmp_path, base, material=material, name=f"q{len(material)}{material.get('alphaCutoff', 0)}.gltf")
        return np.asarray(animkit.render_frame(animkit.load(path), 0.0, size=(32, 24), lighting="unlit",
                                               background=(1, 1, 1)))[11, 15].astype(int)
    enc = np.floor(srgb_encode(base[:3]) * 255 + 0.5)
    assert np.abs(centre({})[:3] - enc).max() <= 1
    assert np.abs(centre({"alphaMode": "MASK", "alphaCutoff": 0.25})[:3] - enc).max() <= 1
    assert np.array_equal(centre({"alphaMode": "MASK", "alphaCutoff": 0.5})[:3], [255, 255, 255])
    blended = centre({"alphaMode": "BLEND"})
    assert np.abs(blended[:3] - (enc * 0.3 + 255 * 0.7)).max() <= 1


def test_texcoord_1_and_texture_transform(tmp_path):
    # The base colour texture reads TEXCOORD_1 when texCoord is 1, through its
    # KHR_texture_transform: a 2x1 red|green texture, TEXCOORD_0 all at the red texel,
    # TEXCOORD_1 at the green one, or back at the red one after an offset of -0.5 in u.
    import io

    png = io.BytesIO()
    Image.fromarray(np.array([[[255, 0, 0, 255], [0, 255, 0, 255]]], np.uint8)).save(png, "PNG")
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    uv0 = np.full((4, 2), 0.25, np.float32)
    uv1 = np.full((4, 2), 0.75, np.float32)
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    blob = pos.tobytes() + uv0.tobytes() + uv1.tobytes() + idx.tobytes()
    def doc(transform):
        info = {"index": 0, "texCoord": 1}
        if transform:
            info["extensions"] = {"KHR_texture_transform": {"offset": [-0.5, 0.0]}}
        return {
            "asset": {"version": "2.0"}, "extensionsUsed": ["KHR_materials_unlit", "KHR_texture_transform"],
            "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                         + base64.b64encode(blob).decode()}],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 32},
                            {"buffer": 0, "byteOffset": 80, "byteLength": 32}, {"buffer": 0, "byteOffset": 112, "byteLength": 12}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]},
                          {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
                          {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
                          {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}],
            "images": [{"uri": "data:image/png;base64," + base64.b64encode(png.getvalue()).decode()}],
            "samplers": [{"magFilter": 9728, "minFilter": 9728}],
            "textures": [{"source": 0, "sampler": 0}],
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": info}, "extensions": {"KHR_materials_unlit": {}}}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 2}, "indices": 3,
                                        "material": 0}]}],
            "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0, 0, 2]}],
            "cameras": [{"type": "perspective", "perspective": {"yfov": 1.2, "znear": 0.1}}],
            "scenes": [{"nodes": [0, 1]}], "scene": 0}
    for transform, want in ((False, [0, 255, 0]), (True, [255, 0, 0])):
        path = tmp_path / f"uv1_{transform}.gltf"
        path.write_text(json.dumps(doc(transform)))
        img = np.asarray(animkit.render_frame(animkit.load(path), 0.0, size=(16, 12)))
        assert img[5, 7, :3].tolist() == want


def test_camera_matrices_and_argument_errors(tmp_path):
    asset = animkit.load(quad_gltf(tmp_path, (0.2, 0.5, 0.05, 1.0)))
    from animkit.render.frame import camera_matrices

    view, proj = camera_matrices(asset, asset.scene.rest_pose(), 4 / 3)
    given = np.asarray(animkit.render_frame(asset, 0.0, size=(32, 24), camera=(view, proj)))
    assert np.array_equal(given, np.asarray(animkit.render_frame(asset, 0.0, size=(32, 24))))
    bad = [dict(size=(32.0, 24)), dict(size=(True, 24)), dict(size=(32,)), dict(aa=2), dict(aa=True),
           dict(lighting="sunny"), dict(method="slurp"), dict(camera=(np.eye(3), proj)),
           dict(camera=(np.full((4, 4), np.nan), proj)), dict(camera="front")]
    for kwargs in bad:
        with pytest.raises(RenderError):
            animkit.render_frame(asset, 0.0, **{"size": (8, 6), **kwargs})
    for t in (float("nan"), float("inf"), "soon", None):
        with pytest.raises(RenderError):
            animkit.render_frame(asset, t, size=(8, 6))


def test_aa4_gives_partial_coverage_on_silhouette_edges(tmp_path):
    # A slanted white unlit quad on black.  aa=1 is all or nothing; the pixels the silhouette
    # crosses are those 16 samples see partly covered, and most of them are partial at aa=4 too.
    asset = animkit.load(quad_gltf(tmp_path, (1, 1, 1, 1)))
    c, s = np.cos(0.3), np.sin(0.3)
    view = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, -3], [0, 0, 0, 1]], float)
    from animkit.spatial import projection

    proj = projection.perspective(0.9, 4 / 3, 0.1, 10.0)
    one, four, sixteen = (np.asarray(animkit.render_frame(asset, 0.0, size=(96, 72), camera=(view, proj), aa=aa,
                                                          background=(0, 0, 0)))[..., 0].astype(int)
                          for aa in (1, 4, 16))
    assert set(np.unique(one)) <= {0, 255}
    crossed = (sixteen > 0) & (sixteen < 255)
    partial = (four > 0) & (four < 255)
    assert crossed.sum() > 100
    assert (partial & crossed).sum() >= 0.75 * crossed.sum()
    assert (partial & ~crossed).sum() <= 0.05 * partial.sum()
    # Away from the silhouette the three agree.
    assert np.array_equal(one[~crossed & ~partial], four[~crossed & ~partial])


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


def test_frames_do_not_depend_on_the_frames_before_them():
    # render_frame reuses visibility buffers per asset: a frame is the same after other
    # frames, other sizes and other sample counts as on a fresh load.
    man = animkit.load(clip_path("CesiumMan"))
    first = np.asarray(animkit.render_frame(man, 0.2, size=(64, 48), aa=4))
    for t, size, aa in ((0.9, (64, 48), 4), (0.5, (40, 30), 1), (0.9, (64, 48), 1)):
        animkit.render_frame(man, t, size=size, aa=aa)
    np.testing.assert_array_equal(np.asarray(animkit.render_frame(man, 0.2, size=(64, 48), aa=4)), first)
    fresh = animkit.load(clip_path("CesiumMan"))
    np.testing.assert_array_equal(np.asarray(animkit.render_frame(fresh, 0.2, size=(64, 48), aa=4)), first)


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


def morph_gltf(tmp_path, n_targets=6):
    """A quad with n_targets morph targets, each lifting it by 1 in y, played one at a time
    (weights one-hot per key, STEP), like frame-by-frame morph clips (Parrot, Stork)."""
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    delta = np.tile(np.array([[0, 1, 0]], np.float32), (4, 1))
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    times = np.arange(n_targets, dtype=np.float32)
    weights = np.eye(n_targets, dtype=np.float32).reshape(-1)
    blob = pos.tobytes() + delta.tobytes() + idx.tobytes() + bytes(4) + times.tobytes() + weights.tobytes()
    views = [(0, 48), (48, 48), (96, 12), (112, 4 * n_targets), (112 + 4 * n_targets, 4 * n_targets * n_targets)]
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": o, "byteLength": n} for o, n in views],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 1, 0], "max": [0, 1, 0]},
                      {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
                      {"bufferView": 3, "componentType": 5126, "count": n_targets, "type": "SCALAR",
                       "min": [0], "max": [n_targets - 1]},
                      {"bufferView": 4, "componentType": 5126, "count": n_targets * n_targets, "type": "SCALAR"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 2,
                                    "targets": [{"POSITION": 1}] * n_targets}], "weights": [0.0] * n_targets}],
        "nodes": [{"mesh": 0}],
        "animations": [{"samplers": [{"input": 3, "output": 4, "interpolation": "STEP"}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}],
        "scenes": [{"nodes": [0]}], "scene": 0,
    }
    path = tmp_path / "morph.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_automatic_camera_frames_morphs_by_their_actual_weights(tmp_path):
    from animkit.render.framing import scene_bounds

    asset = animkit.load(morph_gltf(tmp_path))
    lo, hi = scene_bounds(asset, asset.clips[0])
    # Always exactly one target at weight 1: the quad is lifted by 1 (adding every target's
    # reach would give a box 6 higher).
    assert np.allclose(lo, [-1, 0, 0]) and np.allclose(hi, [1, 2, 0])


def test_far_away_scene_gives_a_render_error_or_a_sane_camera(tmp_path):
    path = quad_gltf(tmp_path, (1, 1, 1, 1), camera=False)
    doc = json.loads(path.read_text())
    # Everywhere 1e17 away: float64 cannot offset the camera from a 2-unit quad there.
    doc["nodes"][0]["translation"] = [1e17, 1e17, 1e17]
    path.write_text(json.dumps(doc))
    with pytest.raises(RenderError, match="float64"):
        animkit.render_frame(animkit.load(path), 0.0, size=(16, 12))
    # 1e17 along x only (the case that raised a bare ValueError from look_at): a camera.
    doc["nodes"][0]["translation"] = [1e17, 0, 0]
    path.write_text(json.dumps(doc))
    assert animkit.render_frame(animkit.load(path), 0.0, size=(16, 12)).size == (16, 12)
    # Something near the origin too: the box is huge, the camera sane, the image drawn.
    doc["nodes"].append({"mesh": 0})
    doc["scenes"][0]["nodes"].append(1)
    path.write_text(json.dumps(doc))
    assert animkit.render_frame(animkit.load(path), 0.0, size=(16, 12)).size == (16, 12)


def test_cli_choices_are_render_frames():
    from animkit import argtypes
    from animkit.render.frame import AA_SAMPLES
    from animkit.render.lighting import LIGHTING_MODES

    assert set(argtypes.LIGHTING_MODES) == set(LIGHTING_MODES)
    assert tuple(argtypes.AA_SAMPLES) == tuple(AA_SAMPLES)


@pytest.mark.parametrize("kind", ["directional", "point", "spot"])
def test_file_lights_follow_khr_lights_punctual(tmp_path, kind):
    # One light of the file on a rough dielectric quad, seen head-on: directional E = I n.l;
    # point E = I / d^2 n.l, windowed by (1 - (d/range)^4)^2; spot additionally by the
    # extension's smooth cone falloff.  Plus the file mode's ambient.  None picks "file".
    from animkit.render.lighting import FILE_AMBIENT

    base = (0.6, 0.6, 0.6, 1.0)
    path = quad_gltf(tmp_path, base, unlit=False,
                     material={"pbrMetallicRoughness": {"baseColorFactor": list(base), "metallicFactor": 0.0}})
    doc = json.loads(path.read_text())
    light = {"type": kind, "intensity": 2.0, "color": [1.0, 0.9, 0.8]}
    pos = np.array([0.5, 0.7, 1.5])  # world; the quad's centre is the origin, the camera at z = 2
    if kind != "directional":
        light["range"] = 4.0
    if kind == "spot":
        light["spot"] = {"innerConeAngle": 0.05, "outerConeAngle": 0.4}
    # The light's -Z axis points from pos at the quad's centre, slightly off for the spot cone.
    aim = -pos / np.linalg.norm(pos)
    if kind == "spot":
        aim = (aim + np.array([0.15, 0.0, 0.0])) / np.linalg.norm(aim + np.array([0.15, 0.0, 0.0]))
    z = -aim
    x = np.cross([0, 1, 0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    from animkit.spatial import quat

    q = quat.from_matrix(np.stack([x, y, z], axis=1))
    doc["extensionsUsed"] = doc.get("extensionsUsed", []) + ["KHR_lights_punctual"]
    doc["extensions"] = {"KHR_lights_punctual": {"lights": [light]}}
    doc["nodes"].append({"translation": pos.tolist(), "rotation": q.tolist(),
                         "extensions": {"KHR_lights_punctual": {"light": 0}}})
    doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    path.write_text(json.dumps(doc))
    img = np.asarray(animkit.render_frame(animkit.load(path), 0.0, size=(64, 48)))
    # View space = world moved by -2 in z (the camera at z = 2 looks down -Z).
    x_ndc, y_ndc = 2 * 31.5 / 64 - 1, 1 - 2 * 23.5 / 48
    p = 2.0 * np.array([x_ndc * np.tan(0.6) * 64 / 48, y_ndc * np.tan(0.6), -1.0])
    light_view = pos - np.array([0, 0, 2.0])
    to_light = light_view - p
    d = np.linalg.norm(to_light)
    e = 2.0 * np.array([1.0, 0.9, 0.8])
    if kind == "directional":
        to_light = -aim
    else:
        e = e / d ** 2 * np.clip(1 - (d / 4.0) ** 4, 0, 1) ** 2
    if kind == "spot":
        cd = np.dot(-to_light / d, aim)
        t = np.clip((cd - np.cos(0.4)) / (np.cos(0.05) - np.cos(0.4)), 0, 1)
        e = e * t * t
    want = np.array([three_key(base[c:c + 1], 0.0, 1.0, np.array([0, 0, 1.0]), -p / np.linalg.norm(p), l=to_light,
                               e_direct=e[c], e_ambient=FILE_AMBIENT, three=False)[0] for c in range(3)])
    assert np.abs(img[23, 31, :3].astype(int) - np.floor(srgb_encode(np.clip(want, 0, 1)) * 255 + 0.5)).max() <= 1

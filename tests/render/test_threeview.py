"""render_frame against three.js r187 (threeview) on real glTF samples, ``key`` and ``unlit``.

Each case (and variants of some: WaterBottle without its TANGENTs, for three's derivative
tangent frame; the Duck with a KHR_materials_sheen layer, a KHR_materials_clearcoat one,
KHR_materials_ior and _specular, KHR_materials_anisotropy or KHR_materials_iridescence added;
the CesiumMilkTruck's
windows as glass, with and without KHR_materials_dispersion: factors and textures) is
rendered by threeview once per lighting mode (all its times in one call, two calls
at a time) and by animkit with the camera matrices threeview reports, at aa=1 (three without
MSAA samples pixel centres too).  The figures are issue 10's: SSIM mean and minimum, the
foreground mean absolute difference per channel in every frame, and the share of foreground
pixels within 4 levels over all frames.
"""

import base64
import io
import json
import shutil
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from PIL import Image

import animkit

from threeview import CASES, SIZE, Case, available, figures, frame_camera, render_three

pytest.importorskip("skimage")

#: lighting: (mean SSIM, min SSIM, max foreground MAE per frame, share of pixels within 4 levels)
LIMITS = {"key": (0.975, 0.96, 3.0, 0.90), "unlit": (0.99, 0.98, 2.0, 0.95)}


def variant(case, folder, suffix, edit):
    """A copy of a .gltf case whose JSON ``edit(doc)`` changed, as the case ``<name>-<suffix>``."""
    shutil.copytree(case.path.parent, folder)
    doc = json.loads((folder / case.path.name).read_text())
    edit(doc)
    path = folder / f"{case.path.stem}_{suffix}.gltf"
    path.write_text(json.dumps(doc))
    return Case(f"{case.name}-{suffix}", path, case.times, case.animation)


def drop_tangents(doc):
    """No TANGENT attributes: three then builds the normal map's frame from screen-space
    derivatives (and so must animkit's key mode)."""
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            prim["attributes"].pop("TANGENT", None)


def _use_extension(doc, name, params):
    for mat in doc["materials"]:
        mat.setdefault("extensions", {})[name] = params(mat)
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {name})


def add_sheen(doc):
    """A KHR_materials_sheen layer: an orange sheen colour scaled by the base colour texture,
    roughness 0.45 scaled by that texture's alpha (without the sheen, animkit's frame misses
    three's by 4.5 levels on the Duck)."""
    def params(mat):
        texture = mat["pbrMetallicRoughness"]["baseColorTexture"]["index"]
        return {"sheenColorFactor": [1.0, 0.45, 0.2], "sheenRoughnessFactor": 0.45,
                "sheenColorTexture": {"index": texture}, "sheenRoughnessTexture": {"index": texture}}
    _use_extension(doc, "KHR_materials_sheen", params)


def _own_texture(doc):
    """A new texture (and sampler, a copy of its) of the first texture's image; its index."""
    doc["samplers"].append(dict(doc["samplers"][doc["textures"][0].get("sampler", 0)]))
    doc["textures"].append({"sampler": len(doc["samplers"]) - 1, "source": doc["textures"][0]["source"]})
    return len(doc["textures"]) - 1


def add_clearcoat(doc):
    """A KHR_materials_clearcoat layer over a rough (0.9) surface: the coat's factor 1 scaled by
    the base colour image's R, roughness 0.35 by its G (without the coat, animkit's frame is 9
    levels off in blue on the Duck).  The coat reads the image through a texture of its own
    with a sampler of its own: three shares one Texture object per (image, sampler) and the
    last colour space set wins, so with the base colour's texture it would decode the coat's
    texels as sRGB."""
    coat = _own_texture(doc)
    for mat in doc["materials"]:
        mat["pbrMetallicRoughness"]["roughnessFactor"] = 0.9
    _use_extension(doc, "KHR_materials_clearcoat", lambda mat: {
        "clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 0.35, "clearcoatTexture": {"index": coat},
        "clearcoatRoughnessTexture": {"index": coat}})


def add_glass(doc):
    """The truck's windows as light, slightly rough, thick orange glass
    (KHR_materials_transmission 0.9, roughness 0.3, KHR_materials_ior 1.25, KHR_materials_volume
    thickness 0.5 with attenuation to (0.9, 0.5, 0.2) over 0.5): the cab is seen through them
    displaced by the refraction, tinted, blurred by half the roughness (as three scales it for
    the ior).  animkit's frame is at MAE 2.12 from three's without the volume, 22.1 with the
    windows shaded opaque."""
    for mat in doc["materials"]:
        if mat["name"] == "glass":
            mat["pbrMetallicRoughness"].update(baseColorFactor=[0.7, 0.9, 0.8, 1.0], roughnessFactor=0.3)
            mat["extensions"] = {"KHR_materials_transmission": {"transmissionFactor": 0.9},
                                 "KHR_materials_ior": {"ior": 1.25},
                                 "KHR_materials_volume": {"thicknessFactor": 0.5, "attenuationDistance": 0.5,
                                                          "attenuationColor": [0.9, 0.5, 0.2]}}
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {
        "KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"})


def add_dispersion(doc):
    """:func:`add_glass` with KHR_materials_dispersion 20 at ior 1.5 (each channel refracted
    with an ior of its own: 1.25, 1.5 and 1.75): the cab behind the windows splits into
    colour fringes."""
    add_glass(doc)
    for mat in doc["materials"]:
        if mat["name"] == "glass":
            mat["extensions"]["KHR_materials_ior"]["ior"] = 1.5
            mat["extensions"]["KHR_materials_dispersion"] = {"dispersion": 20.0}
    doc["extensionsUsed"] = sorted(set(doc["extensionsUsed"]) | {"KHR_materials_dispersion"})


def _png_uri(rgb):
    """A 2x2 PNG of one colour, as a data URI."""
    out = io.BytesIO()
    Image.new("RGB", (2, 2), rgb).save(out, format="PNG")
    return "data:image/png;base64," + base64.b64encode(out.getvalue()).decode()


def add_anisotropy(doc):
    """KHR_materials_anisotropy (strength 0.8, rotated 0.6 rad, turned and scaled by a texture
    of direction (200, 100) and strength 230/255) on a metallic, smoother (0.35) Duck: without
    TANGENT, three (and animkit's key mode) builds the tangent frame from the derivatives of the
    base colour's UV, and the highlight stretches along the rotated direction.  Without the
    anisotropy, animkit's frame is 36 levels off three's."""
    doc["images"].append({"uri": _png_uri((200, 100, 230))})
    doc["samplers"].append({})
    doc["textures"].append({"sampler": len(doc["samplers"]) - 1, "source": len(doc["images"]) - 1})
    direction = len(doc["textures"]) - 1
    for mat in doc["materials"]:
        mat["pbrMetallicRoughness"].update(metallicFactor=1.0, roughnessFactor=0.35)
    _use_extension(doc, "KHR_materials_anisotropy", lambda mat: {
        "anisotropyStrength": 0.8, "anisotropyRotation": 0.6, "anisotropyTexture": {"index": direction}})


def _bumps_uri(size=128, periods=8):
    """A grey PNG of smooth bumps, ``0.5 + 0.5 sin(2 pi k x) sin(2 pi k y)`` for k periods, as a
    data URI."""
    x = (np.arange(size) + 0.5) / size
    height = 0.5 + 0.5 * np.outer(np.sin(2 * np.pi * periods * x), np.sin(2 * np.pi * periods * x))
    out = io.BytesIO()
    Image.fromarray(np.repeat(np.round(255 * height).astype(np.uint8)[..., None], 3, axis=-1), "RGB").save(
        out, format="PNG")
    return "data:image/png;base64," + base64.b64encode(out.getvalue()).decode()


def add_bump(doc):
    """EXT_materials_bump (factor 3) with a texture of smooth bumps on the Duck, which has no
    normal map: three tilts the normal against the height's screen-space gradient in the frame
    of the position's derivatives.  Without the bumps, animkit's frame is 5.6 levels off
    three's (MAE)."""
    doc["images"].append({"uri": _bumps_uri()})
    doc["samplers"].append({})
    doc["textures"].append({"sampler": len(doc["samplers"]) - 1, "source": len(doc["images"]) - 1})
    heights = len(doc["textures"]) - 1
    _use_extension(doc, "EXT_materials_bump", lambda mat: {"bumpFactor": 3.0, "bumpTexture": {"index": heights}})


def add_iridescence(doc):
    """KHR_materials_iridescence (factor 1, film ior 1.3) on a smoother (0.3) Duck, the film's
    thickness between 100 and 500 nm by the base colour image's G (read through a texture and
    sampler of its own, linear: see :func:`add_clearcoat`): colours that change with n.v and
    the thickness.  Without the film, animkit's frame is 3.97 levels off three's."""
    film = _own_texture(doc)
    for mat in doc["materials"]:
        mat["pbrMetallicRoughness"]["roughnessFactor"] = 0.3
    _use_extension(doc, "KHR_materials_iridescence", lambda mat: {
        "iridescenceFactor": 1.0, "iridescenceIor": 1.3, "iridescenceThicknessMinimum": 100.0,
        "iridescenceThicknessMaximum": 500.0, "iridescenceThicknessTexture": {"index": film}})


def add_specular(doc):
    """KHR_materials_ior 2.2 and KHR_materials_specular (factor 0.7, an orange colour scaled by
    the base colour image, sRGB, and the factor by its alpha) on a smoother (0.35) Duck: the
    plain smoother Duck is 8 levels off three's frame."""
    texture = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"]
    for mat in doc["materials"]:
        mat["pbrMetallicRoughness"]["roughnessFactor"] = 0.35
    _use_extension(doc, "KHR_materials_ior", lambda mat: {"ior": 2.2})
    _use_extension(doc, "KHR_materials_specular", lambda mat: {
        "specularFactor": 0.7, "specularColorFactor": [1.0, 0.45, 0.2], "specularColorTexture": {"index": texture},
        "specularTexture": {"index": texture}})


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    why = available()
    if why:
        pytest.skip(f"threeview unavailable: {why}")
    missing = [c.label for c in CASES if not c.path.exists()]
    if missing:
        pytest.skip(f"../shared samples missing: {missing}")
    bottle = next(c for c in CASES if c.name == "WaterBottle")
    duck = next(c for c in CASES if c.name == "Duck")
    truck = next(c for c in CASES if c.name == "CesiumMilkTruck")
    return CASES + [variant(bottle, tmp_path_factory.mktemp("no_tangents") / "WaterBottle", "no-tangents",
                            drop_tangents),
                    variant(duck, tmp_path_factory.mktemp("sheen") / "Duck", "sheen", add_sheen),
                    variant(duck, tmp_path_factory.mktemp("clearcoat") / "Duck", "clearcoat", add_clearcoat),
                    variant(truck, tmp_path_factory.mktemp("glass") / "CesiumMilkTruck", "glass", add_glass),
                    variant(truck, tmp_path_factory.mktemp("dispersion") / "CesiumMilkTruck", "dispersion",
                            add_dispersion),
                    variant(duck, tmp_path_factory.mktemp("specular") / "Duck", "specular", add_specular),
                    variant(duck, tmp_path_factory.mktemp("anisotropy") / "Duck", "anisotropy", add_anisotropy),
                    variant(duck, tmp_path_factory.mktemp("iridescence") / "Duck", "iridescence", add_iridescence),
                    variant(duck, tmp_path_factory.mktemp("bump") / "Duck", "bump", add_bump)]


@pytest.fixture(scope="module")
def three_frames(cases, tmp_path_factory):
    root = tmp_path_factory.mktemp("threeview")
    jobs = [(c, lighting) for c in cases for lighting in LIMITS]
    with ThreadPoolExecutor(2) as pool:
        results = pool.map(lambda job: render_three(job[0], job[1], root / job[0].label / job[1]), jobs)
        return {(c.label, lighting): r for (c, lighting), r in zip(jobs, results)}


@pytest.mark.parametrize("lighting", sorted(LIMITS))
def test_frames_match_three_js(cases, three_frames, lighting):
    mean_ssim, min_ssim, max_mae, share = LIMITS[lighting]
    rows, ssims, n_fg, n_within = [], [], 0, 0
    for case in cases:
        asset = animkit.load(case.path)
        images, info = three_frames[(case.label, lighting)]
        for ref, frame in zip(images, info["frames"]):
            img = animkit.render_frame(asset, frame["time"], size=SIZE, camera=frame_camera(frame),
                                       lighting=lighting, aa=1, background=(0, 0, 0), animation=case.animation)
            s, mae, n, within = figures(ref, np.asarray(img.convert("RGB")))
            rows.append((case.label, frame["time"], s, mae, within / max(n, 1)))
            ssims.append(s)
            n_fg += n
            n_within += within
    table = "\n".join(f"{label:28s} t={t:5.2f} ssim={s:.4f} mae={m:5.2f} within4={w:.3f}"
                      for label, t, s, m, w in rows)
    print(f"\n{lighting}: mean SSIM {np.mean(ssims):.4f}, within 4 levels {n_within / n_fg:.4f}\n{table}")
    assert np.mean(ssims) >= mean_ssim, table
    assert min(ssims) >= min_ssim, table
    assert max(r[3] for r in rows) <= max_mae, table
    assert n_within / n_fg >= share, table

"""render_frame against three.js r187 (threeview) on real glTF samples, ``key`` and ``unlit``.

Each case (and WaterBottle without its TANGENTs, for three's derivative tangent frame, and the
Duck with a KHR_materials_sheen layer added: colour factor and texture, roughness factor and
texture) is
rendered by threeview once per lighting mode (all its times in one call, two calls
at a time) and by animkit with the camera matrices threeview reports, at aa=1 (three without
MSAA samples pixel centres too).  The figures are issue 10's: SSIM mean and minimum, the
foreground mean absolute difference per channel in every frame, and the share of foreground
pixels within 4 levels over all frames.
"""

import json
import shutil
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import animkit

from threeview import CASES, SIZE, Case, available, figures, frame_camera, render_three

pytest.importorskip("skimage")

#: lighting: (mean SSIM, min SSIM, max foreground MAE per frame, share of pixels within 4 levels)
LIMITS = {"key": (0.975, 0.96, 3.0, 0.90), "unlit": (0.99, 0.98, 2.0, 0.95)}


def without_tangents(case, folder):
    """A copy of a .gltf case with its TANGENT attributes removed: three then builds the normal
    map's frame from screen-space derivatives (and so must animkit's key mode)."""
    shutil.copytree(case.path.parent, folder)
    doc = json.loads((folder / case.path.name).read_text())
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            prim["attributes"].pop("TANGENT", None)
    path = folder / f"{case.path.stem}_no_tangents.gltf"
    path.write_text(json.dumps(doc))
    return Case(f"{case.name}-no-tangents", path, case.times, case.animation)


def with_sheen(case, folder):
    """A copy of a .gltf case whose materials get a KHR_materials_sheen layer: an orange sheen
    colour scaled by the base colour texture, roughness 0.45 scaled by that texture's alpha
    (without the sheen, animkit's frame misses three's by 4.5 levels on the Duck)."""
    shutil.copytree(case.path.parent, folder)
    doc = json.loads((folder / case.path.name).read_text())
    for mat in doc["materials"]:
        texture = mat["pbrMetallicRoughness"]["baseColorTexture"]["index"]
        mat.setdefault("extensions", {})["KHR_materials_sheen"] = {
            "sheenColorFactor": [1.0, 0.45, 0.2], "sheenRoughnessFactor": 0.45,
            "sheenColorTexture": {"index": texture}, "sheenRoughnessTexture": {"index": texture}}
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"KHR_materials_sheen"})
    path = folder / f"{case.path.stem}_sheen.gltf"
    path.write_text(json.dumps(doc))
    return Case(f"{case.name}-sheen", path, case.times, case.animation)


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
    return CASES + [without_tangents(bottle, tmp_path_factory.mktemp("no_tangents") / "WaterBottle"),
                    with_sheen(duck, tmp_path_factory.mktemp("sheen") / "Duck")]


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

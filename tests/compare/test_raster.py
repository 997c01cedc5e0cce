"""compare-raster: uv error of affine and span16 interpolation against perspective-correct uv,
which is itself checked against a ray-plane intersection written here."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from animkit.compare import raster
from animkit.render import rasterize
from animkit.spatial import projection

TEX = 64
SIZE = 128
POS = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
IDX = np.array([[0, 1, 2], [0, 2, 3]])
UV = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], float)
TEXTURE = np.zeros((TEX, TEX, 3), np.uint8)
DATA = Path(__file__).resolve().parents[1] / "data"


def model_view(angle):
    """The quad turned by ``angle`` about the vertical axis, 3 units in front of the camera."""
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    m[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    m[2, 3] = -3.0
    return m


PROJ = projection.perspective(np.radians(60), 1.0, 0.1, 100.0)


def frames(angle):
    mvp = PROJ @ model_view(angle)
    return {m: rasterize(POS, IDX, mvp, SIZE, SIZE, uv=UV, texture=TEXTURE, interpolation=m, return_uv=True)
            for m in ("perspective", "affine", "span16")}


def ray_cast_uv(angle):
    """uv at every pixel centre from the eye ray through it meeting the quad's plane."""
    f = 1.0 / np.tan(np.radians(30))
    col, row = np.meshgrid(np.arange(SIZE) + 0.5, np.arange(SIZE) + 0.5)
    x_ndc = 2.0 * col / SIZE - 1.0
    y_ndc = 1.0 - 2.0 * row / SIZE  # images are stored top row first
    ray = np.stack([x_ndc / f, y_ndc / f, -np.ones_like(x_ndc)], axis=-1)
    mv = model_view(angle)
    normal, origin = mv[:3, 2], mv[:3, 3]
    hit = ray * ((origin @ normal) / (ray @ normal))[..., None]
    local = (hit - origin) @ mv[:3, :3]  # rows of R^T: back to the quad's own axes
    return np.stack([(local[..., 0] + 1) / 2, (1 - local[..., 1]) / 2], axis=-1)


def test_perspective_uv_is_the_ray_cast():
    ref = frames(np.radians(50))["perspective"]
    err = raster.uv_error_texels(ref.uv, ray_cast_uv(np.radians(50)), (TEX, TEX))
    assert np.isfinite(err).sum() > 1000
    assert np.nanmax(err) < 1e-3


def test_affine_error_zero_facing_the_camera_and_growing_with_the_angle():
    maxima = []
    for degrees in (0, 20, 40, 60):
        f = frames(np.radians(degrees))
        err = raster.uv_error_texels(f["affine"].uv, f["perspective"].uv, (TEX, TEX))
        maxima.append(np.nanmax(err))
    assert maxima[0] < 1e-3
    assert all(b > a + 0.5 for a, b in zip(maxima, maxima[1:]))


def test_span16_exact_on_every_16th_column():
    f = frames(np.radians(60))
    err = raster.uv_error_texels(f["span16"].uv, f["perspective"].uv, (TEX, TEX))
    assert np.isfinite(err[:, ::16]).sum() > 50
    assert np.nanmax(err[:, ::16]) == 0.0
    # Between the exact columns the linear pieces do deviate, far less than affine does.
    affine = raster.uv_error_texels(f["affine"].uv, f["perspective"].uv, (TEX, TEX))
    assert 1e-3 < np.nanmax(err) < 0.5 * np.nanmax(affine)


def test_command_on_a_textured_box(tmp_path):
    parser = argparse.ArgumentParser()
    raster.add_arguments(parser)
    path = DATA / "BoxTextured" / "glTF-Binary" / "BoxTextured.glb"
    assert raster.run(parser.parse_args([str(path), "--size", "96x72", "-o", str(tmp_path)])) == 0
    data = json.loads((tmp_path / "compare_raster.json").read_text())
    assert set(data["metrics"]) == {"affine", "span16", "w-buffer", "reversed-z"}
    for name, *_ in raster.VARIANTS:
        assert (tmp_path / f"{name}.png").exists()
    for name in data["metrics"]:
        assert (tmp_path / f"uv_error_{name}.png").exists()
    m = data["metrics"]
    # Every box pixel is textured, so its texel size is known and it is compared.
    assert m["affine"]["pixels_compared"] > 1000
    assert m["affine"]["max_uv_error_texels"] > m["span16"]["max_uv_error_texels"]
    # Depth-buffer variants change which fragment wins only where depths tie: not on a box.
    for name in ("w-buffer", "reversed-z"):
        assert m[name]["coverage_mismatch"] == 0
        assert m[name]["max_uv_error_texels"] < 1e-3
    assert "| affine |" in (tmp_path / "compare_raster.md").read_text()

"""Golden images rendered by Mesa llvmpipe (glref), and live glref comparisons when present."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from animkit.render import rasterize
from raster_scenes import golden_scenes

GOLDEN = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "golden")
GLREF_DIR = os.environ.get("GLREF_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "tools", "glref"))
GLREF_VENV = os.environ.get("GLREF_VENV") or os.path.join(os.path.expanduser("~"), ".cache", "glref-venv")


def _kwargs(sc):
    # glref's scene vocabulary and defaults, mapped onto rasterize's arguments.
    kw = dict(colors=sc.get("colors"), uv=sc.get("uv"), texture=sc.get("texture"),
              filter=str(sc.get("filter", "linear")), wrap=str(sc.get("wrap", "repeat")),
              cull=None if str(sc.get("cull", "none")) == "none" else str(sc["cull"]),
              front_face=str(sc.get("front_face", "ccw")), shading=str(sc.get("shading", "unlit")),
              interpolation=str(sc.get("interp", "perspective")),
              background=sc.get("clear", np.zeros(4)), light_dir=sc.get("light_dir", (0, 0, 1)),
              ambient=float(sc.get("ambient", 0.2)), diffuse=float(sc.get("diffuse", 0.8)))
    if kw["shading"] in ("gouraud", "lambert"):
        kw["normals"] = sc["normals"]
    return kw


def _render(sc):
    return rasterize(sc["positions"], sc["indices"], sc["mvp"], int(sc["width"]), int(sc["height"]),
                     **_kwargs(sc))


def _agreement(ours, ref_rgba, ref_covered):
    same_cov = (ours.depth < 1.0) == ref_covered
    close = np.all(np.abs(ours.color.astype(int) - ref_rgba.astype(int)) <= 1, axis=-1)
    return float(np.mean(same_cov & close))


@pytest.mark.parametrize("name", sorted(golden_scenes()))
def test_matches_llvmpipe_golden(name):
    sc = golden_scenes()[name]
    ref = np.asarray(Image.open(os.path.join(GOLDEN, f"raster_{name}.png")).convert("RGBA"))
    f = _render(sc)
    # The scenes clear to alpha 0 and draw alpha 1, so the golden's alpha is its coverage.
    assert _agreement(f, ref, ref[..., 3] > 0) >= 0.999
    assert (f.depth < 1).mean() > 0.3


def _have_glref():
    py = os.path.join(GLREF_VENV, "bin", "python")
    if not (os.path.exists(py) and os.path.exists(os.path.join(GLREF_DIR, "glref.py"))):
        return False
    return subprocess.run([py, os.path.join(GLREF_DIR, "glref.py"), "info"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _have_glref(), reason="glref (Mesa llvmpipe) not set up")
@pytest.mark.parametrize("name", ["quad", "sphere", "sheet"])
def test_matches_llvmpipe_on_benchmark_scenes(name, tmp_path):
    subprocess.run([sys.executable, os.path.join(GLREF_DIR, "scenes.py"), name, str(tmp_path / "s.npz")], check=True)
    subprocess.run([sys.executable, os.path.join(GLREF_DIR, "glref.py"), "render", str(tmp_path / "s.npz"),
                    "--png", str(tmp_path / "c.png"), "--depth", str(tmp_path / "d.npy")],
                   check=True, capture_output=True)
    z = np.load(tmp_path / "s.npz")
    sc = {k: (z[k][()] if z[k].ndim == 0 else z[k]) for k in z.files}
    f = _render(sc)
    ref = np.asarray(Image.open(tmp_path / "c.png").convert("RGBA"))
    ref_depth = np.load(tmp_path / "d.npy")
    assert _agreement(f, ref, ref_depth < 1.0) >= 0.999
    np.testing.assert_allclose(f.depth, ref_depth, atol=1e-5)

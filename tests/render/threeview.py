"""three.js (threeview) as the oracle of render_frame: the cases, running it, comparing images.

threeview (``../shared/tools/threeview``, three r187 in headless Chromium) renders each case once
per lighting mode with all its times in one call; animkit renders the same poses with the camera
matrices threeview wrote to ``frames.json``.  The figures are the ones issue 10 asks for: SSIM
(scikit-image) over the image and the mean absolute difference per channel over the foreground
(pixels either renderer covers, on the black background both use).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

SHARED = Path(__file__).resolve().parents[3] / "shared"
SAMPLES = SHARED / "gltf-samples"
PBR = SHARED / "gltf-samples-pbr-draco"
RENDER_MJS = SHARED / "tools" / "threeview" / "render.mjs"
SIZE = (320, 180)


@dataclass(frozen=True)
class Case:
    """One model and the times (seconds) of the clip it is compared at."""

    name: str
    path: Path
    times: tuple = (0.0,)
    animation: int | None = None

    @property
    def label(self):
        return self.name if self.animation is None else f"{self.name}-anim{self.animation}"


CASES = [
    Case("BoxTextured", SAMPLES / "BoxTextured/glTF/BoxTextured.gltf"),
    Case("Duck", SAMPLES / "Duck/glTF/Duck.gltf"),
    Case("CesiumMan", SAMPLES / "CesiumMan/glTF/CesiumMan.gltf", (0.4, 1.3)),
    Case("Fox", SAMPLES / "Fox/glTF/Fox.gltf", (0.3,), animation=1),
    Case("CesiumMilkTruck", SAMPLES / "CesiumMilkTruck/glTF/CesiumMilkTruck.gltf", (0.5,)),
    Case("AnimatedMorphCube", SAMPLES / "AnimatedMorphCube/glTF/AnimatedMorphCube.gltf", (1.0,)),
    Case("WaterBottle", PBR / "WaterBottle/glTF/WaterBottle.gltf"),
    Case("NormalTangentMirrorTest", PBR / "NormalTangentMirrorTest/glTF-Binary/NormalTangentMirrorTest.glb"),
    Case("MetalRoughSpheresNoTextures", PBR / "MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb"),
    Case("TextureTransformTest", PBR / "TextureTransformTest/glTF/TextureTransformTest.gltf"),
    Case("EmissiveStrengthTest", PBR / "EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb"),
    Case("TextureEncodingTest", PBR / "TextureEncodingTest/glTF-Binary/TextureEncodingTest.glb"),
    Case("SimpleInstancing", SAMPLES / "SimpleInstancing/glTF/SimpleInstancing.gltf"),
    Case("AlphaBlendModeTest", PBR / "AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb"),
    # beyond the list: an NPOT texture's mipmaps, and point and line primitives
    Case("BoxTexturedNonPowerOfTwo", SAMPLES / "BoxTexturedNonPowerOfTwo/glTF/BoxTexturedNonPowerOfTwo.gltf"),
    Case("MeshPrimitiveModes", SAMPLES / "MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf"),
    # clear coats (and their normal maps) with texture transforms and texCoord 1
    Case("TextureTransformMultiTest", PBR / "TextureTransformMultiTest/glTF-Binary/TextureTransformMultiTest.glb"),
    # sheen cloth, a clear-coated body and transmissive glass in one real file
    Case("ToyCar", PBR / "ToyCar/glTF/ToyCar.gltf"),
]


def available():
    """Why threeview cannot run here, or None when it can."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not RENDER_MJS.exists():
        return f"{RENDER_MJS} is missing"
    if not Path("/usr/bin/chromium").exists():
        return "chromium is not installed (bash ../shared/tools/threeview/setup.sh)"
    return None


def render_three(case: Case, lighting: str, out_dir: Path, size=SIZE):
    """Run threeview once for all of the case's times; returns (images, frames.json dict)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cmd = ["node", str(RENDER_MJS), str(case.path), "--lighting", lighting, "--msaa", "0",
           "--size", f"{size[0]}x{size[1]}", "--times", ",".join(map(repr, map(float, case.times))),
           "--out-dir", str(out_dir), "--quiet"]
    if case.animation is not None:
        cmd += ["--animation", str(case.animation)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    info = json.loads((out_dir / "frames.json").read_text())
    images = [np.asarray(Image.open(out_dir / f["file"]).convert("RGB")) for f in info["frames"]]
    return images, info


def frame_camera(frame: dict):
    """(view, projection) column-vector matrices of one frames.json entry (column-major lists)."""
    cam = frame["camera"]
    return (np.array(cam["view"], float).reshape(4, 4).T, np.array(cam["projection"], float).reshape(4, 4).T)


def figures(ref: np.ndarray, img: np.ndarray):
    """(SSIM, foreground MAE per channel, foreground pixel count, pixels within 4 levels).

    Foreground: pixels either image covers (not the black background in both).
    """
    from skimage.metrics import structural_similarity

    ssim = structural_similarity(ref, img, channel_axis=2, data_range=255)
    fg = (ref.max(axis=2) > 0) | (img.max(axis=2) > 0)
    d = np.abs(ref.astype(np.int16) - img.astype(np.int16))
    n = int(fg.sum())
    mae = float(d[fg].mean()) if n else 0.0
    within = int((d[fg].max(axis=1) <= 4).sum()) if n else 0
    return float(ssim), mae, n, within

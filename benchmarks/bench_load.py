"""Load time of animkit vs trimesh on the same files, same run.

    python3 benchmarks/bench_load.py [--repeat N]

animkit decodes more than trimesh does here (all accessors, animations as tracks, skins,
textures as RGBA arrays, the scene graph and clips); trimesh builds its Scene of meshes.
Prints the median over repeats and the ratio animkit / trimesh (target <= 1.0).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

import trimesh

import animkit

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = [("CesiumMilkTruck", "glTF-Binary", ".glb"), ("Fox", "glTF-Binary", ".glb"),
           ("CesiumMan", "glTF-Binary", ".glb"), ("MorphStressTest", "glTF-Binary", ".glb")]
FALLBACK_VARIANTS = ("glTF-Binary", "glTF", "glTF-Embedded")


def find(name: str) -> Path | None:
    for base in (ROOT / "tests" / "data", Path("/work/shared/gltf-samples")):
        for variant in FALLBACK_VARIANTS:
            ext = ".glb" if variant == "glTF-Binary" else ".gltf"
            path = base / name / variant / f"{name}{ext}"
            if path.exists():
                return path
    return None


def median_seconds(fn, repeat: int) -> float:
    fn()  # warm the OS file cache and imports
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    print(f"{'file':<44} {'animkit ms':>11} {'trimesh ms':>11} {'ratio':>7}")
    ratios = []
    for name, _, _ in SAMPLES:
        path = find(name)
        if path is None:
            print(f"{name:<44} {'missing':>11}")
            continue
        ours = median_seconds(lambda: animkit.load(path), args.repeat)
        theirs = median_seconds(lambda: trimesh.load(str(path), force="scene"), args.repeat)
        ratios.append(ours / theirs)
        label = str(path.relative_to(path.parents[2]))
        print(f"{label:<44} {ours * 1e3:>11.2f} {theirs * 1e3:>11.2f} {ours / theirs:>7.2f}")
    if ratios:
        print(f"{'geometric mean ratio':<44} {'':>11} {'':>11} {statistics.geometric_mean(ratios):>7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

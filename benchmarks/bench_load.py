"""Load time of animkit vs trimesh on the same files, same run.

    python3 benchmarks/bench_load.py [--repeat N]

animkit decodes and checks more than trimesh does here (every accessor, animations as checked
tracks, skins, cameras, the scene graph; image headers), trimesh builds its Scene of meshes.
Both defer image pixel decoding (trimesh keeps lazy PIL images, animkit decodes on first
access).  The "+clips" column also builds ``asset.clips`` (the samplers' set-up), which load
defers to first access.  Prints medians over repeats and ratios animkit / trimesh (target <= 1).

The Draco rows load the KHR_draco_mesh_compression variants of ../shared/gltf-samples-pbr-draco
and print how many triangles each library decoded: trimesh decodes Draco only when DracoPy is
installed (it is, as animkit's dependency) and returns empty geometry otherwise, so its time
is only comparable where its triangle count matches.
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
SAMPLES = ["CesiumMilkTruck", "Fox", "CesiumMan", "MorphStressTest"]
DRACO = ["Box", "Duck", "CesiumMilkTruck", "WaterBottle"]
DRACO_DIR = ROOT.parent / "shared" / "gltf-samples-pbr-draco"
FALLBACK_VARIANTS = ("glTF-Binary", "glTF", "glTF-Embedded")


def find(name: str) -> Path | None:
    """The sample's GLB if any copy has one (tests/data first), else its .gltf."""
    for variant in FALLBACK_VARIANTS:
        ext = ".glb" if variant == "glTF-Binary" else ".gltf"
        for base in (ROOT / "tests" / "data", ROOT.parent / "shared" / "gltf-samples"):
            path = base / name / variant / f"{name}{ext}"
            if path.exists():
                return path
    return None


def triangles(asset=None, scene=None) -> int:
    """Triangles one library decoded (animkit asset or trimesh Scene), each mesh counted once."""
    if asset is not None:
        return sum(p.indices.shape[0] for m in asset.meshes for p in m.primitives)
    return sum(len(getattr(g, "faces", ())) for g in scene.geometry.values())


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
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    print(f"{'file':<48} {'animkit ms':>10} {'+clips ms':>10} {'trimesh ms':>10} {'ratio':>6} {'+clips':>6}")
    ratios, ratios_clips = [], []
    for name in SAMPLES:
        path = find(name)
        if path is None:
            print(f"{name:<48} {'missing':>10}")
            continue
        ours = median_seconds(lambda: animkit.load(path), args.repeat)
        with_clips = median_seconds(lambda: animkit.load(path).clips, args.repeat)
        theirs = median_seconds(lambda: trimesh.load(str(path), force="scene"), args.repeat)
        ratios.append(ours / theirs)
        ratios_clips.append(with_clips / theirs)
        label = str(path.relative_to(path.parents[2]))
        print(f"{label:<48} {ours * 1e3:>10.2f} {with_clips * 1e3:>10.2f} {theirs * 1e3:>10.2f} "
              f"{ours / theirs:>6.2f} {with_clips / theirs:>6.2f}")
    if ratios:
        print(f"{'geometric mean':<48} {'':>10} {'':>10} {'':>10} {statistics.geometric_mean(ratios):>6.2f} "
              f"{statistics.geometric_mean(ratios_clips):>6.2f}")
    draco_rows(args.repeat)
    return 0


def draco_rows(repeat: int) -> None:
    """KHR_draco_mesh_compression variants: times, ratio and the triangles each library got."""
    print(f"\n{'Draco variant':<48} {'animkit ms':>10} {'trimesh ms':>10} {'ratio':>6} {'tris ak':>8} {'tris tm':>8}")
    ratios = []
    for name in DRACO:
        path = DRACO_DIR / name / "glTF-Draco" / f"{name}.gltf"
        if not path.exists():
            print(f"{name:<48} {'missing':>10}")
            continue
        ours = median_seconds(lambda: animkit.load(path), repeat)
        theirs = median_seconds(lambda: trimesh.load(str(path), force="scene"), repeat)
        ak, tm = triangles(asset=animkit.load(path)), triangles(scene=trimesh.load(str(path), force="scene"))
        note = "" if tm == ak else "  (trimesh: empty geometry)" if tm == 0 else "  (trimesh: other count)"
        if tm == ak:
            ratios.append(ours / theirs)
        label = str(path.relative_to(path.parents[2]))
        print(f"{label:<48} {ours * 1e3:>10.2f} {theirs * 1e3:>10.2f} {ours / theirs:>6.2f} {ak:>8} {tm:>8}{note}")
    if ratios:
        print(f"{'geometric mean (rows where trimesh decoded it all)':<48} {'':>10} {'':>10} "
              f"{statistics.geometric_mean(ratios):>6.2f}")


if __name__ == "__main__":
    raise SystemExit(main())

"""Keyframe reduction: animkit's world-space reducer vs glTF-Transform resample(), same baked files.

    python3 benchmarks/bench_optimize.py

For Fox (3 clips), CesiumMan, RiggedFigure, RecursiveSkeletons and InterpolationTest, each as
it is and baked at 30 fps (``anim.edit.resample``), written to a GLB and re-loaded (so every
reducer starts from the same float32 keys):

* animkit ``reduce`` (LINEAR and ``--fit cubic``) at tolerance ``1e-4`` of the clip's skeleton
  height, virtual points at 1.7% of it; the result is written, re-loaded and its error measured
  by an independent dense re-sampling (``anim.reduce.measure``: 8 samples per key interval,
  every skinned vertex), not by the reducer's own estimate;
* glTF-Transform ``resample()`` with default settings (node, ``tests/node/resample.mjs``) on
  the same baked file, its result measured the same way; then animkit again at a tolerance
  equal to glTF-Transform's measured maximum error ("at equal or lower max error"; only the
  maximum is bounded there, as glTF-Transform bounds no percentile).

Errors are printed in units of the tolerance.  Throughput (input keys per second of
``reduce``) is printed for the whole set and for one long clip (CesiumMan's walk baked and
repeated to 100 s).  It is the warm rate: each clip is reduced ``REPEATS`` times and the
fastest call counts, so the first call's one-time costs (loading the compiled kernels from
numba's cache, the clip's sampler tables) and the shared machine's noise stay out of it.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

import animkit
from animkit.anim import edit
from animkit.anim.clip import Clip
from animkit.anim.reduce import measure, reduce, skeleton_height
from animkit.io.writer import write

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "gltf-samples"
FILES = {"Fox": ROOT / "clips/Fox.glb", "CesiumMan": ROOT / "clips/CesiumMan.glb",
         "RiggedFigure": SHARED / "RiggedFigure/glTF-Binary/RiggedFigure.glb",
         "RecursiveSkeletons": SHARED / "RecursiveSkeletons/glTF-Binary/RecursiveSkeletons.glb",
         "InterpolationTest": SHARED / "InterpolationTest/glTF-Binary/InterpolationTest.glb"}
NODE = ROOT / "tests" / "node"
REPEATS = 7  # reduce calls per clip for the throughput figures; the fastest counts (3 left a 10% spread)


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", animkit.AnimkitWarning)
        return animkit.load(path)


def keys(clip) -> int:
    return int(sum(t.times.size for t in clip.tracks))


def worst(m) -> float:
    return max(m["points_max"], m["vertices_max"])


def p99(m) -> float:
    return max(m["points_p99"], m["vertices_p99"])


def timed(repeats, f, *args, **kwargs):
    """``(f(*args, **kwargs), seconds)``: the fastest of ``repeats`` calls (all give the same result)."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        out = f(*args, **kwargs)
        best = min(best, time.perf_counter() - start)
    return out, best


def reduce_file(src, tolerances, fit, folder, tag, repeats=1, **options):
    """Reduce every clip of ``src`` (an Asset) at its tolerance; write, re-load, measure.

    Returns the re-loaded clips, their measurements and the seconds of ``reduce`` (per clip
    the fastest of ``repeats`` calls, summed).
    """
    clips, seconds = [], 0.0
    for clip, tol, d in zip(src.clips, tolerances, distances(src)):
        small, s = timed(repeats, reduce, clip, src.scene, tol, distance=d, fit=fit, meshes=src.meshes,
                         skins=src.skins, **options)
        clips.append(small)
        seconds += s
    out = folder / f"{tag}.glb"
    write(src, out, clips=clips)
    again = load(out)
    rows = [measure(c, r, again.scene, distance=d, meshes=again.meshes, skins=again.skins)
            for c, r, d in zip(src.clips, again.clips, distances(src))]
    return again.clips, rows, seconds


def heights(asset):
    return [skeleton_height(asset.scene, c, meshes=asset.meshes, skins=asset.skins) for c in asset.clips]


def distances(asset):
    return [0.017 * h for h in heights(asset)]


def glTF_transform(baked: Path, out: Path) -> float | None:
    if shutil.which("node") is None or not (NODE / "node_modules" / "@gltf-transform").is_dir():
        return None
    run = subprocess.run(["node", str(NODE / "resample.mjs"), str(baked), str(out)], capture_output=True, text=True,
                         check=True)
    return json.loads(run.stdout)[str(baked)] / 1000.0


def long_clip(asset, repeats=50):
    """CesiumMan's walk baked at 30 fps and played ``repeats`` times in a row, as one clip."""
    clip = edit.resample(asset.clips[0], 30)
    tracks = []
    for t in clip.tracks:
        times = np.concatenate([t.times[:-1] + k * clip.duration for k in range(repeats)] + [t.times[-1:] + (repeats - 1) * clip.duration])
        values = np.concatenate([t.values[:-1]] * repeats + [t.values[-1:]])
        tracks.append(replace(t, times=times, values=values))
    return Clip("long", tracks, clip.rest)


def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="bench_optimize_"))
    total = {k: 0 for k in ("bake", "linear", "cubic", "gt", "matched", "in_keys")}
    secs = 0.0
    print(f"{'file':18s} {'clip':14s} {'src':5s} {'keys':>6s} | {'linear':>6s} {'max':>5s} {'p99':>5s} | "
          f"{'cubic':>6s} {'max':>5s} | {'GT':>6s} {'max':>5s} | {'@GTerr':>6s} {'max':>5s}  (errors / tolerance)")
    matched_err_ok = True
    for name, path in FILES.items():
        if not path.exists():
            print(f"{name}: missing ({path})")
            continue
        asset = load(path)
        for variant in ("orig", "bake"):
            clips = asset.clips if variant == "orig" else [edit.resample(c, 30) for c in asset.clips]
            src_path = folder / f"{name}_{variant}.glb"
            write(asset, src_path, clips=clips)
            src = load(src_path)
            tols = [1e-4 * h for h in heights(src)]
            lin, lin_m, lin_s = reduce_file(src, tols, "linear", folder, f"{name}_{variant}_linear", REPEATS)
            cub, cub_m, _ = reduce_file(src, tols, "cubic", folder, f"{name}_{variant}_cubic")
            gt_rows = [None] * len(src.clips)
            matched = [None] * len(src.clips)
            if variant == "bake":
                gt_path = folder / f"{name}_gt.glb"
                if glTF_transform(src_path, gt_path) is not None:
                    gt = load(gt_path)
                    gt_m = [measure(c, g, gt.scene, distance=d, meshes=gt.meshes, skins=gt.skins)
                            for c, g, d in zip(src.clips, gt.clips, distances(src))]
                    gt_rows = list(zip(gt.clips, gt_m))
                    # animkit bounded by glTF-Transform's own measured maximum error (floored at float
                    # noise, 1e-3 tol), its maximum only (glTF-Transform bounds no percentile), with
                    # a wider margin for what lies between the grid's samples
                    match_tol = [max(worst(m), 1e-3 * t) for m, t in zip(gt_m, tols)]
                    mc, mm, _ = reduce_file(src, match_tol, "linear", folder, f"{name}_matched", tail=1.0,
                                            safety=0.85)
                    matched = list(zip(mc, mm))
            secs += lin_s
            for k, clip in enumerate(src.clips):
                tol = tols[k]
                line = (f"{name:18s} {clip.name[:14]:14s} {variant:5s} {keys(clip):6d} | {keys(lin[k]):6d} "
                        f"{worst(lin_m[k]) / tol:5.2f} {p99(lin_m[k]) / tol:5.2f} | {keys(cub[k]):6d} "
                        f"{worst(cub_m[k]) / tol:5.2f} |")
                if gt_rows[k] is not None:
                    g, gm = gt_rows[k]
                    mc, mm = matched[k]
                    line += f" {keys(g):6d} {worst(gm) / tol:5.2f} | {keys(mc):6d} {worst(mm) / tol:5.2f}"
                    matched_err_ok &= worst(mm) <= max(worst(gm), 1e-3 * tol)
                    total["gt"] += keys(g)
                    total["matched"] += keys(mc)
                print(line)
                total["in_keys"] += keys(clip)
                if variant == "bake":
                    total["bake"] += keys(clip)
                    total["linear"] += keys(lin[k])
                    total["cubic"] += keys(cub[k])
    print()
    print(f"baked keys {total['bake']}: animkit LINEAR {total['linear']} ({total['linear'] / total['bake']:.1%} of the bake), "
          f"cubic {total['cubic']} ({total['cubic'] / max(total['linear'], 1):.1%} of LINEAR)")
    if total["gt"]:
        print(f"glTF-Transform resample(): {total['gt']} keys; animkit at tolerance 1e-4 h: {total['linear']} "
              f"({total['linear'] / total['gt']:.2f}x); animkit at glTF-Transform's max error: {total['matched']} "
              f"({total['matched'] / total['gt']:.2f}x; its max error <= glTF-Transform's on every clip: {matched_err_ok})")
    print(f"throughput, all files (LINEAR): {total['in_keys'] / secs:,.0f} input keys/s ({total['in_keys']} keys, {secs:.2f} s)")
    man = load(FILES["CesiumMan"])
    big = long_clip(man)
    h = skeleton_height(man.scene, big, meshes=man.meshes, skins=man.skins)
    small, s = timed(REPEATS, reduce, big, man.scene, 1e-4 * h, distance=0.017 * h, meshes=man.meshes,
                     skins=man.skins)
    m = measure(big, small, man.scene, distance=0.017 * h, meshes=man.meshes, skins=man.skins, oversample=2)
    print(f"throughput, one {big.duration:.0f} s clip: {keys(big) / s:,.0f} input keys/s ({keys(big)} -> {keys(small)} keys, "
          f"{s:.2f} s, max error {worst(m) / (1e-4 * h):.2f} tol)")
    shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()

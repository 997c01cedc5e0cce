"""Benchmark animkit's rasterizer on glref's three scenes, against Mesa llvmpipe when present.

    python benchmarks/bench_raster.py [--scenes DIR] [--frames 10] [--rounds 3] [--no-glref]

Scenes (``../shared/tools/glref/scenes.py`` beside the repository, or $GLREF_DIR/scenes.py): a full-screen
bilinear-textured quad at 1280x720, unlit ("quad") and lit by per-pixel Lambert ("quad_lit": the
same scene with glref's ``--shading lambert`` and its vertex normals), an 81,920-triangle
icosphere with per-pixel Lambert at 1280x720 ("sphere", lit), and a 1,000,000-triangle wavy sheet
at 1920x1080.  Once: JIT compile time (first call
in a fresh process with an empty numba cache).  For each scene: the first frame in a fresh
process with numba's on-disk cache, warm ms/frame (median) with 1 thread
and with all threads, peak Python-heap memory of one frame (tracemalloc, NumPy buffers
included), pixel agreement with llvmpipe (identical coverage and colour within 1/255), and
llvmpipe's draw+read colour+depth time with LP_NUM_THREADS=0 (one core) and default threads,
measured in the same run, with ratios: ``--rounds`` rounds of ours then llvmpipe's per scene,
each figure the fastest round's median.  Then ``render_frame`` rows (``--no-frames`` skips them):
CesiumMan, CesiumMilkTruck and WaterBottle from ../shared at 640x360, ``lighting="key"``, one
thread, warm, at aa=1 and aa=4 with the aa=4/aa=1 ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
GLREF_DIR = os.environ.get("GLREF_DIR", os.path.join(os.path.dirname(HERE), "..", "shared", "tools", "glref"))


#: Rows that are a glref scene file with settings changed: name -> (scene file, settings).
#: glref gets the same settings as flags (``--shading lambert``).
VARIANTS = {"quad_lit": ("quad", {"shading": "lambert"})}


def vertex_normals(positions, indices):
    """Area-weighted vertex normals, as glref computes them for lit scenes that have none."""
    p = np.asarray(positions, np.float64)
    t = np.asarray(indices, np.int64)
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    vn = np.zeros_like(p)
    for k in range(3):
        np.add.at(vn, t[:, k], fn)
    n = np.linalg.norm(vn, axis=1, keepdims=True)
    return (vn / np.where(n > 0, n, 1.0)).astype(np.float32)


def load_scene(path, settings=None):
    """Read a glref scene .npz into a dict (0-d arrays become Python scalars/strings), with
    ``settings`` applied (and normals made for a lit scene without them)."""
    z = np.load(path, allow_pickle=False)
    out = {}
    for k in z.files:
        v = z[k]
        out[k] = v[()].item() if v.ndim == 0 and hasattr(v[()], "item") else (str(v[()]) if v.ndim == 0 else v)
    out.update(settings or {})
    if out.get("shading") in ("gouraud", "lambert") and "normals" not in out:
        out["normals"] = vertex_normals(out["positions"], out["indices"])
    return out


def scene_path(scenes, name):
    """(.npz path, settings, glref flags) of a row."""
    base, settings = VARIANTS.get(name, (name, {}))
    flags = [a for k, v in settings.items() for a in (f"--{k.replace('_', '-')}", str(v))]
    return os.path.join(scenes, base + ".npz"), settings, flags


def scene_kwargs(sc):
    """Map a glref scene dict to ``rasterize`` arguments with glref's defaults."""
    kw = dict(
        positions=sc["positions"], indices=sc["indices"], mvp=sc.get("mvp", np.eye(4)),
        width=int(sc.get("width", 256)), height=int(sc.get("height", 256)),
        colors=sc.get("colors"), uv=sc.get("uv"), texture=sc.get("texture"),
        filter=sc.get("filter", "linear"), wrap=sc.get("wrap", "repeat"),
        cull=None if sc.get("cull", "none") == "none" else sc["cull"],
        front_face=sc.get("front_face", "ccw"), shading=sc.get("shading", "unlit"),
        interpolation=sc.get("interp", "perspective"),
        background=sc.get("clear", (0.0, 0.0, 0.0, 0.0)), base_color=sc.get("base_color", (1, 1, 1, 1)),
        light_dir=sc.get("light_dir", (0.0, 0.0, 1.0)), ambient=float(sc.get("ambient", 0.2)),
        diffuse=float(sc.get("diffuse", 0.8)), normal_matrix=sc.get("normal_matrix"),
    )
    if kw["shading"] in ("gouraud", "lambert"):
        kw["normals"] = sc["normals"]
    return kw


def agreement(ours, gl_rgba, gl_depth):
    """Fraction of pixels with the same coverage and every channel within 1/255."""
    cov_a = ours.depth < 1.0
    cov_b = gl_depth < 1.0
    close = np.all(np.abs(ours.color.astype(int) - gl_rgba.astype(int)) <= 1, axis=-1)
    return float(np.mean((cov_a == cov_b) & close)), float(np.mean(cov_a == cov_b))


def _child_compile(scene_path, settings):
    # Runs in a fresh interpreter: time of the first frame = imports + JIT (or cache load).
    t0 = time.perf_counter()
    from animkit.render import rasterize

    kw = scene_kwargs(load_scene(scene_path, json.loads(settings)))
    rasterize(**kw)
    print(json.dumps({"first_s": time.perf_counter() - t0}))


def compile_time(scene_path, settings, fresh_cache):
    env = dict(os.environ)
    if fresh_cache:
        env["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="animkit-numba-")
    out = subprocess.run([sys.executable, __file__, "--child-compile", scene_path, "--settings", json.dumps(settings)],
                         capture_output=True, text=True, env=env)
    if out.returncode != 0:
        sys.stderr.write(out.stderr)
        return float("nan")
    return json.loads(out.stdout.strip().splitlines()[-1])["first_s"]


def time_frames(kw, frames, threads):
    """Median wall ms/frame and median process CPU ms/frame (robust to a busy machine)."""
    from animkit.render import rasterize

    rasterize(**kw, threads=threads)
    ts, cs = [], []
    for _ in range(frames):
        t0, c0 = time.perf_counter(), time.process_time()
        rasterize(**kw, threads=threads)
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return 1e3 * float(np.median(ts)), 1e3 * float(np.median(cs))


def peak_memory(kw):
    from animkit.render import rasterize

    tracemalloc.start()
    rasterize(**kw)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def glref_bench(scene_path, frames, flags=()):
    out = subprocess.run([sys.executable, os.path.join(GLREF_DIR, "glref.py"), "bench", scene_path, *flags,
                          "--frames", str(frames), "--threads", "0,default", "--json", "/dev/stdout"],
                         capture_output=True, text=True)
    if out.returncode != 0:
        return None
    text = out.stdout
    res = json.loads(text[text.index("["):])
    return {r["threads"]: r["draw_read_color_depth"]["median_ms"] for r in res}


def glref_render(scene_path, flags=()):
    with tempfile.TemporaryDirectory() as d:
        png, dep = os.path.join(d, "c.png"), os.path.join(d, "d.npy")
        out = subprocess.run([sys.executable, os.path.join(GLREF_DIR, "glref.py"), "render", scene_path, *flags,
                              "--png", png, "--depth", dep], capture_output=True, text=True)
        if out.returncode != 0:
            return None
        from PIL import Image

        return np.asarray(Image.open(png).convert("RGBA")), np.load(dep)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", default=None, help="folder with quad/sphere/sheet .npz (made if absent)")
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=3, help="rounds of ours and llvmpipe's timings per scene")
    ap.add_argument("--no-glref", action="store_true")
    ap.add_argument("--no-frames", action="store_true", help="skip the render_frame rows")
    ap.add_argument("--only", default="quad,quad_lit,sphere,sheet")
    ap.add_argument("--child-compile", help=argparse.SUPPRESS)
    ap.add_argument("--settings", default="{}", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child_compile:
        _child_compile(a.child_compile, a.settings)
        return 0
    import numba

    scenes = a.scenes or tempfile.mkdtemp(prefix="animkit-scenes-")
    if not all(os.path.exists(scene_path(scenes, n)[0]) for n in a.only.split(",")):
        subprocess.run([sys.executable, os.path.join(GLREF_DIR, "scenes.py"), "all", scenes], check=True)
    have_glref = not a.no_glref and subprocess.run(
        [sys.executable, os.path.join(GLREF_DIR, "glref.py"), "info"], capture_output=True).returncode == 0
    nt = numba.config.NUMBA_NUM_THREADS
    print(f"numba threads available: {nt}; glref: {'yes' if have_glref else 'no'}; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    first = a.only.split(",")[0]
    print(f"JIT compile, first frame ({first}) in a fresh process with an empty numba cache: "
          f"{compile_time(*scene_path(scenes, first)[:2], fresh_cache=True):.1f} s", flush=True)
    for name in a.only.split(","):
        path, settings, flags = scene_path(scenes, name)
        kw = scene_kwargs(load_scene(path, settings))
        jit_warm = compile_time(path, settings, fresh_cache=False)
        # Rounds of ours then llvmpipe's, each figure the fastest round's median: a slow phase
        # of the shared host (they come and go for tens of seconds) then slows a round of
        # both, not one side of the ratio.
        t1 = c1 = tn = np.inf
        g = {} if have_glref else None
        for _ in range(a.rounds):
            r1, rc = time_frames(kw, a.frames, 1)
            t1, c1 = min(t1, r1), min(c1, rc)
            tn = min(tn, time_frames(kw, a.frames, nt)[0])
            if have_glref:
                for threads, ms in (glref_bench(path, a.frames, flags) or {}).items():
                    g[threads] = min(g.get(threads, np.inf), ms)
        mem = peak_memory(kw)
        line = (f"{name:8s} {kw['shading']:7s} {len(kw['indices']):8d} tris {kw['width']}x{kw['height']}: "
                f"1 thread {t1:8.2f} ms (CPU {c1:7.2f} ms) | {nt} threads {tn:8.2f} ms | first frame (cached JIT, with imports) "
                f"{jit_warm:5.2f} s | peak {mem:6.1f} MiB")
        if have_glref:
            ref = glref_render(path, flags)
            if g:
                g0, gd = g.get("0"), g.get("default")
                line += (f"\n        llvmpipe 1 core {g0:8.2f} ms (ours/llvmpipe {t1 / g0:5.2f}x) | "
                         f"default threads {gd:8.2f} ms (ours {nt}t/llvmpipe {tn / gd:5.2f}x)")
            if ref is not None:
                from animkit.render import rasterize

                ag, cov = agreement(rasterize(**kw), *ref)
                line += f"\n        pixel agreement with llvmpipe {100 * ag:.3f}% (coverage {100 * cov:.3f}%)"
        print(line, flush=True)
    # render_frame rows (R1): measured after the rasterizer rows, printed in the same style.
    if not a.no_frames:
        frame_rows(a.frames, a.rounds)
    return 0


#: render_frame rows: glTF samples beside the repository (../shared), the time rendered.
FRAME_MODELS = {"CesiumMan": ("gltf-samples/CesiumMan/glTF/CesiumMan.gltf", 0.5),
                "CesiumMilkTruck": ("gltf-samples/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf", 0.5),
                "WaterBottle": ("gltf-samples-pbr-draco/WaterBottle/glTF/WaterBottle.gltf", 0.0)}


def frame_rows(frames, rounds):
    """``render_frame`` at 640x360, lighting="key", one thread, warm: aa=1 and aa=4 (its peer),
    ``rounds`` rounds of both."""
    import animkit

    shared = os.path.join(os.path.dirname(HERE), "..", "shared")
    for name, (rel, t) in FRAME_MODELS.items():
        path = os.path.join(shared, rel)
        if not os.path.exists(path):
            print(f"render_frame {name}: {path} missing, skipped")
            continue
        asset = animkit.load(path)
        ms = {1: (np.inf, np.inf), 4: (np.inf, np.inf)}
        for aa in (1, 4):
            animkit.render_frame(asset, t, size=(640, 360), lighting="key", aa=aa, threads=1)
        for _ in range(rounds):  # aa=1 and aa=4 in turn, each the fastest round's median
            for aa in (1, 4):
                ts, cs = [], []
                for k in range(frames):
                    t0, c0 = time.perf_counter(), time.process_time()
                    animkit.render_frame(asset, t + 1e-3 * k, size=(640, 360), lighting="key", aa=aa, threads=1)
                    ts.append(time.perf_counter() - t0)
                    cs.append(time.process_time() - c0)
                ms[aa] = tuple(min(old, 1e3 * float(np.median(new))) for old, new in zip(ms[aa], (ts, cs)))
        print(f"render_frame {name:16s} 640x360 key 1 thread: aa=1 {ms[1][0]:7.2f} ms (CPU {ms[1][1]:7.2f} ms) | "
              f"aa=4 {ms[4][0]:7.2f} ms (CPU {ms[4][1]:7.2f} ms, aa4/aa1 {ms[4][0] / ms[1][0]:4.2f}x)", flush=True)


if __name__ == "__main__":
    sys.exit(main())

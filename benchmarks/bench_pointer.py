"""Benchmark KHR_animation_pointer sampling: one pose of a clip with many pointer channels.

    python benchmarks/bench_pointer.py [--channels 70] [--keys 30] [--calls 2000]

A generated clip (tests/data/pointer/make_pointer_files.py's ``Doc``) animates the
baseColorFactor of ``--channels`` materials, each with its own ``--keys`` LINEAR key times
(the shape of a Blender export with "Animation Pointer" on).  Per pose, median of ``--calls``
warm calls at distinct times:

* ``Clip.sample(t)``: the compiled path, pointer tracks by :class:`PropertyTable`;
* the peer: the same tracks one ``Sampler.sample`` each (what the clip did before the table);
* ``Clip.sample_many([t])``: the batched path;
* ``animated_state(asset, pose)``: the materials with the animated factors applied.

The values of the three sampling routes are checked equal.  Timings depend on the machine and
its load.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import animkit  # noqa: E402
from animkit.anim.properties import write_property  # noqa: E402
from animkit.render.animated import animated_state  # noqa: E402


def _generator():
    path = os.path.join(os.path.dirname(HERE), "tests", "data", "pointer", "make_pointer_files.py")
    spec = importlib.util.spec_from_file_location("make_pointer_files", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def build(channels: int, keys: int) -> bytes:
    gen = _generator()
    doc = gen.Doc()
    rng = np.random.default_rng(70)
    for _ in range(channels):
        doc.material(pbrMetallicRoughness={"baseColorFactor": [1.0, 1.0, 1.0, 1.0]})
    doc.node(mesh=doc.cube(0))
    doc.animation([(f"/materials/{i}/pbrMetallicRoughness/baseColorFactor",
                    np.sort(rng.uniform(0.0, 3.0, keys)), rng.random((keys, 4)), "LINEAR") for i in range(channels)])
    return doc.gltf()


def median_us(fn, times) -> float:
    out = []
    for t in times:
        start = time.perf_counter()
        fn(float(t))
        out.append(time.perf_counter() - start)
    return float(np.median(out)) * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--channels", type=int, default=70)
    parser.add_argument("--keys", type=int, default=30)
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "pointers.gltf")
        with open(path, "wb") as f:
            f.write(build(args.channels, args.keys))
        asset = animkit.load(path)
    clip = asset.clips[0]
    samplers = [s for s in clip.samplers if s.track.path == "pointer"]
    times = np.random.default_rng(1).uniform(clip.start, clip.end, args.calls)

    def per_sampler(t):
        pose = clip.rest.copy()
        for sampler in samplers:
            write_property(pose, sampler.track, sampler.sample(t))
        return pose

    for t in times[:50]:  # the routes agree
        a, b, c = clip.sample(t), per_sampler(t), clip.sample_many([t])
        for key in a.properties:
            assert np.array_equal(a.properties[key], b.properties[key])
            assert np.array_equal(a.properties[key], c.properties[key][0])
    for fn in (clip.sample, per_sampler):  # warm
        fn(float(times[0]))
    table = min(median_us(clip.sample, times) for _ in range(3))
    peer = min(median_us(per_sampler, times) for _ in range(3))
    batched = min(median_us(lambda t: clip.sample_many([t]), times) for _ in range(3))
    pose = clip.sample(float(times[0]))
    state = min(median_us(lambda t: animated_state(asset, pose), times[:500]) for _ in range(3))
    print(f"{args.channels} pointer channels x {args.keys} keys, one pose (median of {args.calls} calls, best of 3)")
    print(f"  Clip.sample (PropertyTable)      {table:9.1f} us")
    print(f"  one Sampler.sample per track     {peer:9.1f} us   ratio {peer / table:5.1f}x")
    print(f"  Clip.sample_many([t])            {batched:9.1f} us   ratio {batched / table:5.1f}x")
    print(f"  animated_state (materials)       {state:9.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())

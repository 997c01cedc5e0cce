"""Cold first frame: ``render_frame`` in a fresh process with an empty numba cache.

    python benchmarks/bench_coldstart.py [--model clips/CesiumMan.glb] [--lighting studio] [--aa 4]

Each row is a new Python process with ``NUMBA_CACHE_DIR`` set to an empty temporary folder, so
every kernel the frame uses is compiled (as after a fresh install).  It imports animkit, loads
the model and renders one 640x360 frame; printed: wall and CPU seconds of that first frame
(the CPU of the process and of its children: the shading pass's kernel compiles in a child
while the process compiles the rest, ``animkit._jit.compile_ahead``), and the compile time of
each top-level kernel the process compiled itself (numba's compile events; a kernel's time
includes the callees it compiled).  Then the same with ``ANIMKIT_COMPILE_AHEAD=0`` (everything
compiled in the process, one after the other), and with the cache the first run wrote: the
cost of loading cached kernels.  The CPU time is the figure to compare on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

_CHILD = r"""
import json, resource, sys, time, warnings
wall0, cpu0 = time.perf_counter(), time.process_time()

def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime

from numba.core import event
compiles, stack = {}, []

class Timer(event.Listener):
    def on_start(self, ev):
        stack.append(time.perf_counter())

    def on_end(self, ev):
        start = stack.pop()
        if not stack:  # top level: its callees' compiles are inside it
            f = ev.data["dispatcher"].py_func
            name = f"{f.__module__}.{f.__qualname__}"
            compiles[name] = compiles.get(name, 0.0) + time.perf_counter() - start

event.register("numba:compile", Timer())
import animkit
warnings.simplefilter("ignore", animkit.AnimkitWarning)
asset = animkit.load(sys.argv[1])
wall1, cpu1, child1 = time.perf_counter(), time.process_time(), children_cpu()
animkit.render_frame(asset, 0.0, size=(640, 360), lighting=sys.argv[2], aa=int(sys.argv[3]))
print(json.dumps({"import_load": wall1 - wall0, "wall": time.perf_counter() - wall1,
                  "cpu": time.process_time() - cpu1, "child_cpu": children_cpu() - child1, "compiles": compiles}))
"""


def first_frame(model, lighting, aa, cache, ahead=True):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, ANIMKIT_COMPILE_AHEAD="1" if ahead else "0")
    run = subprocess.run([sys.executable, "-c", _CHILD, model, lighting, str(aa)], capture_output=True, text=True,
                         env=env, check=True, cwd=ROOT)
    return json.loads(run.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default=os.path.join(ROOT, "clips", "CesiumMan.glb"))
    ap.add_argument("--lighting", default="studio")
    ap.add_argument("--aa", type=int, default=4)
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; {os.path.basename(a.model)}, "
          f"640x360, lighting={a.lighting}, aa={a.aa}")
    with tempfile.TemporaryDirectory(prefix="animkit-numba-cache-") as cache:
        cold = first_frame(a.model, a.lighting, a.aa, cache)
        warm = first_frame(a.model, a.lighting, a.aa, cache)
    with tempfile.TemporaryDirectory(prefix="animkit-numba-cache-") as cache:
        serial = first_frame(a.model, a.lighting, a.aa, cache, ahead=False)
    print(f"cold first frame (empty cache): {cold['wall']:.2f} s wall, {cold['cpu'] + cold['child_cpu']:.2f} s CPU "
          f"({cold['cpu']:.2f} s in the process, {cold['child_cpu']:.2f} s in the child compiling the shade ahead; "
          f"import and load before it {cold['import_load']:.2f} s)")
    for name, seconds in sorted(cold["compiles"].items(), key=lambda kv: -kv[1]):
        if seconds >= 0.05:
            print(f"    {seconds:6.2f} s  {name}")
    print(f"cold first frame, ANIMKIT_COMPILE_AHEAD=0 (all compiled in the process): {serial['wall']:.2f} s wall, "
          f"{serial['cpu'] + serial['child_cpu']:.2f} s CPU; {serial['wall'] / cold['wall']:.2f}x the wall time above")
    for name, seconds in sorted(serial["compiles"].items(), key=lambda kv: -kv[1])[:3]:
        print(f"    {seconds:6.2f} s  {name}")
    print(f"first frame with the cache written above: {warm['wall']:.2f} s wall, {warm['cpu'] + warm['child_cpu']:.2f} s CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())

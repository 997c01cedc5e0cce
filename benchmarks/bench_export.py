"""Frames/s of ``animkit render`` for each bundled clip at 640x360 to PNG, 1 and 2 workers.

Whole-process wall time of the real command, with start-up (interpreter, imports, loading
the clip, numba's cache load or JIT compile and, for 2 workers, spawning the pool) measured by
a render of one frame per worker of the same clip in the same run and shown on its own.
Frames/s is ``(frames - workers) / (total - startup)``.  Every process renders with one numba thread
(NUMBA_NUM_THREADS=1; the pool's workers do that themselves), so "1 worker" is one core and
"2 workers" two.  Each clip is rendered at ``--fps`` or at the rate that gives it
``--min-frames`` frames, whichever is more: a short clip's few frames take less time than the
start-up's run-to-run noise (two workers' start-up varies by a second here), which made its
rate meaningless.  The work per frame does not depend on the rate.

    python benchmarks/bench_export.py [--clips robot_arm,gimbal] [--fps 30] [--min-frames 480]

Target (issue): >= 30 frames/s per core, near-linear scaling to 2 workers.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from animkit import load
from animkit.bundled import list_clips, resolve


ONE_THREAD = {**os.environ, "NUMBA_NUM_THREADS": "1"}


def timed(cmd):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ONE_THREAD)
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", default=",".join(c.name for c in list_clips()))
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--min-frames", type=int, default=480)
    args = parser.parse_args()
    base = [sys.executable, "-m", "animkit.cli", "render", "--size", args.size, "--format", "png", "--quiet"]
    print(f"animkit render --size {args.size} --fps {args.fps:g} (or more, for >= {args.min_frames} frames) "
          f"--format png   ({os.cpu_count()} cores)")
    print(f"{'clip':20s} {'frames':>6s} {'whole run 1/2 s':>15s} {'startup 1/2 s':>13s} {'1 worker f/s':>12s} "
          f"{'2 workers f/s':>13s} {'scaling':>8s}")
    worst_per_core = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.clips.split(","):
            out = os.path.join(tmp, name)
            clip = load(resolve(name)).clips[0]
            duration = clip.end - clip.start
            rate = max(args.fps, args.min_frames / max(duration, 1e-9))
            # Start-up of each configuration: the interpreter, imports, loading the clip and
            # numba's cache, plus (2 workers) spawning the pool, measured as the time of a
            # render of as many frames as there are workers.
            startups, totals, rates = [], [], []
            for workers in (1, 2):
                fps = str(0.999 * workers / max(duration, 1e-9))
                startup = min(timed(base + [name, "--fps", fps, "--workers", str(workers),
                                            "-o", f"{out}_s{workers}_{k}"]) for k in range(2))
                target = f"{out}_{workers}"
                total = timed(base + [name, "--fps", repr(rate), "--workers", str(workers), "-o", target])
                n = sum(1 for f in os.listdir(target) if f.startswith("frame_"))
                startups.append(startup)
                totals.append(total)
                # A run no longer than its start-up measured nothing: no rate rather than a huge one.
                rates.append((n - workers) / (total - startup) if total > startup else float("nan"))
            worst_per_core = min(worst_per_core, rates[0]) if rates[0] == rates[0] else float("nan")
            print(f"{name:20s} {n:6d} {totals[0]:9.2f}/{totals[1]:<5.2f} {startups[0]:7.2f}/{startups[1]:<5.2f} "
                  f"{rates[0]:12.1f} {rates[1]:13.1f} "
                  f"{rates[1] / rates[0]:7.2f}x")
    verdict = "met" if worst_per_core >= 30 else "NOT met"
    print(f"target >= 30 frames/s per core on every clip: {verdict} (slowest {worst_per_core:.1f} f/s)")


if __name__ == "__main__":
    main()

"""Rotation interpolation throughput: animkit's quaternion slerp/nlerp and matrix slerp against
scipy's Slerp, all measured in the same run.

Workload: 1,000 random keys at sorted random times, sampled at 1,000,000 sorted random times
(an animation played in order), then at the same times in random order.  Every route does the
whole job a player does: find each sample's segment, gather its two keys, interpolate.  The
NumPy routes search with searchsorted and gather with take; ``quat.sample_slerp`` does all three
in one compiled pass.  scipy's ``Slerp`` is built once outside the timing (its per-key
precomputation is its advantage to keep).  Each figure is the best of a few repeats, taken
round-robin.

    python benchmarks/bench_spatial.py [--samples N] [--keys K] [--repeats R]

Targets: animkit slerp at least 10x faster per sample than scipy's Slerp (issue 2), in sorted
and in random sample order (issue 15: the fused ``quat.sample_slerp`` route).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from animkit.spatial import quat, rotmat

TARGET = 10.0


def segments(times, samples):
    """Segment index ``i`` (keys ``i``, ``i + 1``) and local parameter in [0, 1] of each sample.

    Searching the interior knots gives the clamped segment index in one pass.
    """
    i = np.searchsorted(times[1:-1], samples, side="right")
    u = samples - times.take(i)
    u *= (1.0 / np.diff(times)).take(i)
    return i, u


def best_of(routes, repeats):
    """Best wall time and last output of each route; the repeats go round-robin so that a
    burst of load on a shared machine hits every route alike."""
    seconds = {name: np.inf for name, _, _ in routes}
    outputs = {}
    for _ in range(repeats):
        for name, _, fn in routes:
            start = time.perf_counter()
            outputs[name] = fn()
            seconds[name] = min(seconds[name], time.perf_counter() - start)
    return seconds, outputs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--keys", type=int, default=1_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)

    rng = np.random.default_rng(2024)
    keys = Rotation.random(args.keys, random_state=2024).as_quat()
    key_mats = quat.to_matrix(keys)
    times = np.sort(rng.uniform(0.0, 100.0, args.keys))
    sorted_samples = np.sort(rng.uniform(times[0], times[-1], args.samples))
    shuffled = rng.permutation(sorted_samples)
    scipy_slerp = Slerp(times, Rotation.from_quat(keys))
    quat.sample_slerp(times, keys, sorted_samples[:10])  # compile (or load) the kernel untimed
    for order, samples in [("sorted", sorted_samples), ("random", shuffled)]:
        run_order(order, times, keys, key_mats, samples, scipy_slerp, args)


def run_order(order, times, keys, key_mats, samples, scipy_slerp, args):
    """Time every route on one sample order and print the table and verdicts."""
    def quat_route(kernel):
        def run():
            i, u = segments(times, samples)
            return kernel(keys.take(i, axis=0), keys[1:].take(i, axis=0), u)

        return run

    def matrix_slerp():
        i, u = segments(times, samples)
        return rotmat.slerp(key_mats.take(i, axis=0), key_mats[1:].take(i, axis=0), u)

    routes = [
        ("animkit quat.sample_slerp (fused)", "quat", lambda: quat.sample_slerp(times, keys, samples)),
        ("animkit quat.slerp", "quat", quat_route(quat.slerp)),
        ("animkit quat.nlerp", "quat", quat_route(quat.nlerp)),
        ("animkit quat.slerp -> to_matrix", "3x3", lambda: quat.to_matrix(quat_route(quat.slerp)())),
        ("animkit rotmat.slerp (matrix slerp)", "3x3", matrix_slerp),
        ("scipy Slerp", "Rotation", lambda: scipy_slerp(samples)),
        ("scipy Slerp -> as_matrix", "3x3", lambda: scipy_slerp(samples).as_matrix()),
    ]
    seconds, outputs = best_of(routes, args.repeats)

    ours, ref = outputs["animkit quat.slerp"], outputs["scipy Slerp"].as_quat()
    agree = np.max(quat.angle(ours, ref))
    fused_agree = np.max(quat.angle(outputs["animkit quat.sample_slerp (fused)"], ref))
    mat_agree = np.max(
        np.linalg.norm(outputs["animkit rotmat.slerp (matrix slerp)"] - outputs["scipy Slerp -> as_matrix"], axis=(1, 2))
    )

    base = seconds["animkit quat.slerp"]
    scipy_time = seconds["scipy Slerp"]
    print(f"{args.samples:,} interpolations over {args.keys:,} keys, {order} sample order, best of "
          f"{args.repeats} (segment search included)")
    print(f"{'route':38s} {'output':>8s} {'ns/sample':>10s} {'vs scipy Slerp':>15s} {'vs quat.slerp':>14s}")
    for name, out_kind, _ in routes:
        sec = seconds[name]
        print(
            f"{name:38s} {out_kind:>8s} {sec / args.samples * 1e9:10.1f} "
            f"{scipy_time / sec:14.1f}x {sec / base:13.2f}x"
        )
    print(f"max angle vs scipy Slerp: animkit slerp {agree:.2e} rad, fused {fused_agree:.2e} rad; "
          f"max |matrix slerp - scipy matrix|: {mat_agree:.2e}")
    mat_ratio = seconds["animkit rotmat.slerp (matrix slerp)"] / base
    print(f"matrix slerp costs {mat_ratio:.1f}x quaternion slerp per sample")
    ratio = scipy_time / seconds["animkit quat.sample_slerp (fused)"]
    verdict = "met" if ratio >= TARGET else "NOT met"
    print(f"target ({order} order): the slerp sampling route (quat.sample_slerp: search + gather + slerp) "
          f">= {TARGET:.0f}x faster than scipy Slerp: {ratio:.1f}x -> {verdict} "
          f"(searchsorted + take + quat.slerp: {scipy_time / base:.1f}x)\n")


if __name__ == "__main__":
    main()

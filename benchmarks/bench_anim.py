"""Benchmark animation sampling and world matrices against scipy and trimesh in the same run.

    python benchmarks/bench_anim.py [--times 10000] [--nodes 10000] [--poses 1000]
                                    [--chunk 50] [--trimesh-poses 1] [--calls 1000] [--crowd 100]

(a) Sampling: every channel of every clip of CesiumMan and Fox at ``--times`` evenly spaced
    times (``Clip.sample_many``): ns per channel-sample.  Then the rotation channels alone,
    through animkit's samplers and through ``scipy.spatial.transform.Slerp`` built on the same
    unit keys (construction not timed, times clamped to the key range for scipy as glTF does):
    ns per rotation sample and the ratio.
(b) World matrices: a random 10,000-node forest with depth up to 50 and random TRS poses.
    animkit: ``Scene.world_matrices`` on batched poses of ``--chunk`` poses at a time (the whole
    1,000 at once would need 1.3 GB of matrices), all ``--poses`` timed.  trimesh: a
    ``SceneGraph`` holding the same tree; per pose every edge is updated with the node's local
    matrix and then every node's transform is read with ``graph.get``.  trimesh is timed on
    ``--trimesh-poses`` poses and scaled to ``--poses`` (it is linear in the pose count), and
    its matrices are checked against animkit's.
(c) One pose: ``clip.sample(t)`` + ``scene.world_matrices(pose)`` on CesiumMan, RiggedFigure and
    Fox, median of ``--calls`` warm calls at distinct times, next to the batched NumPy samplers
    for the same single time (``sample_many([t])``) and, when ``panda3d`` and ``panda3d-gltf``
    are installed, Panda3D's ``Actor.pose`` + ``update(force=True)`` at as many distinct frames
    (Panda bakes clips into frames at load).  Target: <= 50 us.
(d) A crowd: ``--crowd`` CesiumMan instances at distinct times and speeds, one ``Crowd.tick``
    (poses) + world matrices + joint matrices per frame on one core, median of 300 ticks, next
    to the same work done one instance at a time.  Target: <= 2 ms per tick for 100.

Best of three runs for the fast paths.  Timings depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import animkit  # noqa: E402
from animkit.anim.player import Crowd  # noqa: E402
from animkit.anim.pose import Pose  # noqa: E402
from animkit.anim.skinning import joint_matrices  # noqa: E402
from animkit.scene.graph import Scene  # noqa: E402
from animkit.spatial import mat4  # noqa: E402

DATA = os.path.join(os.path.dirname(HERE), "tests", "data")
MODELS = {"CesiumMan": "CesiumMan/glTF/CesiumMan.gltf", "Fox": "Fox/glTF/Fox.gltf"}
POSE_MODELS = {"CesiumMan": MODELS["CesiumMan"], "RiggedFigure": "RiggedFigure/glTF/RiggedFigure.gltf",
               "Fox": MODELS["Fox"]}
SINGLE_POSE_TARGET_US = 50.0
CROWD_TARGET_MS = 2.0


def best_of(fn, repeat=3):
    fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_sampling(n_times: int) -> None:
    from scipy.spatial.transform import Rotation, Slerp

    print(f"(a) sampling every channel at {n_times:,} times (ns per sample, best of 3)")
    header = f"{'model':<10} {'clips':>5} {'channels':>8} {'all ns/ch-sample':>17} {'rot ch':>6} {'animkit rot ns':>14} {'scipy Slerp ns':>14} {'ratio':>6}"
    print(header)
    print("-" * len(header))
    for name, rel in MODELS.items():
        asset = animkit.load(os.path.join(DATA, rel))
        clips = asset.clips
        grids = [np.linspace(c.start, c.end, n_times) for c in clips]
        n_channels = sum(len(c.tracks) for c in clips)
        t_all = best_of(lambda: [c.sample_many(g) for c, g in zip(clips, grids)])

        rot = [(s, g) for c, g in zip(clips, grids) for s in c.samplers
               if s.track.path == "rotation" and s.track.interpolation == "LINEAR"]
        t_ours = best_of(lambda: [s.sample(g) for s, g in rot])
        slerps = [(Slerp(s.times, Rotation.from_quat(s.keys)), np.clip(g, s.times[0], s.times[-1])) for s, g in rot]
        t_scipy = best_of(lambda: [f(g) for f, g in slerps])
        # Same curve (up to sign): a wrong kernel would make the timing meaningless.
        for (s, g), (f, gc) in zip(rot, slerps):
            dots = np.abs(np.sum(s.sample(g) * f(gc).as_quat(), axis=-1))
            assert np.all(dots > 1 - 1e-9), f"{name}: animkit and scipy slerp disagree"
        n_rot = len(rot) * n_times
        print(f"{name:<10} {len(clips):>5} {n_channels:>8} {t_all / (n_channels * n_times) * 1e9:>17.1f} "
              f"{len(rot):>6} {t_ours / n_rot * 1e9:>14.1f} {t_scipy / n_rot * 1e9:>14.1f} {t_scipy / t_ours:>5.1f}x")
    print("target: rotation sampling >= 10x faster than scipy Slerp per sample\n")


def random_forest(rng, n: int, max_depth: int) -> np.ndarray:
    """Parent array of a random forest: a chain of max_depth+1 nodes, the rest attached to random
    earlier nodes of depth < max_depth (so depths reach max_depth but never exceed it)."""
    parent = np.full(n, -1, dtype=np.int64)
    depth = np.zeros(n, dtype=np.int64)
    for i in range(1, n):
        if i <= max_depth:
            parent[i] = i - 1
        else:
            candidates = rng.integers(0, i, size=8)
            ok = candidates[depth[candidates] < max_depth]
            parent[i] = ok[0] if ok.size else 0
        depth[i] = depth[parent[i]] + 1
    return parent


def random_poses(rng, batch: int, n: int) -> Pose:
    q = rng.normal(size=(batch, n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return Pose(rng.normal(scale=0.1, size=(batch, n, 3)), q, rng.uniform(0.98, 1.02, size=(batch, n, 3)))


def bench_world(n_nodes: int, n_poses: int, chunk: int, trimesh_poses: int) -> None:
    from trimesh.scene.transforms import SceneGraph

    rng = np.random.default_rng(0)
    parent = random_forest(rng, n_nodes, 50)
    ident = np.tile(np.eye(4), (n_nodes, 1, 1))
    scene = Scene(parent, [f"n{i}" for i in range(n_nodes)], -np.ones(n_nodes), -np.ones(n_nodes),
                  -np.ones(n_nodes), np.zeros((n_nodes, 3)), np.tile([0.0, 0, 0, 1], (n_nodes, 1)),
                  np.ones((n_nodes, 3)), ident, np.zeros(n_nodes, bool), {})
    chunks = [random_poses(rng, chunk, n_nodes) for _ in range(n_poses // chunk)]
    print(f"(b) world matrices: {n_nodes:,} nodes, max depth {int(scene.depth.max())}, {len(scene.levels)} levels, "
          f"{n_poses:,} poses")

    def ours():
        for pose in chunks:
            scene.world_matrices(pose)

    t_ours = best_of(ours)

    graph = SceneGraph(base_frame="world")
    locals_ = mat4.trs(chunks[0].translation[:trimesh_poses], chunks[0].rotation[:trimesh_poses],
                       chunks[0].scale[:trimesh_poses])
    names = ["world" if p < 0 else int(p) for p in parent]
    worlds = []
    t_update = t_get = 0.0
    for p in range(trimesh_poses):
        t0 = time.perf_counter()
        for i in range(n_nodes):
            graph.update(frame_from=names[i], frame_to=i, matrix=locals_[p, i])
        t1 = time.perf_counter()
        worlds.append(np.stack([graph.get(i)[0] for i in range(n_nodes)]))
        t_update += t1 - t0
        t_get += time.perf_counter() - t1
    t_trimesh = (t_update + t_get) / trimesh_poses * n_poses
    expect = scene.world_matrices(Pose(chunks[0].translation[:trimesh_poses], chunks[0].rotation[:trimesh_poses],
                                       chunks[0].scale[:trimesh_poses]))
    err = float(np.max(np.abs(np.stack(worlds) - expect)))
    assert err < 1e-9, f"trimesh and animkit world matrices differ by {err}"

    header = f"{'implementation':<34} {'total s':>9} {'ms/pose':>9} {'ns/node-pose':>13}"
    print(header)
    print("-" * len(header))
    for label, t in [(f"animkit (batches of {chunk})", t_ours),
                     (f"trimesh SceneGraph ({trimesh_poses} poses, scaled)", t_trimesh)]:
        print(f"{label:<34} {t:>9.3f} {t / n_poses * 1e3:>9.3f} {t / (n_poses * n_nodes) * 1e9:>13.1f}")
    print(f"trimesh split: edge updates {t_update / trimesh_poses:.2f} s/pose, get() of every node "
          f"{t_get / trimesh_poses:.2f} s/pose")
    print(f"ratio trimesh / animkit: {t_trimesh / t_ours:.0f}x (target >= 50x); max |difference| {err:.1e}")


def median_call(fn, args) -> float:
    """Median seconds of ``fn(a)`` over ``args``, one timed call each, after one warm-up pass."""
    for a in args:
        fn(a)
    spent = np.empty(len(args))
    for k, a in enumerate(args):
        t0 = time.perf_counter()
        fn(a)
        spent[k] = time.perf_counter() - t0
    return float(np.median(spent))


def panda_pose_seconds(path: str, calls: int):
    """Median seconds of Panda3D's Actor.pose + update(force=True) at distinct frames, or None
    (with the reason) when panda3d / panda3d-gltf are not installed."""
    try:
        from panda3d.core import NodePath, loadPrcFileData

        loadPrcFileData("", "window-type none\naudio-library-name null\nnotify-level error\n")
        import gltf
        from direct.actor.Actor import Actor
    except ImportError as exc:
        return None, f"skipped: {exc.name} not installed (pip install panda3d panda3d-gltf)"
    actor = Actor(NodePath(gltf.load_model(path)))
    anim = actor.getAnimNames()[0]
    frames = np.linspace(0, actor.getNumFrames(anim) - 1, calls)

    def pose(frame):
        actor.pose(anim, frame)
        actor.update(force=True)

    return median_call(pose, frames), f"{actor.getNumFrames(anim)} baked frames"


def bench_single_pose(calls: int) -> None:
    print(f"(c) one pose: clip.sample(t) + scene.world_matrices(pose), median of {calls:,} warm calls at distinct times")
    header = f"{'model':<13} {'nodes':>5} {'tracks':>6} {'animkit us':>10} {'batched path us':>15} {'Panda3D us':>10}  verdict"
    print(header)
    print("-" * len(header))
    for name, rel in POSE_MODELS.items():
        path = os.path.join(DATA, rel)
        asset = animkit.load(path)
        scene, clip = asset.scene, asset.clips[0]
        # distinct times, none on a key: a fraction of a frame off an even grid
        times = np.linspace(clip.start, clip.end, calls) + 0.37 * clip.duration / calls
        ours = median_call(lambda t: scene.world_matrices(clip.sample(t)), times)
        batched = median_call(lambda t: scene.world_matrices(clip.sample_many(np.array([t]))), times)
        panda, note = panda_pose_seconds(path, calls)
        panda_text = f"{panda * 1e6:10.1f}" if panda is not None else f"{'-':>10}"
        verdict = "met" if ours * 1e6 <= SINGLE_POSE_TARGET_US else "NOT met"
        print(f"{name:<13} {scene.n_nodes:>5} {len(clip.tracks):>6} {ours * 1e6:>10.1f} {batched * 1e6:>15.1f} "
              f"{panda_text}  {verdict} (<= {SINGLE_POSE_TARGET_US:.0f} us); Panda3D: {note}")
    print()


def bench_crowd(n: int) -> None:
    asset = animkit.load(os.path.join(DATA, MODELS["CesiumMan"]))
    scene, clip, skin = asset.scene, asset.clips[0], asset.skins[0]
    rng = np.random.default_rng(5)
    crowd = Crowd(clip, n, time=rng.uniform(0.0, clip.duration, n), speed=rng.uniform(0.5, 1.5, n))

    def tick(_):
        world = scene.world_matrices(crowd.tick(1 / 60))
        return joint_matrices(world, skin)

    def one_at_a_time(_):
        for t in crowd.clip_times():
            joint_matrices(scene.world_matrices(clip.sample(t)), skin)

    ticks = range(300)
    t_crowd = median_call(tick, ticks)
    t_each = median_call(one_at_a_time, range(30))
    print(f"(d) crowd: {n} CesiumMan instances at distinct times, pose + world + joint matrices per tick, one core")
    verdict = "met" if t_crowd * 1e3 <= CROWD_TARGET_MS else "NOT met"
    print(f"Crowd.tick + world_matrices + joint_matrices: {t_crowd * 1e3:.3f} ms/tick "
          f"({t_crowd / n * 1e6:.2f} us per instance); one instance at a time: {t_each * 1e3:.3f} ms "
          f"({t_each / t_crowd:.1f}x the crowd); target <= {CROWD_TARGET_MS:g} ms: {verdict}\n")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--times", type=int, default=10_000)
    ap.add_argument("--nodes", type=int, default=10_000)
    ap.add_argument("--poses", type=int, default=1_000)
    ap.add_argument("--chunk", type=int, default=50)
    ap.add_argument("--trimesh-poses", type=int, default=1)
    ap.add_argument("--calls", type=int, default=1_000)
    ap.add_argument("--crowd", type=int, default=100)
    args = ap.parse_args(argv)
    bench_single_pose(args.calls)
    bench_crowd(args.crowd)
    bench_sampling(args.times)
    bench_world(args.nodes, args.poses, args.chunk, args.trimesh_poses)


if __name__ == "__main__":
    main()

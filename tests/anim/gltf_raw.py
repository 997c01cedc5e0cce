"""Independent oracle for the anim tests: raw glTF data read with pygltflib + numpy, and the
glTF 2.0 interpolation formulas (spec section 3.11 / Appendix C) evaluated one time at a time.

Nothing here imports animkit except the fixed data types Track and Pose (to hand raw data to
the code under test before the loader exists).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pygltflib
from scipy.spatial.transform import Rotation

from animkit.anim.pose import Pose
from animkit.anim.track import Track

DATA = Path(__file__).resolve().parent.parent / "data"

_DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Raw:
    """A .gltf file with external .bin buffers, read without animkit."""

    def __init__(self, path):
        self.path = Path(path)
        self.gltf = pygltflib.GLTF2().load(str(self.path))
        self.buffers = [(self.path.parent / b.uri).read_bytes() for b in self.gltf.buffers]

    def accessor(self, index: int) -> np.ndarray:
        acc = self.gltf.accessors[index]
        view = self.gltf.bufferViews[acc.bufferView]
        dtype = np.dtype(_DTYPES[acc.componentType])
        ncomp = _NCOMP[acc.type]
        stride = view.byteStride or dtype.itemsize * ncomp
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        data = self.buffers[view.buffer]
        out = np.empty((acc.count, ncomp), dtype=np.float64)
        for i in range(acc.count):
            out[i] = np.frombuffer(data, dtype=dtype, count=ncomp, offset=start + i * stride)
        if acc.normalized:
            # glTF 2.0 section 3.11: normalized integers, c / (2^(n-1) - 1) for signed, clamped at -1.
            info = np.iinfo(dtype)
            out = np.maximum(out / info.max, -1.0)
        return out

    def tracks(self, animation: int) -> list[Track]:
        anim = self.gltf.animations[animation]
        tracks = []
        for c, ch in enumerate(anim.channels):
            if ch.target.node is None:
                continue
            s = anim.samplers[ch.sampler]
            times = self.accessor(s.input)[:, 0]
            values = self.accessor(s.output)
            interp = s.interpolation or "LINEAR"
            ncomp = values.size // (times.size * (3 if interp == "CUBICSPLINE" else 1))
            shape = (times.size, 3, ncomp) if interp == "CUBICSPLINE" else (times.size, ncomp)
            tracks.append(
                Track(ch.target.node, ch.target.path, times, values.reshape(shape), interp,
                      f"/animations/{animation}/channels/{c}")
            )
        return tracks

    def rest_pose(self) -> Pose:
        n = len(self.gltf.nodes)
        t = np.zeros((n, 3))
        r = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        s = np.ones((n, 3))
        weights = {}
        for i, node in enumerate(self.gltf.nodes):
            if node.translation:
                t[i] = node.translation
            if node.rotation:
                r[i] = node.rotation
            if node.scale:
                s[i] = node.scale
            if node.mesh is not None:
                mesh = self.gltf.meshes[node.mesh]
                targets = mesh.primitives[0].targets or []
                if targets:
                    w = getattr(node, "weights", None) or mesh.weights or [0.0] * len(targets)
                    weights[i] = np.array(w, dtype=np.float64)
        return Pose(t, r, s, weights)

    def parents(self) -> list[int]:
        parent = [-1] * len(self.gltf.nodes)
        for i, node in enumerate(self.gltf.nodes):
            for c in node.children or []:
                parent[c] = i
        return parent

    def local_matrix(self, i: int, t, r, s) -> np.ndarray:
        node = self.gltf.nodes[i]
        if node.matrix and node.matrix != [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]:
            return np.array(node.matrix, dtype=np.float64).reshape(4, 4).T
        m = np.eye(4)
        m[:3, :3] = Rotation.from_quat(r).as_matrix() * np.asarray(s)[None, :]
        m[:3, 3] = t
        return m

    def world(self, pose_t, pose_r, pose_s) -> np.ndarray:
        """World matrices by naive recursion, one node at a time (column vectors)."""
        parent = self.parents()
        cache = {}

        def world_of(i):
            if i not in cache:
                local = self.local_matrix(i, pose_t[i], pose_r[i], pose_s[i])
                cache[i] = local if parent[i] < 0 else world_of(parent[i]) @ local
            return cache[i]

        return np.stack([world_of(i) for i in range(len(self.gltf.nodes))])


def spec_sample(track: Track, t: float) -> np.ndarray:
    """The glTF 2.0 value of a track at one time, straight from the spec's formulas."""
    times = [float(x) for x in track.times]
    values = np.asarray(track.values, dtype=np.float64)
    rotation = track.path == "rotation"
    cubic = track.interpolation == "CUBICSPLINE"
    key_values = values[:, 1] if cubic else values

    def unit(q):
        return q / math.sqrt(float(np.dot(q, q))) if rotation else q

    if t <= times[0] or len(times) == 1:
        return unit(key_values[0])
    if t >= times[-1]:
        return unit(key_values[-1])
    k = max(i for i in range(len(times)) if times[i] <= t)
    td = times[k + 1] - times[k]
    u = (t - times[k]) / td
    if track.interpolation == "STEP":
        return unit(key_values[k])
    if track.interpolation == "LINEAR":
        if not rotation:
            return (1 - u) * key_values[k] + u * key_values[k + 1]
        a, b = unit(key_values[k]), unit(key_values[k + 1])
        d = float(np.dot(a, b))
        if d < 0:
            b, d = -b, -d
        theta = math.acos(min(d, 1.0))
        if theta < 1e-12:
            return a
        return (math.sin((1 - u) * theta) * a + math.sin(u * theta) * b) / math.sin(theta)
    v0, b0 = values[k, 1], values[k, 2]
    v1, a1 = values[k + 1, 1], values[k + 1, 0]
    p = ((2 * u**3 - 3 * u**2 + 1) * v0 + td * (u**3 - 2 * u**2 + u) * b0
         + (-2 * u**3 + 3 * u**2) * v1 + td * (u**3 - u**2) * a1)
    return unit(p)


def same_rotation(q, r) -> np.ndarray:
    """|q·r| for unit quaternions: 1 when they are the same rotation (q or -q)."""
    return np.abs(np.sum(np.asarray(q) * np.asarray(r), axis=-1))

"""Clip tables: a clip's node tracks flattened into a few arrays, sampled by one compiled kernel.

:meth:`Clip.sample_many` runs one NumPy pass per track over many times, which is fast per
sample but costs several microseconds of call overhead per track: for one pose that overhead
is everything.  :class:`ClipTables` concatenates every node track's key times and interpolation
tables (the same tables the :class:`~animkit.anim.sampler.Sampler` objects hold, so the
arithmetic is the batched path's) and :func:`sample_kernel` evaluates all channels of one or
many times in a compiled loop:

1. **locate**: per distinct key-time array, the segment and position of the clamped time
   (:func:`animkit.spatial.keyframes.find_segment`, :func:`~animkit.spatial.keyframes.step_key`);
2. **evaluate**: per channel, the interpolation's formula on the gathered keys: constant (one
   key), STEP, LINEAR ``v_k + u (v_{k+1} - v_k)``, slerp on the segment tables of
   :func:`animkit.spatial.quat.slerp_segments`, CUBICSPLINE's Hermite blend (rotations
   renormalized);
3. **store**: into the pose's translation, rotation, scale or morph-weight rows, over a copy of
   the rest pose.

Only the default rotation method (slerp) is compiled; the other methods, and clips whose
morph weights are also driven by KHR_animation_pointer, go through the batched path.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..spatial.keyframes import find_segment, slerp_weights, step_key
from .pose import Pose

__all__ = ["ClipTables", "sample_kernel"]

# Channel kinds (column _KIND of the channel table).
_CONSTANT, _STEP, _LINEAR, _SLERP, _CUBIC, _CUBIC_ROTATION = range(6)
# Destinations (column _PATH): rows of the pose's arrays.
_PATHS = {"translation": 0, "rotation": 1, "scale": 2, "weights": 3}
# Columns of the channel table.
_PATH, _KIND, _GROUP, _DATA, _WIDTH, _ROW = range(6)


@njit(cache=True)
def _locate(times, groups, x, seg, u, step):
    """Stage 1: segment, position and STEP key of time ``x`` in every key-time group."""
    for g in range(groups.shape[0]):
        start, n_keys = groups[g, 0], groups[g, 1]
        seg[g], u[g] = find_segment(times, start, n_keys, x)
        step[g] = step_key(times, start, n_keys, x)


@njit(cache=True)
def _evaluate(kind, data, base, width, seg, u, step, value):
    """Stage 2: one channel's value at its group's ``(seg, u, step)``, written to ``value[:width]``."""
    if kind == _CONSTANT:
        for c in range(width):
            value[c] = data[base + c]
    elif kind == _STEP:
        row = base + step * width
        for c in range(width):
            value[c] = data[row + c]
    elif kind == _LINEAR:
        row = base + seg * width
        for c in range(width):
            v0 = data[row + c]
            value[c] = v0 + u * (data[row + width + c] - v0)
    elif kind == _SLERP:
        # per segment: q0 (4), q1 (4), θ/2, 2/sin θ
        row = base + seg * 10
        a, b = slerp_weights(data[row + 8], data[row + 9], u)
        for c in range(4):
            value[c] = data[row + c] * a + data[row + 4 + c] * b
    else:
        # per segment: v_k, td·b_k, v_{k+1}, td·a_{k+1} (width each)
        row = base + seg * 4 * width
        u2 = u * u
        u3 = u2 * u
        h00 = 2.0 * u3 - 3.0 * u2 + 1.0
        h10 = u3 - 2.0 * u2 + u
        h01 = 3.0 * u2 - 2.0 * u3
        h11 = u3 - u2
        norm2 = 0.0
        for c in range(width):
            p = (h00 * data[row + c] + h10 * data[row + width + c]
                 + h01 * data[row + 2 * width + c] + h11 * data[row + 3 * width + c])
            value[c] = p
            norm2 += p * p
        if kind == _CUBIC_ROTATION:
            norm = np.sqrt(norm2)
            for c in range(width):
                value[c] /= norm


@njit(cache=True)
def _copy_rest(rest_t, rest_r, rest_s, rest_w, out_t, out_r, out_s, out_w):
    """Stage 0: the rest pose into one output pose."""
    for n in range(rest_t.shape[0]):
        for c in range(3):
            out_t[n, c] = rest_t[n, c]
            out_s[n, c] = rest_s[n, c]
        for c in range(4):
            out_r[n, c] = rest_r[n, c]
    for k in range(rest_w.shape[0]):
        out_w[k] = rest_w[k]


@njit(cache=True)
def _store(path, row, width, value, out_t, out_r, out_s, out_w):
    """Stage 3: a channel's value into its node's row (or its span of the morph weights)."""
    if path == 0:
        for c in range(3):
            out_t[row, c] = value[c]
    elif path == 1:
        for c in range(4):
            out_r[row, c] = value[c]
    elif path == 2:
        for c in range(3):
            out_s[row, c] = value[c]
    else:
        for c in range(width):
            out_w[row + c] = value[c]


@njit(cache=True)
def sample_kernel(t, times, groups, channels, data, rest_t, rest_r, rest_s, rest_w,
                  out_t, out_r, out_s, out_w):
    """Poses at times ``t``: the rest pose with every channel of the tables written over it.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Seconds (already clamped to the clip's range; each group clamps to its own keys).
    times : ndarray, shape (sum K,)
        Every distinct key-time array, concatenated.
    groups : ndarray of int64, shape (G, 2)
        Start in ``times`` and key count of each key-time array.
    channels : ndarray of int64, shape (n_channels, 6)
        Per channel: destination path, kind, group, start of its tables in ``data``, component
        count and destination row (node, or start of the node's morph weights in ``out_w``).
    data : ndarray, shape (...)
        Every channel's tables, concatenated.
    rest_t, rest_r, rest_s : ndarray, shapes (n, 3), (n, 4), (n, 3)
    rest_w : ndarray, shape (W,)
        The rest pose (all morph weights side by side).
    out_t, out_r, out_s : ndarray, shapes (N, n, 3), (N, n, 4), (N, n, 3)
    out_w : ndarray, shape (N, W)
        Written with the poses.
    """
    n_groups = groups.shape[0]
    seg = np.empty(n_groups, np.int64)
    u = np.empty(n_groups)
    step = np.empty(n_groups, np.int64)
    width = 4
    for ch in range(channels.shape[0]):
        width = max(width, channels[ch, _WIDTH])
    value = np.empty(width)
    for i in range(t.shape[0]):
        pose_t, pose_r, pose_s, pose_w = out_t[i], out_r[i], out_s[i], out_w[i]
        _copy_rest(rest_t, rest_r, rest_s, rest_w, pose_t, pose_r, pose_s, pose_w)
        _locate(times, groups, t[i], seg, u, step)
        for ch in range(channels.shape[0]):
            g = channels[ch, _GROUP]
            width = channels[ch, _WIDTH]
            _evaluate(channels[ch, _KIND], data, channels[ch, _DATA], width, seg[g], u[g], step[g], value)
            _store(channels[ch, _PATH], channels[ch, _ROW], width, value, pose_t, pose_r, pose_s, pose_w)


class ClipTables:
    """A clip's node tracks as flat tables for :func:`sample_kernel`.

    Parameters
    ----------
    groups : list of (ndarray, list of Sampler)
        The clip's samplers by shared key times, in :meth:`Clip.write`'s order (where two
        tracks drive the same channel the later one wins, as there).  Samplers of node tracks
        (``path`` translation, rotation, scale or weights) are taken, others left out.
    rest : Pose
        The scene's rest pose (batch shape ``()``).

    Attributes
    ----------
    weight_rows : dict[int, tuple[int, int]]
        Start and count of each node's morph weights in the flat weight row.
    """

    def __init__(self, groups, rest: Pose):
        samplers = [sampler for _, members in groups for sampler in members if sampler.track.path in _PATHS]
        self.rest_t = np.ascontiguousarray(rest.translation, dtype=np.float64)
        self.rest_r = np.ascontiguousarray(rest.rotation, dtype=np.float64)
        self.rest_s = np.ascontiguousarray(rest.scale, dtype=np.float64)
        rows, weights = {}, []
        n_weights = 0
        for node, w in rest.weights.items():
            rows[node] = (n_weights, w.shape[-1])
            weights.append(np.asarray(w, dtype=np.float64).reshape(-1))
            n_weights += w.shape[-1]
        for sampler in samplers:  # animated weights of a node without rest weights
            track = sampler.track
            if track.path == "weights" and track.node not in rows:
                rows[track.node] = (n_weights, sampler.n_components)
                weights.append(np.zeros(sampler.n_components))
                n_weights += sampler.n_components
        self.weight_rows = rows
        self.rest_w = np.concatenate(weights) if weights else np.zeros(0)

        group_of: dict[bytes, int] = {}
        times, groups, channels, data = [], [], [], []
        n_times = n_data = 0
        for sampler in samplers:
            track = sampler.track
            key = sampler.times.tobytes()
            if key not in group_of:
                group_of[key] = len(groups)
                groups.append((n_times, sampler.times.shape[0]))
                times.append(sampler.times)
                n_times += sampler.times.shape[0]
            kind, table = _channel_table(sampler)
            width = sampler.n_components
            if track.path == "weights":
                row, count = rows[track.node]
                if count != width:
                    raise ValueError(f"{track.pointer}: {width} morph weights, the node has {count}")
            else:
                row = track.node
            channels.append((_PATHS[track.path], kind, group_of[key], n_data, width, row))
            data.append(table.reshape(-1))
            n_data += table.size
        self.times = np.concatenate(times) if times else np.zeros(0)
        self.groups = np.array(groups, dtype=np.int64).reshape(-1, 2)
        self.channels = np.array(channels, dtype=np.int64).reshape(-1, 6)
        self.data = np.concatenate(data) if data else np.zeros(0)

    def sample(self, t) -> tuple:
        """Pose arrays at times ``t`` (N,): ``translation (N, n, 3)``, ``rotation (N, n, 4)``,
        ``scale (N, n, 3)`` and the flat morph weights ``(N, W)`` (see :attr:`weight_rows`)."""
        n = t.shape[0]
        n_nodes = self.rest_t.shape[0]
        out_t = np.empty((n, n_nodes, 3))
        out_r = np.empty((n, n_nodes, 4))
        out_s = np.empty((n, n_nodes, 3))
        out_w = np.empty((n, self.rest_w.shape[0]))
        sample_kernel(t, self.times, self.groups, self.channels, self.data, self.rest_t, self.rest_r,
                      self.rest_s, self.rest_w, out_t, out_r, out_s, out_w)
        return out_t, out_r, out_s, out_w

    def pose(self, t: float) -> Pose:
        """The pose at ``t`` seconds (already clamped to the clip's range), batch shape ``()``."""
        out_t, out_r, out_s, out_w = self.sample(np.array([t]))
        w = out_w[0]
        return Pose(out_t[0], out_r[0], out_s[0], {node: w[a:a + k] for node, (a, k) in self.weight_rows.items()})

    def poses(self, t: np.ndarray) -> Pose:
        """Poses at times ``t`` (N,) (already clamped), batch shape ``(N,)``."""
        out_t, out_r, out_s, out_w = self.sample(np.ascontiguousarray(t, dtype=np.float64))
        return Pose(out_t, out_r, out_s, {node: out_w[:, a:a + k] for node, (a, k) in self.weight_rows.items()})


def _channel_table(sampler) -> tuple[int, np.ndarray]:
    """Kind and interpolation table of one sampler (its own precomputed arrays, flattened)."""
    if sampler.keys.shape[0] == 1:
        return _CONSTANT, sampler.keys[:1]
    if sampler.interpolation == "STEP":
        return _STEP, sampler.keys
    if sampler.interpolation == "CUBICSPLINE":
        return (_CUBIC_ROTATION if sampler.is_rotation else _CUBIC), sampler._segments
    if sampler.is_rotation:
        slerp = sampler._rotation_kernel("slerp", "")
        return _SLERP, np.concatenate([slerp.q0, slerp.q1, slerp.angle], axis=1)
    return _LINEAR, sampler.keys

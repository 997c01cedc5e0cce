"""Clip tables: a clip's node tracks flattened into a few arrays, sampled by one compiled kernel.

:meth:`Clip.sample_many` runs one NumPy pass per track over many times, which is fast per
sample but costs several microseconds of call overhead per track: for one pose that overhead
is everything.  :class:`ClipTables` concatenates every node track's key times and lays out the
interpolation tables (the same tables the :class:`~animkit.anim.sampler.Sampler` objects hold,
so the arithmetic is the batched path's) row by row over the tracks sharing key times, and
:func:`sample_kernel` evaluates all channels of one or many times in a compiled loop:

0. **rest**: the rest pose's values where no channel writes (translation, rotation, scale,
   morph weights as consecutive blocks of one buffer, so a batch of poses is four C-contiguous
   arrays);
1. **locate**: per distinct key-time array, the segment and position of the clamped time
   (:func:`animkit.spatial.keyframes.find_segment`, :func:`~animkit.spatial.keyframes.step_key`);
2. **evaluate**: per channel, the interpolation's formula on the gathered keys, written over its
   node's row: constant (one key), STEP, LINEAR ``v_k + u (v_{k+1} - v_k)``, slerp on the
   segment tables of :func:`animkit.spatial.quat.slerp_segments`, CUBICSPLINE's Hermite blend
   (rotations renormalized).

Only the default rotation method (slerp) is compiled; the other methods, and clips whose
morph weights are also driven by KHR_animation_pointer, go through the batched path.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..spatial.keyframes import find_segment, slerp_weights, step_key
from .pose import Pose

__all__ = ["ClipTables", "sample_kernel"]

# Channel kinds (column _KIND of the channel table).
_CONSTANT, _STEP, _LINEAR, _SLERP, _CUBIC, _CUBIC_ROTATION = range(6)
# Destinations (column _PATH): the pose's four arrays, in the order of the output buffer.
_PATHS = {"translation": 0, "rotation": 1, "scale": 2, "weights": 3}
_PATH_WIDTHS = (3, 4, 3, 1)  # per node (weights: per morph weight)
# Columns of the channel table.
_PATH, _KIND, _GROUP, _DATA, _WIDTH, _OFFSET = range(6)


@kernel
def _hermite(u):
    """Weights of ``v_k, td·b_k, v_{k+1}, td·a_{k+1}`` in glTF's cubic spline (Appendix C)."""
    u2 = u * u
    u3 = u2 * u
    return 2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, 3.0 * u2 - 2.0 * u3, u3 - u2


@kernel
def sample_kernel(t, times, groups, channels, data, rest, blocks, fill, out):
    """Poses at times ``t``: the rest pose with every channel of the tables written over it.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Seconds (already clamped to the clip's range; each group clamps to its own keys).
    times : ndarray, shape (sum K,)
        Every distinct key-time array, concatenated.
    groups : ndarray of int64, shape (G, 3)
        Start in ``times`` and key count of each key-time array, and the length of a row of its
        tables in ``data``.
    channels : ndarray of int64, shape (n_channels, 6)
        Per channel: destination array (translation, rotation, scale, weights), kind, group,
        start of its tables' first row in ``data``, component count and start in one pose's
        row of the destination array.
    data : ndarray, shape (...)
        Every group's tables, one block of (key count, row length) each: row ``r`` holds table
        row ``r`` of each of the group's channels (a key, or a segment's coefficients).
    rest : ndarray, shape (10 n + W,)
        The rest pose's translation, rotation, scale and morph weights, flat, side by side.
    blocks : ndarray of int64, shape (4, 2)
        Start in ``rest`` and length of each of the four.
    fill : ndarray of int64, shape (R, 3)
        The runs of a pose's values that no channel writes, which keep the rest pose's: block
        (0-3), start within the block's row and length.
    out : ndarray, shape (N (10 n + W),)
        Written with the poses, one block per array: all N translations ``(N, n, 3)``, then all
        rotations ``(N, n, 4)``, scales ``(N, n, 3)`` and morph weights ``(N, W)``.

    Notes
    -----
    The stages are written out in the loop rather than as helpers taking arrays: each array
    passed to a compiled helper costs two atomic reference-count updates, which per channel
    were most of the time.
    """
    n_poses = t.shape[0]
    n_groups = groups.shape[0]
    seg = np.empty(n_groups, np.int64)
    u = np.empty(n_groups)
    step = np.empty(n_groups, np.int64)
    row = np.empty(4, np.int64)  # start of pose i's row in each block of out
    for i in range(n_poses):
        # Stage 0: the rest pose, where no channel writes over it.
        for p in range(4):
            row[p] = n_poses * blocks[p, 0] + i * blocks[p, 1]
        for r in range(fill.shape[0]):
            p, start = fill[r, 0], fill[r, 1]
            src, dst = blocks[p, 0] + start, row[p] + start
            for k in range(fill[r, 2]):
                out[dst + k] = rest[src + k]
        # Stage 1: locate t in every key-time group.
        for g in range(n_groups):
            seg[g], u[g] = find_segment(times, groups[g, 0], groups[g, 1], t[i])
            step[g] = step_key(times, groups[g, 0], groups[g, 1], t[i])
        # Stage 2: evaluate every channel into its destination.
        for ch in range(channels.shape[0]):
            kind = channels[ch, _KIND]
            g = channels[ch, _GROUP]
            base = channels[ch, _DATA]
            stride = groups[g, 2]  # from one table row to the next
            width = channels[ch, _WIDTH]
            dst = row[channels[ch, _PATH]] + channels[ch, _OFFSET]
            if kind == _CONSTANT or kind == _STEP:
                key = base + (step[g] * stride if kind == _STEP else 0)
                for c in range(width):
                    out[dst + c] = data[key + c]
            elif kind == _LINEAR:  # v_k + u (v_{k+1} - v_k)
                key = base + seg[g] * stride
                for c in range(width):
                    v0 = data[key + c]
                    out[dst + c] = v0 + u[g] * (data[key + stride + c] - v0)
            elif kind == _SLERP:  # per segment: q0 (4), q1 (4), θ/2, 2/sin θ
                key = base + seg[g] * stride
                a, b = slerp_weights(data[key + 8], data[key + 9], u[g])
                for c in range(4):
                    out[dst + c] = data[key + c] * a + data[key + 4 + c] * b
            else:  # per segment: v_k, td·b_k, v_{k+1}, td·a_{k+1} (width each)
                key = base + seg[g] * stride
                h00, h10, h01, h11 = _hermite(u[g])
                norm2 = 0.0
                for c in range(width):
                    v = (h00 * data[key + c] + h10 * data[key + width + c]
                         + h01 * data[key + 2 * width + c] + h11 * data[key + 3 * width + c])
                    out[dst + c] = v
                    norm2 += v * v
                if kind == _CUBIC_ROTATION:
                    norm = np.sqrt(norm2)
                    for c in range(width):
                        out[dst + c] /= norm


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
        self.n_nodes = n = rest.translation.shape[-2]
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
        self.rest = np.concatenate([np.asarray(rest.translation, dtype=np.float64).reshape(-1),
                                    np.asarray(rest.rotation, dtype=np.float64).reshape(-1),
                                    np.asarray(rest.scale, dtype=np.float64).reshape(-1)] + weights)
        sizes = [3 * n, 4 * n, 3 * n, n_weights]
        self.blocks = np.array([(sum(sizes[:p]), sizes[p]) for p in range(4)], dtype=np.int64)
        self._starts = (3 * n, 7 * n, 10 * n)  # of rotation, scale and weights, per pose
        self._n_weights = n_weights

        # Tables by key-time group, row-major: row r of a group holds every one of its channels'
        # table row r side by side, so one pose reads one stretch of memory per group rather
        # than one far-off row per channel (a baked skeleton's tables are MBs).
        group_of: dict[bytes, int] = {}
        times, groups, channels, tables = [], [], [], []
        n_times = 0
        for sampler in samplers:
            track = sampler.track
            key = sampler.times.tobytes()
            if key not in group_of:
                group_of[key] = len(groups)
                groups.append([n_times, sampler.times.shape[0], 0])
                times.append(sampler.times)
                n_times += sampler.times.shape[0]
            g = group_of[key]
            kind, table = _channel_table(sampler)
            width = sampler.n_components
            path = _PATHS[track.path]
            if track.path == "weights":
                offset, count = rows[track.node]
                if count != width:
                    raise ValueError(f"{track.pointer}: {width} morph weights, the node has {count}")
            else:
                offset = track.node * _PATH_WIDTHS[path]
            table = table.reshape(table.shape[0], -1)
            # _DATA: the channel's column in its group's rows, until the groups' blocks are placed
            channels.append([path, kind, g, groups[g][2], width, offset])
            tables.append(table)
            groups[g][2] += table.shape[1]
        # each group's block: (key count, row length), rows past a table's end (a segment
        # table's last) left zero and never read
        sizes = [k * stride for _, k, stride in groups]
        base = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.data = np.zeros(int(base[-1]))
        for ch, table in zip(channels, tables):
            _, k, stride = groups[ch[_GROUP]]
            block = self.data[base[ch[_GROUP]]:base[ch[_GROUP] + 1]].reshape(k, stride)
            block[:table.shape[0], ch[_DATA]:ch[_DATA] + table.shape[1]] = table
            ch[_DATA] += base[ch[_GROUP]]
        self.times = np.concatenate(times) if times else np.zeros(0)
        self.groups = np.array(groups, dtype=np.int64).reshape(-1, 3)
        self.channels = np.array(channels, dtype=np.int64).reshape(-1, 6)
        self.fill = _unwritten(self.channels, self.blocks)

    def sample(self, t: np.ndarray, batch: tuple) -> Pose:
        """Poses at times ``t``, shape (N,) (already clamped), as a Pose of batch shape ``batch``
        (``(N,)``, or ``()`` for N = 1).

        The four arrays are consecutive blocks of one buffer; the morph weights of each node
        are views of the weight block (see :attr:`weight_rows`).
        """
        n_poses, n = t.shape[0], self.n_nodes
        out = np.empty(n_poses * self.rest.shape[0])
        sample_kernel(t, self.times, self.groups, self.channels, self.data, self.rest, self.blocks, self.fill, out)
        r, s, w = self._starts
        r, s, w = n_poses * r, n_poses * s, n_poses * w  # no generator: ~0.3 us of a single pose's ~6
        weights = out[w:].reshape(batch + (self._n_weights,))
        return Pose(out[:r].reshape(batch + (n, 3)), out[r:s].reshape(batch + (n, 4)),
                    out[s:w].reshape(batch + (n, 3)),
                    {node: weights[..., a:a + k] for node, (a, k) in self.weight_rows.items()})

    def pose(self, t: float) -> Pose:
        """The pose at ``t`` seconds (already clamped to the clip's range), batch shape ``()``."""
        return self.sample(np.array([t]), ())

    def poses(self, t: np.ndarray) -> Pose:
        """Poses at times ``t`` (N,) (already clamped), batch shape ``(N,)``."""
        t = np.ascontiguousarray(t, dtype=np.float64)
        return self.sample(t, t.shape)


def _unwritten(channels: np.ndarray, blocks: np.ndarray) -> np.ndarray:
    """The runs of a pose's values that no channel writes, as :func:`sample_kernel`'s ``fill``.

    Every channel writes all its components at every time, so what channels cover needs no
    copy of the rest pose first (on a baked skeleton, nearly all of it).

    Parameters
    ----------
    channels : ndarray of int64, shape (n_channels, 6)
    blocks : ndarray of int64, shape (4, 2)

    Returns
    -------
    ndarray of int64, shape (R, 3)
        Block, start within the block's row and length of each run (no run crosses a block's
        end).
    """
    size = int(blocks[-1, 0] + blocks[-1, 1])
    starts = blocks[channels[:, _PATH], 0] + channels[:, _OFFSET]
    # channels over each value: a running sum of +1 where one starts and -1 past its end
    depth = (np.bincount(starts, minlength=size + 1)
             - np.bincount(starts + channels[:, _WIDTH], minlength=size + 1))
    free = np.zeros(size + 2, dtype=bool)
    free[1:-1] = np.cumsum(depth[:-1]) == 0
    edge = np.zeros(size + 1, dtype=bool)
    edge[blocks[:, 0]] = True  # a run ends at its block's end
    begin = np.flatnonzero(free[1:] & (~free[:-1] | edge))
    end = np.flatnonzero(free[:-1] & (~free[1:] | edge))
    block = np.searchsorted(blocks[:, 0], begin, side="right") - 1
    return np.stack([block, begin - blocks[block, 0], end - begin], axis=1).astype(np.int64)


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

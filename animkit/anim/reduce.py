"""Error-bounded keyframe reduction, with the error measured in world space where it is seen.

>>> from animkit.anim.reduce import reduce, skeleton_height
>>> h = skeleton_height(asset.scene, clip, meshes=asset.meshes, skins=asset.skins)   # doctest: +SKIP
>>> small = reduce(clip, asset.scene, tolerance=1e-4 * h, distance=0.017 * h,
...                meshes=asset.meshes, skins=asset.skins)                           # doctest: +SKIP

What is bounded
    The distance between where the original and the reduced clip put, in world space, the
    *virtual points* of every node (its origin and three points at ``distance`` along its local
    axes, like the Animation Compression Library's virtual vertices) and, for skinned meshes,
    every skinned vertex.  Error piling up along a bone chain counts, which per-channel
    local-space tolerances (glTF-Transform, gltfpack) do not see.

How (each stage batched over all tracks; the per-sample and dense work compiled, :mod:`.reduce_kernels`)
    1. *Reference.*  The clip is sampled on a grid ``G2``: every key time (plus a 60 Hz grid
       where a track is CUBICSPLINE) and the midpoints between them.  From the world matrices
       there, per node and time: the parent's largest stretch ``σ`` and condition number ``κ``,
       and ``r``, how far from the node's origin the points it moves reach (its own virtual
       points, its descendants' and the skinned vertices of its subtree's joints).
    2. *One track at a time.*  Changing only node ``n``'s rotation from ``q`` to ``q'`` moves a
       point at distance ``r`` from it by at most ``κ · 2 sin(θ/2) · r`` (``cos(θ/2) = |q·q'|``);
       a translation change ``Δt`` moves every point by at most ``σ |Δt|``; a scale change by at
       most ``κ max|Δs/s| r``; morph weights by ``Σ |Δw_k| · max|target_k|``.  Each track is
       reduced against its own budget, keys taken from the track's own key times (or the grid,
       for CUBICSPLINE input): LINEAR by a compiled greedy forward scan (from each key, the
       farthest next key whose span stays within the budget), CUBICSPLINE by a Douglas-Peucker
       split (every too-far segment of every track split at its worst key in the same pass).
       LINEAR fitting keeps the source values at the kept keys and interpolates them as the
       file is played (slerp for rotations, never across a hemisphere: a span with
       ``q·q' < 0`` is always split).  CUBICSPLINE fitting solves each segment's out- and
       in-tangents by least squares on the samples inside it.
    3. *The whole clip.*  The reduced clip on ``G2`` (the reference pose with the fitted curves
       the groups already evaluated there, no re-sampling) and the true world-space error of
       every virtual point and skinned vertex measured (all skinned primitives as one vertex
       set, identical vertices once; first the vertices farthest from each joint, then all of
       them; a cubic fit also on a grid four times finer; a vertex whose cheap bound from its
       joints' matrix differences is conclusive is not blended exactly, nor visited where all
       its joints' bounds are; and at a time where every chain's one-track bounds sum within
       half of what is conclusive, nothing is composed: they vouch for it).
       Wherever a node or a vertex is over the limit, the track most to blame on its chain
       (largest one-track bound there) gets a key, and the two segments beside it are fitted
       again, until the maximum is within ``safety · tolerance`` and the 99th percentile within
       ``tail`` of that; a chain that still cannot get there keeps its source tracks.

STEP tracks keep every key whose value changes (exact); first and last keys never move; property
tracks (KHR_animation_pointer) pass through unchanged.
"""

from __future__ import annotations

import copy
import math
import threading
import weakref
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ..conventions import TARGET_PATHS
from ..errors import AnimationError
from ..render.runs import in_parallel, run_count
from .clip import Clip
from .pose import Pose
from .track import Track
from .reduce_kernels import (ROTATION, SCALE, TRANSLATION, WEIGHTS, add_bounds, blame_culprits,
                             candidate_neighbours, chain_bounds, continuous_runs, distinct_rows, fit_and_bound,
                             greedy_linear_keys, group_samples, influence_distances, joint_lists, node_factors,
                             point_violations, room, scatter_tracks, segments, skinned_vertex_errors,
                             splittable_samples, vertex_violations, virtual_point_errors, worst_per_segment)

__all__ = ["reduce", "skeleton_height", "virtual_points", "measure", "FITS"]

#: Interpolations :func:`reduce` can fit.
FITS = ("linear", "cubic")
_CUBIC_RATE = 60.0  # grid (Hz) a CUBICSPLINE source is sampled on: its candidate key times
_RIDGE = 1e-6  # pulls an under-determined tangent fit towards the chord
_MODES = {"rotation": ROTATION, "translation": TRANSLATION, "scale": SCALE, "weights": WEIGHTS}
_CHUNK = 2_000_000  # float64 values per block of skinned-vertex work (16 MB)
_VOUCH = 0.5  # chain sums of one-track bounds within this part of stage 3's conclusive need no measuring
_SKIN_CACHE_SIZE = 16  # scenes whose _SkinTables are kept (the benchmark reduces clips of 10)
_SPARE_BYTES = 64 << 20  # memory of finished reductions' largest arrays kept for the next ones (_borrow)
_PARALLEL_SAMPLES = 1 << 15  # samples of a group from which its greedy scan is shared among the numba threads


# --- the scene side: virtual points, reach, skinned vertices --------------------------------------


def _animated_nodes(scene, clip: Clip | None, skins) -> np.ndarray:
    """Nodes the clip moves (animated ones and their descendants) and the joints of every skin."""
    nodes = [t.node for t in clip.tracks if t.path in TARGET_PATHS and t.node >= 0] if clip is not None else []
    for skin in skins or ():
        nodes.extend(int(j) for j in skin.joints)
    return scene.descendants(nodes) if nodes else np.arange(scene.n_nodes)


def skeleton_height(scene, clip: Clip | None = None, *, meshes=None, skins=None, samples: int = 64) -> float:
    """Size of what a clip animates: the largest extent of its bounding box over the clip.

    The box holds the world origins of the nodes the clip moves (and of every skin joint) and,
    for the unskinned meshes among them, their bounding-box corners, at ``samples`` times.

    Parameters
    ----------
    scene : Scene
    clip : Clip, optional
        None: the rest pose of the whole scene.
    meshes, skins : list, optional
        ``asset.meshes`` / ``asset.skins``.
    samples : int

    Returns
    -------
    float
        World units (1.8 for a 1.8 m character); at least the largest mesh size when the
        nodes are few (a single animated cube).
    """
    nodes = _animated_nodes(scene, clip, skins)
    if clip is None or not clip.tracks:
        world = scene.world_matrices()[None]
    else:
        world = scene.world_matrices(clip.sample_many(np.linspace(clip.start, clip.end, samples)))
    points = [world[:, nodes, :3, 3].reshape(-1, 3)]
    for n in nodes:
        m = int(scene.mesh[n])
        if meshes is None or m < 0 or int(scene.skin[n]) >= 0:
            continue
        pos = np.concatenate([p.positions for p in meshes[m].primitives if p.positions.size] or [np.zeros((1, 3))])
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        corners = np.stack(np.meshgrid(*zip(lo, hi), indexing="ij"), axis=-1).reshape(-1, 3)
        points.append((world[:, n, :3, :3] @ corners.T).transpose(0, 2, 1).reshape(-1, 3) + np.repeat(
            world[:, n, :3, 3], 8, axis=0))
    points = np.concatenate(points)
    return float(np.max(points.max(axis=0) - points.min(axis=0)))


def _column_scale(m3: np.ndarray) -> np.ndarray:
    """Mean column length of ``(..., 3, 3)`` matrices (the scale of a similarity)."""
    return np.sqrt(np.einsum("...ij,...ij->...", m3, m3) / 3.0)


def virtual_points(scene, distance: float) -> np.ndarray:
    """Virtual points of every node in its local frame: origin and ``distance`` along x, y, z.

    ``distance`` is in world units at the rest pose (divided by the node's rest world scale).

    Returns
    -------
    ndarray, shape (n_nodes, 4, 4)
        Homogeneous points ``[x, y, z, 1]`` per node.
    """
    scale = _column_scale(scene.world_matrices()[:, :3, :3])
    offset = distance / np.where(scale > 0, scale, 1.0)
    pts = np.zeros((scene.n_nodes, 4, 4))
    pts[:, :, 3] = 1.0
    pts[:, 1:, :3] = np.eye(3)[None] * offset[:, None, None]
    return pts


def _skinned(scene, meshes, skins):
    """``(node, skin, positions, joints, weights)`` of every skinned mesh primitive.

    Positions and weights as contiguous float64, joints as intp (what the kernels take).
    """
    out, arrays = [], {}  # a primitive's arrays converted once, however many skinned nodes show it
    if meshes is None or skins is None:
        return out
    for n in np.flatnonzero((scene.skin >= 0) & (scene.mesh >= 0)):
        skin = skins[int(scene.skin[n])]
        for p in meshes[int(scene.mesh[n])].primitives:
            if p.joints is not None and p.weights is not None and p.positions.size:
                if id(p) not in arrays:
                    arrays[id(p)] = (np.ascontiguousarray(p.positions, dtype=np.float64),
                                     np.ascontiguousarray(p.joints, dtype=np.intp),
                                     np.ascontiguousarray(p.weights, dtype=np.float64))
                out.append((int(n), skin, *arrays[id(p)]))
    return out


class _Vertices(NamedTuple):
    """Skinned vertices of several primitives as one set, over one table of (primitive, joint) pairs.

    Stage 3 measures them in one compiled call however many skinned nodes the scene has.
    """

    pos: np.ndarray  # (N, 3) bind-pose positions, float64
    joints: np.ndarray  # (N, K) intp: rows of the joint table
    weights: np.ndarray  # (N, K) float64
    joint_nodes: np.ndarray  # (J,) intp: the node of each table row
    inverse_bind: np.ndarray  # (J, 4, 4) float64: its inverse bind matrix


def _vertex_set(skinned: list) -> list:
    """The primitives of :func:`_skinned` as one :class:`_Vertices` (a list of it, empty for none).

    Each primitive gets its own rows of the joint table (its skin's joints), and fewer
    influences than the widest are padded with weight 0.
    """
    if not skinned:
        return []
    width = max(joints.shape[1] for _, _, _, joints, _ in skinned)
    base = np.cumsum([0] + [skin.joints.size for _, skin, _, _, _ in skinned])

    def padded(a):
        return a if a.shape[1] == width else np.pad(a, ((0, 0), (0, width - a.shape[1])))

    return [_Vertices(np.concatenate([pos for _, _, pos, _, _ in skinned]),
                      np.concatenate([padded(e[3]) + b for e, b in zip(skinned, base)]).astype(np.intp),
                      np.concatenate([padded(e[4]) for e in skinned]),
                      np.concatenate([skin.joints for _, skin, _, _, _ in skinned]).astype(np.intp),
                      np.ascontiguousarray(np.concatenate([skin.inverse_bind_matrices for _, skin, _, _, _ in skinned]),
                                           dtype=np.float64))]


def _influence_distances(vertices: _Vertices) -> np.ndarray:
    """``(N, K)``: each vertex's distance from each of its joints, in that joint's bind frame."""
    out = np.empty(vertices.joints.shape)
    influence_distances(vertices.pos, vertices.joints, vertices.inverse_bind, out)
    return out


def _bind_distances(joints, weights, reach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every weighted (vertex, joint) influence and the vertex's distance from that joint in its bind frame.

    ``reach`` is :func:`_influence_distances`.  Returns ``(vertex, joint, distance)``, one entry
    per influence with a positive weight (``joint`` indexes the joint table).
    """
    vertex, k = np.nonzero(weights > 0)
    return vertex, joints[vertex, k], reach[vertex, k]


def _subsampled(vertex_set: list, reach: list, per_joint: int | None) -> tuple[list, list]:
    """The vertex set with only the vertices farthest from their joints (all for None).

    Per joint, the ``per_joint`` vertices weighted to it that lie farthest from it in its bind
    frame: the ones a joint's rotation error moves most.  The one-track bounds of stage 2 cover
    every vertex (through the joints' reach); this set is what stage 3 measures.  Returns the
    set and its :func:`_influence_distances` (``reach``, subsampled alike).
    """
    if per_joint is None:
        return vertex_set, reach
    out, out_reach = [], []
    for vertices, dist_nk in zip(vertex_set, reach):
        vertex, joint, dist = _bind_distances(vertices.joints, vertices.weights, dist_nk)
        order = np.lexsort((-dist, joint))  # by joint, farthest first
        joint = joint[order]
        start = np.flatnonzero(np.r_[True, joint[1:] != joint[:-1]])
        rank = np.arange(joint.size) - np.repeat(start, np.diff(np.r_[start, joint.size]))
        pick = np.unique(vertex[order][rank < per_joint])
        out.append(vertices._replace(pos=vertices.pos[pick], joints=vertices.joints[pick],
                                     weights=vertices.weights[pick]))
        out_reach.append(dist_nk[pick])
    return out, out_reach


def _distinct(vertex_set: list, reach: list) -> tuple[list, list, list]:
    """The vertex set with each vertex once among its identical copies, and how many each stands for.

    Copies (same bind position, joints and weights: a UV or normal seam) move alike, so stage 3
    measures one and counts it as many.  Returns the set (the first of each group of copies, in
    order), its ``reach`` alike, and each vertex's number of copies ``(N',)``.
    """
    out, out_reach, copies = [], [], []
    for vertices, dist_nk in zip(vertex_set, reach):
        rows = np.concatenate([vertices.pos, vertices.joints, vertices.weights], axis=1)
        pick, count = np.empty(rows.shape[0], dtype=np.intp), np.empty(rows.shape[0], dtype=np.intp)
        m = distinct_rows(rows.view(np.int64), pick, count)
        pick = pick[:m]
        out.append(vertices._replace(pos=vertices.pos[pick], joints=vertices.joints[pick],
                                     weights=vertices.weights[pick]))
        out_reach.append(dist_nk[pick])
        copies.append(count[:m])
    return out, out_reach, copies


def _joint_affine(world: np.ndarray, skin) -> np.ndarray:
    """World-space joint matrices ``W[joint] @ inverseBind`` as ``(T, J, 3, 4)``."""
    return (world[:, skin.joints] @ skin.inverse_bind_matrices)[..., :3, :]


def _vertex_error(delta: np.ndarray, pos: np.ndarray, joints: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``|Σ_k w_k ΔM_{j_k} [p, 1]|`` per time and vertex: the skinned-vertex error of joint-matrix errors.

    Linear blend skinning is linear in the joint matrices, so the displacement of a vertex is
    the blend of its joints' matrix differences ``delta`` ``(T, J, 3, 4)`` applied to it; the
    blends of all vertices are one matrix product with the ``(N, J)`` weight matrix.
    Returns ``(T, N)``.
    """
    n, t, n_joints = pos.shape[0], delta.shape[0], delta.shape[1]
    blend_weights = np.zeros((n, n_joints))
    np.add.at(blend_weights, (np.repeat(np.arange(n), joints.shape[1]), joints.ravel()), weights.ravel())
    out = np.empty((t, n))
    step = max(1, _CHUNK // max(12 * n, 1))  # times per chunk: the blends of one chunk stay small
    for a in range(0, t, step):
        blend = (blend_weights @ delta[a:a + step].reshape(-1, n_joints, 12)).reshape(-1, n, 3, 4)
        moved = (blend[..., 3] + blend[..., 0] * pos[:, 0, None] + blend[..., 1] * pos[:, 1, None]
                 + blend[..., 2] * pos[:, 2, None])
        out[a:a + step] = np.sqrt(np.einsum("tni,tni->tn", moved, moved))
    return out


def _vertex_tables(vertex_set: list, influence: list) -> list:
    """For the vertex set, what :func:`.reduce_kernels.skinned_vertex_errors` takes besides its vertices and joints.

    ``(joint_reach, weight_sum, joint_start, joint_vertices)``: the largest bind distance
    (``influence``, from :func:`_influence_distances`) of the vertices weighted to each joint
    ``(J,)``, the largest sum of a vertex's absolute weights, and the vertices weighted to each
    joint (ascending, each once) as offsets into one array.
    """
    out = []
    for vertices, reach in zip(vertex_set, influence):
        joint_start, joint_vertices, joint_reach = joint_lists(vertices.joints, vertices.weights, reach,
                                                               vertices.joint_nodes.size)
        out.append((joint_reach, float(np.abs(vertices.weights).sum(axis=1).max(initial=0.0)), joint_start,
                    joint_vertices))
    return out


def _joint_reach(scene, vertex_set: list, influence: list) -> np.ndarray:
    """Per node, the farthest skinned vertex weighted to it, in its bind-local frame (0 for none)."""
    reach = np.zeros(scene.n_nodes)
    for vertices, dist_nk in zip(vertex_set, influence):
        _, joint, dist = _bind_distances(vertices.joints, vertices.weights, dist_nk)
        np.maximum.at(reach, vertices.joint_nodes[joint], dist)
    return reach


class _SkinTables:
    """A scene's skinned vertices as one set (:func:`_vertex_set`) and what the stages derive from them alone.

    Built by :func:`_skin_tables`, which keeps it for the next reduction over the same scene
    while the arrays it was built from hold the same values.

    Attributes
    ----------
    every : list of _Vertices
        Every skinned vertex (a list of one set, empty without skinned meshes).
    every_reach : list of ndarray, shape (N, K)
        Their :func:`_influence_distances`.
    joint_reach : ndarray, shape (n_nodes,)
        :func:`_joint_reach` of every vertex.
    weight_bound : float
        A skinned vertex moves at most this times the most any of its joints' points do (at least 1).
    """

    def __init__(self, scene, skinned: list):
        self.scene = weakref.ref(scene)
        self.inputs = _skin_inputs(skinned, copy=True)
        self.every = every = _vertex_set(skinned)
        self.every_reach = [_influence_distances(vertices) for vertices in every]
        self.joint_reach = _joint_reach(scene, every, self.every_reach)
        self.weight_bound = max([1.0] + [float(np.abs(v.weights).sum(axis=1).max(initial=0.0)) for v in every])
        self._measured: dict = {}

    def measured(self, per_joint: int | None) -> tuple[list, list, list, list]:
        """``(vertices, reach, copies, tables)`` stage 3 measures: :func:`_subsampled` by ``per_joint`` (None:
        every vertex), :func:`_distinct`, :func:`_vertex_tables`; built on first use."""
        got = self._measured.get(per_joint)
        if got is None:
            vertices, reach, copies = _distinct(*_subsampled(self.every, self.every_reach, per_joint))
            got = self._measured[per_joint] = (vertices, reach, copies, _vertex_tables(vertices, reach))
        return got

    def holds(self, scene, skinned: list) -> bool:
        """Whether this was built from ``scene`` (the same object) and arrays bit for bit equal to ``skinned``'s.

        Each (array, kept copy) pair is compared once: primitives share arrays (RecursiveSkeletons'
        84 skinned nodes show one primitive), and so do their copies (:func:`_skin_inputs`), bit for
        bit (the same bits give the same tables): a byte comparison, where an array_equal costs ~3 us
        a pair (RecursiveSkeletons: 171 pairs).
        """
        if self.scene() is not scene or len(self.inputs) != len(skinned):
            return False
        same: dict = {}
        for kept, now in zip(self.inputs, _skin_inputs(skinned)):
            if kept[0] != now[0]:
                return False
            for a, b in zip(kept[1:], now[1:]):
                key = (id(a), id(b))
                if key not in same:
                    b = np.asarray(b)
                    same[key] = a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
                if not same[key]:
                    return False
        return True


def _skin_inputs(skinned: list, copy: bool = False) -> list:
    """What :class:`_SkinTables` is computed from, per primitive of :func:`_skinned`: its node, skin joints,
    inverse bind matrices, positions, joints and weights (with ``copy``, copies, one per array however many
    primitives share it: an edit in place is seen)."""
    copies: dict = {}

    def take(a):
        if not copy:
            return a
        if id(a) not in copies:
            copies[id(a)] = (a, np.array(a))  # (a kept too: its id stays its own while the copy is made)
        return copies[id(a)][1]

    return [(node, take(skin.joints), take(skin.inverse_bind_matrices), take(pos), take(joints), take(weights))
            for node, skin, pos, joints, weights in skinned]


_skin_cache: dict = {}  # id(scene) -> _SkinTables (each checks it still holds before it is used)


def _skin_tables(scene, meshes, skins) -> _SkinTables:
    """:class:`_SkinTables` of the scene's skinned meshes, the one of the last reduction over it where its
    inputs are unchanged (the vertex set's tables cost more than a small clip's whole reduction)."""
    skinned = _skinned(scene, meshes, skins)
    tables = _skin_cache.get(id(scene))
    if tables is None or not tables.holds(scene, skinned):
        tables = _SkinTables(scene, skinned)
        _skin_cache.pop(id(scene), None)
        while len(_skin_cache) >= _SKIN_CACHE_SIZE:
            _skin_cache.pop(next(iter(_skin_cache)))  # the oldest
        _skin_cache[id(scene)] = tables
    return tables


_spare: list = []  # 1-D float64 buffers of arrays finished reductions no longer use (_give_back), largest first
_spare_lock = threading.Lock()  # reductions in several threads share _spare


def _borrow(shape: tuple) -> np.ndarray:
    """An uninitialized float64 array of ``shape`` in the smallest spare buffer that holds it (else a fresh one).

    For the largest arrays a reduction writes (RecursiveSkeletons baked: the reference world
    matrices 14 MB, the point errors 3.6 MB, a group's rotations 3.2 MB), which :func:`reduce`
    gives back when it is done: fresh memory costs a page fault per 4 kB (~2.4 us each here).
    """
    size = math.prod(shape)
    with _spare_lock:
        fits = [k for k, buf in enumerate(_spare) if buf.size >= size]
        buf = _spare.pop(fits[-1]) if fits else None  # the smallest that holds it
    return np.empty(shape) if buf is None else buf[:size].reshape(shape)


def _give_back(array: np.ndarray) -> None:
    """Keep the buffer of a :func:`_borrow` array, no longer used, for the next (the smallest go past ``_SPARE_BYTES``)."""
    buf = (array.base if array.base is not None else array).reshape(-1)  # the whole (contiguous) owner, flat
    with _spare_lock:
        _spare.append(buf)
        _spare.sort(key=lambda b: -b.size)
        while sum(b.nbytes for b in _spare) > _SPARE_BYTES:
            _spare.pop()


def _ancestor_pairs(scene) -> tuple[np.ndarray, np.ndarray]:
    """``(ancestor, descendant)`` index pairs, self included, sorted by ancestor."""
    anc, desc = [np.arange(scene.n_nodes)], [np.arange(scene.n_nodes)]
    up = scene.parent.copy()
    while (up >= 0).any():
        has = np.flatnonzero(up >= 0)
        anc.append(up[has])
        desc.append(has)
        up = np.where(up >= 0, scene.parent[np.maximum(up, 0)], -1)
    anc, desc = np.concatenate(anc), np.concatenate(desc)
    order = np.argsort(anc, kind="stable")
    return anc[order], desc[order]


def _sampled(clip: Clip, times: np.ndarray) -> Pose:
    """``clip.sample_many(times)`` with the TRS arrays C-contiguous ``(T, n, C)``, read through flat (row, node) indices.

    ``times`` lie within the clip's range.  The clip's tables (:meth:`Clip.sample_each`, one
    compiled pass over every channel, the same arithmetic: the same bits on the 62 bench
    reductions' grids) where it has them; otherwise its channels written over the rest pose
    repeated time-major (``sample_many``'s copies of the rest pose keep the rest pose's layout,
    the time axis innermost, which every consumer here would copy again).
    """
    if clip.tables is not None:
        return clip.sample_each(times)
    rest = clip.rest

    def rows(a):
        return np.repeat(a[None], times.size, axis=0)

    pose = Pose(rows(rest.translation), rows(rest.rotation), rows(rest.scale),
                {k: rows(v) for k, v in rest.weights.items()}, {k: rows(v) for k, v in rest.properties.items()})
    return clip.write(pose, times)


class _Reference:
    """The original clip on the check grid, and the per-node factors of the one-track error bounds.

    ``pose`` (the clip on the grid) is what the groups read their samples from when they are
    built; its arrays then become the fitted pose (:class:`_Fitted`, which stage 2 writes
    into), so every group is built before any is refined.  ``world`` stays the reference's.
    """

    def __init__(self, clip: Clip, scene, distance: float, meshes, skins, per_joint: int, fit: str = "linear",
                 between: int | None = None):
        self.scene = scene
        # grid rows per key interval (a cubic bends more in between)
        self.stride = (4 if fit == "cubic" else 2) if between is None else between + 1
        self.grid = _check_grid(clip, self.stride - 1)
        self.pose = _sampled(clip, self.grid)
        self.world = scene.world_matrices(self.pose, out=_borrow((self.grid.size, scene.n_nodes, 4, 4)))
        self.points = virtual_points(scene, distance)
        self.skin = skin = _skin_tables(scene, meshes, skins)
        # the vertices checked in stage 3 (one of each group of identical copies), their distances from
        # their joints, how many copies each stands for and their kernel tables
        self.skinned, self.skinned_reach, self.copies, self.tables = skin.measured(per_joint)
        offset = np.linalg.norm(self.points[:, 1, :3], axis=-1)
        own_reach = np.maximum(offset, skin.joint_reach)  # all vertices
        self.parent = np.asarray(scene.parent, dtype=np.intp)
        self.order = np.concatenate(scene.levels).astype(np.intp)  # parents first
        # (T, n): each node's stretch, its parent's stretch, and its parent's condition times how
        # far the node's points reach
        self.own_sigma, self.sigma, self.kappa_reach = (np.empty(self.world.shape[:2]) for _ in range(3))
        node_factors(self.world, self.parent, self.order, own_reach, self.own_sigma, self.sigma, self.kappa_reach)
        # a skinned vertex moves at most this times the most any of its joints' points do
        self.weight_bound = skin.weight_bound
        self.morph = _morph_reach(scene, meshes)
        self.fitted = _Fitted(self.pose)

    def every_vertex(self) -> "_Reference":
        """The same reference watching every skinned vertex (it shares everything else)."""
        other = copy.copy(self)
        other.skinned, other.skinned_reach, other.copies, other.tables = self.skin.measured(None)
        return other

    def errors(self, pose: Pose, conclusive: float = 0.0) -> tuple[np.ndarray, list]:
        """True world-space errors of ``pose`` (a clip on the grid): points ``(T, n, 4)``, vertices.

        The vertices' errors are listed only where they are over ``conclusive``
        (:func:`.reduce_kernels.skinned_vertex_errors`: a vertex whose cheap bound is within it
        is not blended exactly), one :class:`_VertexErrors` for the vertex set (none without one).
        """
        world = self.scene.world_matrices(pose)
        rows = np.arange(world.shape[0])
        point_err = np.empty(world.shape[:2] + self.points.shape[1:2])
        virtual_point_errors(world, self.world, rows, self.points, point_err)
        return point_err, self._vertex_errors(world, rows, conclusive, 0.0)

    def fitted_errors(self, conclusive: float, groups: list) -> tuple[np.ndarray, list]:
        """:meth:`errors` of the fitted pose (:class:`_Fitted`), measured where the groups' bounds cannot vouch for it.

        At a time where every node's chain (itself and its ancestors) has one-track bounds
        (:meth:`_Group.evaluate`, of the ``groups``) summing to at most ``_VOUCH · conclusive /
        weight_bound``, no virtual point and no skinned vertex is over ``conclusive``: changing
        the tracks one at a time from the root down, each change moves every point by at most
        its bound (the factors are the reference's, up to how the changed scales above it
        differ, which the margin ``_VOUCH`` covers), and a vertex by at most ``weight_bound``
        times its joints' largest.  There the world matrices are not composed, each point's
        error is its node's chain sum (a bound within ``conclusive``, to rounding: nothing there
        is listed or counted over it) and the vertices' ``worst`` is at least the bound of them
        all.  (On the benchmark's clips, linear and cubic, every true error at such a time was
        at most ``0.4998 · conclusive``.)

        Its world matrices and point errors are kept while it is unchanged: the every-vertex
        pass starts where the subsampled one stopped without measuring them again.
        """
        fitted = self.fitted
        threshold = _VOUCH * conclusive / self.weight_bound
        if fitted.world is None or fitted.threshold != threshold:
            own = np.zeros(self.world.shape[:2])
            for group, _ in groups:
                if group.path != "weights":  # morph weights move no point
                    add_bounds(own, group.rows, group.node, group.err)
            if fitted.point_err is None:  # kept from round to round (only the last round's is used)
                fitted.point_err = _borrow(own.shape + self.points.shape[1:2])
            measured = np.empty(own.shape[0], dtype=bool)
            # the times vouched for get their points' bounds (the others are measured next)
            largest = chain_bounds(own, self.parent, self.order, threshold, measured, fitted.point_err)
            fitted.measured = rows = np.flatnonzero(measured)
            fitted.world = self.scene.world_matrices(fitted.at(rows))
            virtual_point_errors(fitted.world, self.world, rows, self.points, fitted.point_err)
            fitted.vouched = self.weight_bound * largest
            fitted.threshold = threshold
        return fitted.point_err, self._vertex_errors(fitted.world, fitted.measured, conclusive, fitted.vouched)

    def _vertex_errors(self, world: np.ndarray, rows: np.ndarray, conclusive: float, vouched: float) -> list:
        """Skinned-vertex errors over ``conclusive`` of the world matrices ``world`` at the grid rows ``rows``.

        ``vouched`` bounds every vertex error at the other rows.
        """
        vertex_err = []
        for vertices, reach, tables, copies in zip(self.skinned, self.skinned_reach, self.tables, self.copies):
            found = skinned_vertex_errors(world, self.world, rows, vertices.pos, vertices.joints, vertices.weights,
                                          reach, vertices.joint_nodes, vertices.inverse_bind, *tables, conclusive)
            vertex_err.append(_VertexErrors(max(found[0], vouched), self.world.shape[0] * int(copies.sum()),
                                            *found[1:], copies.take(found[2])))
        return vertex_err


class _Fitted:
    """The reduced clip on the grid, and its world matrices and virtual-point errors once measured.

    The reference pose with each group's fitted curve in its rows (written by
    :meth:`_Group.evaluate`, or for a LINEAR group's greedy fit when the pose is first read:
    :meth:`defer`), in the reference pose's own arrays (not copied: the groups have read their
    samples from them before the first write).  Outside a track's own range its reduced
    version holds the same first and last keys, so those rows are the reference's; morph
    weights move no point (and are not written).
    """

    def __init__(self, pose: Pose):
        self.pose = Pose(pose.translation, pose.rotation, pose.scale)
        # of the current pose (world None: not measured since it changed): the grid rows measured,
        # their world matrices, every point error, the bound of the vertex errors elsewhere and
        # the threshold of the chain sums that chose them (:meth:`_Reference.fitted_errors`)
        self.measured = self.world = self.point_err = self.vouched = self.threshold = None
        # (group, curve at every sample) of the LINEAR groups' greedy fits, not written into the pose yet: a
        # pose whose rows are all vouched for is never read (RecursiveSkeletons baked: 101,640 samples)
        self.pending: list = []

    def at(self, rows: np.ndarray) -> Pose:
        """The pose at the grid rows ``rows`` (ascending)."""
        if rows.size:
            self.flush()
        if rows.size == self.pose.translation.shape[0]:
            return self.pose
        return Pose(*(getattr(self.pose, k).take(rows, axis=0) for k in ("translation", "rotation", "scale")))

    def rows(self, path: str) -> np.ndarray:
        """``path``'s values as ``(T * n, C)`` rows, one per (grid row, node), to be written (unmeasures the pose)."""
        self.flush()
        array = getattr(self.pose, path)  # (T, n, C), contiguous
        self.world = None
        return array.reshape(-1, array.shape[-1])

    def defer(self, group: "_Group", curve: np.ndarray) -> None:
        """Write ``group``'s fitted curve at every sample ``curve`` ``(S, C)`` into the pose when it is first read."""
        self.world = None
        self.pending.append((group, curve))

    def flush(self) -> None:
        """Write the deferred curves (:meth:`defer`) into the pose, every sample."""
        for group, curve in self.pending:
            array = getattr(self.pose, group.path)
            scatter_tracks(curve, group.first, group.lo, group.count, group.track_nodes, group.n_nodes,
                           array.reshape(-1, array.shape[-1]))
            _give_back(curve)
        self.pending.clear()


class _VertexErrors(NamedTuple):
    """The vertex set's errors on the grid, listed where they are over the round's ``conclusive``."""

    worst: float  # the largest error (where none is over conclusive, a bound of them all within it)
    size: int  # (time, vertex) pairs measured, each vertex counted with its copies (_distinct)
    time: np.ndarray  # grid row of each listed pair
    vertex: np.ndarray  # vertex of each listed pair
    error: np.ndarray  # its exact error
    copies: np.ndarray  # how many identical vertices it stands for


def _morph_reach(scene, meshes) -> dict:
    """Per node with morph targets: the largest POSITION displacement of each target ``(n_targets,)``."""
    out = {}
    if meshes is None:
        return out
    for n in np.flatnonzero(scene.mesh >= 0):
        mesh = meshes[int(scene.mesh[n])]
        if not getattr(mesh, "n_targets", 0):
            continue
        reach = np.zeros(mesh.n_targets)
        for p in mesh.primitives:
            for k, target in enumerate(p.targets[:mesh.n_targets]):
                if "POSITION" in target and target["POSITION"].size:
                    reach[k] = max(reach[k], float(np.linalg.norm(target["POSITION"], axis=-1).max()))
        out[int(n)] = reach
    return out


def _check_grid(clip: Clip, between: int = 1) -> np.ndarray:
    """Every key time of the node tracks (a 60 Hz grid where one is CUBICSPLINE), ``between`` more per interval.

    Even rows are the key times (candidates), odd ones the points between them.
    """
    # each key-time array once (channels of one glTF sampler input share theirs)
    keys = list({id(t.times): t.times for t in clip.tracks if t.path in TARGET_PATHS}.values())
    if any(t.interpolation == "CUBICSPLINE" for t in clip.tracks):
        n = int(np.ceil(clip.duration * _CUBIC_RATE)) + 1
        keys.append(np.linspace(clip.start, clip.end, max(n, 2)))
    g = np.unique(np.concatenate(keys)) if keys else np.array([clip.start])
    u = np.arange(between + 1) / (between + 1)
    return np.concatenate([(g[:-1, None] + u * (g[1:] - g[:-1])[:, None]).ravel(), g[-1:]])


# --- one batch of tracks: the Douglas-Peucker split ----------------------------------------------


def _continuous_runs(rows: np.ndarray, index: np.ndarray, first: np.ndarray) -> np.ndarray:
    """:func:`animkit.spatial.quat.continuous` of each run of ``rows[index]`` ``(S, 4)`` starting at ``first``, in one
    pass (gathered there: no copy of ``rows[index]`` first).

    Each quaternion takes the sign that puts it in the previous one's hemisphere; the first of
    each run is kept (:func:`.reduce_kernels.continuous_runs`).
    """
    starts = np.zeros(index.size, dtype=bool)
    starts[first] = True
    out = _borrow((index.size, 4))  # every row written (the group's samples: given back when the reduction ends)
    continuous_runs(np.ascontiguousarray(rows, dtype=np.float64), index, starts, out)
    return out


class _Group:
    """Tracks of one path (and component count) laid end to end on the grid, reduced together.

    Samples are the grid times inside each track's range; ``keep`` marks the kept keys, which
    hold the source values there.  A refinement pass fits the kept keys (LINEAR: nothing to
    fit; CUBICSPLINE: each segment's tangents), measures each sample's one-track error bound and
    splits every segment over budget at its worst sample (the nearest candidate key time), for
    all tracks being refined at once, until none is over.
    """

    def __init__(self, ref: _Reference, tracks: list, path: str, fit: str):
        self.tracks, self.path, self.fit = tracks, path, fit
        grid = ref.grid
        key_times = np.concatenate([t.times for t in tracks])  # track k's: key_start[k]:key_start[k + 1]
        key_start = np.cumsum([0] + [t.times.size for t in tracks])
        lo = np.searchsorted(grid, key_times[key_start[:-1]])  # each track's first and last key
        hi = np.searchsorted(grid, key_times[key_start[1:] - 1], side="right")
        counts = hi - lo
        self.first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.last = self.first + counts - 1
        size = int(counts.sum())
        self.rows, self.flat, self.track_of, self.node, self.first_of, self.last_of = (
            np.empty(size, dtype=np.intp) for _ in range(6))
        self.time, self.cand = np.empty(size), np.empty(size, dtype=bool)
        self.lo, self.track_nodes = lo, np.array([t.node for t in tracks], dtype=np.intp)  # tracks' first rows, nodes
        group_samples(grid, lo, hi, self.first, self.track_nodes,
                      np.array([t.interpolation == "CUBICSPLINE" for t in tracks]), key_times, key_start, ref.stride,
                      ref.scene.n_nodes, self.rows, self.flat, self.time, self.track_of, self.node, self.first_of,
                      self.last_of, self.cand)
        self.count, self.n_nodes = counts, ref.scene.n_nodes  # samples per track; the pose rows per grid row
        flat = self.flat  # (grid row, node) as one index into (T * n) arrays
        if path == "weights":
            self.y = np.concatenate([ref.pose.weights[t.node][a:b] for t, a, b in zip(tracks, lo, hi)])
        elif path == "rotation":  # one hemisphere along each track, so kept keys interpolate the short way
            self.y = _continuous_runs(ref.pose.rotation.reshape(-1, 4), flat, self.first)
        else:
            values = getattr(ref.pose, path)
            self.y = values.reshape(-1, values.shape[-1]).take(flat, axis=0)
        if path == "rotation":
            fac = ref.kappa_reach.take(flat)
        elif path == "translation":
            fac = ref.sigma.take(flat)
        elif path == "scale":
            fac = np.maximum(np.abs(self.y), 1e-12)
            np.divide(ref.kappa_reach.take(flat)[:, None], fac, out=fac)
        else:
            reach = np.stack([ref.morph.get(t.node, np.zeros(self.y.shape[1])) for t in tracks])[self.track_of]
            fac = ref.own_sigma.take(flat)[:, None] * reach
        self.y = np.ascontiguousarray(self.y)
        self.fac = np.ascontiguousarray(fac.reshape(size, -1))  # (S, 1) or (S, C): the kernels' factors
        self.mode = _MODES[path]
        self.prev_cand, self.next_cand = np.empty(size, dtype=np.intp), np.empty(size, dtype=np.intp)
        candidate_neighbours(self.cand, self.prev_cand, self.next_cand)
        self.keep = np.zeros(size, dtype=bool)
        self.keep[self.first] = self.keep[self.last] = True
        self.kept = np.flatnonzero(self.keep)  # kept in step with keep (refine() and split() change it)
        if fit == "cubic":
            self.out_tangent = np.zeros(self.y.shape)  # td·b of the segment starting at a kept sample
            self.in_tangent = np.zeros(self.y.shape)  # td·a of the segment ending at a kept sample
        self.tau = np.zeros(len(tracks))
        self.err = np.zeros(size)
        if fit == "cubic":  # the fitted curve at every sample (refine() fits all, evaluate() updates)
            self.approx = np.empty(self.y.shape)
        self.fitted = ref.fitted  # ... and in the reference's rows (LINEAR: only there)
        # what evaluate() passes for what a kernel does not read (and what a path no pose holds)
        self._none, self._no_index = np.empty((0, self.y.shape[1])), np.empty(0, dtype=np.intp)
        self.splittable = np.ones(size, dtype=bool)

    def share(self, err: np.ndarray, splittable: np.ndarray) -> None:
        """Keep the bounds and room in ``err`` and ``splittable`` (views of a caller's larger arrays) from now on."""
        err[:], splittable[:] = self.err, self.splittable
        self.err, self.splittable = err, splittable

    def evaluate(self, sel: np.ndarray | None = None):
        """Fit the segments of samples ``sel`` (all of each segment; None: every sample) and bound each sample's error.

        One compiled pass (:func:`.reduce_kernels.fit_and_bound`): each sample's segment, the
        fitted curve (LINEAR: computed there; CUBICSPLINE: :meth:`_hermite` first), written into
        the fitted pose, its one-track bound (``self.err``) and whether a key can still be added
        there.  A CUBICSPLINE fit returns ``(start, end, err)``: each sample's segment (kept
        sample indices) and error bound (what its refinement splits by); LINEAR returns None.
        (Every sample of a LINEAR fit, after its greedy scan: :meth:`refine`.)
        """
        kept = self.kept
        rows = self._rows()
        whole = sel is None and rows.shape[0] > 0  # every sample: the pose's rows written row by row
        sel = np.arange(self.keep.size) if sel is None else sel
        if self.fit == "linear":
            fit_and_bound(self.y, self.fac, self.time, self.keep, kept, sel, self.first_of, self.last_of,
                          self.prev_cand, self.next_cand, self.mode, True, self._no_index, self._no_index, self._none,
                          self.err, self.splittable, self.flat, rows)
            return None
        start, end = np.empty(sel.size, dtype=np.intp), np.empty(sel.size, dtype=np.intp)
        segments(kept, sel, self.last_of, start, end)
        u = (self.time[sel] - self.time[start]) / (self.time[end] - self.time[start])
        self.approx[sel] = self._hermite(sel, start, end, u, kept)
        fit_and_bound(self.y, self.fac, self.time, self.keep, kept, sel, self.first_of, self.last_of, self.prev_cand,
                      self.next_cand, self.mode, False, start, end, self.approx, self.err, self.splittable, self.flat,
                      self._none if whole else rows)
        if whole:
            scatter_tracks(self.approx, self.first, self.lo, self.count, self.track_nodes, self.n_nodes, rows)
        return start, end, self.err[sel]

    def _rows(self) -> np.ndarray:
        """The fitted pose's rows of this path (:meth:`_Fitted.rows`; none for morph weights, which move no point)."""
        return self.fitted.rows(self.path) if self.path != "weights" else self._none

    def _room(self, at: np.ndarray):
        """:func:`.reduce_kernels.room`: the candidates nearest each sample ``at`` and whether each can be kept."""
        lo, hi = np.empty(at.size, dtype=np.intp), np.empty(at.size, dtype=np.intp)
        lo_ok, hi_ok = np.empty(at.size, dtype=bool), np.empty(at.size, dtype=bool)
        room(self.keep, self.kept, at, self.first_of, self.last_of, self.prev_cand, self.next_cand, lo, hi, lo_ok,
             hi_ok)
        return lo, hi, lo_ok, hi_ok

    def split(self, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keep the candidate nearest each sample ``at`` that is not kept yet; return them and which ``at`` got one.

        At most one ``at`` per segment.  The kept keys on either side of a new one get their
        room (``splittable``) anew; the samples between them need :meth:`evaluate`.
        """
        lo, hi, lo_ok, hi_ok = self._room(at)
        ok = lo_ok | hi_ok
        pick = np.where(lo_ok & (~hi_ok | (at - lo <= hi - at)), lo, hi)[ok]
        self.keep[pick] = True
        self.kept = np.flatnonzero(self.keep)
        ends = np.concatenate(self._neighbours(pick))
        _, _, lo_ok, hi_ok = self._room(ends)
        self.splittable[ends] = lo_ok | hi_ok
        return pick, ok

    def _neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The kept keys before and after each kept key ``keys`` (none of them a track's end), ``(K,)`` each."""
        pos = np.searchsorted(self.kept, keys)
        return self.kept[pos - 1], self.kept[pos + 1]

    def around(self, keys: np.ndarray) -> np.ndarray:
        """Every sample of the segments on either side of each new kept key ``keys`` (what :meth:`split` changes)."""
        a, b = self._neighbours(keys)
        stop = b + (b == self.last[self.track_of[b]])  # a track's last sample belongs to the segment before it
        n = stop - a
        return np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n) + np.repeat(a, n)

    def refine(self, tau: np.ndarray) -> None:
        """Reduce every track until each segment is within its budget ``tau[track]`` ``(K,)``.

        LINEAR: a compiled greedy forward scan (:func:`.reduce_kernels.greedy_linear_keys`), which
        also fits what it keeps (the bounds, and the curve, which the fitted pose takes when it is
        first read: :meth:`_Fitted.defer`); CUBICSPLINE: Douglas-Peucker splits, refitting the
        tangents after each pass.
        """
        self.tau[:] = tau
        if self.fit == "linear":
            keys = np.flatnonzero(self.cand | self.keep)  # candidates and each track's ends
            approx = _borrow(self.y.shape)  # every row written
            first, last = np.searchsorted(keys, self.first), np.searchsorted(keys, self.last)
            # Tracks are scanned independently (each writes only its own samples): many samples
            # go to the numba threads, whole tracks each, in runs of about equal samples.
            runs = run_count(self.keep.size, _PARALLEL_SAMPLES)
            cut = np.concatenate([[0], np.searchsorted(self.first, np.arange(1, runs) * self.keep.size // runs),
                                  [len(self.tracks)]])
            in_parallel(lambda r: greedy_linear_keys(self.y, self.fac, self.time, keys, first[cut[r]:cut[r + 1]],
                                                     last[cut[r]:cut[r + 1]], self.tau[cut[r]:cut[r + 1]], self.mode,
                                                     self.keep, approx, self.err), runs)
            self.kept = np.flatnonzero(self.keep)
            splittable_samples(self.keep, self.kept, self.first_of, self.last_of, self.prev_cand, self.next_cand,
                               self.splittable)
            if self.path != "weights":  # (morph weights move no point)
                self.fitted.defer(self, approx)
            else:
                _give_back(approx)
            return
        sel = None  # every sample, then the segments split in the last pass (the others are done)
        while True:
            start, end, err = self.evaluate(sel)
            sel = np.arange(self.keep.size) if sel is None else sel
            over = err > self.tau[self.track_of[sel]]
            if not over.any():
                break
            # per failing segment, its worst sample (first on ties)
            seg_of = np.searchsorted(self.kept, start)
            worst = np.full(seg_of.max() + 1, -1.0)
            np.maximum.at(worst, seg_of, np.where(over, err, -1.0))
            hit = np.flatnonzero(over & (err >= worst[seg_of]))
            hit = hit[np.unique(seg_of[hit], return_index=True)[1]]
            a, b = start[hit], end[hit]
            at = np.where(np.isinf(err[hit]), (a + b) // 2, sel[hit])
            pick, ok = self.split(at)
            if pick.size == 0:
                break  # what is over budget lies between candidate times: nothing left to split
            sel = sel[np.isin(start, a[ok])]

    def _hermite(self, sel, start, end, u, kept):
        """Least-squares out/in tangents of each segment (Appendix C's Hermite basis), then the curve."""
        seg, n = np.searchsorted(kept, start), kept.size
        ya, yb = self.y[start], self.y[end]
        u2, u3 = u * u, u * u * u
        h00, h01 = 2 * u3 - 3 * u2 + 1, 3 * u2 - 2 * u3
        h10, h11 = u3 - 2 * u2 + u, u3 - u2
        resid = self.y[sel] - h00[:, None] * ya - h01[:, None] * yb
        s11 = np.bincount(seg, h10 * h10, n) + _RIDGE
        s12 = np.bincount(seg, h10 * h11, n)
        s22 = np.bincount(seg, h11 * h11, n) + _RIDGE
        chord = self.y[kept[np.minimum(np.arange(n) + 1, n - 1)]] - self.y[kept]  # pulls a lone segment straight
        r1 = np.stack([np.bincount(seg, h10 * resid[:, j], n) for j in range(resid.shape[1])], axis=1) + _RIDGE * chord
        r2 = np.stack([np.bincount(seg, h11 * resid[:, j], n) for j in range(resid.shape[1])], axis=1) + _RIDGE * chord
        det = (s11 * s22 - s12 * s12)[:, None]
        out_t, in_t = (s22[:, None] * r1 - s12[:, None] * r2) / det, (s11[:, None] * r2 - s12[:, None] * r1) / det
        present = np.unique(seg)  # only the segments fitted here: the others keep their tangents
        real = present[~np.isin(kept[present], self.last)]
        self.out_tangent[kept[real]] = out_t[real]
        self.in_tangent[kept[real + 1]] = in_t[real]
        p = h00[:, None] * ya + h10[:, None] * out_t[seg] + h01[:, None] * yb + h11[:, None] * in_t[seg]
        if self.path == "rotation":
            p = p / np.linalg.norm(p, axis=-1, keepdims=True)
        return p

    def reduced(self) -> list:
        """The reduced tracks, in group order (their arrays views of one gather over the kept samples)."""
        kept = self.kept
        bounds = np.searchsorted(kept, np.append(self.first, self.keep.size)).tolist()
        times, values = self.time.take(kept), self.y.take(kept, axis=0)
        if self.fit == "cubic":
            cubic = np.zeros((kept.size, 3, self.y.shape[1]))
            cubic[:, 1] = values
            td = np.diff(times)[:, None]
            ends = np.array(bounds[1:-1], dtype=np.intp) - 1  # a track's last key, before the next track's first
            td[ends] = 1.0  # (no interval: the tangents across it are cleared below)
            cubic[:-1, 2] = self.out_tangent.take(kept[:-1], axis=0) / td
            cubic[1:, 0] = self.in_tangent.take(kept[1:], axis=0) / td
            cubic[ends, 2] = cubic[ends + 1, 0] = 0.0  # a track's last key has no out-tangent, its first no in-tangent
            values, interpolation = cubic, "CUBICSPLINE"
        else:
            interpolation = "LINEAR"
        # a plain Track built directly (dataclasses.replace costs ~5 us a track: 840 tracks, 4 ms)
        return [Track(t.node, t.path, times[a:b], values[a:b], interpolation, t.pointer) if type(t) is Track
                else replace(t, times=times[a:b], values=values[a:b], interpolation=interpolation)
                for t, a, b in zip(self.tracks, bounds[:-1], bounds[1:])]


# --- the clip ------------------------------------------------------------------------------------


def _exact_step(track):
    """A STEP track without the keys that repeat the previous value (plays the same)."""
    v = track.values
    if v.shape[0] <= 2:
        return track
    same = np.all(v[1:] == v[:-1], axis=tuple(range(1, v.ndim)))
    keep = np.concatenate([[True], ~same[:-1], [True]])
    return replace(track, times=track.times[keep], values=v[keep])


def reduce(clip: Clip, scene, tolerance: float, *, distance: float | None = None, fit: str = "linear",
           meshes=None, skins=None, safety: float = 0.9, tail: float = 0.5, per_joint: int = 8,
           max_rounds: int = 60, progress=None) -> Clip:
    """The clip with the fewest keys this method finds that keep the world-space error within ``tolerance``.

    Parameters
    ----------
    clip : Clip
    scene : Scene
    tolerance : float
        Largest allowed distance (world units) between where the original and the reduced clip
        put any virtual point or skinned vertex, at any time.
    distance : float, optional
        Offset of the virtual points from their node (world units at rest); default 1.7% of
        :func:`skeleton_height`.
    fit : str
        ``"linear"`` (LINEAR keys, slerp for rotations) or ``"cubic"`` (CUBICSPLINE keys with
        least-squares tangents).
    meshes, skins : list, optional
        ``asset.meshes`` and ``asset.skins``: skinned vertices and morph targets join the error.
    safety : float
        The grid's maximum must stay within ``safety · tolerance`` (the grid has two samples
        per key interval; between them the error can be a little larger).
    tail : float
        And its 99th percentile within ``tail · safety · tolerance``.
    per_joint : int
        Skinned vertices per joint that stage 3 checks (the farthest from the joint; the bounds
        of stage 2 cover all of them).
    max_rounds : int
        Rounds of stage 3 at most.
    progress : callable, optional
        ``progress(done, total)`` after each round of stage 3.

    Returns
    -------
    Clip
        Same name, rest pose and track order; node tracks LINEAR or CUBICSPLINE (STEP ones
        STEP), starting and ending where they did.  A cubic fit that would not have fewer
        keys than ``clip`` gives ``clip`` itself.

    Raises
    ------
    AnimationError
        For a bad ``fit``, a tolerance that is not a positive number.
    """
    if fit not in FITS:
        raise AnimationError(f"fit must be one of {FITS}, got {fit!r}")
    tolerance = float(tolerance)
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise AnimationError(f"tolerance must be a positive number, got {tolerance!r}")
    if distance is None:
        distance = 0.017 * skeleton_height(scene, clip, meshes=meshes, skins=skins)
    tracks = list(clip.tracks)
    members: dict[tuple, list] = {}  # the free tracks (reduced) by path and component count, in clip order
    for k, t in enumerate(tracks):
        if t.interpolation == "STEP":
            tracks[k] = _exact_step(t)
        elif t.path in TARGET_PATHS and t.node >= 0 and t.times.size > 2:
            members.setdefault((t.path, t.values.shape[-1]), []).append(k)
    if not members:
        return Clip(clip.name, tracks, clip.rest)
    ref = _Reference(clip, scene, distance, meshes, skins, per_joint, fit)
    # every group built (its samples read from ref.pose) before any writes its fit there
    groups = [(_Group(ref, [tracks[k] for k in ks], key[0], fit), np.array(ks)) for key, ks in members.items()]
    for group, ks in groups:  # stage 2: every track within the tolerance on its own
        group.refine(np.full(ks.size, tolerance))
    limit = safety * tolerance
    settle = dict(limit=limit, tail=tail, max_rounds=max_rounds, progress=progress)
    blame = _Blame(scene, ref, groups)
    worst, errors = _settle(ref, blame, **settle)
    # Stage 3 watched the vertices farthest from each joint; now every vertex, and for a cubic,
    # which can bend between the grid's points, on a grid four times finer.
    final = _Reference(clip, scene, distance, meshes, skins, None, fit, between=7) if fit == "cubic" else ref.every_vertex()
    if fit == "cubic":
        blame = _Blame(scene, final, [])
        result = _assemble(clip, tracks, groups)
        errors = final.errors(_sampled(result, final.grid), limit)
        worst = max([errors[0].max()] + [v.worst for v in errors[1]])
    else:
        blame = blame.watching(final)
        worst, errors = _settle(final, blame, **settle)
        result = _assemble(clip, tracks, groups)
    if worst > limit:  # the last resort: the chains still over the limit keep their source tracks
        anc, desc = _ancestor_pairs(scene)
        chain = set(anc[np.isin(desc, blame.violations(*errors, limit)[1])].tolist())
        for k in np.concatenate([ks for _, ks in groups]):
            if tracks[k].node in chain:
                tracks[k] = clip.tracks[k]
        result = Clip(clip.name, tracks, clip.rest)
    # the largest arrays of this reduction, for the next (final shares ref's where it is not a reference of its own)
    done = [ref.world, final.world, ref.fitted.point_err, final.fitted.point_err] + [
        group.y for group, _ in groups if group.path == "rotation"] + [curve for _, curve in ref.fitted.pending]
    for k, array in enumerate(done):
        if array is not None and all(array is not other for other in done[:k]):
            _give_back(array)
    if fit == "cubic" and _key_count(result) >= _key_count(clip):
        # Nothing gained: the source is exact and no larger (a CUBICSPLINE source's own keys
        # can be fewer than a new fit's, whose key times come from the grid).
        return clip
    return result


def _key_count(clip: Clip) -> int:
    return sum(t.times.size for t in clip.tracks)


def _assemble(clip, tracks, groups) -> Clip:
    """The clip with each group's reduced tracks in their places (``tracks``, the clip's list, updated)."""
    for group, ks in groups:
        for k, t in zip(ks, group.reduced()):
            tracks[k] = t
    return Clip(clip.name, tracks, clip.rest)


def _settle(ref, blame, *, limit, tail, max_rounds, progress):
    """Stage 3: add keys where the true error is over the limit until it is not (or nothing can).

    Returns ``(worst error, (point errors, vertex errors))`` of the last round.
    """
    for round_ in range(max_rounds):
        point_err, vertex_err = ref.fitted_errors(tail * limit, blame.groups)
        worst = max([point_err.max()] + [v.worst for v in vertex_err])
        if progress is not None:
            progress(round_ + 1, max_rounds)
        if worst <= limit and _p99_within(point_err, vertex_err, tail * limit):
            break
        if not blame.split(point_err, vertex_err, limit if worst > limit else tail * limit):
            break  # nothing left to split (the error lies between candidate key times)
    return worst, (point_err, vertex_err)


def _p99_within(point_err: np.ndarray, vertex_err: list, limit: float) -> bool:
    """Whether the 99th percentile (``np.quantile``'s linear one) of all errors is surely within ``limit``.

    Counts instead of sorting: with ``m`` of the ``n`` errors over ``limit``, the two sorted
    values the percentile interpolates lie within it when ``m <= n - 2 - floor(0.99 (n - 1))``.
    ``limit`` is at least the vertex errors' ``conclusive`` (the ones within it are not listed).
    """
    n = point_err.size + sum(v.size for v in vertex_err)
    over = np.count_nonzero(point_err > limit) + sum(int(v.copies[v.error > limit].sum()) for v in vertex_err)
    return n == 1 and over == 0 or over <= n - 2 - int(np.floor(0.99 * (n - 1)))


class _Blame:
    """Stage 3's step: at every (time, node) over the limit, a key for the track most to blame.

    The culprit is the track, on the chain from the node up to its root, whose one-track
    error bound at that time is largest; a skinned vertex over the limit blames the chains of
    the joints it is weighted to.  One new key per track segment and round (the worst one).
    """

    def __init__(self, scene, ref: _Reference, groups: list):
        self.ref, self.groups = ref, groups
        self._slot = None  # the violations' scratch (:meth:`violations`)
        self.parent = np.asarray(scene.parent, dtype=np.intp)
        # per node, the free tracks that move it (column = path), -1 for none
        slots = {"translation": 0, "rotation": 1, "scale": 2, "weights": 3}
        self.node_tracks = np.full((scene.n_nodes, 4), -1, dtype=np.intp)
        # free track -> (group, track in group), the groups' tracks numbered end to end
        sizes = [len(group.tracks) for group, _ in groups]
        self.group_of = np.repeat(np.arange(len(groups), dtype=np.int64), sizes)
        self.local_of = np.arange(self.group_of.size, dtype=np.int64) - np.repeat(
            np.cumsum([0] + sizes, dtype=np.int64)[:-1], sizes)
        if groups:
            self.node_tracks[np.concatenate([group.track_nodes for group, _ in groups]),
                             np.repeat([slots[group.path] for group, _ in groups], sizes)] = np.arange(
                                 self.group_of.size)
        # each free track's samples in the groups' samples laid end to end: offset, first grid row, count
        base = np.cumsum([0] + [group.rows.size for group, _ in groups])
        first = [(b + group.first, group.rows[group.first], group.last - group.first + 1)
                 for b, (group, _) in zip(base, groups)]
        self.track_start, self.track_row, self.track_count = (
            np.concatenate([f[i] for f in first] or [np.zeros(0)]).astype(np.intp) for i in range(3))
        # every group's one-track bounds and room laid end to end, the groups keeping them there
        self.err, self.splittable = np.empty(base[-1]), np.empty(base[-1], dtype=bool)
        for (group, _), a, b in zip(groups, base[:-1], base[1:]):
            group.share(self.err[a:b], self.splittable[a:b])

    def watching(self, ref: _Reference) -> "_Blame":
        """This blame over ``ref``, a reference on the same grid (:meth:`_Reference.every_vertex`): its
        tables, scratch and the groups' bounds shared, as a new one over the same groups would build them."""
        other = copy.copy(self)
        other.ref = ref
        return other

    def violations(self, point_err: np.ndarray, vertex_err: list, limit: float):
        """``(time rows, nodes, errors)`` over ``limit``: virtual points, and skinned vertices' joints.

        Each (time, node) pair once, with its largest error, in the order of the first of its
        worst violations (points by time and node, then each listed vertex's joints): what
        :meth:`split` would pick from every violation listed.  ``limit`` is at least the vertex
        errors' ``conclusive`` (the ones within it are not listed).
        """
        size = point_err.shape[0] * point_err.shape[1]
        if self._slot is None:  # scratch kept from round to round: one entry per (time, node)
            self._slot = np.full(size, -1, dtype=np.intp)
            self._pos, self._t, self._n = (np.empty(size, dtype=np.intp) for _ in range(3))
            self._e = np.empty(size)
        slot, pos, out_t, out_n, out_e = self._slot, self._pos, self._t, self._n, self._e
        m, p = point_violations(point_err, limit, slot, pos, out_t, out_n, out_e)
        for verr, vertices in zip(vertex_err, self.ref.skinned):
            m, p = vertex_violations(verr.time, verr.vertex, verr.error, limit, vertices.joints, vertices.weights,
                                     vertices.joint_nodes, point_err.shape[1], slot, pos, out_t, out_n, out_e, m, p)
        slot[out_t[:m] * point_err.shape[1] + out_n[:m]] = -1  # cleared for the next round
        order = np.argsort(pos[:m])
        return out_t[order], out_n[order], out_e[order]

    def split(self, point_err: np.ndarray, vertex_err: list, limit: float) -> bool:
        """Add a key, for each violation of ``limit``, to the track most to blame; False if none could be."""
        t_idx, nodes, err = self.violations(point_err, vertex_err, limit)
        if t_idx.size == 0:
            return False
        culprit = np.empty(t_idx.size, dtype=np.intp)
        blame_culprits(t_idx.astype(np.intp), nodes.astype(np.intp), self.parent, self.node_tracks, self.err,
                       self.splittable, self.track_start, self.track_row, self.track_count, culprit)
        viol = np.flatnonzero(culprit >= 0)
        if viol.size == 0:
            return False
        culprit = culprit[viol]
        added = False
        for g, (group, _) in enumerate(self.groups):
            mine = np.flatnonzero(self.group_of[culprit] == g)
            if mine.size == 0:
                continue
            local = self.local_of[culprit[mine]]
            rows = t_idx[viol[mine]]
            at = group.first[local] + rows - group.rows[group.first[local]]
            inside = (at >= group.first[local]) & (at <= group.last[local])
            at, sev = at[inside], err[viol[mine]][inside]
            if at.size == 0:
                continue
            best = np.full(group.keep.size, -1, dtype=np.intp)  # the worst violation of each segment
            worst_per_segment(group.kept, at, sev, group.last_of, best)
            pick, _ = group.split(at[best[best >= 0]])
            if pick.size:
                added = True
                group.evaluate(group.around(pick))
        return added


def measure(original: Clip, reduced: Clip, scene, *, distance: float, meshes=None, skins=None,
            oversample: int = 8) -> dict:
    """World-space error of ``reduced`` against ``original`` on a dense grid of their own sampling.

    Both clips are sampled with ``Clip.sample_many`` at ``oversample`` times per interval of
    the union of their key times; their world matrices, virtual points (:func:`virtual_points`)
    and skinned vertices (every vertex) are compared.

    Returns
    -------
    dict
        ``points_max``, ``points_p99``, ``vertices_max``, ``vertices_p99`` (world units; the
        vertex entries are 0.0 without skinned meshes) and ``samples`` (times).
    """
    keys = np.unique(np.concatenate([t.times for c in (original, reduced) for t in c.tracks
                                     if t.path in TARGET_PATHS] or [np.array([original.start])]))
    if keys.size > 1:
        u = np.arange(oversample) / oversample
        times = np.concatenate([(keys[:-1, None] + u * np.diff(keys)[:, None]).ravel(), keys[-1:]])
    else:
        times = keys
    pts = virtual_points(scene, distance)
    skinned = _skinned(scene, meshes, skins)
    out = {"samples": int(times.size)}
    worlds = []
    for clip in (original, reduced):
        worlds.append(scene.world_matrices(clip.sample_many(times)))
    p = [w @ np.swapaxes(pts, -1, -2)[None] for w in worlds]
    e = np.linalg.norm((p[0] - p[1])[..., :3, :], axis=-2)
    out["points_max"], out["points_p99"] = float(e.max()), float(np.quantile(e, 0.99))
    if skinned:
        ev = np.concatenate([_vertex_error(_joint_affine(worlds[1], skin) - _joint_affine(worlds[0], skin), pos,
                                           joints, weights).ravel() for _, skin, pos, joints, weights in skinned])
        out["vertices_max"], out["vertices_p99"] = float(ev.max()), float(np.quantile(ev, 0.99))
    else:
        out["vertices_max"] = out["vertices_p99"] = 0.0
    return out

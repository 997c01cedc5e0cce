"""The scene graph: parent-index arrays and world matrices composed in topological order.

Nodes are indexed by glTF node index.  ``parent[i]`` is the parent of node ``i`` (-1 for a
root).  World matrices are ``W[i] = W[parent[i]] @ L[i]`` (column vectors, ``p_world = W @
p_local``), composed by one compiled pass over the nodes sorted by depth
(:mod:`animkit.scene.hierarchy`): no recursion, so a 100,000-deep chain is fine, and no
per-level call overhead, so one pose of a small rig costs microseconds.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..anim.pose import Pose
from ..errors import AnimationError
from ..spatial import mat4

__all__ = ["Scene", "node_depths"]


def node_depths(parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth of every node of a parent-index forest, by pointer jumping (no recursion).

    Parameters
    ----------
    parent : ndarray, shape (n,), int
        Parent index per node, -1 for roots.

    Returns
    -------
    depth : ndarray, shape (n,), int64
        Number of ancestors (0 for roots).
    on_cycle : ndarray, shape (n,), bool
        Nodes whose ancestor chain never reaches a root (on or below a cycle); their depth is
        meaningless.
    """
    parent = np.asarray(parent, dtype=np.int64)
    n = parent.shape[0]
    depth = (parent >= 0).astype(np.int64)
    jump = parent.copy()
    # Each round doubles the span of every node's jump, so ceil(log2 n) + 1 rounds reach the
    # roots of any forest; whatever is still jumping after that is caught in a cycle.
    for _ in range(max(n, 2).bit_length() + 1):
        active = jump >= 0
        if not active.any():
            break
        targets = jump[active]
        depth[active] += depth[targets]
        jump[active] = jump[targets]
    return depth, jump >= 0


class Scene:
    """Every node of a glTF document, as flat arrays indexed by node index.

    Parameters
    ----------
    parent : array_like, shape (n,), int
        -1 for roots.  Must be a forest (the loader checks for cycles and two-parent nodes).
    names : list of str
    mesh, camera, skin : array_like, shape (n,), int
        Index of the node's mesh / camera / skin, -1 for none.
    translation : array_like, shape (n, 3)
    rotation : array_like, shape (n, 4)
        Unit quaternions (x, y, z, w).
    scale : array_like, shape (n, 3)
    matrix : array_like, shape (n, 4, 4)
        Local matrix ``M[row, col]`` of nodes with a glTF ``matrix`` (identity elsewhere).
    has_matrix : array_like, shape (n,), bool
        Nodes whose local transform is ``matrix`` (their TRS is its decomposition, for
        information only).
    weights : dict[int, ndarray]
        Default morph weights ``(n_targets,)`` of every node whose mesh has morph targets.
    depth : array_like, shape (n,), int, optional
        ``node_depths(parent)[0]`` when the caller already has it for this (acyclic) parent
        array; computed, and the array checked for cycles, when omitted.
    light : array_like, shape (n,), int, optional
        Index of the node's KHR_lights_punctual light into ``asset.lights``, -1 for none (the
        default: no lights).

    Attributes
    ----------
    n_nodes : int
    levels : list of ndarray of int64
        Node indices grouped by depth: ``levels[0]`` are the roots, ``levels[d]`` the nodes with
        ``d`` ancestors (a topological order).
    """

    def __init__(self, parent, names, mesh, camera, skin, translation, rotation, scale, matrix,
                 has_matrix, weights, *, depth=None, light=None):
        self.parent = _frozen(np.array(parent, dtype=np.int64))
        self.n_nodes = int(self.parent.shape[0])
        self.names = list(names)
        self.mesh = _frozen(np.array(mesh, dtype=np.int64))
        self.camera = _frozen(np.array(camera, dtype=np.int64))
        self.skin = _frozen(np.array(skin, dtype=np.int64))
        self.light = _frozen(np.full(self.n_nodes, -1, dtype=np.int64) if light is None
                             else np.array(light, dtype=np.int64).reshape(self.n_nodes))
        self.translation = _frozen(np.array(translation, dtype=np.float64).reshape(self.n_nodes, 3))
        self.rotation = _frozen(np.array(rotation, dtype=np.float64).reshape(self.n_nodes, 4))
        self.scale = _frozen(np.array(scale, dtype=np.float64).reshape(self.n_nodes, 3))
        self.matrix = _frozen(np.array(matrix, dtype=np.float64).reshape(self.n_nodes, 4, 4))
        self.has_matrix = _frozen(np.array(has_matrix, dtype=bool))
        self.weights = {int(k): _frozen(np.array(v, dtype=np.float64)) for k, v in weights.items()}
        if depth is None:
            depth, on_cycle = node_depths(self.parent)
            if on_cycle.any():
                raise ValueError(f"parent array has a cycle through node {int(np.flatnonzero(on_cycle)[0])}")
        else:  # the caller's node_depths(parent) of this acyclic parent array (the loader has it)
            depth = np.array(depth, dtype=np.int64)
        order = np.argsort(depth, kind="stable")
        ends = np.cumsum(np.bincount(depth)).tolist() if self.n_nodes else []
        self.depth = _frozen(depth)
        order.flags.writeable = False
        self.levels = [order[a:b] for a, b in zip([0] + ends[:-1], ends)]
        self._order = order
        self._matrix_nodes = np.flatnonzero(self.has_matrix)
        self._rest_local = None
        self._rest_world = None

    @property
    def roots(self) -> np.ndarray:
        """Indices of the nodes without a parent, ascending."""
        return np.flatnonzero(self.parent < 0)

    def children(self, node: int) -> np.ndarray:
        """Indices of the children of ``node``, ascending."""
        return np.flatnonzero(self.parent == node)

    def rest_pose(self) -> Pose:
        """The rest pose (the nodes' own TRS and default morph weights) as a fresh, writable Pose."""
        return Pose(self.translation.copy(), self.rotation.copy(), self.scale.copy(),
                    {k: v.copy() for k, v in self.weights.items()})

    def local_matrices(self, pose: Pose | None = None) -> np.ndarray:
        """Local matrices ``L = T(t) R(q) S(s)`` of every node (its ``matrix`` where it has one).

        Parameters
        ----------
        pose : Pose, optional
            Single (batch shape ``()``) or batched (``(T,)``); None means the rest pose.

        Returns
        -------
        ndarray, shape (*pose.batch_shape, n_nodes, 4, 4)
            Read-only (cached) for the rest pose, a fresh array otherwise.
        """
        if pose is None:
            if self._rest_local is None:
                self._rest_local = _frozen(self._compose_local(self.translation, self.rotation, self.scale))
            return self._rest_local
        self._check_pose(pose)
        return self._compose_local(pose.translation, pose.rotation, pose.scale)

    def _compose_local(self, t, q, s) -> np.ndarray:
        local = mat4.trs(t, q, s)
        if self._matrix_nodes.size:
            local[..., self._matrix_nodes, :, :] = self.matrix[self._matrix_nodes]
        return local

    def _check_pose(self, pose: Pose) -> None:
        if pose.n_nodes != self.n_nodes:
            raise AnimationError(f"pose has {pose.n_nodes} nodes, the scene has {self.n_nodes}")

    def world_matrices(self, pose: Pose | None = None, *, out: np.ndarray | None = None) -> np.ndarray:
        """World matrices of every node: ``W[i] = W[parent[i]] @ L[i]``, roots ``W = L``.

        One compiled pass over the nodes in topological order per pose.

        Parameters
        ----------
        pose : Pose, optional
            Single or batched; None means the rest pose.
        out : ndarray, shape (*pose.batch_shape, n_nodes, 4, 4), optional
            Writable, C-contiguous float64 array to write the matrices into and return (a
            caller that composes the same shape again reuses its memory instead of a fresh
            array's page faults).

        Returns
        -------
        ndarray, shape (*pose.batch_shape, n_nodes, 4, 4)
            ``p_world = W[i] @ p_local`` for a point of node ``i``.  Read-only (cached) for the
            rest pose; ``out`` where given.

        Raises
        ------
        AnimationError
            For a pose of another node count, or an ``out`` of the wrong shape or kind.
        """
        if out is not None:
            shape = (pose.batch_shape if pose is not None else ()) + (self.n_nodes, 4, 4)
            if (not isinstance(out, np.ndarray) or out.shape != shape or out.dtype != np.float64
                    or not out.flags.c_contiguous or not out.flags.writeable):
                raise AnimationError(f"out must be a writable C-contiguous float64 array of shape {shape}")
        if pose is None and self._rest_world is not None:
            if out is None:
                return self._rest_world
            out[...] = self._rest_world
            return out
        if pose is None:  # fresh copies: the kernel is compiled for writable arrays only
            rest = self.rest_pose()
            t, q, s, batch = rest.translation, rest.rotation, rest.scale, ()
        else:
            self._check_pose(pose)
            t, q, s, batch = pose.translation, pose.rotation, pose.scale, pose.batch_shape
        n, b = self.n_nodes, math.prod(batch)
        world = np.empty(batch + (n, 4, 4)) if out is None else out
        _hierarchy().world_kernel(_rows(t, b, n, 3), _rows(q, b, n, 4), _rows(s, b, n, 3), self.parent,
                                  self._order, self.has_matrix, self.matrix, world.reshape(b, n, 4, 4))
        if pose is None:
            if out is not None:
                return out
            self._rest_world = _frozen(world)
        return world

    def view_matrix(self, camera_node: int, pose: Pose | None = None) -> np.ndarray:
        """View matrix of a camera node: the rigid inverse of its world matrix, scale removed.

        glTF camera nodes should be rigid; any scale in the hierarchy is divided out (and the
        rotation orthonormalized) so the result is a pure rotation + translation.
        ``ModelView = view @ world``.

        Parameters
        ----------
        camera_node : int
            Node index (any node works; it need not carry a camera).
        pose : Pose, optional

        Returns
        -------
        ndarray, shape (*pose.batch_shape, 4, 4)
            ``p_eye = V @ p_world``; the camera looks down -Z of eye space.
        """
        world = self.world_matrices(pose)[..., camera_node, :, :]
        t, q, _ = mat4.decompose(world)
        return mat4.rigid_inverse(mat4.trs(t, q, np.ones(t.shape)))

    def descendants(self, roots) -> np.ndarray:
        """Sorted indices of ``roots`` and every node below them (e.g. the nodes of one glTF scene)."""
        mark = np.zeros(self.n_nodes, dtype=bool)
        mark[np.asarray(roots, dtype=np.int64)] = True
        for lvl in self.levels[1:]:
            mark[lvl] |= mark[self.parent[lvl]]
        return np.flatnonzero(mark)


@functools.cache
def _hierarchy():
    """:mod:`animkit.scene.hierarchy`, imported on first use: numba only once matrices are wanted
    (cached: an import statement per call would cost more than a small rig's kernel)."""
    from . import hierarchy

    return hierarchy


def _rows(a, b: int, n: int, width: int) -> np.ndarray:
    """``a`` (..., n, width) as a C-contiguous float64 (b, n, width) array (a view when it is one)."""
    return np.ascontiguousarray(a, dtype=np.float64).reshape(b, n, width)


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr

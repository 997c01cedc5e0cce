"""Compiled kernels of :mod:`animkit.anim.reduce`: the dense world-space error checks.

Stage 3 of the reducer measures, every round, how far the reduced clip moves every virtual
point and every skinned vertex from where the original puts it.  A virtual point ``p`` of
node ``n`` moves by ``|(W_reduced - W_original)[n] p|``.  A skinned vertex: linear blend
skinning is linear in the joint matrices, so its displacement is the blend of the joints'
matrix differences
``ΔM_j = (W_reduced - W_original)[joint_j] @ inverseBind_j`` applied to the bind-pose vertex:
``|Σ_k w_k ΔM_{j_k} [p, 1]|``.  Done per vertex over its own influences (usually four) it costs
``4 · 12`` multiply-adds per vertex and time, with nothing allocated but the result; the NumPy
formulation (:func:`animkit.anim.reduce._vertex_error`, used by the independent ``measure``)
blends through a dense ``(N, J)`` weight matrix instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["virtual_point_errors", "skinned_vertex_errors"]


@njit(cache=True)
def _joint_deltas(world, ref_world, t, joint_nodes, inverse_bind, delta):
    """Stage 1: ``delta[j] = (world - ref_world)[t, joint_nodes[j]] @ inverse_bind[j]``, rows 0-2."""
    for j in range(joint_nodes.size):
        n = joint_nodes[j]
        for r in range(3):
            for c in range(4):
                acc = 0.0
                for m in range(4):
                    acc += (world[t, n, r, m] - ref_world[t, n, r, m]) * inverse_bind[j, m, c]
                delta[j, r, c] = acc


@njit(cache=True)
def _blend_distance(delta, px, py, pz, joints_v, weights_v):
    """Stage 2: the length of ``Σ_k w_k ΔM_{j_k} [p, 1]`` for one vertex."""
    x = y = z = 0.0
    for k in range(joints_v.size):
        w = weights_v[k]
        if w == 0.0:
            continue
        j = joints_v[k]
        x += w * (delta[j, 0, 0] * px + delta[j, 0, 1] * py + delta[j, 0, 2] * pz + delta[j, 0, 3])
        y += w * (delta[j, 1, 0] * px + delta[j, 1, 1] * py + delta[j, 1, 2] * pz + delta[j, 1, 3])
        z += w * (delta[j, 2, 0] * px + delta[j, 2, 1] * py + delta[j, 2, 2] * pz + delta[j, 2, 3])
    return np.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def skinned_vertex_errors(world, ref_world, joint_nodes, inverse_bind, pos, joints, weights, out):
    """Distance between the skinned vertices of two batches of world matrices, per time and vertex.

    Parameters
    ----------
    world, ref_world : ndarray, shape (T, n_nodes, 4, 4)
        World matrices of the reduced and the original clip at the same ``T`` times.
    joint_nodes : ndarray of intp, shape (J,)
        The skin's joints (node indices).
    inverse_bind : ndarray, shape (J, 4, 4)
    pos : ndarray, shape (N, 3)
        Bind-pose positions.
    joints : ndarray of intp, shape (N, K)
        Each vertex's joints (indices into ``joint_nodes``).
    weights : ndarray, shape (N, K)
    out : ndarray, shape (T, N)
        Receives the distances.
    """
    delta = np.empty((joint_nodes.size, 3, 4))
    for t in range(world.shape[0]):
        _joint_deltas(world, ref_world, t, joint_nodes, inverse_bind, delta)
        for v in range(pos.shape[0]):
            out[t, v] = _blend_distance(delta, pos[v, 0], pos[v, 1], pos[v, 2], joints[v], weights[v])


@njit(cache=True)
def virtual_point_errors(world, ref_world, points, out):
    """Distance between the virtual points placed by two batches of world matrices.

    Parameters
    ----------
    world, ref_world : ndarray, shape (T, n_nodes, 4, 4)
    points : ndarray, shape (n_nodes, P, 4)
        Homogeneous points of every node in its local frame.
    out : ndarray, shape (T, n_nodes, P)
        Receives ``|(world - ref_world)[t, n, :3] @ points[n, p]|``.
    """
    for t in range(world.shape[0]):
        for n in range(world.shape[1]):
            for p in range(points.shape[1]):
                sq = 0.0
                for r in range(3):
                    d = 0.0
                    for c in range(4):
                        d += (world[t, n, r, c] - ref_world[t, n, r, c]) * points[n, p, c]
                    sq += d * d
                out[t, n, p] = np.sqrt(sq)

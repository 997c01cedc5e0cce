"""Compiled hierarchy kernels: local TRS matrices, world matrices and joint matrices.

One pass per pose over the nodes in topological order (parents before children), each node's
world matrix composed from its parent's finished one: ``W[i] = W[parent[i]] @ L[i]`` with
``L = T(t) R(q) S(s)`` (:func:`animkit.spatial.mat4.trs`, the rotation matrix of
:func:`animkit.spatial.quat.to_matrix`), or the node's own glTF ``matrix``.  The arithmetic is
the same as NumPy's on the same matrices; there is no per-level or per-node call overhead, so a
single pose of a 20-node rig costs a microsecond rather than a NumPy call per depth level.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["world_kernel", "joint_kernel"]


@njit(cache=True)
def _local(t, q, s, out):
    """``out = T(t) R(q) S(s)`` (4, 4): the rotation matrix's columns scaled by ``s``."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    x2, y2, z2 = 2.0 * x, 2.0 * y, 2.0 * z
    xx, yy, zz = x * x2, y * y2, z * z2
    xy, xz, yz = x * y2, x * z2, y * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    out[0, 0] = (1.0 - (yy + zz)) * s[0]
    out[0, 1] = (xy - wz) * s[1]
    out[0, 2] = (xz + wy) * s[2]
    out[1, 0] = (xy + wz) * s[0]
    out[1, 1] = (1.0 - (xx + zz)) * s[1]
    out[1, 2] = (yz - wx) * s[2]
    out[2, 0] = (xz - wy) * s[0]
    out[2, 1] = (yz + wx) * s[1]
    out[2, 2] = (1.0 - (xx + yy)) * s[2]
    out[0, 3] = t[0]
    out[1, 3] = t[1]
    out[2, 3] = t[2]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _mul(a, b, out):
    """``out = a @ b`` for (4, 4) matrices (``out`` distinct from both)."""
    for r in range(4):
        a0, a1, a2, a3 = a[r, 0], a[r, 1], a[r, 2], a[r, 3]
        for c in range(4):
            out[r, c] = a0 * b[0, c] + a1 * b[1, c] + a2 * b[2, c] + a3 * b[3, c]


@njit(cache=True)
def _copy(a, out):
    """``out[:] = a`` for (4, 4) matrices."""
    for r in range(4):
        for c in range(4):
            out[r, c] = a[r, c]


@njit(cache=True)
def world_kernel(translation, rotation, scale, parent, order, has_matrix, matrix, out):
    """World matrices of a batch of poses.

    Parameters
    ----------
    translation, rotation, scale : ndarray, shapes (B, n, 3), (B, n, 4), (B, n, 3)
        Local TRS of every node of each pose (rotation unit quaternions x, y, z, w).
    parent : ndarray of int64, shape (n,)
        -1 for roots.
    order : ndarray of int64, shape (n,)
        The nodes in topological order (parents first).
    has_matrix : ndarray of bool, shape (n,)
    matrix : ndarray, shape (n, 4, 4)
        Local matrices of the nodes with a glTF ``matrix`` (their TRS is ignored).
    out : ndarray, shape (B, n, 4, 4)
        Written with the world matrices.
    """
    local = np.empty((4, 4))
    for b in range(translation.shape[0]):
        world = out[b]
        for k in range(order.shape[0]):
            i = order[k]
            p = parent[i]
            if has_matrix[i]:
                if p < 0:
                    _copy(matrix[i], world[i])
                else:
                    _mul(world[p], matrix[i], world[i])
            elif p < 0:
                _local(translation[b, i], rotation[b, i], scale[b, i], world[i])
            else:
                _local(translation[b, i], rotation[b, i], scale[b, i], local)
                _mul(world[p], local, world[i])


@njit(cache=True)
def joint_kernel(world, joints, inverse_bind, out):
    """Joint matrices ``world[joints[j]] @ inverse_bind[j]`` of a batch of poses.

    Parameters
    ----------
    world : ndarray, shape (B, n, 4, 4)
    joints : ndarray of int64, shape (J,)
    inverse_bind : ndarray, shape (J, 4, 4)
    out : ndarray, shape (B, J, 4, 4)
    """
    for b in range(world.shape[0]):
        for j in range(joints.shape[0]):
            _mul(world[b, joints[j]], inverse_bind[j], out[b, j])

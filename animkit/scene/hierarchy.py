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

from .._jit import helper, kernel

__all__ = ["world_kernel", "joint_kernel"]


@helper
def _trs_rows(tx, ty, tz, x, y, z, w, sx, sy, sz):
    """Top three rows of ``T(t) R(q) S(s)``: the rotation matrix's columns scaled by ``s``, then ``t``."""
    x2, y2, z2 = 2.0 * x, 2.0 * y, 2.0 * z
    xx, yy, zz = x * x2, y * y2, z * z2
    xy, xz, yz = x * y2, x * z2, y * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    return ((1.0 - (yy + zz)) * sx, (xy - wz) * sy, (xz + wy) * sz, tx,
            (xy + wz) * sx, (1.0 - (xx + zz)) * sy, (yz - wx) * sz, ty,
            (xz - wy) * sx, (yz + wx) * sy, (1.0 - (xx + yy)) * sz, tz)


@kernel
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

    Notes
    -----
    The stages are written out in the loop, not as helpers taking arrays: each array passed to
    a compiled helper costs two atomic reference-count updates, most of the time per node.
    """
    local = np.empty((4, 4))
    for b in range(translation.shape[0]):
        for k in range(order.shape[0]):
            i = order[k]
            # Stage 1: the local matrix.
            if has_matrix[i]:
                for r in range(4):
                    for c in range(4):
                        local[r, c] = matrix[i, r, c]
            else:
                m = _trs_rows(translation[b, i, 0], translation[b, i, 1], translation[b, i, 2],
                              rotation[b, i, 0], rotation[b, i, 1], rotation[b, i, 2], rotation[b, i, 3],
                              scale[b, i, 0], scale[b, i, 1], scale[b, i, 2])
                for r in range(3):
                    for c in range(4):
                        local[r, c] = m[4 * r + c]
                local[3, 0] = 0.0
                local[3, 1] = 0.0
                local[3, 2] = 0.0
                local[3, 3] = 1.0
            # Stage 2: compose with the parent's finished world matrix (roots: world = local).
            p = parent[i]
            if p < 0:
                for r in range(4):
                    for c in range(4):
                        out[b, i, r, c] = local[r, c]
            else:
                for r in range(4):
                    a0, a1, a2, a3 = out[b, p, r, 0], out[b, p, r, 1], out[b, p, r, 2], out[b, p, r, 3]
                    for c in range(4):
                        out[b, i, r, c] = a0 * local[0, c] + a1 * local[1, c] + a2 * local[2, c] + a3 * local[3, c]


@kernel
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
            node = joints[j]
            for r in range(4):
                a0, a1, a2, a3 = world[b, node, r, 0], world[b, node, r, 1], world[b, node, r, 2], world[b, node, r, 3]
                for c in range(4):
                    out[b, j, r, c] = (a0 * inverse_bind[j, 0, c] + a1 * inverse_bind[j, 1, c]
                                       + a2 * inverse_bind[j, 2, c] + a3 * inverse_bind[j, 3, c])

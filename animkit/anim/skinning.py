"""Skinning: joint matrices and linear blend skinning of positions and normals."""

from __future__ import annotations

import math

import numpy as np

from ..errors import AnimationError

__all__ = ["joint_matrices", "skin_vertices"]


def joint_matrices(scene_world: np.ndarray, skin, mesh_node: int | None = None) -> np.ndarray:
    """Joint matrices ``inverse(world[mesh_node]) · world[joint] · inverseBind`` for every joint.

    Parameters
    ----------
    scene_world : ndarray, shape (..., n_nodes, 4, 4)
        World matrices of all nodes (column vectors, ``p' = M @ p``), e.g. from
        ``Scene.world_matrices(pose)``; leading axes batch over poses.
    skin : object
        Has ``joints`` (J,) int node indices and ``inverse_bind_matrices`` (J, 4, 4).
    mesh_node : int or None
        Node that instantiates the skinned mesh.  Its world transform is factored out so that
        the result maps bind-space vertices into the mesh node's space (the renderer then
        applies the node's world matrix as for any mesh).  ``None`` returns world-space joint
        matrices (glTF ignores the mesh node's transform for skinned meshes).

    Returns
    -------
    ndarray, shape (..., J, 4, 4)
        Composed by one compiled pass (:func:`animkit.scene.hierarchy.joint_kernel`) for one
        pose or many.
    """
    from ..scene.hierarchy import joint_kernel  # compiled: numba only once matrices are wanted

    world = np.ascontiguousarray(scene_world, dtype=np.float64)
    joints = np.asarray(skin.joints, dtype=np.int64)
    lead, n = world.shape[:-3], world.shape[-3]
    if joints.size and (joints.min() < 0 or joints.max() >= n):
        raise AnimationError(f"skin joints must index the {n} nodes, got {joints.min()}..{joints.max()}")
    inverse_bind = np.ascontiguousarray(skin.inverse_bind_matrices, dtype=np.float64)
    if inverse_bind.shape != joints.shape + (4, 4):
        raise AnimationError(f"expected {joints.shape[0]} inverse bind matrices, got shape {inverse_bind.shape}")
    b = math.prod(lead)
    mats = np.empty(lead + (joints.shape[0], 4, 4))
    joint_kernel(world.reshape(b, n, 4, 4), joints, inverse_bind, mats.reshape(b, joints.shape[0], 4, 4))
    if mesh_node is None:
        return mats
    return np.linalg.inv(world[..., mesh_node, :, :])[..., None, :, :] @ mats


def skin_vertices(
    positions: np.ndarray,
    normals: np.ndarray | None,
    joints: np.ndarray,
    weights: np.ndarray,
    joint_mats: np.ndarray,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Linear blend skinning of all vertices at once.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
    normals : ndarray, shape (N, 3), or None
    joints : ndarray of int, shape (N, K)
        Indices into the skin's joint list (``JOINTS_0``, ``JOINTS_1``, ... side by side).
    weights : ndarray, shape (N, K)
        Matching weights (``WEIGHTS_n``); used as given (glTF requires them to sum to 1).
    joint_mats : ndarray, shape (..., J, 4, 4)
        From :func:`joint_matrices`; leading axes batch over poses.

    Returns
    -------
    positions : ndarray, shape (..., N, 3)
        ``M_v @ [p, 1]`` with the blended matrix ``M_v = Σ_k w_vk · joint_mats[j_vk]``.
    normals : ndarray, shape (..., N, 3), or None
        The normals transformed by the inverse-transpose of each blended 3x3 (correct for the
        non-rigid blends between joints and for scaled joints), then renormalized.  The
        inverse-transpose is taken as ``sign(det) · cofactor`` so that near-singular blends stay
        finite and mirrored joints still flip normals correctly.
    """
    mats = np.asarray(joint_mats, dtype=np.float64)
    blend = np.einsum("nk,...nkij->...nij", np.asarray(weights, dtype=np.float64), mats[..., joints, :, :])
    lin = blend[..., :3, :3]
    pos = np.einsum("...nij,nj->...ni", lin, np.asarray(positions, dtype=np.float64)) + blend[..., :3, 3]
    if normals is None:
        return pos, None
    c0, c1, c2 = lin[..., :, 0], lin[..., :, 1], lin[..., :, 2]
    # Columns of the cofactor matrix; cof(A) = det(A) · A^-T.
    cof = np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=-1)
    det = np.einsum("...i,...i->...", c0, cof[..., :, 0])
    nrm = np.einsum("...nij,nj->...ni", cof, np.asarray(normals, dtype=np.float64))
    nrm = nrm * np.where(det < 0, -1.0, 1.0)[..., None]
    length = np.linalg.norm(nrm, axis=-1, keepdims=True)
    return pos, nrm / np.where(length > 0, length, 1.0)

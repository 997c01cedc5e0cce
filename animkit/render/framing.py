"""Automatic camera: frame a scene's bounding box over a whole clip from a three-quarter view."""

from __future__ import annotations

import numpy as np

from ..anim.morph import morph
from ..anim.skinning import joint_matrices, skin_vertices
from ..errors import RenderError
from ..spatial import mat4, projection

__all__ = ["scene_bounds", "auto_camera", "AZIMUTH", "ELEVATION", "YFOV"]

#: Three-quarter view: the camera sits this far around +Y from the +Z axis, and this far up.
AZIMUTH = np.radians(35.0)
ELEVATION = np.radians(22.0)
#: Vertical field of view of the automatic camera.
YFOV = np.radians(40.0)


def _box_corners(lo, hi):
    """(..., 8, 3) corners of the axis-aligned boxes [lo, hi] (shapes (..., 1, 3) or (3,))."""
    sel = (np.arange(8)[:, None] >> np.arange(3)) & 1
    return np.where(sel == 1, hi, lo)


def _morph_weights(pose, node, mesh, n_times):
    """(T, n_targets) morph weights of a node over the sampled times (the mesh's default
    weights where the clip does not animate them), or None without targets."""
    n_targets = len(mesh.weights)
    if n_targets == 0:
        return None
    w = None if pose is None else pose.weights.get(node)
    w = np.broadcast_to(mesh.weights if w is None else np.asarray(w), (n_times, n_targets))
    return w


def _morphed(prim, weights, step):
    """(T, N, 3) positions of every step-th vertex morphed by each time's weights ((1, N, 3)
    without morphing): the actual shapes over the clip, not every target's reach at once."""
    positions = prim.positions[::step]
    deltas = [t.get("POSITION") for t in prim.targets]
    if weights is None or not any(d is not None for d in deltas) or not np.any(weights):
        return positions[None]
    stacked = np.stack([np.zeros_like(prim.positions) if d is None else d for d in deltas])[:, ::step]
    return morph(positions, stacked, weights[:, : len(deltas)])


def scene_bounds(asset, clip=None, samples=24, nodes=None):
    """Axis-aligned world-space bounds of everything drawn, over the whole clip.

    Parameters
    ----------
    asset : Asset
    clip : Clip, optional
        Sampled at ``samples`` evenly spaced times (both ends); None uses the rest pose.
    samples : int
    nodes : array_like of int, optional
        Nodes to consider (default: the asset's default scene).

    Returns
    -------
    lo, hi : ndarray, shape (3,)
        World bounds; ``(-1, -1, -1)`` and ``(1, 1, 1)`` for a scene without geometry.
    """
    scene = asset.scene
    if clip is not None and clip.tracks:
        pose = clip.sample_many(np.linspace(clip.start, clip.end, samples))
        world = scene.world_matrices(pose)  # (T, n, 4, 4)
    else:
        pose = None
        world = scene.world_matrices()[None]
    nodes = asset.scene_nodes() if nodes is None else np.asarray(nodes)
    points = []
    for node in nodes[scene.mesh[nodes] >= 0]:
        mesh = asset.meshes[scene.mesh[node]]
        skin = asset.skins[scene.skin[node]] if scene.skin[node] >= 0 else None
        weights = _morph_weights(pose, int(node), mesh, len(world))
        for prim in mesh.primitives:
            if len(prim.positions) == 0:
                continue
            skinned = skin is not None and prim.joints is not None and prim.weights is not None
            # Big skinned meshes: a subsample of the vertices bounds them well.
            step = max(1, len(prim.positions) // 512) if skinned else 1
            p = _morphed(prim, weights, step)  # (T or 1, N, 3)
            if skinned:
                mats = joint_matrices(world, skin)
                if len(p) == 1:
                    p, _ = skin_vertices(p[0], None, prim.joints[::step], prim.weights[::step], mats)
                else:
                    p = np.stack([skin_vertices(p[k], None, prim.joints[::step], prim.weights[::step], mats[k])[0]
                                  for k in range(len(p))])
                points.append(p.reshape(-1, 3))
            else:
                # The box of the (morphed) vertices at each time, moved by the node at that time.
                lo, hi = p.min(axis=1), p.max(axis=1)
                corners = _box_corners(lo[:, None, :], hi[:, None, :])  # (T or 1, 8, 3)
                pts = np.einsum("tij,tkj->tki", world[:, node, :3, :3], corners) + world[:, node, None, :3, 3]
                points.append(pts.reshape(-1, 3))
    if not points:
        return -np.ones(3), np.ones(3)
    allp = np.concatenate(points)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    if len(allp) == 0:
        return -np.ones(3), np.ones(3)
    return allp.min(axis=0), allp.max(axis=0)


def auto_camera(lo, hi, aspect, depth="gl"):
    """View and projection matrices that frame the box [lo, hi] from a three-quarter view.

    The camera looks at the box centre from azimuth :data:`AZIMUTH` (about +Y, from +Z) and
    elevation :data:`ELEVATION`, far enough that the bounding sphere fits both fields of view.

    Parameters
    ----------
    lo, hi : array_like, shape (3,)
    aspect : float
        Image width / height.
    depth : {"gl", "dx", "reversed"}

    Returns
    -------
    view : ndarray, shape (4, 4)
        ``p_eye = view @ p_world``.
    proj : ndarray, shape (4, 4)
        ``clip = proj @ p_eye`` (perspective, finite far plane).

    Raises
    ------
    RenderError
        Bounds that are not finite, or a scene so small for its distance from the origin that
        float64 cannot hold the camera's offset from it.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    half = min(YFOV / 2, np.arctan(np.tan(YFOV / 2) * aspect))
    dist = radius / np.sin(half) * 1.02
    direction = np.array([np.cos(ELEVATION) * np.sin(AZIMUTH), np.sin(ELEVATION),
                          np.cos(ELEVATION) * np.cos(AZIMUTH)])
    eye = centre + dist * direction
    if not (np.all(np.isfinite(eye)) and np.isfinite(radius)):
        raise RenderError(f"cannot frame the scene automatically: its bounds {lo} .. {hi} are not finite")
    if np.linalg.norm(eye - centre) < 0.5 * dist:
        # float64 cannot place a camera this close to a scene this far from the origin.
        raise RenderError(f"cannot frame the scene automatically: it lies {np.abs(centre).max():.3g} from the "
                          f"origin but is only {radius:.3g} across (float64 loses the camera's offset)")
    view = mat4.look_at(eye, centre, [0.0, 1.0, 0.0])
    near = max(dist - radius * 1.5, dist * 1e-3)
    proj = projection.perspective(YFOV, aspect, near, dist + radius * 1.5, depth=depth)
    return view, proj

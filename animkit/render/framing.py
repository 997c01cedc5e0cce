"""Automatic camera: frame a scene's bounding box over a whole clip from a three-quarter view."""

from __future__ import annotations

import numpy as np

from ..anim.skinning import joint_matrices, skin_vertices
from ..spatial import mat4, projection

__all__ = ["scene_bounds", "auto_camera", "AZIMUTH", "ELEVATION", "YFOV"]

#: Three-quarter view: the camera sits this far around +Y from the +Z axis, and this far up.
AZIMUTH = np.radians(35.0)
ELEVATION = np.radians(22.0)
#: Vertical field of view of the automatic camera.
YFOV = np.radians(40.0)


def _box_corners(lo, hi):
    """(8, 3) corners of the axis-aligned box [lo, hi]."""
    sel = (np.arange(8)[:, None] >> np.arange(3)) & 1
    return np.where(sel == 1, hi, lo)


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
        world = scene.world_matrices()[None]
    nodes = asset.scene_nodes() if nodes is None else np.asarray(nodes)
    points = []
    for node in nodes[scene.mesh[nodes] >= 0]:
        mesh = asset.meshes[scene.mesh[node]]
        skin = asset.skins[scene.skin[node]] if scene.skin[node] >= 0 else None
        for prim in mesh.primitives:
            if len(prim.positions) == 0:
                continue
            if skin is not None and prim.joints is not None and prim.weights is not None:
                # Skinned vertices move with their joints; a subsample of them bounds the mesh well.
                step = max(1, len(prim.positions) // 512)
                mats = joint_matrices(world, skin)
                p, _ = skin_vertices(prim.positions[::step], None, prim.joints[::step],
                                     prim.weights[::step], mats)
                points.append(p.reshape(-1, 3))
            else:
                lo, hi = prim.positions.min(axis=0), prim.positions.max(axis=0)
                if prim.targets:
                    # Morphing can move vertices by at most the sum of |Δ| over targets at weight 1.
                    reach = sum(np.abs(t["POSITION"]).max(axis=0) for t in prim.targets if "POSITION" in t)
                    lo, hi = lo - reach, hi + reach
                pts = mat4.transform_points(world[:, node], _box_corners(lo, hi))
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
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    half = min(YFOV / 2, np.arctan(np.tan(YFOV / 2) * aspect))
    dist = radius / np.sin(half) * 1.02
    direction = np.array([np.cos(ELEVATION) * np.sin(AZIMUTH), np.sin(ELEVATION),
                          np.cos(ELEVATION) * np.cos(AZIMUTH)])
    view = mat4.look_at(centre + dist * direction, centre, [0.0, 1.0, 0.0])
    near = max(dist - radius * 1.5, dist * 1e-3)
    proj = projection.perspective(YFOV, aspect, near, dist + radius * 1.5, depth=depth)
    return view, proj

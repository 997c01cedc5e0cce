"""World-space effect of the rotation method: how far nodes and skinned vertices move apart.

A local rotation difference of a few degrees near the root of a hierarchy moves everything
below it by the angle times the lever arm, so the same channel metrics can matter a lot or not
at all.  :func:`propagation` samples the clip with every method on one time grid, composes the
world matrices (``asset.scene.world_matrices`` on the batched pose) and measures, against the
reference method (slerp):

- each node's origin ``world[:3, 3]``: the largest distance over time (scene units);
- each mesh's vertices in world space (skinned meshes through linear blend skinning of the
  bind-pose positions, rigid ones through their node's world matrix; morph targets are left
  out because the rotation method does not change them): the largest distance over vertices
  and time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..anim.rotation import check_method
from ..anim.skinning import joint_matrices, skin_vertices
from ..conventions import ROTATION_METHODS

__all__ = ["Propagation", "propagation"]

# Vertex positions cost O(times x vertices) per method (skinning x influences); fewer times keep it quick while
# still catching the worst frames of clips whose keys are a few tenths of a second apart.
_MAX_VERTEX_TIMES = 64


@dataclass
class Propagation:
    """Displacements between rotation methods in world space.

    Attributes
    ----------
    clip : str
    reference : str
        The method everything is compared with (``"slerp"``).
    methods : tuple of str
    times : ndarray, shape (T,)
        Seconds, evenly spaced over the clip.
    nodes : ndarray of int, shape (n,)
        glTF node indices (the default scene's nodes).
    node_names : list of str
    scene_size : float
        Diagonal of the box around every node origin over the clip (scene units), for scale.
    max_origin_displacement : dict[str, ndarray], each shape (n,)
        Per method: ``max_t |o_method(t) - o_reference(t)|`` per node (scene units).
    origin_displacement_over_time : dict[str, ndarray], each shape (T,)
        Per method: the largest node displacement at each time.
    vertices : dict[str, dict[int, float]]
        Per method: mesh node index -> largest vertex displacement (scene units).
    skinned_nodes : list of int
        The mesh nodes of ``vertices`` that are skinned.
    """

    clip: str
    reference: str
    methods: tuple
    times: np.ndarray
    nodes: np.ndarray
    node_names: list
    scene_size: float
    max_origin_displacement: dict = field(default_factory=dict)
    origin_displacement_over_time: dict = field(default_factory=dict)
    vertices: dict = field(default_factory=dict)
    skinned_nodes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready dict (plain lists and floats)."""
        return {
            "clip": self.clip,
            "reference": self.reference,
            "methods": list(self.methods),
            "times": self.times.tolist(),
            "nodes": self.nodes.tolist(),
            "node_names": list(self.node_names),
            "scene_size": self.scene_size,
            "max_origin_displacement": {m: v.tolist() for m, v in self.max_origin_displacement.items()},
            "origin_displacement_over_time": {m: v.tolist() for m, v in self.origin_displacement_over_time.items()},
            "vertices": {m: {str(k): v for k, v in d.items()} for m, d in self.vertices.items()},
            "skinned_nodes": list(self.skinned_nodes),
        }


def _mesh_positions(asset, world: np.ndarray) -> dict:
    """Mesh node -> world-space vertex positions ``(T, N, 3)`` of all its primitives."""
    scene = asset.scene
    out = {}
    for node in asset.scene_nodes():
        if scene.mesh[node] < 0:
            continue
        prims = [p for p in asset.meshes[scene.mesh[node]].primitives if len(p.positions)]
        skinned = scene.skin[node] >= 0
        if skinned:
            mats = joint_matrices(world, asset.skins[scene.skin[node]])
        parts = []
        for p in prims:
            if skinned and p.joints is not None and p.weights is not None:
                parts.append(skin_vertices(p.positions, None, p.joints, p.weights, mats)[0])
            else:
                m = world[:, node]
                parts.append(np.einsum("tij,nj->tni", m[:, :3, :3], p.positions) + m[:, None, :3, 3])
        if parts:
            out[int(node)] = np.concatenate(parts, axis=-2)
    return out


def propagation(asset, clip, methods=ROTATION_METHODS, n_times: int = 200, reference: str = "slerp") -> Propagation:
    """Max world-space displacement of node origins and mesh vertices between methods.

    Parameters
    ----------
    asset : Asset
        The asset ``clip`` belongs to.
    clip : Clip
    methods : sequence of str
        Rotation methods to compare with ``reference``.
    n_times : int
        Number of evenly spaced sample times over ``[clip.start, clip.end]`` (>= 2).
    reference : str
        Method the others are measured against.

    Returns
    -------
    Propagation
        Distances in scene units (glTF: metres).
    """
    methods = tuple(methods)
    for method in (reference,) + methods:
        check_method(method)
    n_times = max(2, int(n_times))
    times = np.linspace(clip.start, clip.end, n_times)
    nodes = asset.scene_nodes()
    vert_idx = np.unique(np.linspace(0, n_times - 1, min(n_times, _MAX_VERTEX_TIMES)).round().astype(int))

    def sample(method):
        world = asset.scene.world_matrices(clip.sample_many(times, method))
        return world[:, nodes][..., :3, 3], _mesh_positions(asset, world[vert_idx])

    ref_origins, ref_verts = sample(reference)
    flat = ref_origins.reshape(-1, 3)
    size = float(np.linalg.norm(flat.max(axis=0) - flat.min(axis=0))) if flat.size else 0.0
    result = Propagation(clip.name, reference, methods, times, nodes,
                         [asset.scene.names[n] or "" for n in nodes], size,
                         skinned_nodes=[n for n in ref_verts if asset.scene.skin[n] >= 0])
    for method in methods:
        origins, verts = sample(method)
        dist = np.linalg.norm(origins - ref_origins, axis=-1)
        result.max_origin_displacement[method] = dist.max(axis=0) if dist.size else np.zeros(0)
        result.origin_displacement_over_time[method] = dist.max(axis=1) if dist.size else np.zeros(n_times)
        result.vertices[method] = {node: float(np.linalg.norm(pos - ref_verts[node], axis=-1).max())
                                   for node, pos in verts.items()}
    return result

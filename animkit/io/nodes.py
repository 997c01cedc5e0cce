"""glTF nodes, scenes, cameras and skins, validated into the scene-graph types.

Node ``matrix`` arrays are column-major in glTF; they are transposed here, once, into
``M[row, col]`` (see :mod:`animkit.conventions`).  The node hierarchy must be a forest:
a node listed as a child twice (two parents) is ``NODE_PARENT_OVERRIDE``, a cycle (including a
node that is its own child) is ``NODE_LOOP``.
"""

from __future__ import annotations

import numpy as np

from ..errors import GltfError
from ..scene.camera import Camera
from ..scene.graph import Scene, node_depths
from ..scene.skin import Skin
from ..spatial import mat4
from .accessors import Accessors
from .schema import (MISSING, child, get_enum, get_index, get_index_list, get_indices, get_list, get_number,
                     get_number_list, get_numbers, get_obj, get_str)

__all__ = ["read_nodes", "read_scenes", "read_cameras", "read_skins", "UNIT_TOLERANCE"]

#: Largest |‖q‖ - 1| accepted silently for a rotation; beyond it, renormalize and warn.
UNIT_TOLERANCE = 1e-5
_TRS_KEYS = ("translation", "rotation", "scale")
_ZERO3 = [0.0, 0.0, 0.0]
_ONE3 = [1.0, 1.0, 1.0]
_IDENTITY_Q = [0.0, 0.0, 0.0, 1.0]
_DIAG = np.arange(4)


def read_nodes(doc: dict, meshes: list, n_cameras: int, n_skins: int, warn, light=None) -> Scene:
    """Build the :class:`Scene` over every node of ``doc``.

    Parameters
    ----------
    doc : dict
    meshes : list of Mesh
        For index checks and default morph weights.
    n_cameras, n_skins : int
        Lengths of the camera and skin arrays (for index checks).
    warn : callable
        ``warn(message, code, pointer)`` for repaired input (non-unit rotations).
    light : ndarray, shape (n_nodes,), int, optional
        Light index per node (:func:`animkit.io.lights.node_lights`), -1 for none.
    """
    nodes = get_list(doc, "nodes", "")
    n = len(nodes)
    n_meshes = len(meshes)
    matrix = np.zeros((n, 4, 4))
    matrix[:, _DIAG, _DIAG] = 1.0  # identity everywhere (np.tile is slower for small n)
    has_matrix = np.zeros(n, dtype=bool)
    # Per-node values as Python lists, converted once: per-node numpy calls would dominate
    mesh, camera, skin = [-1] * n, [-1] * n, [-1] * n
    t_list, r_list, s_list = [], [], []
    names = []
    weights = {}
    edge_parent, edge_child, edge_slot = [], [], []
    for i, node in enumerate(nodes):
        ptr = f"/nodes/{i}"
        if not isinstance(node, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        name = node.get("name", "")
        names.append(name if type(name) is str else get_str(node, "name", ptr, ""))
        if "children" in node:
            kids = get_index_list(node, "children", ptr, n, "nodes")
            edge_child.extend(kids)
            edge_parent.extend([i] * len(kids))
            edge_slot.extend(range(len(kids)))
        if "matrix" in node:
            if any(key in node for key in _TRS_KEYS):
                raise GltfError("NODE_MATRIX_TRS", child(ptr, "matrix"),
                                "a node has either matrix or translation/rotation/scale, not both")
            m = get_numbers(node, "matrix", ptr, 16).reshape(4, 4).T  # column-major in glTF
            if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
                raise GltfError("NODE_MATRIX_NON_TRS", child(ptr, "matrix"),
                                f"expected an affine matrix (last row 0 0 0 1), found {m[3].tolist()}")
            matrix[i] = m
            has_matrix[i] = True
        t_list.append(get_number_list(node, "translation", ptr, 3) if "translation" in node else _ZERO3)
        r_list.append(get_number_list(node, "rotation", ptr, 4, minimum=-1.0, maximum=1.0)
                      if "rotation" in node else _IDENTITY_Q)
        s_list.append(get_number_list(node, "scale", ptr, 3) if "scale" in node else _ONE3)
        m = -1
        if "mesh" in node:
            m = mesh[i] = get_index(node, "mesh", ptr, n_meshes, "meshes")
        if "camera" in node:
            camera[i] = get_index(node, "camera", ptr, n_cameras, "cameras")
        if "skin" in node:
            skin[i] = get_index(node, "skin", ptr, n_skins, "skins")
            if m < 0:
                raise GltfError("NODE_SKIN_NO_MESH", child(ptr, "skin"), "a node with a skin must have a mesh")
        n_targets = meshes[m].n_targets if m >= 0 else 0
        if "weights" in node:
            w = get_list(node, "weights", ptr)
            if len(w) != n_targets or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in w):
                raise GltfError("NODE_WEIGHTS_INVALID", child(ptr, "weights"),
                                f"expected {n_targets} numbers (the mesh's morph target count), found {w!r:.80}")
            weights[i] = np.array(w, dtype=np.float64)
        elif n_targets:
            weights[i] = meshes[m].weights.copy()
    mesh = np.array(mesh, dtype=np.int64)
    camera = np.array(camera, dtype=np.int64)
    skin = np.array(skin, dtype=np.int64)
    translation = np.array(t_list, dtype=np.float64).reshape(n, 3)
    rotation = np.array(r_list, dtype=np.float64).reshape(n, 4)
    scale = np.array(s_list, dtype=np.float64).reshape(n, 3)

    norms = np.sqrt(np.add.reduce(rotation * rotation, axis=1))  # np.linalg.norm(rotation, axis=1), spelled out
    if np.any(norms < 1e-12):
        bad = int(np.flatnonzero(norms < 1e-12)[0])
        raise GltfError("ROTATION_ZERO_QUATERNION", f"/nodes/{bad}/rotation", "a rotation quaternion is all zeros")
    off = np.abs(norms - 1.0) > UNIT_TOLERANCE
    if off.any():
        first = int(np.flatnonzero(off)[0])
        warn(f"{int(off.sum())} node rotation(s) are not unit quaternions (first: node {first}, "
             f"|q| = {norms[off][0]:.6g}); renormalized", "ROTATION_NON_UNIT", f"/nodes/{first}/rotation")
    rotation /= norms[:, None]
    if has_matrix.any():
        # huge (finite) entries overflow the decomposition: its TRS is for information only
        # (such nodes are drawn with their matrix), so no NumPy overflow warning leaks from here
        with np.errstate(over="ignore", invalid="ignore"):
            t, q, s = mat4.decompose(matrix[has_matrix])
        translation[has_matrix], rotation[has_matrix], scale[has_matrix] = t, q, s

    if edge_child:
        parent, depth = _parents(n, np.array(edge_parent, dtype=np.int64), np.array(edge_child, dtype=np.int64),
                                 np.array(edge_slot, dtype=np.int64))
    else:  # no children anywhere: every node is a root
        parent, depth = np.full(n, -1, dtype=np.int64), np.zeros(n, dtype=np.int64)
    return Scene(parent, names, mesh, camera, skin, translation, rotation, scale, matrix, has_matrix, weights,
                 depth=depth, light=light)


def _parents(n: int, parents: np.ndarray, children: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The parent array of the ``children`` lists and the node depths, or NODE_LOOP / NODE_PARENT_OVERRIDE."""
    selfish = np.flatnonzero(parents == children)
    if selfish.size:
        e = selfish[0]
        raise GltfError("NODE_LOOP", f"/nodes/{parents[e]}/children/{slots[e]}", f"node {parents[e]} is its own child")
    order = np.argsort(children, kind="stable")
    dup = np.flatnonzero(np.diff(children[order]) == 0)
    if dup.size:
        first, second = order[dup[0]], order[dup[0] + 1]
        raise GltfError("NODE_PARENT_OVERRIDE", f"/nodes/{parents[second]}/children/{slots[second]}",
                        f"node {children[second]} already has parent {parents[first]}")
    parent = np.full(n, -1, dtype=np.int64)
    parent[children] = parents
    depth, on_cycle = node_depths(parent)
    if on_cycle.any():
        # Walk up from a node below or on the cycle until a node repeats: that node is on it.
        seen, node = set(), int(np.flatnonzero(on_cycle)[0])
        while node not in seen:
            seen.add(node)
            node = int(parent[node])
        edge = int(np.flatnonzero(children == node)[0])
        raise GltfError("NODE_LOOP", f"/nodes/{parents[edge]}/children/{slots[edge]}",
                        f"node {node} is its own ancestor")
    return parent, depth


def read_scenes(doc: dict, graph: Scene) -> tuple[list[np.ndarray], int]:
    """Root nodes of every glTF scene and the default scene index.

    A document without scenes gets one scene made of every root node, so there is always a
    scene to show.
    """
    scenes = []
    for s, scene in enumerate(get_list(doc, "scenes", "")):
        ptr = f"/scenes/{s}"
        if not isinstance(scene, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        roots = get_indices(scene, "nodes", ptr, graph.n_nodes, "nodes")
        non_root = np.flatnonzero(graph.parent[roots] >= 0)
        if non_root.size:
            k = int(non_root[0])
            raise GltfError("SCENE_NON_ROOT_NODE", f"{ptr}/nodes/{k}",
                            f"node {roots[k]} has parent {graph.parent[roots[k]]}")
        _, first = np.unique(roots, return_index=True)
        if first.size != roots.size:
            k = int(np.setdiff1d(np.arange(roots.size), first)[0])
            raise GltfError("SCENE_DUPLICATE_NODE", f"{ptr}/nodes/{k}", f"node {roots[k]} is listed twice")
        scenes.append(roots)
    if not scenes:
        return [graph.roots], 0
    return scenes, get_index(doc, "scene", "", len(scenes), "scenes", default=0)


def read_cameras(doc: dict, warn=None) -> list[Camera]:
    """Decode ``doc["cameras"]`` (an absent perspective ``zfar`` is an infinite far plane).

    A perspective ``yfov`` of pi or more (a validator warning, not an error: viewers load such
    files) is kept as given with ``warn(message, code, pointer)``; without ``warn`` it is an error.
    """
    cameras = []
    for c, cam in enumerate(get_list(doc, "cameras", "")):
        ptr = f"/cameras/{c}"
        if not isinstance(cam, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        kind = get_enum(cam, "type", ptr, {"perspective", "orthographic"})
        name = get_str(cam, "name", ptr, "")
        params = get_obj(cam, kind, ptr, MISSING)
        pptr = child(ptr, kind)
        if kind == "perspective":
            znear = get_number(params, "znear", pptr, exclusive_minimum=0.0)
            zfar = get_number(params, "zfar", pptr, None, exclusive_minimum=znear)
            yfov = get_number(params, "yfov", pptr, exclusive_minimum=0.0)
            if yfov >= np.pi:
                message = f"yfov {yfov} >= pi: a degenerate perspective (a view of 180 degrees or more), kept as given"
                if warn is None:
                    raise GltfError("VALUE_NOT_IN_RANGE", child(pptr, "yfov"), message)
                warn(message, "CAMERA_YFOV_GEQUAL_PI", child(pptr, "yfov"))
            cameras.append(Camera(name, kind, yfov=yfov,
                                  aspect_ratio=get_number(params, "aspectRatio", pptr, None, exclusive_minimum=0.0),
                                  znear=znear, zfar=zfar))
        else:
            znear = get_number(params, "znear", pptr, minimum=0.0)
            zfar = get_number(params, "zfar", pptr, exclusive_minimum=znear)
            xmag = get_number(params, "xmag", pptr)
            ymag = get_number(params, "ymag", pptr)
            for key, value in (("xmag", xmag), ("ymag", ymag)):
                if value == 0.0:
                    raise GltfError("VALUE_NOT_IN_RANGE", child(pptr, key), "expected a non-zero magnification")
            cameras.append(Camera(name, kind, znear=znear, zfar=zfar, xmag=xmag, ymag=ymag))
    return cameras


def read_skins(doc: dict, acc: Accessors, n_nodes: int) -> list[Skin]:
    """Decode ``doc["skins"]`` (inverse bind matrices default to identity)."""
    skins = []
    for k, skin in enumerate(get_list(doc, "skins", "")):
        ptr = f"/skins/{k}"
        if not isinstance(skin, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        joints = get_indices(skin, "joints", ptr, n_nodes, "nodes", MISSING, min_items=1)
        if np.unique(joints).size != joints.size:
            raise GltfError("SKIN_DUPLICATE_JOINT", child(ptr, "joints"), "a node is listed twice as a joint")
        ibm_index = get_index(skin, "inverseBindMatrices", ptr, acc.count, "accessors")
        if ibm_index is None:
            ibm = np.tile(np.eye(4), (joints.size, 1, 1))
        else:
            iptr = child(ptr, "inverseBindMatrices")
            info = acc.info(ibm_index)
            if info["type"] != "MAT4" or info["componentType"] != 5126:
                raise GltfError("SKIN_IBM_INVALID_FORMAT", iptr, f"expected MAT4 floats, found {info['type']} / "
                                                                 f"{info['componentType']}")
            if info["count"] < joints.size:
                raise GltfError("INVALID_IBM_ACCESSOR_COUNT", iptr,
                                f"expected {joints.size} matrices (one per joint), found {info['count']}")
            ibm = np.array(acc.read(ibm_index, iptr)[: joints.size])
        skins.append(Skin(get_str(skin, "name", ptr, ""), joints, ibm,
                          get_index(skin, "skeleton", ptr, n_nodes, "nodes")))
    return skins

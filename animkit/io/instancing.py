"""EXT_mesh_gpu_instancing: many copies of a node's mesh, one local TRS matrix each.

A node with ``extensions.EXT_mesh_gpu_instancing.attributes`` draws its mesh once per
instance; instance ``k`` of node ``n`` has the world matrix ``world[n] @ instances[n][k]``
where ``instances[n][k] = T(t_k) R(q_k) S(s_k)`` from the TRANSLATION (VEC3 float), ROTATION
(VEC4 float or normalized byte/short) and SCALE (VEC3 float) accessors, each defaulting to the
identity when absent.  All of them have the same count.  Custom ``_NAME`` attributes are
allowed and not read.
"""

from __future__ import annotations

import numpy as np

from ..errors import GltfError
from ..spatial import mat4
from .accessors import Accessors
from .schema import MISSING, child, get_index, get_obj

__all__ = ["EXTENSION", "read_instances"]

EXTENSION = "EXT_mesh_gpu_instancing"
_FLOAT = {(5126, False)}
#: attribute -> (accessor type, allowed (componentType, normalized))
_FORMATS = {
    "TRANSLATION": ("VEC3", _FLOAT),
    "ROTATION": ("VEC4", _FLOAT | {(5120, True), (5122, True)}),
    "SCALE": ("VEC3", _FLOAT),
}


def read_instances(doc: dict, acc: Accessors, node_mesh: np.ndarray) -> dict[int, np.ndarray]:
    """Instance matrices per instanced node.

    Parameters
    ----------
    doc : dict
    acc : Accessors
    node_mesh : ndarray, shape (n_nodes,), int
        Mesh index per node (an instanced node must have one).

    Returns
    -------
    dict[int, ndarray of shape (K, 4, 4)]
        Node index -> the K local instance matrices (read-only), ``{}`` without the extension.
    """
    out = {}
    for i, node in enumerate(doc.get("nodes") or ()):
        ext = node.get("extensions")
        if type(ext) is not dict or EXTENSION not in ext:
            continue
        eptr = f"/nodes/{i}/extensions/{EXTENSION}"
        attributes = get_obj(get_obj(ext, EXTENSION, f"/nodes/{i}/extensions"), "attributes", eptr, MISSING)
        aptr = child(eptr, "attributes")
        if node_mesh[i] < 0:
            raise GltfError("NODE_EMPTY", eptr, f"node {i} is instanced but has no mesh")
        values, count = {}, None
        for name, (atype, formats) in _FORMATS.items():
            index = get_index(attributes, name, aptr, acc.count, "accessors")
            if index is None:
                continue
            info = acc.info(index)
            if info["type"] != atype or (info["componentType"], info["normalized"]) not in formats:
                raise GltfError("EXT_MESH_GPU_INSTANCING_INVALID_ACCESSOR", child(aptr, name),
                                f"{name} expects {atype} floats{' or normalized integers' if len(formats) > 1 else ''}"
                                f", found {info['type']} / {info['componentType']} normalized={info['normalized']}")
            if count is not None and info["count"] != count:
                raise GltfError("MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT", child(aptr, name),
                                f"expected {count} instances like the other attributes, found {info['count']}")
            count = info["count"]
            values[name] = acc.read(index, child(aptr, name))
        if count is None:
            raise GltfError("UNDEFINED_PROPERTY", aptr, "expected at least one of TRANSLATION, ROTATION, SCALE")
        q = values.get("ROTATION", np.array([0.0, 0.0, 0.0, 1.0]))
        norms = np.sqrt(np.einsum("...i,...i->...", q, q))
        if not norms.all():
            bad = int(np.flatnonzero(norms == 0.0)[0])
            raise GltfError("ROTATION_ZERO_QUATERNION", child(aptr, "ROTATION"), f"instance {bad} is the zero quaternion")
        matrices = mat4.trs(values.get("TRANSLATION", np.zeros(3)), q / norms[..., None], values.get("SCALE", np.ones(3)))
        matrices = np.ascontiguousarray(np.broadcast_to(matrices, (count, 4, 4)))
        matrices.flags.writeable = False
        out[i] = matrices
    return out

"""KHR_node_visibility: each node's own ``visible`` flag as the file sets it.

``nodes[i].extensions.KHR_node_visibility.visible`` (a boolean, default true).  A hidden node
hides its whole subtree; that, and animated flags (KHR_animation_pointer), are resolved per
frame by :func:`animkit.render.animated.animated_state`.
"""

from __future__ import annotations

import numpy as np

from .schema import child, get_bool, get_list, get_obj

__all__ = ["EXTENSION", "read_visibility"]

EXTENSION = "KHR_node_visibility"


def read_visibility(doc: dict) -> np.ndarray:
    """Each node's own ``visible`` flag, bool ``(n_nodes,)`` (True where the node has none).

    Raises
    ------
    GltfError
        ``TYPE_MISMATCH`` at ``/nodes/{i}/extensions/KHR_node_visibility[/visible]`` for a
        non-object extension or a non-boolean flag.
    """
    nodes = get_list(doc, "nodes", "")
    out = np.ones(len(nodes), dtype=bool)
    for i, node in enumerate(nodes):
        ext = node.get("extensions") if type(node) is dict else None
        if type(ext) is dict and EXTENSION in ext:
            eptr = f"/nodes/{i}/extensions"
            out[i] = get_bool(get_obj(ext, EXTENSION, eptr), "visible", child(eptr, EXTENSION), True)
    out.flags.writeable = False
    return out

"""KHR_lights_punctual: the document's lights and which node carries which.

The lights are listed in ``extensions.KHR_lights_punctual.lights`` at the top level; a node
refers to one with ``extensions.KHR_lights_punctual.light``.  Checked as the extension's
schema says: ``type`` one of directional/point/spot, ``color`` three numbers in [0, 1],
``intensity`` >= 0, ``range`` > 0, spot cone angles ``0 <= inner < outer <= pi/2``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import GltfError
from ..scene.light import LIGHT_TYPES, Light
from .schema import MISSING, child, get_enum, get_index, get_list, get_number, get_numbers, get_obj, get_str

__all__ = ["EXTENSION", "read_lights", "node_lights"]

EXTENSION = "KHR_lights_punctual"
_PTR = f"/extensions/{EXTENSION}"


def read_lights(doc: dict) -> list[Light]:
    """The lights of ``doc`` in file order (``[]`` without the extension)."""
    ext = get_obj(get_obj(doc, "extensions", "", {}), EXTENSION, "/extensions", None)
    if ext is None:
        return []
    lights = []
    for i, light in enumerate(get_list(ext, "lights", _PTR)):
        ptr = f"{_PTR}/lights/{i}"
        if not isinstance(light, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        kind = get_enum(light, "type", ptr, LIGHT_TYPES)
        inner, outer = 0.0, math.pi / 4
        if kind == "spot":
            spot = get_obj(light, "spot", ptr, MISSING)
            sptr = child(ptr, "spot")
            outer = get_number(spot, "outerConeAngle", sptr, math.pi / 4, exclusive_minimum=0.0, maximum=math.pi / 2)
            inner = get_number(spot, "innerConeAngle", sptr, 0.0, minimum=0.0)
            if inner >= outer:
                raise GltfError("VALUE_NOT_IN_RANGE", child(sptr, "innerConeAngle"),
                                f"expected innerConeAngle < outerConeAngle ({outer}), found {inner}")
        rng = get_number(light, "range", ptr, None, exclusive_minimum=0.0)
        lights.append(Light(
            type=kind,
            color=get_numbers(light, "color", ptr, 3, (1.0, 1.0, 1.0), minimum=0.0, maximum=1.0),
            intensity=get_number(light, "intensity", ptr, 1.0, minimum=0.0),
            range=None if kind == "directional" else rng,
            inner_cone_angle=inner,
            outer_cone_angle=outer,
            name=get_str(light, "name", ptr, None),
        ))
    return lights


def node_lights(doc: dict, n_lights: int) -> np.ndarray:
    """Light index per node, int64 ``(n_nodes,)``, -1 for none (like ``scene.camera``)."""
    nodes = get_list(doc, "nodes", "")
    out = np.full(len(nodes), -1, dtype=np.int64)
    for i, node in enumerate(nodes):
        ext = node.get("extensions") if type(node) is dict else None
        if type(ext) is dict and EXTENSION in ext:
            eptr = f"/nodes/{i}/extensions"
            out[i] = get_index(get_obj(ext, EXTENSION, eptr), "light", child(eptr, EXTENSION), n_lights,
                               "KHR_lights_punctual lights", default=MISSING)
    return out

"""glTF meshes: primitives as triangle lists (strips and fans converted), attributes, morph targets.

Primitive modes (glTF enum): 0 POINTS, 1 LINES, 2 LINE_LOOP, 3 LINE_STRIP, 4 TRIANGLES,
5 TRIANGLE_STRIP, 6 TRIANGLE_FAN.  Triangles keep the winding the spec gives them: strip
triangle ``i`` is ``(i, i+1, i+2)`` for even ``i`` and ``(i+1, i, i+2)`` for odd ``i``; fan
triangle ``i`` is ``(0, i+1, i+2)``.  Point and line primitives are kept (``points``,
``lines``) and reported, not rasterized.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import GltfError
from . import draco
from .accessors import Accessors
from .schema import MISSING, child, get_enum, get_index, get_list, get_obj, get_str

__all__ = ["Primitive", "Mesh", "MODES", "triangulate", "read_meshes"]

#: glTF primitive mode -> name.
MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
         5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}

_FLOAT = 5126
_UNORM = {5121, 5123}
_SNORM = {5120, 5122}
_INDEX_TYPES = {5121, 5123, 5125}


@dataclass
class Primitive:
    """One glTF mesh primitive, decoded.

    Attributes
    ----------
    mode : int
        glTF primitive mode (4 = TRIANGLES ...).
    positions : ndarray, shape (N, 3), float64
    normals : ndarray, shape (N, 3), float64, or None
    texcoords : list of ndarray, shape (N, 2), float64
        TEXCOORD_0, TEXCOORD_1, ... in glTF's convention (v down from the image's top row).
    colors : ndarray, shape (N, 4), float64 in [0, 1], or None
        COLOR_0; RGB colours get alpha 1.
    joints : ndarray, shape (N, 4), int32, or None
        JOINTS_0 (indices into the skin's ``joints``).
    weights : ndarray, shape (N, 4), float64, or None
        WEIGHTS_0.
    indices : ndarray, shape (M, 3), int32
        Triangle list (strips and fans converted; empty for point and line modes).
    lines : ndarray, shape (L, 2), int32, or None
        Segments for LINES / LINE_LOOP / LINE_STRIP.
    points : ndarray, shape (P,), int32, or None
        Vertex indices for POINTS.
    material : int or None
        Index into ``asset.materials`` (``None``: the default material).
    targets : list of dict
        Morph targets, each ``{"POSITION": (N, 3), "NORMAL": (N, 3)}`` deltas (keys present only
        when the target has them).
    tangents : ndarray, shape (N, 4), float64, or None
        TANGENT: xyz tangent, w = +-1 bitangent sign.

    The arrays are read-only: primitives that share an accessor share its decoded array.
    """

    mode: int
    positions: np.ndarray
    normals: np.ndarray | None
    texcoords: list
    colors: np.ndarray | None
    joints: np.ndarray | None
    weights: np.ndarray | None
    indices: np.ndarray
    lines: np.ndarray | None
    points: np.ndarray | None
    material: int | None
    targets: list = field(default_factory=list)
    tangents: np.ndarray | None = None

    @property
    def n_vertices(self) -> int:
        return self.positions.shape[0]


@dataclass
class Mesh:
    """A glTF mesh.

    Attributes
    ----------
    name : str
    primitives : list of Primitive
    weights : ndarray, shape (n_targets,), float64
        Default morph weights (``mesh.weights``, zeros when absent).
    """

    name: str
    primitives: list
    weights: np.ndarray

    @property
    def n_targets(self) -> int:
        return self.weights.shape[0]


def triangulate(mode: int, elements: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Convert a primitive's vertex index sequence into triangles, segments or points.

    Parameters
    ----------
    mode : int
        glTF primitive mode, 0..6.
    elements : ndarray, shape (K,), int
        Vertex indices in draw order (``arange(N)`` for non-indexed primitives).

    Returns
    -------
    triangles : ndarray, shape (M, 3), int32
        Empty for point and line modes.  Incomplete trailing triangles are dropped, like GL.
    lines : ndarray, shape (L, 2), int32, or None
    points : ndarray, shape (P,), int32, or None
    """
    e = np.asarray(elements, dtype=np.int32)
    none = np.zeros((0, 3), dtype=np.int32)
    if mode == 0:
        return none, None, e
    if mode == 1:
        return none, e[: len(e) // 2 * 2].reshape(-1, 2), None
    if mode in (2, 3):
        if len(e) < 2:
            return none, np.zeros((0, 2), dtype=np.int32), None
        ends = np.concatenate([e[1:], e[:1]]) if mode == 2 else e[1:]
        return none, np.stack([e[: len(ends)], ends], axis=1), None
    if mode == 4:
        return e[: len(e) // 3 * 3].reshape(-1, 3), None, None
    n = max(len(e) - 2, 0)
    i = np.arange(n)
    if mode == 5:
        odd = i % 2 == 1
        a = np.where(odd, i + 1, i)
        b = np.where(odd, i, i + 1)
        tri = np.stack([e[a], e[b], e[i + 2]], axis=1)
    else:
        tri = np.stack([np.full(n, e[0] if len(e) else 0), e[i + 1], e[i + 2]], axis=1)
    return tri.astype(np.int32).reshape(-1, 3), None, None


class _AttributeFormats:
    """Accessor formats allowed per attribute (core spec, widened by KHR_mesh_quantization)."""

    def __init__(self, quantized: bool):
        flt = {(_FLOAT, False)}
        unorm = {(c, True) for c in _UNORM}
        snorm = {(c, True) for c in _SNORM}
        ints = {(c, n) for c in _UNORM | _SNORM for n in (False, True)}
        q = quantized
        # semantic prefix -> (accessor types, allowed (componentType, normalized) pairs)
        self.rules = {
            "POSITION": ({"VEC3"}, flt | (ints if q else set())),
            "NORMAL": ({"VEC3"}, flt | (snorm if q else set())),
            "TANGENT": ({"VEC4"}, flt | (snorm if q else set())),
            "TEXCOORD": ({"VEC2"}, flt | unorm | (ints if q else set())),
            "COLOR": ({"VEC3", "VEC4"}, flt | unorm),
            "JOINTS": ({"VEC4"}, {(c, False) for c in _UNORM}),
            "WEIGHTS": ({"VEC4"}, flt | unorm),
        }

    def check(self, semantic: str, info: dict, aptr: str) -> None:
        """Raise unless accessor ``info`` is a valid format for attribute ``semantic`` (of ``aptr``)."""
        base = semantic.split("_")[0] if semantic[:1] != "_" else semantic
        if base not in self.rules or (base in ("POSITION", "NORMAL", "TANGENT") and semantic != base):
            return
        types, formats = self.rules[base]
        found = (info["componentType"], info["normalized"])
        if info["type"] not in types or found not in formats:
            raise GltfError("MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT", child(aptr, semantic),
                            f"{semantic} expects type {sorted(types)} with (componentType, normalized) in "
                            f"{sorted(formats)}, found {info['type']} {found}")


#: The two rule sets (read-only), built once.
_FORMATS = {False: _AttributeFormats(False), True: _AttributeFormats(True)}


def _float_attr(acc: Accessors, index: int, ptr: str) -> np.ndarray:
    return np.asarray(acc.read(index, ptr), dtype=np.float64)


_DECODED = frozenset({"POSITION", "NORMAL", "TANGENT", "COLOR_0", "WEIGHTS_0"})  # and TEXCOORD_n


def _float_attribute_accessors(doc: dict) -> list:
    """Accessor indices of the attributes and morph targets read_meshes decodes (unchecked)."""
    out = []
    meshes = doc.get("meshes")
    for mesh in meshes if type(meshes) is list else ():
        prims = mesh.get("primitives") if type(mesh) is dict else None
        for prim in prims if type(prims) is list else ():
            if type(prim) is not dict:
                continue
            attributes = prim.get("attributes")
            if type(attributes) is dict:
                out.extend(index for semantic, index in attributes.items()
                           if semantic in _DECODED or semantic.startswith("TEXCOORD_"))
            targets = prim.get("targets")
            for target in targets if type(targets) is list else ():
                if type(target) is dict:
                    out.append(target.get("POSITION"))
                    out.append(target.get("NORMAL"))
    return out


def read_meshes(doc: dict, acc: Accessors, n_materials: int, quantized: bool, warn=None) -> list[Mesh]:
    """Decode ``doc["meshes"]``.

    Parameters
    ----------
    doc : dict
        glTF JSON document.
    acc : Accessors
    n_materials : int
        Length of ``doc["materials"]`` (material indices are range-checked).
    quantized : bool
        Whether KHR_mesh_quantization is in ``extensionsUsed``.
    warn : callable, optional
        ``warn(message, code, pointer)`` for skipped primitives (no POSITION: nothing to draw,
        as viewers do); without it they are an error.

    Returns
    -------
    list of Mesh
        Primitives without POSITION are left out of ``Mesh.primitives``; KHR_draco_mesh_compression
        primitives are decoded (:mod:`animkit.io.draco`).
    """
    formats = _FORMATS[bool(quantized)]
    acc.prefetch(_float_attribute_accessors(doc))
    meshes = []
    for m, mesh in enumerate(get_list(doc, "meshes", "")):
        mptr = f"/meshes/{m}"
        if not isinstance(mesh, dict):
            raise GltfError("TYPE_MISMATCH", mptr, "expected an object")
        prims = [_read_primitive(p, acc, child(child(mptr, "primitives"), j), n_materials, formats, warn)
                 for j, p in enumerate(get_list(mesh, "primitives", mptr, MISSING, min_items=1))]
        prims = [p for p in prims if p is not None]
        n_targets = {len(p.targets) for p in prims} or {len(get_list(mesh, "weights", mptr))}
        if len(n_targets) > 1:
            raise GltfError("MESH_PRIMITIVES_UNEQUAL_TARGETS_COUNT", child(mptr, "primitives"),
                            f"all primitives must have the same number of morph targets, found {sorted(n_targets)}")
        n = n_targets.pop()
        if "weights" in mesh:
            weights = get_list(mesh, "weights", mptr)
            if len(weights) != n or any(isinstance(w, bool) or not isinstance(w, (int, float)) for w in weights):
                raise GltfError("MESH_INVALID_WEIGHTS_COUNT", child(mptr, "weights"),
                                f"expected {n} numbers (one per morph target), found {weights!r:.80}")
            weights = np.array(weights, dtype=np.float64)
        else:
            weights = np.zeros(n)
        meshes.append(Mesh(get_str(mesh, "name", mptr, ""), prims, weights))
    return meshes


def _read_primitive(prim, acc: Accessors, ptr: str, n_materials: int, formats: _AttributeFormats,
                    warn=None) -> Primitive | None:
    if not isinstance(prim, dict):
        raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
    aptr = child(ptr, "attributes")
    attributes = get_obj(prim, "attributes", ptr, MISSING)
    if "POSITION" not in attributes:
        if warn is None:
            raise GltfError("MESH_PRIMITIVE_NO_POSITION", child(aptr, "POSITION"), "the primitive has no POSITION")
        warn(f"{ptr}: primitive without POSITION skipped (nothing to draw)", "MESH_PRIMITIVE_NO_POSITION",
             child(aptr, "POSITION"))
        return None
    extensions = prim.get("extensions")
    if type(extensions) is dict and draco.EXTENSION in extensions:
        draco.decode_primitive(extensions[draco.EXTENSION], prim, ptr, acc)
    indices_of = {}
    count = None
    n_accessors = acc.count
    for semantic in attributes:
        index = get_index(attributes, semantic, aptr, n_accessors, "accessors")
        info = acc.info(index)
        formats.check(semantic, info, aptr)
        if count is not None and info["count"] != count:
            raise GltfError("MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT", child(aptr, semantic),
                            f"expected {count} elements like the other attributes, found {info['count']}")
        count = info["count"]
        indices_of[semantic] = index
    mode = get_enum(prim, "mode", ptr, MODES, 4)
    material = get_index(prim, "material", ptr, n_materials, "materials")

    def attr(name):
        return _float_attr(acc, indices_of[name], child(aptr, name)) if name in indices_of else None

    positions = attr("POSITION")
    texcoords = []
    while f"TEXCOORD_{len(texcoords)}" in indices_of:
        texcoords.append(attr(f"TEXCOORD_{len(texcoords)}"))
    colors = attr("COLOR_0")
    if colors is not None:
        if colors.shape[1] == 3:
            colors = np.concatenate([colors, np.ones((count, 1))], axis=1)
        colors = np.clip(colors, 0.0, 1.0)
    joints = None
    if "JOINTS_0" in indices_of:
        joints = np.asarray(acc.read(indices_of["JOINTS_0"], child(aptr, "JOINTS_0")), dtype=np.int32)

    if "indices" in prim:
        iptr = child(ptr, "indices")
        index = get_index(prim, "indices", ptr, acc.count, "accessors")
        info = acc.info(index)
        if info["type"] != "SCALAR" or info["componentType"] not in _INDEX_TYPES or info["normalized"]:
            raise GltfError("MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT", iptr,
                            f"expected SCALAR unsigned byte/short/int indices, found {info['type']} / "
                            f"{info['componentType']}")
        elements = acc.read(index, iptr)
        if elements.size and int(elements.max()) >= count:
            bad = int(np.argmax(elements >= count))
            raise GltfError("ACCESSOR_INDEX_OOB", iptr,
                            f"index {int(elements[bad])} at element {bad} >= vertex count {count}")
    else:
        elements = np.arange(count)
    triangles, lines, points = triangulate(mode, elements)

    targets = []
    for t, target in enumerate(get_list(prim, "targets", ptr) if "targets" in prim else ()):
        tptr = f"{ptr}/targets/{t}"
        if not isinstance(target, dict):
            raise GltfError("TYPE_MISMATCH", tptr, "expected an object")
        deltas = {}
        for semantic in target:
            index = get_index(target, semantic, tptr, n_accessors, "accessors")
            info = acc.info(index)
            if info["count"] != count:
                raise GltfError("MESH_PRIMITIVE_MORPH_TARGET_INVALID_ATTRIBUTE_COUNT", child(tptr, semantic),
                                f"expected {count} elements, found {info['count']}")
            if semantic in ("POSITION", "NORMAL"):
                if info["type"] != "VEC3":
                    raise GltfError("MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT", child(tptr, semantic),
                                    f"expected VEC3, found {info['type']}")
                deltas[semantic] = _float_attr(acc, index, child(tptr, semantic))
        targets.append(deltas)

    return Primitive(
        mode=mode,
        positions=positions,
        normals=attr("NORMAL"),
        texcoords=texcoords,
        colors=colors,
        joints=joints,
        weights=attr("WEIGHTS_0"),
        indices=triangles,
        lines=lines,
        points=points,
        material=material,
        targets=targets,
        tangents=attr("TANGENT"),
    )

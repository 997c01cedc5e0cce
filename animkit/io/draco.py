"""KHR_draco_mesh_compression: primitives whose attributes and indices are Draco-compressed.

The extension object names a buffer view holding the Draco stream and maps each compressed
attribute semantic to its Draco attribute unique id.  The primitive's accessors keep their
``componentType``, ``type``, ``count`` and ``normalized`` (they say what the decoded data is)
but have no ``bufferView``; :func:`decode_primitive` decodes the stream with DracoPy and hands
the values to :meth:`Accessors.provide <animkit.io.accessors.Accessors.provide>`, so they go
through the same checks (count, finiteness, normalization) and size budget as any accessor.
Attributes not named by the extension, and morph targets, stay ordinary accessors, as the
extension says.  Draco streams decode to triangle lists, so the primitive's mode must be
TRIANGLES (a strip would have to be guessed from them).
"""

from __future__ import annotations

import numpy as np

from ..errors import GltfError
from .accessors import COMPONENT_DTYPES, TYPE_SHAPES, Accessors
from .schema import MISSING, child, get_index, get_int, get_obj

__all__ = ["EXTENSION", "decode_primitive"]

EXTENSION = "KHR_draco_mesh_compression"
_CODE = "KHR_DRACO_MESH_COMPRESSION_INVALID"


def _decode_stream(data: bytes, ptr: str):
    import DracoPy  # imported on first use: files without Draco never pay for it

    try:
        mesh = DracoPy.decode(data)
    except Exception as exc:  # DracoPy raises its own types and ValueError/RuntimeError
        raise GltfError(_CODE, child(ptr, "bufferView"), f"the Draco stream does not decode: {exc}") from None
    if getattr(mesh, "faces", None) is None:
        raise GltfError(_CODE, child(ptr, "bufferView"), "expected a Draco mesh, found a point cloud")
    return mesh


def decode_primitive(ext, prim: dict, ptr: str, acc: Accessors) -> None:
    """Decode one primitive's Draco stream into its accessors (``acc.provide``).

    Parameters
    ----------
    ext : object
        ``prim["extensions"]["KHR_draco_mesh_compression"]`` (checked here).
    prim : dict
        The primitive (its ``attributes``, ``indices`` and ``mode``).
    ptr : str
        JSON pointer of the primitive.
    acc : Accessors

    Raises
    ------
    GltfError
        ``KHR_DRACO_MESH_COMPRESSION_INVALID`` for a stream that does not decode or whose
        attributes, counts or types disagree with the accessors; the usual accessor codes
        after that.
    """
    eptr = child(child(ptr, "extensions"), EXTENSION)
    if not isinstance(ext, dict):
        raise GltfError("TYPE_MISMATCH", eptr, "expected an object")
    view = get_index(ext, "bufferView", eptr, acc.n_views, "bufferViews", default=MISSING)
    ids = get_obj(ext, "attributes", eptr, MISSING)
    attributes = get_obj(prim, "attributes", ptr, MISSING)
    mode = get_int(prim, "mode", ptr, 4)
    if mode != 4:
        raise GltfError(_CODE, child(ptr, "mode"), f"Draco streams decode to TRIANGLES (mode 4), found mode {mode}")
    targets = []  # (accessor index, pointer, draco unique id)
    for semantic in ids:
        aptr = child(child(eptr, "attributes"), semantic)
        if semantic not in attributes:
            raise GltfError(_CODE, aptr, f"{semantic} is compressed but not in the primitive's attributes")
        uid = get_int(ids, semantic, child(eptr, "attributes"), minimum=0)
        index = get_index(attributes, semantic, child(ptr, "attributes"), acc.count, "accessors")
        targets.append((index, aptr, uid))
    for index, aptr, _ in targets:  # the decoded size, charged before the decoder allocates it
        info = acc.info(index)
        acc.charge(info["count"] * TYPE_SHAPES[info["type"]][0] * 4, aptr, "Draco-decoded attribute")
    mesh = _decode_stream(acc.view_bytes(view), eptr)
    n_points = int(mesh.points.shape[0]) if getattr(mesh, "points", None) is not None else None
    for index, aptr, uid in targets:
        attribute = mesh.get_attribute_by_unique_id(uid)
        if attribute is None:
            raise GltfError(_CODE, aptr, f"the Draco stream has no attribute with unique id {uid}")
        acc.provide(index, _as_accessor_values(np.asarray(attribute["data"]), acc.info(index), aptr, n_points), aptr,
                    _CODE)
    if "indices" in prim:
        index = get_index(prim, "indices", ptr, acc.count, "accessors")
        info = acc.info(index)
        iptr = child(ptr, "indices")
        faces = np.asarray(mesh.faces).reshape(-1)
        dtype = COMPONENT_DTYPES[info["componentType"]]
        if dtype.kind != "u" or info["type"] != "SCALAR":
            raise GltfError("MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT", iptr,
                            f"expected SCALAR unsigned indices, found {info['type']} / {info['componentType']}")
        if faces.size and int(faces.max()) > np.iinfo(dtype).max:
            raise GltfError(_CODE, iptr, f"decoded index {int(faces.max())} does not fit componentType "
                                         f"{info['componentType']}")
        acc.provide(index, faces.astype(dtype).reshape(-1, 1), iptr, _CODE)


def _as_accessor_values(data: np.ndarray, info: dict, ptr: str, n_points: int | None) -> np.ndarray:
    """Decoded Draco values as the raw ``(count, n)`` array of the accessor's componentType."""
    rows = TYPE_SHAPES[info["type"]][0]
    if data.ndim == 1:
        data = data.reshape(-1, 1)
    if TYPE_SHAPES[info["type"]][1] != 1 or data.shape != (info["count"], rows):
        raise GltfError(_CODE, ptr, f"the accessor says {info['count']} x {info['type']}, the Draco attribute "
                                    f"decodes to {data.shape[0]} x {data.shape[1]} values"
                                    + (f" ({n_points} points)" if n_points is not None else ""))
    dtype = COMPONENT_DTYPES[info["componentType"]]
    if dtype.kind == "f":
        return data.astype(dtype)
    # Integer (quantized or normalized) accessors take the Draco values as stored: the same
    # integer type, or what the values mean (their normalization divisor) would be a guess.
    if data.dtype.kind != dtype.kind or data.dtype.itemsize != dtype.itemsize:
        raise GltfError(_CODE, ptr, f"the accessor's componentType {info['componentType']} is {dtype}, "
                                    f"the Draco attribute decodes to {data.dtype} values")
    return data.astype(dtype)

"""EXT_meshopt_compression: buffer views stored meshoptimizer-compressed.

A compressed buffer view keeps its place in its (usually *fallback*) buffer, and its
``extensions.EXT_meshopt_compression`` names where the compressed bytes are (``buffer``,
``byteOffset``, ``byteLength``) and how to decode them: ``count`` elements of ``byteStride``
bytes with ``mode`` ATTRIBUTES (``meshopt_decodeVertexBuffer``), TRIANGLES
(``meshopt_decodeIndexBuffer``) or INDICES (``meshopt_decodeIndexSequence``), then the
ATTRIBUTES ``filter`` OCTAHEDRAL, QUATERNION or EXPONENTIAL.  The decoded bytes replace the
view's data, so accessors read them like any buffer view.  A buffer marked
``extensions.EXT_meshopt_compression.fallback`` may have no data at all: nothing reads it,
because every view over it is decoded (the fallback-buffer rule).

Decoding uses the ``meshoptimizer`` package (the library's own decoders); the decoded size is
charged to the byte budget before anything is allocated.
"""

from __future__ import annotations

import numpy as np

from ..errors import GltfError
from .schema import MISSING, child, get_bool, get_enum, get_index, get_int, get_obj

__all__ = ["EXTENSION", "decode_view", "is_fallback"]

EXTENSION = "EXT_meshopt_compression"
_CODE = "EXT_MESHOPT_COMPRESSION_INVALID"
_MODES = {"ATTRIBUTES", "TRIANGLES", "INDICES"}
_FILTERS = {"NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"}
#: byteStride values each filter works on (ATTRIBUTES only).
_FILTER_STRIDES = {"OCTAHEDRAL": (4, 8), "QUATERNION": (8,)}


def is_fallback(buffer: dict, ptr: str) -> bool:
    """Whether ``buffer`` is marked as an EXT_meshopt_compression fallback buffer."""
    ext = get_obj(get_obj(buffer, "extensions", ptr, {}), EXTENSION, child(ptr, "extensions"), None)
    return ext is not None and get_bool(ext, "fallback", child(child(ptr, "extensions"), EXTENSION), False)


def decode_view(ext, ptr: str, buffers: list, view_length: int, view_stride: int | None, budget) -> bytes:
    """The decoded bytes of one compressed buffer view.

    Parameters
    ----------
    ext : object
        The view's ``extensions.EXT_meshopt_compression`` (checked here).
    ptr : str
        Its JSON pointer.
    buffers : list
        The document's buffers (bytes-like, or :class:`~animkit.io.accessors.MissingData`).
    view_length : int
        The view's ``byteLength``, which must be ``count * byteStride``.
    view_stride : int or None
        The view's ``byteStride`` (must equal the extension's for ATTRIBUTES).
    budget : Budget

    Returns
    -------
    bytes
        ``count * byteStride`` bytes.

    Raises
    ------
    GltfError
        ``EXT_MESHOPT_COMPRESSION_INVALID`` for inconsistent properties or data the decoder
        rejects; the buffer's own error when the compressed data's buffer is missing.
    """
    if not isinstance(ext, dict):
        raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
    b = get_index(ext, "buffer", ptr, len(buffers), "buffers", default=MISSING)
    offset = get_int(ext, "byteOffset", ptr, 0, minimum=0)
    length = get_int(ext, "byteLength", ptr, minimum=1)
    stride = get_int(ext, "byteStride", ptr, minimum=1, maximum=256)
    count = get_int(ext, "count", ptr, minimum=1)
    mode = get_enum(ext, "mode", ptr, _MODES)
    filt = get_enum(ext, "filter", ptr, _FILTERS, "NONE")
    source = buffers[b]
    if offset + length > len(source):
        raise GltfError("BUFFER_VIEW_TOO_LONG", child(ptr, "byteLength"),
                        f"compressed data ends at byte {offset + length}, buffer {b} has {len(source)} bytes")
    if type(source) is not memoryview:  # MissingData: the compressed bytes themselves are absent
        raise GltfError(source.error.code, source.error.pointer, f"{source.error.message} (read by {ptr})")
    if mode == "ATTRIBUTES":
        ok = stride % 4 == 0 and (filt == "NONE" or stride in _FILTER_STRIDES.get(filt, (stride,)))
        if view_stride is not None and view_stride != stride:
            raise GltfError(_CODE, child(ptr, "byteStride"),
                            f"expected the buffer view's byteStride {view_stride}, found {stride}")
    else:
        ok = stride in (2, 4) and filt == "NONE" and (mode != "TRIANGLES" or count % 3 == 0)
    if not ok:
        raise GltfError(_CODE, ptr, f"mode {mode} with filter {filt} cannot have byteStride {stride} and count {count}")
    if count * stride != view_length:
        raise GltfError(_CODE, child(ptr, "count"),
                        f"count x byteStride = {count * stride} must be the buffer view's byteLength {view_length}")
    budget.charge(count * max(stride, 4), ptr, "meshopt-decoded buffer view")
    return _decode(source[offset:offset + length], count, stride, mode, filt, ptr)


def _decode(data: memoryview, count: int, stride: int, mode: str, filt: str, ptr: str) -> bytes:
    import meshoptimizer  # imported on first use: files without meshopt never pay for it

    encoded = np.frombuffer(data, dtype=np.uint8)
    try:
        if mode == "ATTRIBUTES":
            out = meshoptimizer.decode_vertex_buffer(count, stride, encoded, dtype=np.dtype((np.uint8, stride)))
            out = out.reshape(-1)
            if filt != "NONE":
                apply = {"OCTAHEDRAL": meshoptimizer.decode_filter_oct, "QUATERNION": meshoptimizer.decode_filter_quat,
                         "EXPONENTIAL": meshoptimizer.decode_filter_exp}[filt]
                out = apply(out, count, stride)
        else:
            decode = meshoptimizer.decode_index_buffer if mode == "TRIANGLES" else meshoptimizer.decode_index_sequence
            # the index codecs do not depend on the index size: decode 32-bit, store the view's
            out = decode(count, 4, encoded).astype(np.uint16 if stride == 2 else np.uint32)
    except (ValueError, RuntimeError) as exc:
        raise GltfError(_CODE, ptr, f"meshoptimizer cannot decode the data: {exc}") from None
    return out.tobytes()

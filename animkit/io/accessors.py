"""glTF buffers, buffer views and accessors decoded into NumPy arrays.

Every component type (5120 BYTE .. 5126 FLOAT) and element type (SCALAR .. MAT4) is read with a
strided :class:`numpy.ndarray` view over the buffer bytes (interleaved ``byteStride`` views
included, no per-element loop), including the column padding glTF requires for MAT2/MAT3 of 1-
and 2-byte components.  Normalized integers use the spec's formulas::

    BYTE   f = max(c / 127.0, -1.0)      UNSIGNED_BYTE  f = c / 255.0
    SHORT  f = max(c / 32767.0, -1.0)    UNSIGNED_SHORT f = c / 65535.0

Sparse accessors (with and without a base buffer view) are applied on top.  Offsets, lengths,
strides and alignment are checked, and the output size charged to the budget, BEFORE any array
is allocated.  Matrices are returned as ``(count, n, n)`` indexed ``M[row, col]``: glTF stores
them column-major and this module transposes them (the loader's only other transpose is the
node ``matrix``).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import GltfError
from . import meshopt
from .container import BUFFER_MIME_TYPES, Budget, Container, read_uri
from .schema import MISSING, child, get_bool, get_enum, get_index, get_int, get_list, get_obj, get_str

__all__ = ["COMPONENT_DTYPES", "TYPE_SHAPES", "NORMALIZED_DIVISORS", "Accessors", "MissingData"]

#: glTF componentType -> little-endian NumPy dtype.
COMPONENT_DTYPES = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}

#: glTF accessor type -> element shape (rows, columns); vectors are one column.
TYPE_SHAPES = {
    "SCALAR": (1, 1),
    "VEC2": (2, 1),
    "VEC3": (3, 1),
    "VEC4": (4, 1),
    "MAT2": (2, 2),
    "MAT3": (3, 3),
    "MAT4": (4, 4),
}

#: Divisor of each normalizable componentType; signed ones are clamped at -1.
NORMALIZED_DIVISORS = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}

_SPARSE_INDEX_TYPES = {5121, 5123, 5125}


class Accessors:
    """Decoder for the accessors of one document.

    Buffers are read (and their URIs resolved) when the object is built; accessors are decoded
    on demand and cached, because meshes share them.

    Parameters
    ----------
    container : Container
    budget : Budget
    warn : callable, optional
        ``warn(message, code, pointer)`` for repaired buffer URIs (a data: URI without ``;base64``).
    """

    def __init__(self, container: Container, budget: Budget, warn=None):
        doc = container.document
        self._budget = budget
        self._warn = warn
        self._doc_accessors = get_list(doc, "accessors", "")
        self._buffers = self._read_buffers(container, budget)
        self._view_buffer: list[int] = []  # buffer index of each view
        self._views = self._check_views(get_list(doc, "bufferViews", ""))
        self._cache: dict[int, np.ndarray] = {}
        self._info: dict[int, dict] = {}
        self._ready: dict[int, np.ndarray] = {}  # decoded by prefetch, not yet charged or read

    @property
    def count(self) -> int:
        """Number of accessors in the document."""
        return len(self._doc_accessors)

    def _read_buffers(self, container: Container, budget: Budget) -> list:
        buffers = []
        self.missing = {}  # buffer index -> (GltfError raised when read, whether it is a meshopt fallback)
        for i, buf in enumerate(get_list(container.document, "buffers", "")):
            ptr = f"/buffers/{i}"
            if not isinstance(buf, dict):
                raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
            length = get_int(buf, "byteLength", ptr, minimum=1)
            uri = get_str(buf, "uri", ptr, None)
            try:
                if uri is None:
                    if i != 0 or container.glb_bin is None:
                        raise GltfError("BUFFER_MISSING_GLB_DATA", ptr,
                                        "a buffer without uri must be buffer 0 of a GLB with a BIN chunk")
                    data = container.glb_bin
                else:
                    data, _ = read_uri(uri, container.base_dir, child(ptr, "uri"), BUFFER_MIME_TYPES, budget,
                                       self._warn)
            except GltfError as exc:
                if exc.code not in ("BUFFER_MISSING_GLB_DATA", "FILE_NOT_FOUND"):
                    raise
                # Missing data is an error only when something reads it (validators accept a
                # buffer nothing uses; EXT_meshopt_compression's fallback buffers have none).
                self.missing[i] = (exc, meshopt.is_fallback(buf, ptr))
                buffers.append(MissingData(length, exc))
                continue
            if len(data) < length:
                raise GltfError("BUFFER_BYTE_LENGTH_MISMATCH", child(ptr, "byteLength"),
                                f"declared {length} bytes, the data has only {len(data)}")
            buffers.append(memoryview(data)[:length])
        return buffers

    def _check_views(self, views: list) -> list[tuple[memoryview, int | None, int]]:
        out = []
        buffers = self._buffers
        n_buffers = len(buffers)
        for i, view in enumerate(views):
            if type(view) is dict and "extensions" not in view:
                # the common case without the checking helpers' calls (the checked path below
                # raises whatever error this one lets through)
                b, offset, length = view.get("buffer"), view.get("byteOffset", 0), view.get("byteLength")
                stride = view.get("byteStride")  # absent: None (a null byteStride takes the checked path)
                if (type(b) is int and 0 <= b < n_buffers and type(offset) is int and offset >= 0
                        and type(length) is int and length >= 1 and offset + length <= len(buffers[b])
                        and ("byteStride" not in view or (type(stride) is int and 4 <= stride <= 252 and not stride % 4))):
                    out.append((buffers[b][offset:offset + length], stride, offset))
                    self._view_buffer.append(b)
                    continue
            ptr = f"/bufferViews/{i}"
            if not isinstance(view, dict):
                raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
            b = get_index(view, "buffer", ptr, len(self._buffers), "buffers", default=MISSING)
            offset = get_int(view, "byteOffset", ptr, 0, minimum=0)
            length = get_int(view, "byteLength", ptr, minimum=1)
            stride = get_int(view, "byteStride", ptr, None, minimum=4, maximum=252)
            if stride is not None and stride % 4:
                raise GltfError("BUFFER_VIEW_INVALID_BYTE_STRIDE", child(ptr, "byteStride"),
                                f"expected a multiple of 4, found {stride}")
            size = len(self._buffers[b])
            if offset + length > size:
                raise GltfError("BUFFER_VIEW_TOO_LONG", child(ptr, "byteLength"),
                                f"view ends at byte {offset + length}, buffer {b} has {size} bytes")
            ext = get_obj(get_obj(view, "extensions", ptr, {}), meshopt.EXTENSION, child(ptr, "extensions"), None)
            if ext is not None:  # the decoded bytes replace the view's (fallback) data
                data = meshopt.decode_view(ext, child(child(ptr, "extensions"), meshopt.EXTENSION), self._buffers,
                                           length, stride, self._budget)
                out.append((memoryview(data), stride, 0))
                self._view_buffer.append(-1)  # not in a buffer (prefetch reads buffers)
            else:
                out.append((self._buffers[b][offset:offset + length], stride, offset))
                self._view_buffer.append(b)
        return out

    def view_bytes(self, index: int) -> bytes:
        """The bytes of buffer view ``index`` (for images and compressed streams stored in a view)."""
        data = self._views[index][0]
        if type(data) is MissingData:
            raise data.error
        return bytes(data)

    def charge(self, nbytes: int, pointer: str, what: str) -> None:
        """Charge ``nbytes`` to the load's budget (:meth:`Budget.charge`), e.g. before a decoder allocates."""
        self._budget.charge(nbytes, pointer, what)

    def provide(self, index: int, raw: np.ndarray, pointer: str, code: str) -> None:
        """Serve decompressed values for accessor ``index`` (KHR_draco_mesh_compression).

        ``raw`` must be what the accessor's buffer view would hold: shape ``(count, n)`` of
        the accessor's componentType.  It is checked, charged and converted like data read
        from a buffer view (normalization, NaN/infinity), then :meth:`read` returns it.

        Raises
        ------
        GltfError
            ``code`` at ``pointer`` when the shape or dtype disagree with the accessor.
        """
        info = self.info(index)
        rows, cols = TYPE_SHAPES[info["type"]]
        dtype = COMPONENT_DTYPES[info["componentType"]]
        if cols != 1 or raw.shape != (info["count"], rows) or raw.dtype != dtype:
            raise GltfError(code, pointer, f"decoded data {raw.shape} {raw.dtype} does not match accessor {index} "
                                           f"({info['count']} x {info['type']} {dtype})")
        self._ready.pop(index, None)
        self._budget.charge(raw.size * 8, pointer, "decoded accessor data")
        out = _values(raw, info, f"/accessors/{index}")
        self._cache[index] = out.reshape(info["count"]) if rows == 1 else out

    @property
    def n_views(self) -> int:
        return len(self._views)

    def info(self, index: int) -> dict:
        """Validated properties of accessor ``index``.

        Returns
        -------
        dict
            ``componentType``, ``type``, ``count``, ``normalized`` and the raw ``min``/``max``
            lists (``None`` when absent).
        """
        info = self._info.get(index)
        if info is None:
            acc = self._doc_accessors[index]
            if type(acc) is dict:
                # the common case without the checking helpers' calls; anything unusual takes the
                # helpers' path, which raises the right error
                ctype, atype, count = acc.get("componentType"), acc.get("type"), acc.get("count")
                normalized = acc.get("normalized", False)
                if (type(ctype) is int and ctype in COMPONENT_DTYPES and type(atype) is str and atype in TYPE_SHAPES
                        and type(count) is int and count >= 1 and normalized is False):
                    info = self._info[index] = {"componentType": ctype, "type": atype, "count": count,
                                                "normalized": False, "min": acc.get("min"), "max": acc.get("max")}
                    return info
            info = self._info[index] = self._check_info(index)
        return info

    def _check_info(self, index: int) -> dict:
        ptr = f"/accessors/{index}"
        acc = self._doc_accessors[index]
        if not isinstance(acc, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        ctype = get_enum(acc, "componentType", ptr, COMPONENT_DTYPES)
        atype = get_enum(acc, "type", ptr, TYPE_SHAPES)
        normalized = get_bool(acc, "normalized", ptr, False)
        if normalized and ctype not in NORMALIZED_DIVISORS:
            raise GltfError("ACCESSOR_NORMALIZED_INVALID", child(ptr, "normalized"),
                            f"only byte and short component types can be normalized, found {ctype}")
        return {
            "componentType": ctype,
            "type": atype,
            "count": get_int(acc, "count", ptr, minimum=1),
            "normalized": normalized,
            "min": acc.get("min"),
            "max": acc.get("max"),
        }

    def _strided(self, view_index: int, byte_offset: int, count: int, ctype: int, atype: str,
                 ptr: str, allow_stride: bool = True) -> np.ndarray:
        """``count`` elements of a buffer view as a read-only view of the raw values.

        Shape ``(count, rows)`` for scalars and vectors (SCALAR is ``(count, 1)``), ``(count,
        cols, rows)`` for matrices (stored column-major).
        """
        dtype = COMPONENT_DTYPES[ctype]
        csize = dtype.itemsize
        rows, cols = TYPE_SHAPES[atype]
        col_stride = rows * csize if cols == 1 else -(-rows * csize // 4) * 4
        element = cols * col_stride if cols > 1 else rows * csize
        data, stride, view_offset = self._views[view_index]
        if type(data) is MissingData:
            raise GltfError(data.error.code, data.error.pointer, f"{data.error.message} (read by {ptr})")
        if stride is None or not allow_stride:
            stride = element
        if stride < element:
            raise GltfError("ACCESSOR_TOO_LONG", child(ptr, "bufferView"),
                            f"byteStride {stride} is smaller than the {element}-byte element")
        if (view_offset + byte_offset) % csize or stride % csize:
            raise GltfError("ACCESSOR_TOTAL_OFFSET_ALIGNMENT", child(ptr, "byteOffset"),
                            f"offset {byte_offset} / stride {stride} not a multiple of the {csize}-byte component")
        end = byte_offset + stride * (count - 1) + element
        if end > len(data):
            raise GltfError("ACCESSOR_TOO_LONG", ptr,
                            f"needs {end} bytes of buffer view {view_index}, which has {len(data)}")
        self._budget.charge(count * rows * cols * 8, ptr, "accessor data")
        if cols == 1:
            if stride == element:  # tightly packed: a flat view, cheaper to build than a strided one
                return np.frombuffer(data, dtype, count * rows, byte_offset).reshape(count, rows)
            return np.ndarray((count, rows), dtype=dtype, buffer=data, offset=byte_offset, strides=(stride, csize))
        return np.ndarray((count, cols, rows), dtype=dtype, buffer=data, offset=byte_offset,
                          strides=(stride, col_stride, csize))

    def read(self, index: int, pointer: str = "") -> np.ndarray:
        """Decode accessor ``index``.

        Parameters
        ----------
        index : int
            Accessor index (already range-checked by the caller).
        pointer : str
            Where the accessor is used, for messages (errors about the accessor itself point at
            ``/accessors/index``).

        Returns
        -------
        ndarray
            ``(count,)`` for SCALAR, ``(count, n)`` for VECn, ``(count, n, n)`` for MATn indexed
            ``M[row, col]``.  float64 for FLOAT and normalized accessors, the stored integer dtype
            otherwise.  Read-only, shared between users.
        """
        out = self._cache.get(index)
        if out is None:
            try:
                ready = self._ready.pop(index, None)
                if ready is not None:  # prefetched: every check passed; charge what _decode would
                    self._budget.charge(ready.size * 8, f"/accessors/{index}", "accessor data")
                    out = self._cache[index] = ready
                else:
                    out = self._cache[index] = self._decode(index)
            except GltfError as exc:
                if not pointer:
                    raise
                raise GltfError(exc.code, exc.pointer, f"{exc.message} (accessor used at {pointer})") from None
        return out

    def prefetch(self, indices) -> None:
        """Decode many dense FLOAT SCALAR/VECn accessors together, for :meth:`read` to serve.

        Accessors whose data lie next to each other in a buffer are converted to float64 and
        checked for NaN/infinity as one run (one conversion and one check instead of one per
        accessor); each accessor is then a read-only view of its run.  Only accessors that
        :meth:`_decode` would decode without an error, to the same values, are prepared: anything
        else (other formats, strides, sparse, bad indices, a non-finite value anywhere in a run)
        is left to :meth:`read`, which raises as before.  Nothing is charged to the budget here:
        :meth:`read` charges each accessor what :meth:`_decode` would when it is first asked
        for, and runs are only allocated when they fit in what the budget has left.  Never raises.

        Parameters
        ----------
        indices : iterable of int
            Accessors the caller is about to read (anything that is not a valid index is skipped).
        """
        views, view_buffer, docs = self._views, self._view_buffer, self._doc_accessors
        n_acc, n_views = len(docs), len(views)
        spans: dict[int, list] = {}
        for index in indices:
            if type(index) is not int or not 0 <= index < n_acc or index in self._cache or index in self._ready:
                continue
            try:
                info = self.info(index)
            except Exception:  # read() raises it, in the caller's order
                continue
            if info["componentType"] != 5126 or info["normalized"]:
                continue
            rows, cols = TYPE_SHAPES[info["type"]]
            acc = docs[index]
            view, offset = acc.get("bufferView"), acc.get("byteOffset", 0)
            if (cols != 1 or type(view) is not int or not 0 <= view < n_views or type(offset) is not int
                    or offset < 0 or "sparse" in acc):
                continue
            data, stride, view_offset = views[view]
            if view_buffer[view] < 0 or type(data) is MissingData:  # decoded (meshopt) or absent data
                continue
            count = info["count"]
            size = 4 * rows * count
            if (stride is not None and stride != 4 * rows) or (view_offset + offset) % 4 or offset + size > len(data):
                continue
            start = view_offset + offset  # in the buffer
            spans.setdefault(view_buffer[view], []).append((start, start + size, index, count, rows))
        runs = []
        for b, items in spans.items():
            items.sort()
            run = [items[0]]
            end = items[0][1]
            for item in items[1:]:
                if item[0] <= end + 16:  # adjacent (a few padding bytes are converted along)
                    run.append(item)
                    end = max(end, item[1])
                else:
                    runs.append((b, run, end))
                    run, end = [item], item[1]
            runs.append((b, run, end))
        runs = [r for r in runs if len(r[1]) > 1]
        budget = self._budget
        if not runs or budget.used + sum(2 * (end - run[0][0]) for _, run, end in runs) > budget.max_bytes:
            return
        for b, run, end in runs:
            lo = run[0][0]
            values = np.frombuffer(self._buffers[b], np.dtype("<f4"), (end - lo) // 4, lo).astype(np.float64)
            if not math.isfinite(values.sum()):  # see _decode_general; read() will find it
                continue
            for start, stop, index, count, rows in run:
                out = values[(start - lo) // 4:(stop - lo) // 4]
                if rows > 1:
                    out = out.reshape(count, rows)
                out.flags.writeable = False
                self._ready[index] = out

    def _decode(self, index: int) -> np.ndarray:
        info = self._info.get(index) or self.info(index)
        acc = self._doc_accessors[index]
        view = acc.get("bufferView")
        offset = acc.get("byteOffset", 0)
        rows, cols = TYPE_SHAPES[info["type"]]
        if (cols == 1 and type(view) is int and 0 <= view < len(self._views) and type(offset) is int
                and offset >= 0 and "sparse" not in acc):
            out = self._decode_vectors(index, info, view, offset, rows)
            if out is not None:
                return out
        return self._decode_general(index, info)

    def _decode_vectors(self, index: int, info: dict, view: int, offset: int, rows: int) -> np.ndarray | None:
        """The common case of :meth:`_decode`, with fewer calls: a dense SCALAR/VECn accessor.

        Returns None (nothing charged or allocated) when any check would fail, so that
        :meth:`_decode_general` raises the error.
        """
        ctype, count = info["componentType"], info["count"]
        data, stride, view_offset = self._views[view]
        dtype = COMPONENT_DTYPES[ctype]
        csize = dtype.itemsize
        element = rows * csize
        if stride is None:
            stride = element
        nbytes = count * rows * 8
        budget = self._budget
        if (type(data) is MissingData or stride < element or (view_offset + offset) % csize or stride % csize
                or offset + stride * (count - 1) + element > len(data) or budget.used + nbytes > budget.max_bytes):
            return None
        budget.used += nbytes
        if stride == element:
            raw = np.frombuffer(data, dtype, count * rows, offset)
            shape = (count, rows) if rows > 1 else None
        else:
            raw = np.ndarray((count, rows), dtype=dtype, buffer=data, offset=offset, strides=(stride, csize))
            shape = (count,) if rows == 1 else None
        out = _values(raw, info, f"/accessors/{index}")
        if shape is not None:
            out = out.reshape(shape)
        out.flags.writeable = False
        return out

    def _decode_general(self, index: int, info: dict) -> np.ndarray:
        ptr = f"/accessors/{index}"
        acc = self._doc_accessors[index]
        ctype, atype, count = info["componentType"], info["type"], info["count"]
        rows, cols = TYPE_SHAPES[atype]
        view = get_index(acc, "bufferView", ptr, len(self._views), "bufferViews")
        offset = get_int(acc, "byteOffset", ptr, 0, minimum=0)
        if view is None:
            if offset:
                raise GltfError("UNSATISFIED_DEPENDENCY", child(ptr, "byteOffset"), "byteOffset needs a bufferView")
            self._budget.charge(count * rows * cols * 8, ptr, "accessor data")
            raw = np.zeros((count, rows) if cols == 1 else (count, cols, rows), dtype=COMPONENT_DTYPES[ctype])
        else:
            raw = self._strided(view, offset, count, ctype, atype, ptr)
        if "sparse" in acc:
            sparse = get_obj(acc, "sparse", ptr, None)
            raw = raw.copy()  # the strided view is read-only buffer memory
            self._apply_sparse(raw, sparse, child(ptr, "sparse"), count, ctype, atype)
        out = _values(raw, info, ptr)
        if cols == 1:
            if rows == 1:
                out = out.reshape(count)
        else:
            out = np.ascontiguousarray(out.transpose(0, 2, 1))  # stored column-major: raw[k, col, row]
        out.flags.writeable = False
        return out

    def _apply_sparse(self, raw: np.ndarray, sparse: dict, ptr: str, count: int, ctype: int, atype: str):
        n = get_int(sparse, "count", ptr, minimum=1, maximum=count)
        idx_obj = get_obj(sparse, "indices", ptr, MISSING)
        val_obj = get_obj(sparse, "values", ptr, MISSING)
        iptr, vptr = child(ptr, "indices"), child(ptr, "values")
        ictype = get_enum(idx_obj, "componentType", iptr, _SPARSE_INDEX_TYPES)
        iview = get_index(idx_obj, "bufferView", iptr, len(self._views), "bufferViews", default=MISSING)
        vview = get_index(val_obj, "bufferView", vptr, len(self._views), "bufferViews", default=MISSING)
        ioffset = get_int(idx_obj, "byteOffset", iptr, 0, minimum=0)
        voffset = get_int(val_obj, "byteOffset", vptr, 0, minimum=0)
        indices = self._strided(iview, ioffset, n, ictype, "SCALAR", iptr, allow_stride=False).reshape(n)
        values = self._strided(vview, voffset, n, ctype, atype, vptr, allow_stride=False)
        indices = indices.astype(np.int64)
        if n > 1 and np.any(np.diff(indices) <= 0):
            raise GltfError("ACCESSOR_SPARSE_INDICES_NON_INCREASING", iptr, "sparse indices must strictly increase")
        if indices[-1] >= count:
            raise GltfError("ACCESSOR_SPARSE_INDEX_OOB", iptr,
                            f"sparse index {int(indices[-1])} >= accessor count {count}")
        raw[indices] = values


def _values(raw: np.ndarray, info: dict, ptr: str) -> np.ndarray:
    """Raw accessor values as the decoded array: float64 for FLOAT (checked finite) and
    normalized integers (the spec's formulas), a copy of the integers otherwise."""
    ctype = info["componentType"]
    if ctype == 5126:
        out = raw.astype(np.float64)
        # float32 values cannot overflow a float64 sum, so the sum is finite exactly when
        # every element is (one reduction instead of an isfinite array and its all(); not
        # np.dot, whose BLAS may start threads for long arrays).
        if not math.isfinite(out.sum()):
            bad = int(np.flatnonzero(~np.isfinite(out.reshape(out.shape[0], -1)).all(axis=1))[0])
            raise GltfError("ACCESSOR_INVALID_FLOAT", ptr, f"element {bad} is NaN or infinite")
    elif info["normalized"]:
        out = raw.astype(np.float64)
        out /= NORMALIZED_DIVISORS[ctype]
        if ctype == 5120 or ctype == 5122:
            np.maximum(out, -1.0, out=out)
    else:
        out = np.array(raw)
    return out


class MissingData:
    """A buffer's absent data (no GLB chunk, a missing file): an error only when read.

    ``len()`` is the declared ``byteLength`` and slicing gives the absent part, so buffer views
    over it are checked like any other; reading one raises ``error``.
    """

    __slots__ = ("length", "error")

    def __init__(self, length: int, error: GltfError):
        self.length = length
        self.error = error

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, part: slice) -> "MissingData":
        start, stop, _ = part.indices(self.length)
        return MissingData(max(stop - start, 0), self.error)

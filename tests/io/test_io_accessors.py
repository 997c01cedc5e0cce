"""Accessor decoding against struct.unpack and the spec's formulas, written out here."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from animkit.errors import GltfError
from animkit.io.accessors import Accessors
from animkit.io.container import Budget, Container

from gltf_files import one_accessor_doc

FORMATS = {5120: "b", 5121: "B", 5122: "h", 5123: "H", 5125: "I", 5126: "f"}
SIZES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
N_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def spec_normalize(ctype: int, c: int) -> float:
    """glTF 2.0 spec, 'Animation' / 'Meshes' section: normalized integer to float."""
    if ctype == 5120:
        return max(c / 127.0, -1.0)
    if ctype == 5121:
        return c / 255.0
    if ctype == 5122:
        return max(c / 32767.0, -1.0)
    return c / 65535.0


def decode(doc: dict, index: int = 0) -> np.ndarray:
    return Accessors(Container(doc, None, "/nonexistent", False), Budget(2**30)).read(index)


def random_values(rng, ctype: int, n: int) -> list:
    if ctype == 5126:
        return [float(np.float32(v)) for v in rng.normal(size=n)]
    lo, hi = {5120: (-128, 127), 5121: (0, 255), 5122: (-32768, 32767), 5123: (0, 65535), 5125: (0, 2**32 - 1)}[ctype]
    return [int(v) for v in rng.integers(lo, hi, size=n, endpoint=True)]


# only 8- and 16-bit integers can be normalized
@pytest.mark.parametrize("ctype, normalized", [(c, False) for c in sorted(FORMATS)]
                         + [(c, True) for c in (5120, 5121, 5122, 5123)])
@pytest.mark.parametrize("atype", sorted(N_COMPONENTS))
@pytest.mark.parametrize("padding", [0, 4])
def test_vector_accessors_match_struct(ctype, atype, padding, normalized):
    rng = np.random.default_rng(ctype * 7 + padding + normalized)
    ncomp, csize, count = N_COMPONENTS[atype], SIZES[ctype], 7
    element = ncomp * csize
    # padding 0: tightly packed, no byteStride; else a byteStride (multiple of 4) with a gap
    stride = element if not padding else -(-element // 4) * 4 + padding
    values = random_values(rng, ctype, count * ncomp)
    offset = 8  # accessor byteOffset inside the view
    buf = bytearray(offset + stride * count)
    for k in range(count):
        struct.pack_into("<" + FORMATS[ctype] * ncomp, buf, offset + k * stride, *values[k * ncomp:(k + 1) * ncomp])
    acc = {"bufferView": 0, "byteOffset": offset, "componentType": ctype, "type": atype, "count": count,
           "normalized": normalized}
    out = decode(one_accessor_doc(bytes(buf), acc, {"byteStride": stride} if padding else {}))
    expected = np.array([spec_normalize(ctype, v) for v in values] if normalized else values, dtype=np.float64)
    expected = expected.reshape(count) if ncomp == 1 else expected.reshape(count, ncomp)
    assert out.shape == expected.shape
    np.testing.assert_array_equal(out, expected)
    assert (out.dtype == np.float64) == (normalized or ctype == 5126)


@pytest.mark.parametrize("ctype", [5120, 5121, 5122, 5123, 5126])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_matrix_accessors_follow_column_padding(ctype, n):
    """Each matrix column starts on a 4-byte boundary (MAT2/MAT3 of 1- and 2-byte types are padded)."""
    rng = np.random.default_rng(n * 100 + ctype)
    csize, count = SIZES[ctype], 3
    col_bytes = n * csize
    col_stride = col_bytes + (-col_bytes % 4)
    element = n * col_stride
    columns = [[random_values(rng, ctype, n) for _ in range(n)] for _ in range(count)]
    buf = bytearray(element * count)
    for k in range(count):
        for c in range(n):
            struct.pack_into("<" + FORMATS[ctype] * n, buf, k * element + c * col_stride, *columns[k][c])
    out = decode(one_accessor_doc(bytes(buf), {"bufferView": 0, "componentType": ctype, "type": f"MAT{n}",
                                               "count": count}))
    assert out.shape == (count, n, n)
    for k in range(count):
        for c in range(n):
            for r in range(n):
                assert out[k, r, c] == columns[k][c][r]  # column-major storage -> M[row, col]


def test_mat4_inverse_bind_matrices_are_transposed_from_column_major():
    values = np.arange(16, dtype=np.float32)  # column-major: column 0 is 0,1,2,3
    out = decode(one_accessor_doc(values.tobytes(), {"bufferView": 0, "componentType": 5126, "type": "MAT4",
                                                     "count": 1}))
    assert out[0, 0, 1] == 4.0 and out[0, 1, 0] == 1.0 and out[0, 3, 2] == 11.0


def _sparse_doc(base: bool):
    base_values = np.arange(12, dtype=np.float32).reshape(4, 3)
    indices = np.array([1, 3], dtype=np.uint16)
    values = np.array([[10, 11, 12], [30, 31, 32]], dtype=np.float32)
    blob = base_values.tobytes() + indices.tobytes() + values.tobytes()
    doc = one_accessor_doc(blob, {})
    doc["bufferViews"] = [
        {"buffer": 0, "byteOffset": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 4},
        {"buffer": 0, "byteOffset": 52, "byteLength": 24},
    ]
    acc = {"componentType": 5126, "type": "VEC3", "count": 4,
           "sparse": {"count": 2, "indices": {"bufferView": 1, "componentType": 5123},
                      "values": {"bufferView": 2}}}
    if base:
        acc["bufferView"] = 0
    doc["accessors"] = [acc]
    expected = base_values.astype(np.float64) if base else np.zeros((4, 3))
    expected[1], expected[3] = values
    return doc, expected


@pytest.mark.parametrize("base", [True, False])
def test_sparse_accessor_with_and_without_base_view(base):
    doc, expected = _sparse_doc(base)
    np.testing.assert_array_equal(decode(doc), expected)


def test_sparse_index_out_of_range():
    doc, _ = _sparse_doc(True)
    doc["accessors"][0]["count"] = 3  # sparse index 3 no longer fits
    with pytest.raises(GltfError) as err:
        decode(doc)
    assert (err.value.code, err.value.pointer) == ("ACCESSOR_SPARSE_INDEX_OOB", "/accessors/0/sparse/indices")


def test_sparse_indices_must_increase():
    doc, _ = _sparse_doc(True)
    doc["accessors"][0]["sparse"]["indices"]["componentType"] = 5121  # bytes 01 00 03 00 -> 1, 0
    with pytest.raises(GltfError) as err:
        decode(doc)
    assert (err.value.code, err.value.pointer) == ("ACCESSOR_SPARSE_INDICES_NON_INCREASING",
                                                   "/accessors/0/sparse/indices")


def test_interleaved_views_read_each_attribute():
    pos = np.arange(12, dtype=np.float32).reshape(4, 3)
    nrm = -np.arange(12, dtype=np.float32).reshape(4, 3)
    blob = np.concatenate([pos, nrm], axis=1).tobytes()  # 24-byte interleaved records
    doc = one_accessor_doc(blob, {"bufferView": 0, "componentType": 5126, "type": "VEC3", "count": 4},
                           {"byteStride": 24})
    doc["accessors"].append({"bufferView": 0, "byteOffset": 12, "componentType": 5126, "type": "VEC3", "count": 4})
    np.testing.assert_array_equal(decode(doc, 0), pos)
    np.testing.assert_array_equal(decode(doc, 1), nrm)

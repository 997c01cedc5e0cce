"""KHR_draco_mesh_compression: Draco variants decode to the plain variants' geometry.

Draco quantizes each position to a grid (origin = the attribute's minimum, step = the largest
extent / (2^bits - 1)) and reorders vertices and triangles.  The oracle is the plain variant of
the same model in ../shared/gltf-samples, decoded by the (uncompressed) accessor path: its
positions rounded to the Draco grid must give exactly the decoded triangles (same triangles,
same winding, each corner within half a step per axis), and the triangle counts must agree.
The glTF-Quantized Duck (KHR_mesh_quantization: integer positions and a node transform) is
compared the same way in world space, its grid being the node's scale.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import animkit
from animkit.errors import AnimkitWarning, GltfError

from gltf_files import DATA, SHARED, assert_same_geometry, read_json, world_primitives, write_gltf

PBR = SHARED.parent / "gltf-samples-pbr-draco"


def quiet_load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path, **kw)


def find(name: str, variant: str):
    for base in (DATA, PBR, SHARED):
        path = base / name / variant / f"{name}.gltf"
        if path.exists():
            return path
    return None


def grid_bits(values: np.ndarray, origin: np.ndarray, extent: float) -> tuple[int, float]:
    """The smallest quantization bit count whose grid holds every decoded value (float32)."""
    for bits in range(6, 31):
        step = extent / (2 ** bits - 1)
        q = (values - origin) / step
        if np.abs(q - np.round(q)).max() < 1e-3:
            return bits, step
    raise AssertionError("decoded positions are on no Draco grid")


DRACO = ["Box", "Duck", "CesiumMilkTruck", "WaterBottle"]


@pytest.mark.parametrize("name", DRACO)
def test_draco_matches_plain_variant(name):
    draco_path, plain_path = find(name, "glTF-Draco"), find(name, "glTF")
    if draco_path is None or plain_path is None:
        pytest.skip(f"{name}: a Draco or plain variant is not here (../shared missing)")
    draco, plain = quiet_load(draco_path), quiet_load(plain_path)
    assert "KHR_draco_mesh_compression" in read_json(draco_path)["extensionsRequired"]
    d_prims = [p for m in draco.meshes for p in m.primitives]
    p_prims = [p for m in plain.meshes for p in m.primitives]
    assert [p.indices.shape for p in d_prims] == [p.indices.shape for p in p_prims]  # triangle counts
    for dp, pp in zip(d_prims, p_prims):
        origin = dp.positions.min(axis=0)
        extent = float((dp.positions.max(axis=0) - origin).max())
        bits, step = grid_bits(dp.positions.astype(np.float32), origin, extent)
        va, vb = assert_same_geometry(pp.positions, pp.indices, dp.positions, dp.indices, step)
        # the other compressed attributes follow their corners (Draco quantizes them too)
        for attr, tol in (("normals", 0.02), ("texcoords", 2e-3)):
            a, b = getattr(pp, attr), getattr(dp, attr)
            if attr == "texcoords":
                if not a:
                    continue
                a, b = a[0], b[0]
            np.testing.assert_allclose(b[vb], a[va], atol=tol)
        assert bits <= 16


def test_quantized_duck_matches_plain_after_dequantization():
    quant, plain = find("Duck", "glTF-Quantized"), find("Duck", "glTF")
    if quant is None or plain is None:
        pytest.skip("Duck variants not here (../shared missing)")
    (qpos, qnorm, qtris, m), = world_primitives(quiet_load(quant))
    (ppos, pnorm, ptris, pm), = world_primitives(quiet_load(plain))
    doc = read_json(quant)
    assert doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["componentType"] == 5123
    step = m[0, 0]  # the node's uniform scale dequantizes the integer grid (its translation is the origin)
    va, vb = assert_same_geometry(ppos, ptris, qpos, qtris, step)
    # normals are normalized bytes: within 1/127 per component before renormalization
    n_plain = pnorm[va] @ np.linalg.inv(pm[:3, :3]).T
    n_quant = qnorm[vb] @ np.linalg.inv(m[:3, :3]).T
    n_plain /= np.linalg.norm(n_plain, axis=-1, keepdims=True)
    n_quant /= np.linalg.norm(n_quant, axis=-1, keepdims=True)
    assert np.abs(n_plain - n_quant).max() < 2.0 / 127


def test_draco_errors(tmp_path):
    """A corrupt stream, a wrong attribute id and a count the stream disagrees with are refused."""
    import base64

    path = DATA / "Box" / "glTF-Draco" / "Box.gltf"
    doc = read_json(path)
    blob = (path.parent / doc["buffers"][0]["uri"]).read_bytes()

    def with_blob(data, edit=None):
        d = read_json(path)
        name = f"case{len(list(tmp_path.iterdir()))}.gltf"
        d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
        d["buffers"][0]["byteLength"] = len(data)
        if edit:
            edit(d)
        return write_gltf(tmp_path, d, name)

    ext = ("meshes", 0, "primitives", 0, "extensions", "KHR_draco_mesh_compression")
    ptr = "/" + "/".join(map(str, ext))
    cases = [
        (with_blob(b"DRACO" + bytes(len(blob) - 5)), "KHR_DRACO_MESH_COMPRESSION_INVALID", ptr + "/bufferView"),
        (with_blob(blob, lambda d: d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]
                   ["attributes"].update(POSITION=7)), "KHR_DRACO_MESH_COMPRESSION_INVALID", ptr + "/attributes/POSITION"),
        (with_blob(blob, lambda d: d["accessors"][2].update(count=25)), "KHR_DRACO_MESH_COMPRESSION_INVALID", None),
    ]
    for file, code, pointer in cases:
        with pytest.raises(GltfError) as err:
            quiet_load(file)
        assert err.value.code in (code, "MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT"), str(err.value)
        if pointer:
            assert err.value.pointer == pointer
    with pytest.raises(GltfError) as err:  # the decoded data are charged to the budget
        quiet_load(with_blob(blob), max_bytes=len(blob) + 2000)
    assert err.value.code == "SIZE_LIMIT_EXCEEDED"


def encoded_doc(tmp_path, color_type: int = 5121):
    """A Draco primitive encoded here by DracoPy (order preserved, 14-bit positions, uint8 RGBA
    colours), the accessors describing it; returns the file and the encoder's input."""
    import base64

    import DracoPy

    rng = np.random.default_rng(7)
    points = rng.random((40, 3)).astype(np.float32) * 4 - 2
    faces = rng.integers(0, 40, (30, 3)).astype(np.uint32)
    colors = rng.integers(0, 256, (40, 4)).astype(np.uint8)
    blob = DracoPy.encode(points, faces, quantization_bits=14, preserve_order=True, colors=colors)
    ids = {a["attribute_type"]: a["unique_id"] for a in DracoPy.decode(blob).attributes}  # 0 position, 2 colour
    doc = {
        "asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
        "extensionsRequired": ["KHR_draco_mesh_compression"],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteLength": len(blob)}],
        "accessors": [{"componentType": 5123, "count": 90, "type": "SCALAR"},
                      {"componentType": 5126, "count": 40, "type": "VEC3"},
                      {"componentType": color_type, "normalized": True, "count": 40, "type": "VEC4"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 1, "COLOR_0": 2}, "indices": 0, "extensions": {
            "KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": ids[0], "COLOR_0": ids[2]}}}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
    }
    return write_gltf(tmp_path, doc, f"draco{color_type}.gltf"), points, faces, colors


def test_draco_normalized_integer_attribute(tmp_path):
    """uint8 colours decode by the spec's c / 255, indices and order as encoded, positions within
    half a 14-bit step; an accessor claiming another integer type is refused, not reinterpreted."""
    path, points, faces, colors = encoded_doc(tmp_path)
    prim = quiet_load(path).meshes[0].primitives[0]
    np.testing.assert_array_equal(prim.indices, faces)
    np.testing.assert_array_equal(prim.colors, colors / 255.0)
    step = float((points.max(axis=0) - points.min(axis=0)).max()) / (2 ** 14 - 1)
    assert np.abs(prim.positions - points).max() <= step / 2 * (1 + 1e-3)
    with pytest.raises(GltfError) as err:
        quiet_load(encoded_doc(tmp_path, 5123)[0])
    assert (err.value.code, err.value.pointer) == (
        "KHR_DRACO_MESH_COMPRESSION_INVALID", "/meshes/0/primitives/0/extensions/KHR_draco_mesh_compression/attributes/COLOR_0")

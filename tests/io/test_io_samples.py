"""Every copied sample loads; variants agree; counts and min/max match the JSON."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from PIL import Image

import animkit
from animkit.errors import AnimkitWarning, GltfError

from gltf_files import DATA, SHARED, glb_json, read_json, sample

SAMPLES = sorted(p for p in DATA.rglob("*") if p.suffix in (".gltf", ".glb") and "golden" not in p.parts)
VARIANTS = ("glTF", "glTF-Binary", "glTF-Embedded")
MULTI = sorted({p.parent.parent.name for p in SAMPLES if p.parent.name in VARIANTS
                and sum((p.parent.parent / v).is_dir() for v in VARIANTS) > 1})


def quiet_load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path, **kw)


def expected_triangles(mode: int, n: int) -> int:
    return {4: n // 3, 5: max(n - 2, 0), 6: max(n - 2, 0)}.get(mode, 0)


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: str(p.relative_to(DATA)))
def test_sample_loads_and_matches_json(path):
    asset = quiet_load(path)
    doc = read_json(path) if path.suffix == ".gltf" else glb_json(path)
    assert asset.scene.n_nodes == len(doc.get("nodes", []))
    assert len(asset.meshes) == len(doc.get("meshes", []))
    assert len(asset.clips) == len(doc.get("animations", []))
    accessors = doc.get("accessors", [])
    for m, mesh in enumerate(doc.get("meshes", [])):
        for j, prim in enumerate(mesh["primitives"]):
            got = asset.meshes[m].primitives[j]
            pos = accessors[prim["attributes"]["POSITION"]]
            n = accessors[prim["indices"]]["count"] if "indices" in prim else pos["count"]
            assert got.indices.shape == (expected_triangles(prim.get("mode", 4), n), 3)
            assert got.positions.shape == (pos["count"], 3)
            # (a Draco stream decodes to quantized positions; its accessors' min/max are the originals')
            draco = "KHR_draco_mesh_compression" in prim.get("extensions", {})
            if "min" in pos and not pos.get("normalized") and pos["componentType"] == 5126 and not draco:
                np.testing.assert_allclose(got.positions.min(axis=0), pos["min"], rtol=1e-6, atol=1e-6)
                np.testing.assert_allclose(got.positions.max(axis=0), pos["max"], rtol=1e-6, atol=1e-6)
            if got.indices.size:
                assert got.indices.dtype == np.int32 and got.indices.max() < pos["count"]


def _arrays(asset):
    """Every decoded array of an asset, in a fixed order, for comparing variants."""
    out = [asset.scene.translation, asset.scene.rotation, asset.scene.scale, asset.scene.world_matrices()]
    for mesh in asset.meshes:
        out.append(mesh.weights)
        for p in mesh.primitives:
            out += [p.positions, p.indices] + p.texcoords
            out += [a for a in (p.normals, p.colors, p.joints, p.weights, p.lines, p.points) if a is not None]
            out += [t[k] for t in p.targets for k in sorted(t)]
    for _, tracks in asset.animations:
        out += [a for t in tracks for a in (t.times, t.values)]
    out += [s.inverse_bind_matrices for s in asset.skins] + list(asset.images)
    return out


@pytest.mark.parametrize("name", MULTI)
def test_variants_decode_identically(name):
    loaded = [quiet_load(sample(name, v)) for v in VARIANTS if (DATA / name / v).is_dir()]
    reference = _arrays(loaded[0])
    for other in loaded[1:]:
        arrays = _arrays(other)
        assert len(arrays) == len(reference)
        for a, b in zip(reference, arrays):
            # node TRS comes from JSON text, which exporters print with different last digits
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)


def test_percent_encoded_uris_resolve():
    asset = quiet_load(sample("Box With Spaces"))
    assert len(asset.images) == 3 and all(img.ndim == 3 and img.shape[2] == 4 for img in asset.images)


def test_mesh_primitive_modes():
    asset = quiet_load(sample("MeshPrimitiveModes"))
    prims = [m.primitives[0] for m in asset.meshes]
    assert [p.mode for p in prims] == [0, 1, 2, 3, 4, 5, 6]
    assert prims[0].points.shape == (7,) and prims[0].indices.shape == (0, 3)
    assert prims[1].lines.shape == (6, 2)  # 12 indices -> 6 segments
    assert prims[2].lines.shape == (7, 2)  # loop of 7 closes back to the first
    assert prims[3].lines.shape == (6, 2)  # strip of 7
    doc = read_json(sample("MeshPrimitiveModes"))
    strip_ptr = doc["meshes"][5]["primitives"][0]["indices"]
    fan_ptr = doc["meshes"][6]["primitives"][0]["indices"]
    strip = asset.meshes[5].primitives[0]
    fan = asset.meshes[6].primitives[0]
    assert strip.indices.shape == (doc["accessors"][strip_ptr]["count"] - 2, 3)
    assert fan.indices.shape == (doc["accessors"][fan_ptr]["count"] - 2, 3)


def test_strip_and_fan_winding():
    from animkit.io.meshes import triangulate

    tri, _, _ = triangulate(5, np.array([10, 11, 12, 13, 14]))
    # OpenGL: odd triangles swap their first two vertices to keep a consistent winding.
    np.testing.assert_array_equal(tri, [[10, 11, 12], [12, 11, 13], [12, 13, 14]])
    tri, _, _ = triangulate(6, np.array([10, 11, 12, 13]))
    np.testing.assert_array_equal(tri, [[10, 11, 12], [10, 12, 13]])


def test_non_indexed_triangle():
    prim = quiet_load(sample("TriangleWithoutIndices")).meshes[0].primitives[0]
    np.testing.assert_array_equal(prim.indices, [[0, 1, 2]])


def test_vertex_colors_get_alpha():
    asset = quiet_load(sample("BoxVertexColors"))
    colors = asset.meshes[0].primitives[0].colors
    assert colors.shape[1] == 4 and np.all((colors >= 0) & (colors <= 1))


def test_sparse_sample_positions():
    """SimpleSparseAccessor: the sparse values replace y of the listed vertices (read from the file)."""
    import base64
    doc = read_json(sample("SimpleSparseAccessor", "glTF-Embedded"))
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    views = doc["bufferViews"]

    def floats(view, off, n):
        v = views[view]
        return np.frombuffer(blob, dtype="<f4", count=n, offset=v.get("byteOffset", 0) + off)

    base = floats(acc["bufferView"], acc.get("byteOffset", 0), acc["count"] * 3).reshape(-1, 3).astype(float)
    sp = acc["sparse"]
    iv = views[sp["indices"]["bufferView"]]
    dt = {5121: "<u1", 5123: "<u2", 5125: "<u4"}[sp["indices"]["componentType"]]
    idx = np.frombuffer(blob, dtype=dt, count=sp["count"], offset=iv.get("byteOffset", 0)
                        + sp["indices"].get("byteOffset", 0))
    base[idx] = floats(sp["values"]["bufferView"], sp["values"].get("byteOffset", 0), sp["count"] * 3).reshape(-1, 3)
    np.testing.assert_array_equal(quiet_load(sample("SimpleSparseAccessor")).meshes[0].primitives[0].positions, base)


def test_textures_rgba_top_row_first():
    path = sample("BoxTextured")
    asset = quiet_load(path)
    uri = read_json(path)["images"][0]["uri"]
    ref = np.asarray(Image.open(path.parent / uri).convert("RGBA"))
    np.testing.assert_array_equal(asset.textures[0].image, ref)
    assert asset.textures[0].image.dtype == np.uint8 and not asset.textures[0].image.flags.writeable


def test_cameras_follow_the_json():
    asset = quiet_load(sample("Cameras"))
    persp, ortho = asset.cameras
    assert (persp.type, persp.yfov, persp.aspect_ratio, persp.znear, persp.zfar) == ("perspective", 0.7, 1.0, 0.01, 100)
    assert (ortho.type, ortho.xmag, ortho.ymag) == ("orthographic", 1.0, 1.0)
    # glTF spec, "Projection Matrices": finite perspective
    f = 1 / np.tan(0.35)
    n, z = 0.01, 100.0
    expected = np.array([[f, 0, 0, 0], [0, f, 0, 0], [0, 0, (z + n) / (n - z), 2 * z * n / (n - z)], [0, 0, -1, 0]])
    np.testing.assert_allclose(persp.projection(), expected, rtol=1e-12)
    expected = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2 / (n - z), (z + n) / (n - z)], [0, 0, 0, 1]])
    np.testing.assert_allclose(ortho.projection(), expected, rtol=1e-12)


def test_infinite_far_plane_when_zfar_absent(tmp_path):
    from gltf_files import embedded, write_gltf

    doc = embedded("Cameras")
    del doc["cameras"][0]["perspective"]["zfar"]
    cam = quiet_load(write_gltf(tmp_path, doc)).cameras[0]
    assert cam.zfar is None
    p = cam.projection(aspect=2.0)
    np.testing.assert_allclose(p[2], [0, 0, -1, -2 * 0.01])  # spec: infinite projection row
    np.testing.assert_allclose(p[0, 0], 1 / (2.0 * np.tan(0.35)))


def test_skins_and_default_inverse_bind_matrices(tmp_path):
    from gltf_files import embedded, write_gltf

    asset = quiet_load(sample("SimpleSkin"))
    doc = read_json(sample("SimpleSkin"))
    np.testing.assert_array_equal(asset.skins[0].joints, doc["skins"][0]["joints"])
    doc = embedded("SimpleSkin")
    del doc["skins"][0]["inverseBindMatrices"]
    skin = quiet_load(write_gltf(tmp_path, doc)).skins[0]
    np.testing.assert_array_equal(skin.inverse_bind_matrices, np.tile(np.eye(4), (len(skin.joints), 1, 1)))


def test_multiple_scenes():
    asset = quiet_load(sample("MultipleScenes"))
    assert asset.default_scene == 1
    assert [s.tolist() for s in asset.scenes] == [[0], [1]]
    np.testing.assert_array_equal(asset.scene_nodes(), [1])
    assert quiet_load(sample("MultipleScenes"), scene=0).default_scene == 0


def test_animations_become_clips():
    asset = quiet_load(sample("BoxAnimated", "glTF-Binary"))
    doc = read_json(sample("BoxAnimated"))
    assert len(asset.clips) == 1 and asset.clips[0].name == asset.animations[0][0]
    tracks = asset.animations[0][1]
    assert [(t.node, t.path) for t in tracks] == [(c["target"]["node"], c["target"]["path"])
                                                  for c in doc["animations"][0]["channels"]]
    for t, ch in zip(tracks, doc["animations"][0]["channels"]):
        inp = doc["accessors"][doc["animations"][0]["samplers"][ch["sampler"]]["input"]]
        assert t.times.shape == (inp["count"],)
        np.testing.assert_allclose([t.times[0], t.times[-1]], [inp["min"][0], inp["max"][0]], rtol=1e-6)


def test_non_unit_rotation_keys_are_renormalized_with_a_warning():
    with pytest.warns(AnimkitWarning, match="not unit"):
        asset = animkit.load(sample("SimpleSkin"))
    assert any("not unit" in w for w in asset.warnings)
    q = asset.animations[0][1]
    for t in q:
        if t.path == "rotation":
            np.testing.assert_allclose(np.linalg.norm(t.values, axis=-1), 1.0, rtol=1e-12)


def test_extensions_listed():
    asset = quiet_load(sample("SimpleInstancing"))
    assert "EXT_mesh_gpu_instancing" in asset.extensions_used
    assert asset.extensions_ignored == []  # implemented: asset.instances (tests/io/test_io_extensions.py)


SHARED_DIRS = [SHARED, SHARED.parent / "gltf-samples-pbr-draco"]
SHARED_FILES = sorted(p for d in SHARED_DIRS if d.is_dir() for p in d.rglob("*") if p.suffix in (".gltf", ".glb"))


@pytest.mark.skipif(not SHARED_FILES, reason="../shared/gltf-samples not present")
def test_every_shared_sample_loads():
    """Every file of ../shared/gltf-samples and ../shared/gltf-samples-pbr-draco (Draco,
    quantized, PBR-extension samples) loads."""
    assert any("gltf-samples-pbr-draco" in str(p) for p in SHARED_FILES) or not SHARED_DIRS[1].is_dir()
    failures = []
    for path in SHARED_FILES:
        try:
            quiet_load(path)
        except GltfError as exc:
            # Compatibility_05 requires a made-up extension on purpose: refusing it is right.
            if not (path.name == "Compatibility_05.gltf" and exc.code == "UNSUPPORTED_EXTENSION"):
                failures.append(f"{path}: {exc}")
    assert not failures

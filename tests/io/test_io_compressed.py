"""EXT_meshopt_compression and EXT_texture_webp variants (tests/data/*/glTF-Meshopt, glTF-WebP,
made by tests/data/make_compressed_variants.sh with glTF-Transform's CLI) load and match.

meshopt: every decoded array is bit-identical to the same file decoded by meshoptimizer's own
JavaScript decoder (tests/node/meshopt_decode.mjs writes it uncompressed), and matches the
source sample within the documented error of what glTF-Transform's ``meshopt`` stores:
positions on a 14-bit grid, rotation keys through the 16-bit QUATERNION filter, translation
keys through the EXPONENTIAL filter with 12-bit mantissas.  WebP (lossless): exactly the
source PNG's pixels.
"""

from __future__ import annotations

import shutil
import subprocess
import warnings

import numpy as np
import pytest
from PIL import Image

import animkit
from animkit.errors import AnimkitWarning, GltfError

from gltf_files import NODE_DIR, assert_same_geometry, glb_bytes, glb_json, sample, world_primitives

MESHOPT = ["BoxAnimated", "AnimatedMorphCube"]
HAVE_TRANSFORM = shutil.which("node") is not None and (NODE_DIR / "node_modules" / "@gltf-transform" / "core").is_dir()


def quiet_load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path, **kw)


def decoded_arrays(asset) -> list:
    out = [asset.scene.world_matrices()]
    for mesh in asset.meshes:
        for p in mesh.primitives:
            out += [p.positions, p.indices] + p.texcoords
            out += [a for a in (p.normals, p.colors, p.joints, p.weights) if a is not None]
            out += [t[k] for t in p.targets for k in sorted(t)]
    out += [a for _, tracks in asset.animations for t in tracks for a in (t.times, t.values)]
    return out


@pytest.mark.parametrize("name", MESHOPT)
def test_meshopt_file_is_compressed(name):
    doc = glb_json(sample(name, "glTF-Meshopt", ".glb"))
    assert "EXT_meshopt_compression" in doc["extensionsRequired"]
    filters = {v["extensions"]["EXT_meshopt_compression"].get("filter", "NONE")
               for v in doc["bufferViews"] if "extensions" in v}
    fallback = [b for b in doc["buffers"] if b.get("extensions", {}).get("EXT_meshopt_compression", {}).get("fallback")]
    assert fallback and all("uri" not in b for b in fallback)  # no data: the fallback-buffer rule
    if name == "BoxAnimated":
        assert filters == {"NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"}


@pytest.mark.skipif(not HAVE_TRANSFORM, reason="node or tests/node/node_modules missing")
@pytest.mark.parametrize("name", MESHOPT)
def test_meshopt_bit_exact_with_meshoptimizer_js(tmp_path, name):
    src = sample(name, "glTF-Meshopt", ".glb")
    out = tmp_path / f"{name}.glb"
    subprocess.run(["node", str(NODE_DIR / "meshopt_decode.mjs"), str(src), str(out)], check=True, timeout=60,
                   capture_output=True)
    assert "EXT_meshopt_compression" not in glb_json(out).get("extensionsUsed", [])
    ours, theirs = decoded_arrays(quiet_load(src)), decoded_arrays(quiet_load(out))
    assert len(ours) == len(theirs)
    for a, b in zip(ours, theirs):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", MESHOPT)
def test_meshopt_matches_source_within_quantization(name):
    ours, source = quiet_load(sample(name, "glTF-Meshopt", ".glb")), quiet_load(sample(name, "glTF-Binary"))
    assert [p.indices.shape for m in ours.meshes for p in m.primitives] == \
           [p.indices.shape for m in source.meshes for p in m.primitives]
    for (pos, _, tris, m), (spos, _, stris, _) in zip(world_primitives(ours), world_primitives(source)):
        # int16 positions on a 14-bit grid: 4 units of the node's dequantization scale / 32767
        grid = 4 * np.linalg.norm(m[:3, 0]) / 32767
        assert_same_geometry(spos, stris, pos, tris, 2 * grid)  # within one grid step per axis
    for (_, tracks), (_, stracks) in zip(ours.animations, source.animations):
        for t, s in zip(tracks, stracks):
            assert (t.node, t.path, t.interpolation) == (s.node, s.path, s.interpolation)
            np.testing.assert_array_equal(t.times, s.times)
            if t.path == "rotation":  # q and -q are one rotation; 16-bit components in [-1/sqrt2, 1/sqrt2]
                sign = np.sign(np.sum(t.values * s.values, axis=-1, keepdims=True))
                np.testing.assert_allclose(t.values, sign * s.values, atol=2.0 ** -15)
            elif t.path in ("translation", "scale"):  # 12-bit mantissas: relative error 2^-12
                np.testing.assert_allclose(t.values, s.values, rtol=2.0 ** -12, atol=0)
            else:
                np.testing.assert_allclose(t.values, s.values, atol=1e-6)


def test_meshopt_errors(tmp_path):
    """A corrupt stream, a count that does not fill the view and compressed data whose own buffer
    is missing are refused with their codes."""
    path = sample("BoxAnimated", "glTF-Meshopt", ".glb")
    doc = glb_json(path)
    data = path.read_bytes()
    js_len = int.from_bytes(data[12:16], "little")
    binary = data[20 + js_len + 8:]
    v = next(i for i, view in enumerate(doc["bufferViews"]) if view.get("extensions", {}).get(
        "EXT_meshopt_compression", {}).get("mode") == "TRIANGLES")
    ext = doc["bufferViews"][v]["extensions"]["EXT_meshopt_compression"]
    ptr = f"/bufferViews/{v}/extensions/EXT_meshopt_compression"

    def load(edit, bin_bytes=binary):
        d = glb_json(path)
        edit(d["bufferViews"][v]["extensions"]["EXT_meshopt_compression"], d)
        file = tmp_path / f"case{len(list(tmp_path.iterdir()))}.glb"
        file.write_bytes(glb_bytes(d, bin_bytes))
        with pytest.raises(GltfError) as err:
            quiet_load(file)
        return err.value

    corrupt = bytearray(binary)
    corrupt[ext.get("byteOffset", 0):ext.get("byteOffset", 0) + ext["byteLength"]] = bytes(ext["byteLength"])
    assert load(lambda e, d: None, bytes(corrupt)).code == "EXT_MESHOPT_COMPRESSION_INVALID"
    assert (load(lambda e, d: e.update(count=e["count"] - 3)).pointer, ) == (ptr + "/count", )
    err = load(lambda e, d: e.update(buffer=1))  # buffer 1 is the fallback: it has no data
    assert err.code == "BUFFER_MISSING_GLB_DATA" and err.pointer == "/buffers/1"


def test_webp_lossless_pixels_equal_the_png_source():
    webp, png = sample("BoxTextured", "glTF-WebP", ".glb"), sample("BoxTextured", "glTF")
    doc = glb_json(webp)
    assert doc["images"][0]["mimeType"] == "image/webp" and "EXT_texture_webp" in doc["extensionsRequired"]
    ours = quiet_load(webp)
    source = np.asarray(Image.open(png.parent / "CesiumLogoFlat.png").convert("RGBA"))
    assert ours.textures[0].source == doc["textures"][0]["extensions"]["EXT_texture_webp"]["source"]
    np.testing.assert_array_equal(ours.textures[0].image, source)
    np.testing.assert_array_equal(ours.meshes[0].primitives[0].positions,
                                  quiet_load(png).meshes[0].primitives[0].positions)

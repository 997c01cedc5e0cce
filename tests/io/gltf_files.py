"""Helpers for the io tests: sample paths, and writing small or mutated glTF files."""

from __future__ import annotations

import base64
import copy
import json
import shutil
import struct
import subprocess
import urllib.parse
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "data"
SHARED = Path(__file__).resolve().parents[3] / "shared" / "gltf-samples"


def sample(name: str, variant: str = "glTF", ext: str | None = None) -> Path:
    """Path of ``tests/data/<name>/<variant>/<name>.gltf|.glb``."""
    folder = DATA / name / variant
    if ext is None:
        ext = ".glb" if variant == "glTF-Binary" else ".gltf"
    return folder / f"{name}{ext}"


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def glb_json(path: Path) -> dict:
    """The JSON chunk of a GLB file (the spec's layout: 12-byte header, then the JSON chunk)."""
    data = Path(path).read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + length])


def embedded(name: str) -> dict:
    """The JSON of a sample's glTF-Embedded variant (buffers as data: URIs), as a fresh dict."""
    return copy.deepcopy(read_json(sample(name, "glTF-Embedded")))


def write_gltf(folder: Path, doc: dict, name: str = "asset.gltf") -> Path:
    path = Path(folder) / name
    path.write_text(json.dumps(doc))
    return path


def data_uri(data: bytes, mime: str = "application/octet-stream") -> str:
    return f"data:{mime};base64," + base64.b64encode(data).decode()


def glb_bytes(doc: dict, binary: bytes | None) -> bytes:
    """A GLB file made by the spec's layout (12-byte header, padded JSON and BIN chunks)."""
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    out = struct.pack("<II", len(js), 0x4E4F534A) + js
    if binary is not None:
        binary = binary + b"\0" * (-len(binary) % 4)
        out += struct.pack("<II", len(binary), 0x004E4942) + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(out)) + out


def one_accessor_doc(binary: bytes, accessor: dict, view: dict | None = None, extra: dict | None = None) -> dict:
    """A document with one buffer (embedded), one buffer view over all of it, one accessor."""
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(binary), "uri": data_uri(binary)}],
        "bufferViews": [dict({"buffer": 0, "byteLength": len(binary)}, **(view or {}))],
        "accessors": [accessor],
    }
    doc.update(extra or {})
    return doc


NODE_DIR = Path(__file__).resolve().parents[1] / "node"
HAVE_THREE = shutil.which("node") is not None and (NODE_DIR / "node_modules" / "three").is_dir()
needs_three = pytest.mark.skipif(not HAVE_THREE, reason="node or tests/node/node_modules (three) missing")


def self_contained(path: Path) -> dict:
    """The JSON of a .gltf with its external buffers inlined as data: URIs and its images removed
    (for oracles that read one file and decode no pixels: tests/node/three_sample.mjs)."""
    doc = read_json(path)
    for buf in doc.get("buffers", []):
        if "uri" in buf and not buf["uri"].startswith("data:"):
            buf["uri"] = data_uri((Path(path).parent / urllib.parse.unquote(buf["uri"])).read_bytes())
    for key in ("images", "textures", "samplers"):
        doc.pop(key, None)
    for mat in doc.get("materials", []):
        mat.pop("pbrMetallicRoughness", None)
        for key in ("normalTexture", "occlusionTexture", "emissiveTexture"):
            mat.pop(key, None)
    return doc


def three_sample(path: Path, clip: int = 0, times=()) -> dict:
    """What three.js r187 (GLTFLoader + AnimationMixer) makes of a self-contained glTF: see
    tests/node/three_sample.mjs for the JSON layout."""
    out = subprocess.run(["node", str(NODE_DIR / "three_sample.mjs"), str(path), str(clip), json.dumps(list(times))],
                         capture_output=True, text=True, timeout=60, check=True)
    return json.loads(out.stdout)


def canonical_triangles(ids: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangles as sorted (M, 3) rows of corner ids, each rotated to start at its smallest id
    (winding kept), and the (M, 3) vertex indices in the same order."""
    corners = ids[triangles]
    order = (np.argmin(corners, axis=1)[:, None] + np.arange(3)) % 3
    rows = np.take_along_axis(corners, order, axis=1)
    verts = np.take_along_axis(triangles, order, axis=1)
    sort = np.lexsort(rows.T[::-1])
    return rows[sort], verts[sort]


def assert_same_geometry(plain_pos, plain_tris, grid_pos, grid_tris, step):
    """Every grid vertex is within half a step (per axis) of a plain position, and mapping the
    grid triangles' corners to those positions gives exactly the plain triangles."""
    from scipy.spatial import cKDTree

    unique, plain_ids = np.unique(plain_pos, axis=0, return_inverse=True)
    dist, grid_ids = cKDTree(unique).query(grid_pos, p=np.inf)
    assert dist.max() <= 0.5 * step * (1 + 1e-4) + 1e-6 * np.abs(unique).max()
    rows_a, verts_a = canonical_triangles(plain_ids.reshape(-1), plain_tris)
    rows_b, verts_b = canonical_triangles(grid_ids, grid_tris)
    np.testing.assert_array_equal(rows_a, rows_b)
    return verts_a, verts_b


def world_primitives(asset):
    """(world positions, normals, triangles, world matrix) of every drawn primitive, by mesh index
    (files that moved a mesh to another node still pair up)."""
    world = asset.scene.world_matrices()
    out = []
    order = np.argsort(asset.scene.mesh, kind="stable")
    for node in order[asset.scene.mesh[order] >= 0]:
        for p in asset.meshes[asset.scene.mesh[node]].primitives:
            m = world[node]
            pos = p.positions @ m[:3, :3].T + m[:3, 3]
            out.append((pos, p.normals, p.indices, m))
    return out

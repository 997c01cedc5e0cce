"""Helpers for the io tests: sample paths, and writing small or mutated glTF files."""

from __future__ import annotations

import base64
import copy
import json
import struct
from pathlib import Path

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

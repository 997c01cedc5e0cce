"""Writes the small validator-style files of tests/io/test_io_lenient.py: python tests/io/lenient/make_cases.py

Each file holds one thing viewers accept and animkit repairs with a warning (or one thing that
stays an error), on top of the Triangle sample (tests/data/Triangle, with its license).  They
live beside the test, not in tests/data, so the tests that walk every sample do not load them.
"""

from __future__ import annotations

import base64
import copy
import json
import struct
import urllib.parse
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TRIANGLE = json.loads((HERE.parents[1] / "data" / "Triangle" / "glTF-Embedded" / "Triangle.gltf").read_text())


def data_uri(blob: bytes) -> str:
    return "data:application/octet-stream;base64," + base64.b64encode(blob).decode()


def glb(doc: dict, binary: bytes) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942) + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


def triangle() -> tuple[dict, bytes]:
    doc = copy.deepcopy(TRIANGLE)
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    return doc, blob


def repeated_key_times() -> dict:
    """Four nodes, one channel each, with repeated key times (three.js plays them as jumps)."""
    blob, views, accessors = b"", [], []

    def add(array, atype):
        nonlocal blob
        array = np.asarray(array, dtype=np.float32)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": array.nbytes})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "type": atype,
                          "count": array.shape[0] if atype == "SCALAR" else array.size // {"VEC3": 3, "VEC4": 4}[atype]})
        if atype == "SCALAR":
            accessors[-1].update(min=[float(array.min())], max=[float(array.max())])
        blob += array.tobytes()
        return len(accessors) - 1

    q = lambda angle: [0.0, np.sin(angle / 2), 0.0, np.cos(angle / 2)]  # about y
    samplers = [
        ("translation", "LINEAR", [0, 1, 1, 2, 3, 3], [[0, 0, 0], [1, 0, 0], [5, 0, 0], [6, 1, 0], [7, 0, 0], [9, 0, 2]]),
        ("rotation", "LINEAR", [0, 0, 1, 2, 2, 2, 3], [q(0.1), q(0.2), q(0.8), q(1.2), q(2.0), q(2.2), q(2.6)]),
        ("scale", "STEP", [0, 1, 1, 2], [[1, 1, 1], [2, 2, 2], [3, 1, 3], [4, 4, 4]]),
        ("translation", "CUBICSPLINE", [0, 1, 1, 2],
         [[0, 1, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [0, 0, 2], [3, 3, 0], [1, 0, 0],
          [0, 1, 0], [4, 4, 4], [0, 0, 0]]),
    ]
    channels, gl_samplers = [], []
    for node, (path, interpolation, times, values) in enumerate(samplers):
        atype = "VEC4" if path == "rotation" else "VEC3"
        gl_samplers.append({"input": add(times, "SCALAR"), "output": add(values, atype), "interpolation": interpolation})
        channels.append({"sampler": node, "target": {"node": node, "path": path}})
    return {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0, 1, 2, 3]}], "nodes": [{}, {}, {}, {}],
            "buffers": [{"byteLength": len(blob), "uri": data_uri(blob)}], "bufferViews": views,
            "accessors": accessors, "animations": [{"channels": channels, "samplers": gl_samplers}]}


def main() -> None:
    out = {}
    out["repeated_key_times.gltf"] = json.dumps(repeated_key_times())
    doc = repeated_key_times()  # strict everywhere: times that go back
    doc["buffers"][0]["uri"] = data_uri(base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1]).replace(
        np.float32(3).tobytes() * 2, np.float32(3).tobytes() + np.float32(2.5).tobytes(), 1))
    out["decreasing_key_times.gltf"] = json.dumps(doc)

    doc, blob = triangle()
    del doc["buffers"][0]["uri"]
    data = glb(doc, blob)
    out["glb_trailing_bytes.glb"] = data + b"\0" * 8  # padding after the declared length
    out["glb_too_short.glb"] = data[:-4]  # declared length past the end: strict

    doc, blob = triangle()
    doc["meshes"][0]["primitives"].append({"attributes": {}, "mode": 0})
    out["primitive_without_position.gltf"] = json.dumps(doc)

    doc, blob = triangle()
    doc["buffers"][0]["uri"] = "data:application/octet-stream," + urllib.parse.quote_from_bytes(blob)
    out["data_uri_not_base64.gltf"] = json.dumps(doc)
    doc["buffers"][0]["uri"] = "data:application/octet-stream," + urllib.parse.quote_from_bytes(blob[:-4])
    out["data_uri_not_base64_short.gltf"] = json.dumps(doc)  # fewer bytes than byteLength: strict

    doc, blob = triangle()
    doc["buffers"].append({"byteLength": 64})  # no uri in a .gltf: no data, and nothing reads it
    out["buffer_without_data_unread.gltf"] = json.dumps(doc)
    doc["bufferViews"].append({"buffer": 1, "byteLength": 36})
    doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["bufferView"] = len(doc["bufferViews"]) - 1
    out["buffer_without_data_read.gltf"] = json.dumps(doc)  # strict: the positions would be guessed

    doc, blob = triangle()
    doc["images"] = [{"uri": "missing.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    doc["meshes"][0]["primitives"][0]["material"] = 0
    out["image_missing.gltf"] = json.dumps(doc)

    doc["images"] = [{"uri": "texture.ktx2", "mimeType": "image/ktx2"}]
    doc["textures"] = [{"extensions": {"KHR_texture_basisu": {"source": 0}}}]
    doc["extensionsUsed"] = ["KHR_texture_basisu"]
    out["basisu_without_fallback.gltf"] = json.dumps(doc)
    doc["extensionsRequired"] = ["KHR_texture_basisu"]
    out["basisu_required.gltf"] = json.dumps(doc)  # strict: no KTX2 decoder

    doc, blob = triangle()
    doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 3.5, "znear": 0.1}}]
    doc["nodes"].append({"camera": 0, "translation": [0, 0, 3]})
    doc["scenes"][0]["nodes"].append(1)
    out["camera_yfov_over_pi.gltf"] = json.dumps(doc)

    for name, data in out.items():
        (HERE / name).write_bytes(data if isinstance(data, bytes) else data.encode())


if __name__ == "__main__":
    main()

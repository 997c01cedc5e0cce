"""Independent reader of the KHR_animation_pointer test files (tests/data/pointer): json + base64 +
numpy, no animkit; and the files' generator module, ``gen``.
"""

from __future__ import annotations

import base64
import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np

POINTER_DIR = Path(__file__).resolve().parent.parent / "data" / "pointer"
_spec = importlib.util.spec_from_file_location("make_pointer_files", POINTER_DIR / "make_pointer_files.py")
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)

_DTYPES = {5121: np.uint8, 5123: np.uint16, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


class RawDoc:
    """A generated .gltf (embedded data URI) or .glb read with json + numpy only."""

    def __init__(self, path: Path):
        data = path.read_bytes()
        if data[:4] == b"glTF":
            n = int.from_bytes(data[12:16], "little")
            self.json = json.loads(data[20:20 + n])
            self.bin = data[20 + n + 8:]
        else:
            self.json = json.loads(data)
            buffers = self.json.get("buffers", [])
            uri = buffers[0].get("uri", "") if buffers else ""
            self.bin = base64.b64decode(uri.split(",", 1)[1]) if uri.startswith("data:") else None

    def accessor(self, index: int) -> np.ndarray:
        acc = self.json["accessors"][index]
        view = self.json["bufferViews"][acc["bufferView"]]
        n = _NCOMP[acc["type"]]
        out = np.frombuffer(self.bin, dtype=_DTYPES[acc["componentType"]], count=acc["count"] * n,
                            offset=view.get("byteOffset", 0) + acc.get("byteOffset", 0))
        return out.astype(np.float64).reshape(acc["count"], n)

    def channels(self, animation: int):
        """(channel index, pointer or None, path, node, raw track) of every channel."""
        anim = self.json["animations"][animation]
        for c, ch in enumerate(anim["channels"]):
            s = anim["samplers"][ch["sampler"]]
            times = self.accessor(s["input"])[:, 0]
            values = self.accessor(s["output"])
            interp = s.get("interpolation", "LINEAR")
            per_key = values.size // (times.size * (3 if interp == "CUBICSPLINE" else 1))
            values = values.reshape((times.size, 3, per_key) if interp == "CUBICSPLINE" else (times.size, per_key))
            tgt = ch["target"]
            pointer = tgt.get("extensions", {}).get("KHR_animation_pointer", {}).get("pointer")
            path = "rotation" if pointer and pointer.endswith("/rotation") and pointer.startswith("/nodes") \
                else tgt["path"]
            yield c, pointer, path, tgt.get("node"), SimpleNamespace(path=path, times=times, values=values,
                                                                      interpolation=interp)

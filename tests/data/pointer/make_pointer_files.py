"""Generator of the KHR_animation_pointer test files in this folder.

``python tests/data/pointer/make_pointer_files.py [OUTDIR]`` writes them (default: this folder);
the output is deterministic (plain JSON, buffers embedded as base64 ``data:`` URIs), and
``tests/anim/test_pointer.py`` checks the committed files equal a fresh run.  ``Doc.glb()``
gives the binary form (the tests write ``color_step`` as GLB to a temporary folder).

Files (cube = unit cube at the origin, camera 0 at z = 3 looking down -Z, 40° yfov):

* ``color_step.gltf``: an unlit cube whose baseColorFactor steps through
  four colours at t = 0, 1, 2, 3 (STEP), plus its emissive factor and alpha cutoff (LINEAR);
  every channel is a pointer, and the alpha cutoff key times end at 4 s (the clip's duration).
* ``texture_transform.gltf``: a textured quad, baseColorTexture KHR_texture_transform offset
  (LINEAR), rotation and scale (CUBICSPLINE).
* ``camera_zoom.gltf``: camera 0 yfov from 40° to 20° (LINEAR), znear (CUBICSPLINE); camera 1
  orthographic xmag / ymag (LINEAR); the cube's KHR_materials_emissive_strength (LINEAR).
* ``light_ramp.gltf``: a KHR_lights_punctual spot light: intensity ramp (LINEAR), colour
  (STEP), range (LINEAR), cone angles (CUBICSPLINE); a directional light along -Z (onto the
  cube's front face, which the spot's cone never reaches) ramps from 2 to 0.5 between 1 and 2 s.
* ``visibility.gltf``: a parent cube (node 0, left) with a child cube (node 1, right) and a
  third cube (node 2, centre, not under node 0); node 0's KHR_node_visibility ``visible``
  toggles false at 1 s and true again at 2 s (STEP, unsigned bytes); node 2 starts hidden.
* ``rotation_pointer.gltf``: animation 0 rotates node 0 by ``path: rotation``, animation 1 by
  ``/nodes/0/rotation`` with the same sampler data (LINEAR and a CUBICSPLINE translation by
  pointer); animation 2 animates morph weights by ``/meshes/0/weights``, ``/nodes/1/weights/1``.
* ``invalid_pointers.gltf``: one valid channel (baseColorFactor) and one channel per kind of
  invalid pointer (see ``INVALID`` below).
"""

from __future__ import annotations

import base64
import json
import math
import struct
import sys
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
_FLOAT, _UBYTE = 5126, 5121
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
TT = "extensions/KHR_texture_transform"
BASE_TT = f"/materials/0/pbrMetallicRoughness/baseColorTexture/{TT}"

#: Channel pointer -> expected warning code, for invalid_pointers.gltf (channel k+1 is INVALID[k]).
INVALID = [
    ("/foo/0/bar", "ANIMATION_POINTER_UNKNOWN_OBJECT"),
    ("/materials/0/pbrMetallicRoughness/roughnessFactor", "ANIMATION_POINTER_TYPE_MISMATCH"),  # VEC3 output
    ("/materials/5/alphaCutoff", "ANIMATION_POINTER_INDEX_OUT_OF_RANGE"),
    ("/materials/0/alphaMode", "ANIMATION_POINTER_NOT_ANIMATABLE"),
    ("/nodes/0/matrix", "ANIMATION_POINTER_NOT_ANIMATABLE"),
    ("/cameras/0/perspective/zfar", "ANIMATION_POINTER_UNDEFINED_PROPERTY"),  # infinite: no zfar
    ("materials/0/alphaCutoff", "ANIMATION_POINTER_SYNTAX"),
    (None, "ANIMATION_POINTER_MISSING"),
    ("/materials/0/pbrMetallicRoughness/baseColorFactor", "ANIMATION_POINTER_DUPLICATE_TARGET"),
    ("/nodes/0/weights", "ANIMATION_POINTER_UNDEFINED_PROPERTY"),  # no morph targets
    ("/nodes/0/extensions/KHR_node_visibility/visible", "ANIMATION_POINTER_TYPE_MISMATCH"),  # LINEAR floats
]


class Doc:
    """A glTF JSON document with one embedded buffer."""

    def __init__(self, extensions=()):
        self.json = {"asset": {"version": "2.0", "generator": "animkit tests/data/pointer"},
                     "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [], "materials": [],
                     "accessors": [], "bufferViews": [], "buffers": [],
                     "extensionsUsed": sorted({"KHR_animation_pointer", *extensions})}
        self.data = bytearray()

    def accessor(self, array, n_comp: int, component=_FLOAT, bounds=False) -> int:
        array = np.asarray(array, dtype=np.uint8 if component == _UBYTE else np.float32).reshape(-1, n_comp)
        while len(self.data) % 4:
            self.data.append(0)
        self.json["bufferViews"].append({"buffer": 0, "byteOffset": len(self.data), "byteLength": array.nbytes})
        self.data += array.tobytes()
        acc = {"bufferView": len(self.json["bufferViews"]) - 1, "componentType": component,
               "count": int(array.shape[0]), "type": _TYPES[n_comp]}
        if bounds:
            acc["min"] = [float(v) for v in array.min(axis=0)]
            acc["max"] = [float(v) for v in array.max(axis=0)]
        self.json["accessors"].append(acc)
        return len(self.json["accessors"]) - 1

    def node(self, root=True, **fields) -> int:
        self.json["nodes"].append(fields)
        index = len(self.json["nodes"]) - 1
        if root:
            self.json["scenes"][0]["nodes"].append(index)
        return index

    def cube(self, material: int, size=1.0, targets=()) -> int:
        """A cube mesh (flat faces, 24 vertices) with optional morph targets (position offsets)."""
        positions, normals, indices = _cube(size)
        prim = {"attributes": {"POSITION": self.accessor(positions, 3, bounds=True),
                               "NORMAL": self.accessor(normals, 3)},
                "indices": self._indices(indices), "material": material}
        if targets:
            prim["targets"] = [{"POSITION": self.accessor(np.broadcast_to(t, positions.shape), 3, bounds=True)}
                               for t in targets]
        mesh = {"primitives": [prim]}
        if targets:
            mesh["weights"] = [0.0] * len(targets)
        self.json["meshes"].append(mesh)
        return len(self.json["meshes"]) - 1

    def quad(self, material: int) -> int:
        positions = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
        uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], dtype=np.float64)
        prim = {"attributes": {"POSITION": self.accessor(positions, 3, bounds=True),
                               "NORMAL": self.accessor(np.tile([0.0, 0.0, 1.0], (4, 1)), 3),
                               "TEXCOORD_0": self.accessor(uv, 2)},
                "indices": self._indices(np.array([[0, 1, 2], [0, 2, 3]])), "material": material}
        self.json["meshes"].append({"primitives": [prim]})
        return len(self.json["meshes"]) - 1

    def _indices(self, indices) -> int:
        array = np.asarray(indices, dtype=np.uint16).reshape(-1)
        while len(self.data) % 4:
            self.data.append(0)
        self.json["bufferViews"].append({"buffer": 0, "byteOffset": len(self.data), "byteLength": array.nbytes})
        self.data += array.tobytes()
        self.json["accessors"].append({"bufferView": len(self.json["bufferViews"]) - 1, "componentType": 5123,
                                       "count": int(array.size), "type": "SCALAR"})
        return len(self.json["accessors"]) - 1

    def material(self, **fields) -> int:
        self.json["materials"].append(fields)
        return len(self.json["materials"]) - 1

    def camera_node(self, z=3.0) -> int:
        cams = self.json.setdefault("cameras", [])
        cams.append({"type": "perspective", "perspective": {"yfov": math.radians(40.0), "znear": 0.1,
                                                            "aspectRatio": 1.0}})
        return self.node(camera=len(cams) - 1, translation=[0.0, 0.0, z])

    def animation(self, channels, name=None) -> int:
        """``channels``: (pointer or (node, path), times, values (K, C) or (K, 3, C), interpolation)."""
        anim = {"channels": [], "samplers": []}
        if name:
            anim["name"] = name
        for target, times, values, interpolation, *component in channels:
            values = np.asarray(values, dtype=np.float64)
            n_comp = values.shape[-1] if values.ndim > 1 else 1
            if target is not None and not isinstance(target, str) and target[1] == "weights":
                n_comp = 1
            anim["samplers"].append({"input": self.accessor(times, 1, bounds=True),
                                     "output": self.accessor(values, n_comp, *component),
                                     "interpolation": interpolation})
            if isinstance(target, tuple):
                tgt = {"node": target[0], "path": target[1]}
            else:
                tgt = {"path": "pointer"}
                if target is not None:
                    tgt["extensions"] = {"KHR_animation_pointer": {"pointer": target}}
            anim["channels"].append({"sampler": len(anim["samplers"]) - 1, "target": tgt})
        self.json.setdefault("animations", []).append(anim)
        return len(self.json["animations"]) - 1

    def _finish(self) -> dict:
        doc = json.loads(json.dumps(self.json))
        for key in ("meshes", "materials", "nodes"):
            if not doc[key]:
                del doc[key]
        doc["buffers"] = [{"byteLength": len(self.data)}]
        return doc

    def gltf(self) -> bytes:
        doc = self._finish()
        doc["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                    + base64.b64encode(bytes(self.data)).decode("ascii"))
        return (json.dumps(doc, indent=1) + "\n").encode()

    def glb(self) -> bytes:
        text = json.dumps(self._finish(), separators=(",", ":")).encode()
        text += b" " * (-len(text) % 4)
        data = bytes(self.data) + b"\0" * (-len(self.data) % 4)
        body = struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(data), 0x004E4942) + data
        return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def _cube(size):
    faces = [((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
             ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
             ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0))]
    positions, normals, indices = [], [], []
    for f, (n, r, u) in enumerate(faces):
        n, r, u = (np.array(v, dtype=np.float64) for v in (n, r, u))
        for sr, su in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            positions.append((n + sr * r + su * u) * size / 2)
            normals.append(n)
        indices += [[4 * f, 4 * f + 1, 4 * f + 2], [4 * f, 4 * f + 2, 4 * f + 3]]
    return np.array(positions), np.array(normals), np.array(indices)


def _png(rgb: np.ndarray) -> bytes:
    """An RGB PNG with stored (uncompressed) deflate blocks: identical bytes on every zlib."""
    raw = b"".join(b"\0" + row.tobytes() for row in np.asarray(rgb, dtype=np.uint8))
    blocks, step = [], 65535
    for i in range(0, len(raw), step):
        part = raw[i:i + step]
        blocks.append(bytes([i + step >= len(raw)]) + struct.pack("<HH", len(part), 0xFFFF ^ len(part)) + part)
    stream = b"\x78\x01" + b"".join(blocks) + struct.pack(">I", zlib.adler32(raw))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    h, w = rgb.shape[:2]
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", stream) + chunk(b"IEND", b""))


#: baseColorFactor keys of color_step (linear RGBA), at t = 0, 1, 2, 3.
STEP_COLORS = [[0.8, 0.2, 0.05, 1.0], [0.1, 0.6, 0.3, 1.0], [0.25, 0.25, 0.9, 1.0], [0.95, 0.85, 0.1, 1.0]]


def color_step() -> Doc:
    d = Doc(["KHR_materials_unlit"])
    mat = d.material(pbrMetallicRoughness={"baseColorFactor": STEP_COLORS[0]},
                     extensions={"KHR_materials_unlit": {}})
    d.node(mesh=d.cube(mat))
    d.camera_node()
    d.animation([
        ("/materials/0/pbrMetallicRoughness/baseColorFactor", [0.0, 1.0, 2.0, 3.0], STEP_COLORS, "STEP"),
        ("/materials/0/emissiveFactor", [0.0, 2.0], [[0.0, 0.0, 0.0], [0.5, 0.25, 0.0]], "LINEAR"),
        ("/materials/0/alphaCutoff", [0.5, 1.5, 4.0], [0.2, 0.6, 0.4], "LINEAR"),
    ], name="colors")
    return d


def texture_transform() -> Doc:
    d = Doc(["KHR_texture_transform", "KHR_materials_unlit"])
    checker = (np.indices((8, 8)).sum(axis=0) % 2)[..., None] * np.array([255, 255, 255]) + \
        (1 - np.indices((8, 8)).sum(axis=0) % 2)[..., None] * np.array([40, 90, 200])
    uri = "data:image/png;base64," + base64.b64encode(_png(checker)).decode("ascii")
    d.json["images"] = [{"uri": uri}]
    d.json["samplers"] = [{"magFilter": 9728, "minFilter": 9728}]
    d.json["textures"] = [{"source": 0, "sampler": 0}]
    mat = d.material(pbrMetallicRoughness={"baseColorTexture": {
        "index": 0, "extensions": {"KHR_texture_transform": {"offset": [0.0, 0.0], "rotation": 0.0,
                                                             "scale": [1.0, 1.0]}}}},
        extensions={"KHR_materials_unlit": {}})
    d.node(mesh=d.quad(mat))
    d.camera_node()
    t = [0.0, 1.0, 2.5]
    rot = np.array([[[0.0], [0.0], [0.5]], [[0.3], [0.8], [-0.2]], [[0.1], [0.2], [0.0]]])
    scale = np.array([[[0.0, 0.0], [1.0, 1.0], [1.0, -0.5]],
                      [[0.5, 0.2], [2.0, 1.5], [0.0, 0.4]],
                      [[0.3, 0.0], [0.5, 3.0], [0.0, 0.0]]])
    d.animation([
        (f"{BASE_TT}/offset", t, [[0.0, 0.0], [0.25, 0.5], [-0.5, 1.0]], "LINEAR"),
        (f"{BASE_TT}/rotation", t, rot, "CUBICSPLINE"),
        (f"{BASE_TT}/scale", t, scale, "CUBICSPLINE"),
    ], name="uv")
    return d


def camera_zoom() -> Doc:
    d = Doc(["KHR_materials_emissive_strength"])
    d.material(pbrMetallicRoughness={"baseColorFactor": [0.8, 0.8, 0.8, 1.0]}, emissiveFactor=[0.1, 0.1, 0.1],
               extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}})
    d.node(mesh=d.cube(0))
    d.camera_node()
    d.json["cameras"].append({"type": "orthographic",
                              "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}})
    d.node(camera=1, translation=[0.0, 0.0, 3.0])
    d.animation([
        ("/cameras/0/perspective/yfov", [0.0, 2.0], [math.radians(40.0), math.radians(20.0)], "LINEAR"),
        ("/cameras/0/perspective/znear", [0.0, 1.0, 2.0],
         np.array([[0.0, 0.1, 0.2], [0.05, 0.5, -0.1], [0.3, 0.2, 0.0]]).reshape(3, 3, 1), "CUBICSPLINE"),
        ("/cameras/1/orthographic/xmag", [0.0, 2.0], [1.0, 2.0], "LINEAR"),
        ("/cameras/1/orthographic/ymag", [0.0, 2.0], [1.0, 0.5], "LINEAR"),
        ("/materials/0/extensions/KHR_materials_emissive_strength/emissiveStrength", [0.0, 2.0], [2.0, 6.0],
         "LINEAR"),
    ], name="zoom")
    return d


def light_ramp() -> Doc:
    d = Doc(["KHR_lights_punctual"])
    d.material(pbrMetallicRoughness={"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0})
    d.node(mesh=d.cube(0))
    d.camera_node()
    d.json["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"type": "spot", "color": [1.0, 1.0, 1.0], "intensity": 0.0, "range": 10.0,
         "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}},
        {"type": "directional", "intensity": 2.0}]}}
    d.node(translation=[0.0, 2.0, 2.0], extensions={"KHR_lights_punctual": {"light": 0}})
    d.node(extensions={"KHR_lights_punctual": {"light": 1}})
    lp = "/extensions/KHR_lights_punctual/lights/0"
    d.animation([
        (f"{lp}/intensity", [0.0, 3.0], [0.0, 30.0], "LINEAR"),
        (f"{lp}/color", [0.0, 1.5], [[1.0, 1.0, 1.0], [1.0, 0.5, 0.2]], "STEP"),
        (f"{lp}/range", [0.0, 3.0], [10.0, 4.0], "LINEAR"),
        (f"{lp}/spot/innerConeAngle", [0.0, 3.0], np.array([[0.0, 0.2, 0.1], [0.1, 0.4, 0.0]]).reshape(2, 3, 1),
         "CUBICSPLINE"),
        (f"{lp}/spot/outerConeAngle", [0.0, 3.0], np.array([[0.0, 0.6, 0.0], [0.0, 0.8, 0.0]]).reshape(2, 3, 1),
         "CUBICSPLINE"),
        ("/extensions/KHR_lights_punctual/lights/1/intensity", [1.0, 2.0], [2.0, 0.5], "LINEAR"),
    ], name="ramp")
    return d


def visibility() -> Doc:
    d = Doc(["KHR_node_visibility", "KHR_materials_unlit"])
    d.material(pbrMetallicRoughness={"baseColorFactor": [1.0, 0.5, 0.0, 1.0]}, extensions={"KHR_materials_unlit": {}})
    d.material(pbrMetallicRoughness={"baseColorFactor": [0.0, 0.5, 1.0, 1.0]}, extensions={"KHR_materials_unlit": {}})
    cube = d.cube(0, size=0.5)
    d.json["meshes"].append({"primitives": [dict(d.json["meshes"][0]["primitives"][0], material=1)]})
    d.node(mesh=cube, translation=[-0.8, 0.0, 0.0], children=[1],
           extensions={"KHR_node_visibility": {"visible": True}})
    d.node(root=False, mesh=cube, translation=[1.6, 0.0, 0.0])
    d.node(mesh=1, extensions={"KHR_node_visibility": {"visible": False}})
    d.camera_node()
    d.animation([
        ("/nodes/0/extensions/KHR_node_visibility/visible", [0.0, 1.0, 2.0], [1, 0, 1], "STEP", _UBYTE),
    ], name="toggle")
    return d


def rotation_pointer() -> Doc:
    d = Doc()
    d.material(pbrMetallicRoughness={"baseColorFactor": [0.8, 0.8, 0.8, 1.0]})
    d.node(mesh=d.cube(0), rotation=[0.0, 0.0, 0.0, 1.0])
    morph = d.cube(0, targets=([0.0, 0.5, 0.0], [0.3, 0.0, 0.0], [0.0, 0.0, 0.2]))
    d.node(mesh=morph, translation=[2.0, 0.0, 0.0])  # no weights of its own: /meshes/1/weights drives it
    d.node(mesh=morph, translation=[-2.0, 0.0, 0.0], weights=[0.1, 0.1, 0.1])  # own weights
    t = [0.0, 0.7, 1.5, 3.0]
    half = np.radians([0.0, 50.0, 130.0, 200.0]) / 2
    axis = np.array([1.0, 2.0, 0.5]) / np.linalg.norm([1.0, 2.0, 0.5])
    q = np.concatenate([axis * np.sin(half)[:, None], np.cos(half)[:, None]], axis=1)
    q[3] = -q[3]  # a sign flip: slerp must take the short way for both
    trans = np.array([[[0, 0, 0], [0, 0, 0], [1, 0, 0]], [[0.5, 1, 0], [1, 1, 0], [0, -1, 0]],
                      [[0, 0, 0], [2, 0, 1], [0, 0, 0]], [[1, 1, 1], [0, 0.5, 0], [0, 0, 0]]], dtype=np.float64)
    d.animation([((0, "rotation"), t, q, "LINEAR"), ((0, "translation"), t, trans, "CUBICSPLINE")], name="by_path")
    d.animation([("/nodes/0/rotation", t, q, "LINEAR"), ("/nodes/0/translation", t, trans, "CUBICSPLINE")],
                name="by_pointer")
    w = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.0], [0.2, 1.0, 0.6], [0.0, 0.0, 1.0]])
    d.animation([
        ("/meshes/1/weights", t, w.reshape(-1), "LINEAR"),
        ("/nodes/2/weights/1", [0.0, 2.0], [0.0, 0.8], "LINEAR"),
        ((0, "scale"), [0.0, 1.0], [[1.0, 1.0, 1.0], [2.0, 1.0, 1.0]], "STEP"),
    ], name="weights")
    return d


def invalid_pointers() -> Doc:
    d = Doc(["KHR_node_visibility"])
    d.material(pbrMetallicRoughness={"baseColorFactor": [1.0, 1.0, 1.0, 1.0]})
    d.node(mesh=d.cube(0), matrix=[1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0],
           extensions={"KHR_node_visibility": {"visible": True}})
    d.json["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}}]
    d.node(camera=0, translation=[0.0, 0.0, 3.0])
    channels = [("/materials/0/pbrMetallicRoughness/baseColorFactor", [0.0, 2.0],
                 [[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]], "LINEAR")]
    for pointer, code in INVALID:
        values = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]] if code == "ANIMATION_POINTER_TYPE_MISMATCH" else [0.5, 0.7]
        if pointer == "/materials/0/pbrMetallicRoughness/baseColorFactor":
            values = [[0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0]]
        if pointer and pointer.endswith("visible"):
            values = [0.0, 1.0]
        channels.append((pointer, [0.0, 3.0], values, "LINEAR"))
    d.animation(channels, name="mixed")
    return d


def files() -> dict[str, bytes]:
    """Every test file: name -> bytes."""
    out = {}
    for build in (color_step, texture_transform, camera_zoom, light_ramp, visibility, rotation_pointer, invalid_pointers):
        out[f"{build.__name__}.gltf"] = build().gltf()
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    outdir = Path(argv[0]) if argv else HERE
    outdir.mkdir(parents=True, exist_ok=True)
    for name, data in files().items():
        (outdir / name).write_bytes(data)
        print(outdir / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())

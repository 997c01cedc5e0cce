"""Generator of animkit's bundled clips: small glTF 2.0 binaries, one course idea each.

``python -m animkit.clipgen [OUTDIR]`` writes every generated clip (default: the repository's
``clips/`` folder).  The files are deterministic: the same generator produces byte-identical
files on every run and machine, which the test suite checks against the committed ones.  That is
why this module builds its few rotations with its own small numpy helpers instead of
:mod:`animkit.spatial` (the clips must not change when the math library's rounding does), and why
it writes PNG textures with stored (uncompressed) deflate blocks instead of zlib compression
(compressed bytes depend on the zlib build).

Conventions: quaternions (x, y, z, w); right-handed, +Y up; cameras look down their node's -Z;
key tables and the rotation helpers take degrees (for reading), the files store radians where
glTF wants angles (camera yfov); time in seconds; vertex colours COLOR_0 are linear RGB (glTF),
textures are sRGB PNG.
"""

from __future__ import annotations

import argparse
import struct
import sys
import zlib
from pathlib import Path
from typing import Callable

import numpy as np
import pygltflib as gl

from .bundled import clips_dir
from .errors import AnimkitError
from .export import png

__all__ = ["CLIP_BUILDERS", "build_clip", "write_clips", "main"]

_FLOAT = 5126
_USHORT = 5123
_ARRAY_BUFFER = 34962
_ELEMENT_ARRAY_BUFFER = 34963
_NEAREST, _LINEAR = 9728, 9729
_REPEAT, _CLAMP = 10497, 33071
_ASPECT = 16.0 / 9.0


# --------------------------------------------------------------------------- rotations


def _qaxis(axis, deg) -> np.ndarray:
    """Unit quaternions (..., 4) rotating by ``deg`` degrees about ``axis`` (3,)."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    half = np.radians(np.asarray(deg, dtype=np.float64))[..., None] / 2.0
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def _qmul(a, b) -> np.ndarray:
    """Hamilton product a ⊗ b of (..., 4) quaternions (x, y, z, w): rotate by b, then a."""
    av, aw = a[..., :3], a[..., 3:]
    bv, bw = b[..., :3], b[..., 3:]
    v = aw * bv + bw * av + np.cross(av, bv)
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    return np.concatenate([v, w], axis=-1)


def _qhemisphere(q) -> np.ndarray:
    """Key quaternions (K, 4) with signs flipped so consecutive keys have a non-negative dot."""
    q = np.array(q, dtype=np.float64)
    for k in range(1, len(q)):
        if np.dot(q[k - 1], q[k]) < 0.0:
            q[k] = -q[k]
    return q


def _srgb_to_linear(c) -> np.ndarray:
    """sRGB-encoded colours in [0, 1] to linear RGB (IEC 61966-2-1), for COLOR_0."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# --------------------------------------------------------------------------- geometry
# A mesh part is (positions (N,3), normals (N,3), colors (N,3) sRGB, uv (N,2), indices (M,3)),
# triangles counter-clockwise seen from the side the normals point to.


def _part(positions, normals, colors, uv, indices):
    return (
        np.asarray(positions, dtype=np.float64),
        np.asarray(normals, dtype=np.float64),
        np.asarray(colors, dtype=np.float64),
        np.asarray(uv, dtype=np.float64),
        np.asarray(indices, dtype=np.int64),
    )


def _merge(*parts):
    """Concatenate mesh parts, offsetting each part's indices by the vertices before it."""
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    return _part(
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        np.concatenate([p[2] for p in parts]),
        np.concatenate([p[3] for p in parts]),
        np.concatenate([p[4] + o for p, o in zip(parts, offsets)]),
    )


# Each cube face as (normal, right, up) with right x up = normal, so the quad is CCW from outside.
_FACES = np.array(
    [
        [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
        [[-1, 0, 0], [0, 0, 1], [0, 1, 0]],
        [[0, 1, 0], [1, 0, 0], [0, 0, -1]],
        [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
        [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
        [[0, 0, -1], [-1, 0, 0], [0, 1, 0]],
    ],
    dtype=np.float64,
)
_QUAD_SIGNS = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)


def _box(size, center=(0.0, 0.0, 0.0), color=(1.0, 1.0, 1.0), face_uv=None):
    """An axis-aligned box with flat normals: 24 vertices, 12 triangles.

    ``face_uv`` (6, 4) gives each face's (u0, v0, u1, v1) texture rectangle, in the order of
    ``_FACES`` (+X, -X, +Y, -Y, +Z, -Z); the face's top edge maps to v0.
    """
    half = np.asarray(size, dtype=np.float64) / 2.0
    n, r, u = _FACES[:, 0], _FACES[:, 1], _FACES[:, 2]
    s = _QUAD_SIGNS
    pos = (n[:, None] + s[None, :, 0:1] * r[:, None] + s[None, :, 1:2] * u[:, None]) * half
    pos = pos.reshape(24, 3) + np.asarray(center, dtype=np.float64)
    nrm = np.repeat(n, 4, axis=0)
    if face_uv is None:
        uv = np.zeros((24, 2))
    else:
        f = np.asarray(face_uv, dtype=np.float64)
        a = (s[None, :, 0] + 1.0) / 2.0
        b = (1.0 - s[None, :, 1]) / 2.0
        uv = np.stack([f[:, 0:1] + a * (f[:, 2:3] - f[:, 0:1]), f[:, 1:2] + b * (f[:, 3:4] - f[:, 1:2])], axis=-1)
        uv = uv.reshape(24, 2)
    quad = np.array([[0, 1, 2], [0, 2, 3]])
    idx = (quad[None] + 4 * np.arange(6)[:, None, None]).reshape(12, 3)
    col = np.broadcast_to(np.asarray(color, dtype=np.float64), (24, 3))
    return _part(pos, nrm, col, uv, idx)


def _grid_indices(rows, cols):
    """Two CCW triangles per cell of a (rows+1) x (cols+1) vertex grid, row-major."""
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (i * (cols + 1) + j).ravel()
    b, c, d = a + 1, a + cols + 1, a + cols + 2
    return np.stack([np.stack([a, c, b], -1), np.stack([b, c, d], -1)], axis=1).reshape(-1, 3)


def _torus(major, minor, plane_normal, color, n_major=32, n_minor=8):
    """A torus of radius ``major`` around the axis ``plane_normal`` (one of +X, +Y, +Z)."""
    a = np.linspace(0.0, 2.0 * np.pi, n_major + 1)[:, None]
    b = np.linspace(0.0, 2.0 * np.pi, n_minor + 1)[None, :]
    # Local frame: ring in the (e0, e1) plane, axis e2; then permuted so e2 = plane_normal.
    ring = np.stack([np.cos(a) * np.ones_like(b), np.sin(a) * np.ones_like(b), np.zeros_like(a * b)], -1)
    axis = np.array([0.0, 0.0, 1.0])
    nrm = ring * np.cos(b)[..., None] + axis * np.sin(b)[..., None]
    pos = ring * major + nrm * minor
    perm = {"x": [2, 0, 1], "y": [1, 2, 0], "z": [0, 1, 2]}[plane_normal]
    pos, nrm = pos[..., perm], nrm[..., perm]
    # Along a the ring advances CCW about the axis and along b the tube turns from outward to up:
    # (d/da) x (d/db) is the outward normal, so the grid's triangles are CCW from outside.
    idx = _grid_indices(n_major, n_minor)
    col = np.broadcast_to(np.asarray(color, dtype=np.float64), (pos.shape[0] * pos.shape[1], 3))
    return _part(pos.reshape(-1, 3), nrm.reshape(-1, 3), col, np.zeros((col.shape[0], 2)), idx)


def _sphere(radius, colors: Callable[[np.ndarray], np.ndarray], n_lat=10, n_lon=20):
    """A UV sphere without degenerate pole triangles; ``colors(unit_normals) -> (N, 3)`` sRGB."""
    theta = np.linspace(0.0, np.pi, n_lat + 1)[:, None]  # from +Y down to -Y
    phi = np.linspace(0.0, 2.0 * np.pi, n_lon + 1)[None, :]
    nrm = np.stack(
        [np.sin(theta) * np.sin(phi), np.cos(theta) * np.ones_like(phi), np.sin(theta) * np.cos(phi)], -1
    ).reshape(-1, 3)
    idx = _grid_indices(n_lat, n_lon).reshape(n_lat, n_lon, 2, 3)
    # The first triangle of each top cell and the second of each bottom cell have two vertices on
    # a pole (zero area); drop them.
    keep = np.ones((n_lat, n_lon, 2), dtype=bool)
    keep[0, :, 0] = False
    keep[-1, :, 1] = False
    idx = idx[keep]
    uv = np.stack(np.broadcast_arrays(phi / (2 * np.pi), theta / np.pi), -1).reshape(-1, 2)
    return _part(nrm * radius, nrm, colors(nrm), uv, idx)


def _pyramid(base, height, color):
    """A square pyramid along +Z: base (2*base wide) at z=0, apex at z=height; flat normals."""
    b = base
    apex = np.array([0.0, 0.0, height])
    corners = np.array([[-b, -b, 0], [b, -b, 0], [b, b, 0], [-b, b, 0]], dtype=np.float64)
    tris = [(corners[i], corners[(i + 1) % 4], apex) for i in range(4)]
    tris += [(corners[0], corners[2], corners[1]), (corners[0], corners[3], corners[2])]
    pos = np.array(tris).reshape(-1, 3)
    e1, e2 = pos[1::3] - pos[0::3], pos[2::3] - pos[0::3]
    fn = np.cross(e1, e2)
    fn /= np.linalg.norm(fn, axis=-1, keepdims=True)
    return _part(pos, np.repeat(fn, 3, axis=0), np.broadcast_to(color, (18, 3)), np.zeros((18, 2)),
                 np.arange(18).reshape(6, 3))


def _arrow():
    """An arrow along +Z with a fin along +Y, so that all three rotation axes are visible."""
    shaft = _box((0.16, 0.16, 1.2), center=(0.0, 0.0, -0.2), color=(0.85, 0.85, 0.9))
    tip = _pyramid(0.22, 0.5, (0.9, 0.2, 0.15))
    tip = (tip[0] + [0.0, 0.0, 0.4],) + tip[1:]
    fin = _box((0.04, 0.4, 0.5), center=(0.0, 0.28, -0.5), color=(0.95, 0.8, 0.1))
    return _merge(shaft, tip, fin)


# --------------------------------------------------------------------------- textures


def _png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an (h, w, 3) uint8 image, palette-encoded, deflate in stored blocks.

    A palette keeps the procedural textures (few distinct colours) at one byte per pixel and
    stored blocks make the bytes independent of the zlib build; both are valid PNG.
    """
    h, w, _ = rgb.shape
    flat = rgb.reshape(-1, 3)
    palette, index = np.unique(flat, axis=0, return_inverse=True)
    if len(palette) > 256:
        raise ValueError(f"texture has {len(palette)} colours, a palette PNG holds 256")
    rows = np.concatenate([np.zeros((h, 1), np.uint8), index.reshape(h, w).astype(np.uint8)], axis=1)
    raw = rows.tobytes()
    blocks = []
    for start in range(0, len(raw), 65535):
        chunk = raw[start:start + 65535]
        final = 1 if start + 65535 >= len(raw) else 0
        blocks.append(struct.pack("<BHH", final, len(chunk), len(chunk) ^ 0xFFFF) + chunk)
    stream = b"\x78\x01" + b"".join(blocks) + struct.pack(">I", zlib.adler32(raw))
    return png.SIGNATURE + png.chunk(b"IHDR", png.header(w, h, 3)) \
        + png.chunk(b"PLTE", palette.astype(np.uint8).tobytes()) + png.chunk(b"IDAT", stream) + png.chunk(b"IEND", b"")


def _mix(a, b, t) -> np.ndarray:
    """Per-pixel blend of two sRGB uint8 colours with weights t (h, w) in [0, 1], 8 levels."""
    t = np.round(np.clip(t, 0.0, 1.0) * 7.0)[..., None] / 7.0
    return np.round(np.asarray(a) * (1 - t) + np.asarray(b) * t).astype(np.uint8)


# Pip centres of each die face on a unit square (u right, v down), faces 1..6.
_PIPS = {
    1: [(0.5, 0.5)],
    2: [(0.25, 0.25), (0.75, 0.75)],
    3: [(0.25, 0.25), (0.5, 0.5), (0.75, 0.75)],
    4: [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)],
    5: [(0.25, 0.25), (0.75, 0.25), (0.5, 0.5), (0.25, 0.75), (0.75, 0.75)],
    6: [(0.25, 0.2), (0.75, 0.2), (0.25, 0.5), (0.75, 0.5), (0.25, 0.8), (0.75, 0.8)],
}
_DIE_CELL = 64
_DIE_COLS = 4  # 4 x 2 cells of 64 px: a power-of-two atlas (mipmap friendly), two cells spare
# The atlas holds faces 1..6 row by row; die faces +X..-Z show these values (opposite faces
# sum to 7).
_DIE_FACE_VALUES = (3, 4, 1, 6, 2, 5)


def _die_texture() -> np.ndarray:
    """The (128, 256, 3) pip atlas: ivory faces, dark pips (red for the one), a dark border."""
    c = _DIE_CELL
    yy, xx = np.mgrid[0:c, 0:c]
    u, v = (xx + 0.5) / c, (yy + 0.5) / c
    img = np.full((2 * c, _DIE_COLS * c, 3), 60, dtype=np.uint8)
    for value in range(1, 7):
        d = np.full((c, c), np.inf)
        for pu, pv in _PIPS[value]:
            d = np.minimum(d, np.hypot(u - pu, v - pv))
        radius = 0.13 if value == 1 else 0.085
        pip = np.clip((radius - d) * c + 0.5, 0.0, 1.0)  # one-pixel antialiased edge
        ink = (200, 30, 30) if value == 1 else (25, 25, 35)
        cell = _mix((245, 240, 225), ink, pip)
        edge = np.minimum(np.minimum(u, 1 - u), np.minimum(v, 1 - v)) * c
        cell = np.where((edge < 2.0)[..., None], np.uint8(60), cell)
        r, col = divmod(value - 1, _DIE_COLS)
        img[r * c:(r + 1) * c, col * c:(col + 1) * c] = cell
    return img


def _checker_texture(size=64, cells=8) -> np.ndarray:
    """A (size, size, 3) two-tone checkerboard of cells x cells squares that tiles seamlessly."""
    yy, xx = np.mgrid[0:size, 0:size] // (size // cells)
    odd = ((xx + yy) % 2).astype(bool)
    return np.where(odd[..., None], np.uint8([40, 45, 60]), np.uint8([235, 225, 190])).astype(np.uint8)


# --------------------------------------------------------------------------- glTF builder


class _Builder:
    """Accumulates one glTF document and its single binary buffer, 4-byte aligned."""

    def __init__(self, name: str):
        self.doc = gl.GLTF2(
            asset=gl.Asset(version="2.0", generator="animkit.clipgen"),
            scene=0,
            scenes=[gl.Scene(name=name, nodes=[])],
        )
        self.blob = bytearray()

    def _view(self, data: bytes, target=None) -> int:
        self.doc.bufferViews.append(
            gl.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(data), target=target)
        )
        self.blob += data + b"\0" * (-len(data) % 4)
        return len(self.doc.bufferViews) - 1

    def accessor(self, array, kind: str, target=None, bounds=False) -> int:
        """Store ``array`` as float32 (or uint16 for indices); ``bounds`` writes min/max."""
        if kind == "SCALAR_INDEX":
            data = np.ascontiguousarray(array, dtype=np.uint16).ravel()
            ctype, kind = _USHORT, "SCALAR"
        else:
            data = np.ascontiguousarray(array, dtype=np.float32)
            ctype = _FLOAT
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[kind]
        flat = data.reshape(-1, width)
        acc = gl.Accessor(
            bufferView=self._view(flat.tobytes(), target), byteOffset=0, componentType=ctype,
            count=len(flat), type=kind,
        )
        if bounds:
            acc.min = [float(x) for x in flat.min(axis=0)]
            acc.max = [float(x) for x in flat.max(axis=0)]
        self.doc.accessors.append(acc)
        return len(self.doc.accessors) - 1

    def material(self, name, texture_png: bytes | None = None, wrap=_CLAMP, filt=_LINEAR) -> int:
        pbr = gl.PbrMetallicRoughness(baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0,
                                      roughnessFactor=0.8)
        if texture_png is not None:
            view = self._view(texture_png)
            self.doc.images.append(gl.Image(bufferView=view, mimeType="image/png", name=name))
            self.doc.samplers.append(gl.Sampler(magFilter=filt, minFilter=filt, wrapS=wrap, wrapT=wrap))
            self.doc.textures.append(gl.Texture(sampler=len(self.doc.samplers) - 1,
                                                source=len(self.doc.images) - 1))
            pbr.baseColorTexture = gl.TextureInfo(index=len(self.doc.textures) - 1)
        self.doc.materials.append(gl.Material(name=name, pbrMetallicRoughness=pbr))
        return len(self.doc.materials) - 1

    def mesh(self, name, part, material: int, colors=True, uv=False) -> int:
        pos, nrm, col, tex, idx = part
        attrs = gl.Attributes(
            POSITION=self.accessor(pos, "VEC3", _ARRAY_BUFFER, bounds=True),
            NORMAL=self.accessor(nrm, "VEC3", _ARRAY_BUFFER),
        )
        if uv:
            attrs.TEXCOORD_0 = self.accessor(tex, "VEC2", _ARRAY_BUFFER)
        if colors:
            attrs.COLOR_0 = self.accessor(_srgb_to_linear(col), "VEC3", _ARRAY_BUFFER)
        prim = gl.Primitive(attributes=attrs, indices=self.accessor(idx, "SCALAR_INDEX", _ELEMENT_ARRAY_BUFFER),
                            material=material, mode=4)
        self.doc.meshes.append(gl.Mesh(name=name, primitives=[prim]))
        return len(self.doc.meshes) - 1

    def node(self, name, parent: int | None = None, **fields) -> int:
        """Append a node under ``parent`` (``None``: a scene root); float fields become float32."""
        for key in ("translation", "rotation", "scale"):
            if key in fields:
                fields[key] = [float(x) for x in np.float32(fields[key])]
        self.doc.nodes.append(gl.Node(name=name, **fields))
        index = len(self.doc.nodes) - 1
        if parent is None:
            self.doc.scenes[0].nodes.append(index)
        else:
            parent_node = self.doc.nodes[parent]
            parent_node.children = list(parent_node.children or []) + [index]
        return index

    def camera(self, name, yfov_deg=40.0, znear=0.1, zfar=100.0) -> int:
        self.doc.cameras.append(gl.Camera(
            name=name, type="perspective",
            perspective=gl.Perspective(aspectRatio=float(np.float32(_ASPECT)), yfov=float(np.float32(np.radians(yfov_deg))),
                                       znear=znear, zfar=zfar),
        ))
        return len(self.doc.cameras) - 1

    def framing_camera(self, target, distance, azimuth_deg=35.0, elevation_deg=25.0) -> int:
        """A scene-root camera node looking at ``target`` from a three-quarter view.

        The eye sits ``distance`` from ``target`` at the given azimuth (from +Z toward +X) and
        elevation; Ry(azimuth) Rx(-elevation) turns the camera's +Z onto that direction, so its
        -Z looks at the target with no roll.
        """
        az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
        eye = np.asarray(target, dtype=np.float64) + distance * np.array(
            [np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)]
        )
        rotation = _qmul(_qaxis((0, 1, 0), azimuth_deg), _qaxis((1, 0, 0), -elevation_deg))
        return self.node("camera", camera=self.camera("camera"), translation=eye, rotation=rotation)

    def animation(self, name, channels) -> int:
        """``channels``: (node, path, times (K,), values, interpolation); times shared by identity."""
        inputs: dict[int, int] = {}
        anim = gl.Animation(name=name, channels=[], samplers=[])
        for node, path, times, values, interp in channels:
            if id(times) not in inputs:
                inputs[id(times)] = self.accessor(times, "SCALAR", bounds=True)
            kind = "VEC4" if path == "rotation" else "VEC3"
            out = self.accessor(values, kind)
            anim.samplers.append(gl.AnimationSampler(input=inputs[id(times)], output=out, interpolation=interp))
            anim.channels.append(gl.AnimationChannel(
                sampler=len(anim.samplers) - 1, target=gl.AnimationChannelTarget(node=node, path=path)
            ))
        self.doc.animations.append(anim)
        return len(self.doc.animations) - 1

    def to_glb(self) -> bytes:
        self.doc.buffers = [gl.Buffer(byteLength=len(self.blob))]
        self.doc.set_binary_blob(bytes(self.blob))
        return b"".join(self.doc.save_to_bytes())


# --------------------------------------------------------------------------- the clips


def _robot_arm() -> bytes:
    """Five links, each rotating about one axis at its joint; large keys (up to 170°) apart."""
    b = _Builder("robot_arm")
    mat = b.material("painted")
    links = [  # name, size, joint offset from the parent's joint, colour (sRGB)
        ("base", (1.2, 0.4, 1.2), (0.0, 0.0, 0.0), (0.35, 0.37, 0.42)),
        ("shoulder", (0.6, 0.5, 0.6), (0.0, 0.4, 0.0), (0.95, 0.55, 0.1)),
        ("upper_arm", (0.3, 1.4, 0.3), (0.0, 0.5, 0.0), (0.2, 0.5, 0.9)),
        ("forearm", (0.25, 1.1, 0.25), (0.0, 1.4, 0.0), (0.25, 0.75, 0.35)),
        ("hand", (0.5, 0.2, 0.3), (0.0, 1.1, 0.0), (0.85, 0.2, 0.25)),
    ]
    times = np.linspace(0.0, 4.0, 5)
    keys = {  # joint axis and angles (degrees) at the five keys; first == last for the loop
        "base": ((0, 1, 0), [0, 120, 240, 300, 360]),
        "shoulder": ((0, 0, 1), [0, 20, -15, 25, 0]),
        "upper_arm": ((0, 0, 1), [0, -100, 20, -110, 0]),
        "forearm": ((0, 0, 1), [0, 110, -10, 130, 0]),
        "hand": ((0, 1, 0), [0, 170, 0, -170, 0]),
    }
    parent, channels = None, []
    for name, size, offset, color in links:
        mesh = b.mesh(name, _box(size, center=(0.0, size[1] / 2.0, 0.0), color=color), mat)
        axis, deg = keys[name]
        q = _qaxis(axis, deg)
        parent = b.node(name, parent, mesh=mesh, translation=offset, rotation=q[0])
        channels.append((parent, "rotation", times, q, "LINEAR"))
    hand = parent
    finger_mesh = b.mesh("finger", _box((0.06, 0.3, 0.2), center=(0.0, 0.15, 0.0), color=(0.9, 0.9, 0.9)), mat)
    grip = np.array([0.2, 0.06, 0.2, 0.06, 0.2])  # open, closed, ... distance from the hand's axis
    for side in (-1.0, 1.0):
        t = np.stack([side * grip, np.full(5, 0.2), np.zeros(5)], -1)
        f = b.node("finger_left" if side < 0 else "finger_right", hand, mesh=finger_mesh, translation=t[0])
        channels.append((f, "translation", times, t, "LINEAR"))
    b.animation("wave", channels)
    b.framing_camera((0.0, 1.7, 0.0), 6.8)
    return b.to_glb()


def _gimbal() -> bytes:
    """A yaw-pitch-roll gimbal (Euler keys, one axis per ring) beside its slerped twin."""
    b = _Builder("gimbal")
    mat = b.material("rings")
    times = np.linspace(0.0, 6.0, 7)
    # (yaw about Y, pitch about X, roll about Z) in degrees; the middle ring reaches 90° at t=2
    # and holds it to t=3, where yaw and roll turn about the same world axis (gimbal lock).
    ypr = np.array([
        [0, 0, 0], [60, 45, 30], [90, 90, 0], [150, 90, 90], [120, 30, 150], [45, -30, 60], [0, 0, 0],
    ], dtype=np.float64)
    qy, qx, qz = _qaxis((0, 1, 0), ypr[:, 0]), _qaxis((1, 0, 0), ypr[:, 1]), _qaxis((0, 0, 1), ypr[:, 2])
    root = b.node("gimbal", translation=(-2.2, 0.0, 0.0))
    # Each ring's plane holds its own axis and the next ring's pivots: outer (Y) in XY holds
    # X, middle (X) in XZ holds Z, inner (Z) in YZ.
    outer = b.node("outer_yaw", root, mesh=b.mesh("outer_ring", _torus(1.6, 0.07, "z", (0.9, 0.3, 0.25)), mat))
    middle = b.node("middle_pitch", outer, mesh=b.mesh("middle_ring", _torus(1.35, 0.07, "y", (0.3, 0.8, 0.35)), mat))
    inner = b.node("inner_roll", middle, mesh=b.mesh("inner_ring", _torus(1.1, 0.07, "x", (0.25, 0.45, 0.95)), mat))
    arrow = b.mesh("arrow", _arrow(), mat)
    b.node("gimbal_payload", inner, mesh=arrow)
    twin = b.node("twin_slerp", translation=(2.2, 0.0, 0.0), mesh=arrow)
    composed = _qhemisphere(_qmul(_qmul(qy, qx), qz))  # R = Ry(yaw) Rx(pitch) Rz(roll)
    b.animation("gimbal_lock", [
        (outer, "rotation", times, qy, "LINEAR"),
        (middle, "rotation", times, qx, "LINEAR"),
        (inner, "rotation", times, qz, "LINEAR"),
        (twin, "rotation", times, composed, "LINEAR"),
    ])
    b.framing_camera((0.0, 0.0, 0.0), 7.8, azimuth_deg=20.0, elevation_deg=20.0)
    return b.to_glb()


def _tumbling_die() -> bytes:
    """A pip-textured die tumbling through keys 120°-170° apart about changing axes."""
    b = _Builder("tumbling_die")
    png = _png(_die_texture())
    mat = b.material("die", texture_png=png, wrap=_CLAMP, filt=_LINEAR)
    cells = []
    for value in _DIE_FACE_VALUES:
        r, c = divmod(value - 1, _DIE_COLS)
        cells.append((c / _DIE_COLS, r / 2.0, (c + 1) / _DIE_COLS, (r + 1) / 2.0))
    mesh = b.mesh("die", _box((1.0, 1.0, 1.0), face_uv=cells), mat, colors=False, uv=True)
    times = np.linspace(0.0, 5.0, 6)
    steps = [((1, 1, 0), 150), ((0, 1, 1), 135), ((1, 0, -1), 165), ((1, -1, 1), 120), ((0, 1, -0.5), 160)]
    q = [np.array([0.0, 0.0, 0.0, 1.0])]
    for axis, deg in steps:
        q.append(_qmul(_qaxis(axis, deg), q[-1]))  # each step turns about a world axis
    q = _qhemisphere(q)
    die = b.node("die", mesh=mesh, rotation=q[0])
    b.animation("tumble", [(die, "rotation", times, q, "LINEAR")])
    b.framing_camera((0.0, 0.0, 0.0), 3.2)
    return b.to_glb()


def _checker_flyover() -> bytes:
    """A camera flying low over a repeating checkerboard, looking along it at a grazing angle."""
    b = _Builder("checker_flyover")
    png = _png(_checker_texture())
    mat = b.material("checker", texture_png=png, wrap=_REPEAT, filt=_NEAREST)
    half, repeats = 40.0, 20.0  # 20 tiles of 8x8 squares: 160 squares of 0.5 units across
    pos = np.array([[-half, 0, half], [half, 0, half], [half, 0, -half], [-half, 0, -half]])
    uv = np.array([[0, repeats], [repeats, repeats], [repeats, 0], [0, 0]], dtype=np.float64)
    plane = _part(pos, np.tile([0.0, 1.0, 0.0], (4, 1)), np.ones((4, 3)), uv, [[0, 1, 2], [0, 2, 3]])
    b.node("ground", mesh=b.mesh("ground", plane, mat, colors=False, uv=True))
    times = np.linspace(0.0, 8.0, 9)
    s = times / 8.0
    # An S-curve from z=+20 to z=-20, weaving in x, between 0.5 and 1.6 units above the ground.
    path = np.stack([6.0 * np.sin(2 * np.pi * s), 1.05 - 0.55 * np.cos(2 * np.pi * s * 1.5), 20.0 - 40.0 * s], -1)
    vel = np.stack([6.0 * 2 * np.pi / 8.0 * np.cos(2 * np.pi * s), np.zeros_like(s), np.full_like(s, -5.0)], -1)
    yaw = np.degrees(np.arctan2(-vel[:, 0], -vel[:, 2]))  # -Z of the node along the velocity
    pitch = np.full_like(s, -8.0)  # a few degrees down: the plane is seen at a grazing angle
    rot = _qhemisphere(_qmul(_qaxis((0, 1, 0), yaw), _qaxis((1, 0, 0), pitch)))
    cam = b.node("camera", camera=b.camera("flyover", yfov_deg=55.0, znear=0.05, zfar=200.0),
                 translation=path[0], rotation=rot[0])
    b.animation("flyover", [
        (cam, "translation", times, path, "LINEAR"),
        (cam, "rotation", times, rot, "LINEAR"),
    ])
    return b.to_glb()


def _interpolation_trio() -> bytes:
    """Three boxes on the same keys: STEP, LINEAR and CUBICSPLINE with non-trivial tangents."""
    b = _Builder("interpolation_trio")
    mat = b.material("boxes")
    times = np.linspace(0.0, 4.0, 5)
    heights = np.array([0.0, 1.5, 0.3, 1.2, 0.0])
    angles = np.array([0.0, 90.0, 30.0, 150.0, 0.0])
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    trans = np.stack([np.zeros(5), heights, np.zeros(5)], -1)
    rot = _qaxis(axis, angles)
    # Tangents (per second, as glTF wants them): central differences, one-sided at the ends,
    # doubled for overshoot; the key at t=2 gets a kink (in != out) so both sides matter.
    dh = np.gradient(heights, times) * 2.0
    dh_in, dh_out = dh.copy(), dh.copy()
    dh_in[2], dh_out[2] = -2.5, 2.5
    da = np.radians(np.gradient(angles, times))
    # d/dt (u sin(θ/2), cos(θ/2)) = θ'/2 (u cos(θ/2), -sin(θ/2)).
    half = np.radians(angles)[:, None] / 2.0
    dq = 0.5 * da[:, None] * np.concatenate([axis * np.cos(half), -np.sin(half)], -1)

    def cubic(v, a_in, a_out):
        return np.stack([a_in, v, a_out], axis=1).reshape(-1, v.shape[-1])  # [in, value, out] per key

    zeros = np.zeros(5)
    t_cubic = cubic(trans, np.stack([zeros, dh_in, zeros], -1), np.stack([zeros, dh_out, zeros], -1))
    r_cubic = cubic(rot, dq, dq)
    mesh = {}
    channels = []
    for x, name, interp, color in [(-2.5, "step", "STEP", (0.9, 0.3, 0.25)),
                                   (0.0, "linear", "LINEAR", (0.3, 0.8, 0.35)),
                                   (2.5, "cubicspline", "CUBICSPLINE", (0.25, 0.45, 0.95))]:
        mesh[name] = b.mesh(name, _box((0.8, 0.8, 0.8), center=(0.0, 0.4, 0.0), color=color), mat)
        t = trans + [x, 0.0, 0.0]
        n = b.node(name, mesh=mesh[name], translation=t[0], rotation=rot[0])
        if interp == "CUBICSPLINE":
            tv = t_cubic.copy()
            tv[1::3] = t
            channels += [(n, "translation", times, tv, interp), (n, "rotation", times, r_cubic, interp)]
        else:
            channels += [(n, "translation", times, t, interp), (n, "rotation", times, rot, interp)]
    b.animation("trio", channels)
    b.framing_camera((0.0, 0.9, 0.0), 6.5, azimuth_deg=25.0, elevation_deg=18.0)
    return b.to_glb()


def _solar_system() -> bytes:
    """Sun (pulsing scale), planet orbiting the sun, moon orbiting the planet: nested pivots."""
    b = _Builder("solar_system")
    mat = b.material("bodies")

    def sun_colors(n):
        t = 0.5 + 0.5 * n[:, 1]
        return np.stack([np.ones_like(t), 0.55 + 0.3 * t, 0.1 + 0.1 * t], -1)

    def planet_colors(n):
        band = 0.5 + 0.5 * np.sin(n[:, 1] * 9.0 + 2.0 * np.sin(3.0 * np.arctan2(n[:, 0], n[:, 2])))
        ice = np.abs(n[:, 1]) > 0.8
        col = np.stack([0.15 + 0.2 * band, 0.35 + 0.4 * band, 0.85 - 0.4 * band], -1)
        return np.where(ice[:, None], 0.95, col)

    def moon_colors(n):
        g = 0.55 + 0.2 * np.sin(7.0 * n[:, 0]) * np.cos(5.0 * n[:, 2])
        return np.stack([g, g, g * 0.95], -1)

    loop = 6.0
    sun = b.node("sun", mesh=b.mesh("sun", _sphere(1.2, sun_colors), mat))
    pulse_t = np.linspace(0.0, loop, 13)
    pulse = 1.0 + 0.12 * np.sin(2 * np.pi * pulse_t / 2.0)[:, None] * np.ones(3)
    orbit_t = np.linspace(0.0, loop, 7)  # 60° per key: a whole turn of the planet per loop
    orbit = b.node("planet_orbit")
    planet = b.node("planet", orbit, translation=(3.5, 0.0, 0.0),
                    mesh=b.mesh("planet", _sphere(0.6, planet_colors), mat))
    tilt = b.node("moon_tilt", planet, rotation=_qaxis((1, 0, 0), 15.0))
    moon_t = np.linspace(0.0, loop, 25)  # 60° per key: four turns of the moon per loop
    moon_orbit = b.node("moon_orbit", tilt)
    b.node("moon", moon_orbit, translation=(1.1, 0.0, 0.0), mesh=b.mesh("moon", _sphere(0.22, moon_colors, 8, 16), mat))
    spin_t = np.linspace(0.0, loop, 13)  # the planet spins twice per loop about a tilted axis
    spin_axis = (np.sin(np.radians(23.0)), np.cos(np.radians(23.0)), 0.0)
    b.animation("orbits", [
        (sun, "scale", pulse_t, pulse, "LINEAR"),
        (orbit, "rotation", orbit_t, _qhemisphere(_qaxis((0, 1, 0), np.linspace(0, 360, 7))), "LINEAR"),
        (planet, "rotation", spin_t, _qhemisphere(_qaxis(spin_axis, np.linspace(0, 720, 13))), "LINEAR"),
        (moon_orbit, "rotation", moon_t, _qhemisphere(_qaxis((0, 1, 0), np.linspace(0, 1440, 25))), "LINEAR"),
    ])
    b.framing_camera((0.0, -0.3, 0.0), 11.5, azimuth_deg=30.0, elevation_deg=30.0)
    return b.to_glb()


#: Name of each generated clip -> function returning its GLB bytes.
CLIP_BUILDERS: dict[str, Callable[[], bytes]] = {
    "robot_arm": _robot_arm,
    "gimbal": _gimbal,
    "tumbling_die": _tumbling_die,
    "checker_flyover": _checker_flyover,
    "interpolation_trio": _interpolation_trio,
    "solar_system": _solar_system,
}


def build_clip(name: str) -> bytes:
    """The GLB bytes of the generated clip ``name`` (a key of :data:`CLIP_BUILDERS`).

    Parameters
    ----------
    name : str
        One of ``robot_arm``, ``gimbal``, ``tumbling_die``, ``checker_flyover``,
        ``interpolation_trio``, ``solar_system``.

    Returns
    -------
    bytes
        A glTF 2.0 binary (GLB), identical on every run.
    """
    if name not in CLIP_BUILDERS:
        raise AnimkitError(f"no generated clip named {name!r}; known: {', '.join(CLIP_BUILDERS)}")
    return CLIP_BUILDERS[name]()


def write_clips(outdir: str | Path) -> list[Path]:
    """Write every generated clip as ``<outdir>/<name>.glb``.

    Parameters
    ----------
    outdir : str or Path
        Destination folder, created if missing.

    Returns
    -------
    list of Path
        The written files, in :data:`CLIP_BUILDERS` order.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in CLIP_BUILDERS:
        path = out / f"{name}.glb"
        path.write_bytes(build_clip(name))
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m animkit.clipgen [OUTDIR]`` (default: the bundled clips folder)."""
    parser = argparse.ArgumentParser(prog="python -m animkit.clipgen", description=main.__doc__)
    parser.add_argument("outdir", nargs="?", default=None, help="destination folder (default: the bundled clips folder)")
    args = parser.parse_args(argv)
    for path in write_clips(clips_dir() if args.outdir is None else args.outdir):
        print(f"{path}  {path.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())

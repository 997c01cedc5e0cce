"""Write an :class:`~animkit.asset.Asset` back to glTF (``.glb``, or ``.gltf`` + ``.bin``).

>>> from animkit import load
>>> from animkit.io.writer import write
>>> asset = load("clips/Fox.glb")                                   # doctest: +SKIP
>>> write(asset, "Fox_copy.glb")                                    # doctest: +SKIP
>>> write(asset, "Fox_walk.gltf", clips=[asset.clips[1]])           # doctest: +SKIP

The writer is the loader's mirror and keeps everything it is not asked to change: it starts from
the document JSON as loaded (``asset.source``) and the bytes of every buffer view, so nodes,
meshes, materials, names, ``extras``, unknown extensions, accessor types and normalization,
sparse accessors and image bytes are written as they were.  Only the animations are rewritten,
and only when ``clips`` is given:

* a track whose key times and values are the arrays the loader decoded (the same objects: an
  untouched track, or one rebuilt around them) keeps its accessors byte for byte (copied into
  views of their own, so the old animation data can be dropped);
* an edited track gets new accessors appended after the kept data, in the format of the
  accessor it replaces (float, or the same normalized integer type for rotations and weights
  when its values fit that type's range), the key times as float32 with ``min``/``max``;
* channels and samplers keep their ``extras`` and extensions (looked up by the track's
  ``pointer``), and so do animations; channels the loader does not turn into node tracks (e.g.
  ``KHR_animation_pointer`` targets) are kept with their samplers as they were.

All buffers are merged into one (the GLB ``BIN`` chunk, or ``<name>.bin`` beside a ``.gltf``)
and images stored as external files are embedded in buffer views, so the output stands alone.
``EXT_meshopt_compression`` views stay compressed, as the spec lays them out: their compressed
bytes go into the merged buffer (the extension's ``buffer``/``byteOffset``), and a view whose
own buffer had no data (a ``fallback`` buffer) keeps its place in one data-less fallback buffer
after it, so a reader without the extension still sees the same layout.
Buffer views each keep their offset modulo 4, which keeps every accessor aligned.  Accessors
and buffer views that only the replaced animation data used are dropped (with every index into
them renumbered) unless the document uses an extension whose references the writer does not
know, in which case they stay, unused but valid.  Files are written atomically
(:mod:`animkit.export.atomic`), the ``.bin`` before the ``.gltf`` that names it.
"""

from __future__ import annotations

import base64
import copy
import json
import struct
import urllib.parse
from pathlib import Path

import numpy as np

from ..errors import ExportError, GltfError
from ..export.atomic import atomic_write_bytes
from . import meshopt
from .accessors import COMPONENT_DTYPES, NORMALIZED_DIVISORS
from .container import BUFFER_MIME_TYPES, IMAGE_MIME_TYPES, Budget, read_uri

__all__ = ["write", "COMPACTION_SAFE_EXTENSIONS"]

#: Extensions whose objects hold no accessor or buffer view indices other than those the writer
#: renumbers (``EXT_mesh_gpu_instancing`` attributes); with any other extension in
#: ``extensionsUsed`` no accessor or buffer view is dropped.
COMPACTION_SAFE_EXTENSIONS = frozenset({
    "KHR_mesh_quantization", "KHR_texture_transform", "KHR_materials_unlit", "KHR_materials_emissive_strength",
    "KHR_materials_ior", "KHR_materials_specular", "KHR_materials_transmission", "KHR_materials_volume",
    "KHR_materials_clearcoat", "KHR_materials_sheen", "KHR_materials_iridescence", "KHR_materials_anisotropy",
    "KHR_materials_dispersion", "KHR_materials_variants", "KHR_lights_punctual", "KHR_animation_pointer",
    "KHR_node_visibility", "KHR_texture_basisu", "EXT_texture_webp", "EXT_mesh_gpu_instancing",
    "EXT_meshopt_compression",  # names buffers (rewritten by the merge), no accessor or view
})

_GLB_HEADER = struct.Struct("<4sII")
_CHUNK_HEADER = struct.Struct("<II")
_CHUNK_JSON, _CHUNK_BIN = 0x4E4F534A, 0x004E4942
_FLOAT = 5126
_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_TYPES = {n: name for name, n in _COMPONENTS.items()}
_RANGE = {5120: (-1.0, 1.0), 5121: (0.0, 1.0), 5122: (-1.0, 1.0), 5123: (0.0, 1.0)}
_INT_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2"}


def write(asset, path, *, clips=None, embed: bool = False) -> Path:
    """Write ``asset`` to ``path``: ``.glb`` (binary) or anything else as ``.gltf`` + ``.bin``.

    Parameters
    ----------
    asset : Asset
        A loaded asset (``asset.source`` holds the document and bytes it came from).
    path : str or PathLike
        Output file.  A ``.gltf`` gets its buffer in ``<stem>.bin`` beside it.
    clips : sequence of Clip, optional
        The animations to write, in order, replacing the file's (``None``: the file's
        animations exactly as loaded).  Tracks keep their glTF channel via ``Track.pointer``;
        see the module docstring for what is kept and what is new.
    embed : bool
        For ``.gltf``: the buffer as a base64 ``data:`` URI inside the file instead of a
        ``.bin`` beside it (one self-contained file).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ExportError
        When the asset was not loaded from a file, a track cannot be stored (key times that
        collapse in float32) or the file cannot be written.
    """
    source = getattr(asset, "source", None)
    if source is None:
        raise ExportError("cannot write an asset without its loaded document (asset.source is None)")
    path = Path(path)
    doc = copy.deepcopy(source.document)
    budget = Budget(2**62)  # the loader already charged and checked these bytes
    views = _view_bytes(source, doc, budget)
    if clips is not None:
        old_accessors = _animation_accessors(doc)
        _AnimationWriter(asset, doc, views).write(list(clips))
        if not doc["animations"]:
            del doc["animations"]
        if set(doc.get("extensionsUsed", [])) <= COMPACTION_SAFE_EXTENSIONS:
            _drop_unused(doc, old_accessors, views)
    blob, fallback = _merge(doc, source, views, budget)
    _write_file(doc, blob, fallback, path, embed)
    return path


# --- reading what the file has ------------------------------------------------------------------


class _Compressed:
    """An ``EXT_meshopt_compression`` view: its own bytes (``None`` in a data-less fallback
    buffer), its compressed bytes, and the decoded bytes its accessors read."""

    __slots__ = ("stored", "compressed", "decoded")

    def __init__(self, stored: bytes | None, compressed: bytes, decoded: bytes):
        self.stored, self.compressed, self.decoded = stored, compressed, decoded


def _data(view) -> bytes:
    """The bytes accessors read from a view (decoded, for a compressed one)."""
    return view.decoded if type(view) is _Compressed else view


def _view_bytes(source, doc: dict, budget: Budget) -> list:
    """Every buffer view of ``doc``, in order: its bytes, or a :class:`_Compressed`."""
    buffers = []
    for i, buf in enumerate(doc.get("buffers", [])):
        uri = buf.get("uri")
        if uri is None and (i != 0 or source.glb_bin is None):
            buffers.append(None)  # a meshopt fallback buffer without data (the loader checked it)
            continue
        data = source.glb_bin if uri is None else read_uri(uri, source.base_dir, f"/buffers/{i}/uri",
                                                           BUFFER_MIME_TYPES, budget)[0]
        buffers.append(memoryview(data)[:buf["byteLength"]])

    def stored(b: int, offset: int, length: int) -> bytes | None:
        return None if buffers[b] is None else bytes(buffers[b][offset:offset + length])

    views = []
    for i, v in enumerate(doc.get("bufferViews", [])):
        own = stored(v["buffer"], v.get("byteOffset", 0), v["byteLength"])
        ext = v.get("extensions", {}).get(meshopt.EXTENSION)
        if ext is None:
            if own is None:  # nothing read it, so the loader let it be; the merged buffer cannot hold it
                raise ExportError(f"/bufferViews/{i}: its buffer {v['buffer']} has no data to write")
            views.append(own)
            continue
        decoded = meshopt.decode_view(ext, f"/bufferViews/{i}/extensions/{meshopt.EXTENSION}", buffers,
                                      v["byteLength"], v.get("byteStride"), budget)
        views.append(_Compressed(own, stored(ext["buffer"], ext.get("byteOffset", 0), ext["byteLength"]), decoded))
    return views


def _animation_accessors(doc: dict) -> set[int]:
    return {s[key] for anim in doc.get("animations", []) for s in anim.get("samplers", [])
            for key in ("input", "output") if key in s}


# --- animations ---------------------------------------------------------------------------------


def _parse_pointer(pointer: str):
    """``(animation, channel)`` of a ``/animations/a/channels/c`` pointer, or None."""
    parts = pointer.split("/")
    if len(parts) == 5 and parts[0] == "" and parts[1] == "animations" and parts[3] == "channels" \
            and parts[2].isdigit() and parts[4].isdigit():
        return int(parts[2]), int(parts[4])
    return None


class _AnimationWriter:
    """Rebuilds ``doc["animations"]`` from clips, appending accessors for edited tracks."""

    def __init__(self, asset, doc: dict, views: list):
        self.doc = doc
        self.original = copy.deepcopy(doc.get("animations", []))
        # the tracks as the loader decoded them, by channel pointer
        self.loaded = {t.pointer: t for _, tracks in asset.animations for t in tracks}
        self.accessors = doc.setdefault("accessors", [])
        self.doc_views = doc.setdefault("bufferViews", [])
        self.views = views  # the bytes of every view; the new data goes to one more, at the end
        self.region = bytearray()
        self._times: dict[bytes, int] = {}
        self._copies: dict[int, int] = {}

    def write(self, clips: list) -> None:
        self.doc["animations"] = [anim for anim in map(self._animation, clips) if anim["channels"]]
        if self.region:
            self.doc_views.append({"buffer": 0, "byteLength": len(self.region)})
            self.views.append(bytes(self.region))

    def _origin(self, clip):
        for track in clip.tracks:
            where = _parse_pointer(track.pointer)
            if where is not None and where[0] < len(self.original):
                return where[0]
        return None

    def _animation(self, clip) -> dict:
        a = self._origin(clip)
        source = self.original[a] if a is not None else {}
        anim = {k: copy.deepcopy(v) for k, v in source.items() if k not in ("channels", "samplers")}
        if clip.name != (source.get("name") or f"animation_{a}"):
            anim["name"] = clip.name
        channels, samplers, sampler_index = [], [], {}

        def add_sampler(entry: dict) -> int:
            key = json.dumps(entry, sort_keys=True)
            if key not in sampler_index:
                sampler_index[key] = len(samplers)
                samplers.append(entry)
            return sampler_index[key]

        for track in clip.tracks:
            channel, sampler = self._track(track)
            channel["sampler"] = add_sampler(sampler)
            channels.append(channel)
        if a is not None:  # channels the loader skipped (no node, an invalid pointer) stay as they were
            for c, channel in enumerate(source.get("channels", [])):
                if f"/animations/{a}/channels/{c}" not in self.loaded:
                    kept = copy.deepcopy(channel)
                    kept["sampler"] = add_sampler(copy.deepcopy(source["samplers"][channel["sampler"]]))
                    channels.append(kept)
        anim["channels"], anim["samplers"] = channels, samplers
        return anim

    def _track(self, track) -> tuple[dict, dict]:
        where = _parse_pointer(track.pointer)
        channel, sampler, loaded = {}, {}, None
        if where is not None and where[0] < len(self.original):
            a, c = where
            channels = self.original[a].get("channels", [])
            if c < len(channels):
                channel = copy.deepcopy(channels[c])
                sampler = copy.deepcopy(self.original[a]["samplers"][channel["sampler"]])
                loaded = self.loaded.get(track.pointer)
        channel.pop("sampler", None)
        pointer = getattr(track, "target", "")  # a KHR_animation_pointer PropertyTrack
        if pointer:
            extension = channel.setdefault("target", {"path": "pointer"}).setdefault("extensions", {})
            extension.setdefault("KHR_animation_pointer", {})["pointer"] = pointer
        else:
            target = channel.setdefault("target", {})
            target["node"], target["path"] = int(track.node), track.path
        if loaded is not None and loaded.interpolation == track.interpolation and (
                loaded is track or (loaded.times is track.times and loaded.values is track.values)):
            sampler["input"], sampler["output"] = self._copy(sampler["input"]), self._copy(sampler["output"])
        else:
            sampler["input"] = self._times_accessor(np.asarray(track.times, dtype=np.float64), track.pointer)
            sampler["output"] = self._values_accessor(track, self.accessors[sampler["output"]]
                                                      if "output" in sampler else None)
        sampler["interpolation"] = track.interpolation
        return channel, sampler

    def _copy(self, index: int) -> int:
        """A copy of an unchanged track's accessor in a view of its own (its old view may go).

        Its bytes are copied as they are; strided and sparse accessors keep their index.
        """
        if index not in self._copies:
            accessor = self.accessors[index]
            view = self.doc_views[accessor["bufferView"]] if "bufferView" in accessor else None
            if view is None or "byteStride" in view or "sparse" in accessor:
                self._copies[index] = index
            else:
                size = (COMPONENT_DTYPES[accessor["componentType"]].itemsize * _COMPONENTS[accessor["type"]]
                        * accessor["count"])
                start = accessor.get("byteOffset", 0)
                data = _data(self.views[accessor["bufferView"]])[start:start + size]
                copied = {k: v for k, v in accessor.items() if k not in ("bufferView", "byteOffset")}
                self._copies[index] = self._append(data, copied)
        return self._copies[index]

    def _append(self, data: bytes, accessor: dict) -> int:
        """Add ``accessor`` over ``data`` at a 4-byte aligned offset of the new view."""
        self.region += b"\0" * (-len(self.region) % 4)
        accessor["bufferView"] = len(self.doc_views)  # the view write() adds at the end
        if self.region:
            accessor["byteOffset"] = len(self.region)
        self.region += data
        self.accessors.append(accessor)
        return len(self.accessors) - 1

    def _times_accessor(self, times: np.ndarray, pointer: str) -> int:
        stored = times.astype("<f4")
        if stored.size > 1 and not np.all(stored[1:] > stored[:-1]):
            raise ExportError(f"{pointer or 'a track'}: key times are not strictly increasing in float32")
        data = stored.tobytes()
        if data not in self._times:
            self._times[data] = self._append(data, {
                "componentType": _FLOAT, "count": int(stored.size), "type": "SCALAR",
                "min": [float(stored.min())], "max": [float(stored.max())]})
        return self._times[data]

    def _values_accessor(self, track, original: dict | None) -> int:
        values = np.asarray(track.values, dtype=np.float64)
        if original is not None:
            atype = original["type"]
        else:
            atype = {"weights": "SCALAR", "rotation": "VEC4", "translation": "VEC3", "scale": "VEC3"}.get(
                track.path, _TYPES.get(values.shape[-1], "SCALAR"))
        flat = values.reshape(-1, _COMPONENTS[atype])
        ctype = original.get("componentType", _FLOAT) if original is not None and original.get("normalized") else _FLOAT
        if ctype != _FLOAT and ctype in _RANGE:
            low, high = _RANGE[ctype]
            if flat.min() < low or flat.max() > high:  # tangents can leave the type's range
                ctype = _FLOAT
        if ctype == _FLOAT:
            data = flat.astype("<f4").tobytes()
            accessor = {"componentType": _FLOAT, "count": int(flat.shape[0]), "type": atype}
        else:
            divisor = NORMALIZED_DIVISORS[ctype]
            data = np.round(flat * divisor).astype(_INT_DTYPES[ctype]).tobytes()
            accessor = {"componentType": ctype, "normalized": True, "count": int(flat.shape[0]), "type": atype}
        return self._append(data, accessor)


# --- dropping what only the old animations used -------------------------------------------------


def _accessor_refs(doc: dict):
    """Every place in ``doc`` that holds an accessor index, as ``(container, key)`` pairs."""
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            attributes = prim.get("attributes", {})
            yield from ((attributes, k) for k in attributes)
            if "indices" in prim:
                yield prim, "indices"
            for target in prim.get("targets", []):
                yield from ((target, k) for k in target)
    for skin in doc.get("skins", []):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices"
    for anim in doc.get("animations", []):
        for sampler in anim.get("samplers", []):
            yield from ((sampler, k) for k in ("input", "output") if k in sampler)
    for node in doc.get("nodes", []):
        attributes = node.get("extensions", {}).get("EXT_mesh_gpu_instancing", {}).get("attributes", {})
        yield from ((attributes, k) for k in attributes)


def _view_refs(doc: dict):
    """Every place in ``doc`` that holds a buffer view index."""
    for accessor in doc.get("accessors", []):
        if "bufferView" in accessor:
            yield accessor, "bufferView"
        sparse = accessor.get("sparse", {})
        for part in ("indices", "values"):
            if part in sparse:
                yield sparse[part], "bufferView"
    for image in doc.get("images", []):
        if "bufferView" in image:
            yield image, "bufferView"


def _renumber(refs: list, keep: np.ndarray) -> None:
    new_index = np.cumsum(keep) - 1
    for holder, key in refs:
        holder[key] = int(new_index[holder[key]])


def _drop_unused(doc: dict, old_animation_accessors: set, views: list) -> None:
    """Drop the accessors only the replaced animations used, then the views only they used."""
    refs = list(_accessor_refs(doc))
    used = {holder[key] for holder, key in refs}
    accessors = doc.get("accessors", [])
    keep = np.array([i in used or i not in old_animation_accessors for i in range(len(accessors))], dtype=bool)
    dropped = {"accessors": [accessors[i] for i in np.flatnonzero(~keep)]}
    dropped_views = {holder[key] for holder, key in _view_refs(dropped)}
    _renumber(refs, keep)
    doc["accessors"] = [a for a, k in zip(accessors, keep) if k]
    refs = list(_view_refs(doc))
    used = {holder[key] for holder, key in refs}
    all_views = doc.get("bufferViews", [])
    keep = np.array([i in used or i not in dropped_views for i in range(len(all_views))], dtype=bool)
    _renumber(refs, keep)
    doc["bufferViews"] = [v for v, k in zip(all_views, keep) if k]
    views[:] = [d for d, k in zip(views, keep) if k]


# --- one buffer, one file -----------------------------------------------------------------------


def _image_mime(data: bytes, fallback: str | None) -> str:
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "image/png"
    if data[:3] == b"\xff\xd8\xff":
        return "image/jpeg"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if data[:12] == b"\xabKTX 20\xbb\r\n\x1a\n":
        return "image/ktx2"
    return fallback or "application/octet-stream"


def _merge(doc: dict, source, views: list, budget: Budget) -> tuple[bytes, int]:
    """Lay every buffer view (and every external image) out in one buffer.

    Each view keeps its byte offset modulo 4, so accessor alignment (offset of accessor plus
    view a multiple of the component size) is unchanged.  A compressed view's compressed bytes
    follow its own, 4-byte aligned; a compressed view without data of its own is laid out the
    same way in the fallback buffer (buffer 1).

    Returns
    -------
    blob : bytes
        The merged buffer.
    fallback_length : int
        The byte length of the data-less fallback buffer (0: none).
    """
    doc_views = doc.setdefault("bufferViews", [])
    for i, image in enumerate(doc.get("images", [])):
        uri = image.get("uri")
        if uri is None or uri.startswith("data:"):
            continue
        try:
            data, _ = read_uri(uri, source.base_dir, f"/images/{i}/uri", IMAGE_MIME_TYPES, budget)
        except GltfError as exc:
            if exc.code != "FILE_NOT_FOUND":
                raise
            continue  # the loader warned about it; the reference stays as the file had it
        del image["uri"]
        image["mimeType"] = _image_mime(data, image.get("mimeType"))
        image["bufferView"] = len(doc_views)
        doc_views.append({"buffer": 0, "byteLength": len(data)})
        views.append(data)
    for key in ("accessors", "bufferViews"):
        if key in doc and not doc[key]:
            del doc[key]  # glTF arrays are never empty
    parts, size, fallback = [], 0, 0

    def place(data: bytes, offset: int) -> int:
        nonlocal size
        pad = (offset - size) % 4
        parts.append(b"\0" * pad + data)
        size += pad + len(data)
        return size - len(data)

    for view, data in zip(doc_views, views):
        if type(data) is _Compressed:
            if data.stored is None:
                fallback += (view.get("byteOffset", 0) - fallback) % 4
                view["buffer"], view["byteOffset"] = 1, fallback
                fallback += view["byteLength"]
            else:
                view["buffer"], view["byteOffset"] = 0, place(data.stored, view.get("byteOffset", 0))
            ext = view["extensions"][meshopt.EXTENSION]
            ext["buffer"], ext["byteOffset"] = 0, place(data.compressed, 0)
            if ext["byteOffset"] == 0:
                del ext["byteOffset"]
        else:
            view["buffer"], view["byteOffset"] = 0, place(data, view.get("byteOffset", 0))
        if view["byteOffset"] == 0:
            del view["byteOffset"]
    parts.append(b"\0" * (-size % 4))
    return b"".join(parts), fallback


def _write_file(doc: dict, blob: bytes, fallback: int, path: Path, embed: bool) -> None:
    """Write ``doc`` with ``blob`` as its buffer 0 (and a data-less meshopt fallback buffer 1 of
    ``fallback`` bytes, when not 0), both keeping the name and extras of the file's first such."""
    old = doc.get("buffers", [])
    kinds = [meshopt.is_fallback(buf, f"/buffers/{i}") for i, buf in enumerate(old)]
    first = next((dict(buf) for buf, kind in zip(old, kinds) if not kind), {})
    first.pop("uri", None)
    if not blob:
        doc.pop("buffers", None)
    extra = []
    if fallback:
        marked = next((dict(buf) for buf, kind in zip(old, kinds) if kind),
                      {"extensions": {meshopt.EXTENSION: {"fallback": True}}})
        marked.pop("uri", None)
        extra = [dict(marked, byteLength=fallback)]
    if path.suffix.lower() == ".glb":
        if blob:
            doc["buffers"] = [dict(first, byteLength=len(blob))] + extra
        body = json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
        body += b" " * (-len(body) % 4)
        chunks = _CHUNK_HEADER.pack(len(body), _CHUNK_JSON) + body
        if blob:
            chunks += _CHUNK_HEADER.pack(len(blob), _CHUNK_BIN) + blob
        atomic_write_bytes(path, _GLB_HEADER.pack(b"glTF", 2, _GLB_HEADER.size + len(chunks)) + chunks)
        return
    if blob and embed:
        doc["buffers"] = [dict(first, byteLength=len(blob),
                               uri="data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii"))] + extra
    elif blob:
        bin_path = path.with_name(path.stem + ".bin")
        if bin_path == path:
            raise ExportError(f"cannot write {path}: its buffer file would have the same name")
        doc["buffers"] = [dict(first, byteLength=len(blob), uri=urllib.parse.quote(bin_path.name))] + extra
        atomic_write_bytes(bin_path, blob)
    atomic_write_bytes(path, json.dumps(doc, indent=1, ensure_ascii=False).encode("utf-8"))

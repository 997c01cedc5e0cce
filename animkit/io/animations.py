"""glTF animations as :class:`~animkit.anim.track.Track` lists.

Each channel with its sampler becomes one Track.  Checked: input times are SCALAR floats,
finite, >= 0 and strictly increasing (repeated times are repaired as the jump three.js plays,
with a warning; decreasing ones are an error); the output count is ``K`` (``3K`` for CUBICSPLINE) times
the component count (the morph-target count for weights); output formats per path (float, or
normalized integers for rotations and weights, decoded by the spec's formulas); rotation keys
must not be zero quaternions, and non-unit ones are renormalized with a warning (for
CUBICSPLINE only the values, never the tangents).  Channels without ``target.node`` are skipped
with a warning.  KHR_animation_pointer channels (``path: "pointer"``) are resolved and checked by
:mod:`animkit.anim.properties` and become PropertyTracks; invalid ones are skipped with a warning.
"""

from __future__ import annotations

import numpy as np

from ..anim.properties import PointerProblem, channel_pointer, check_output, resolve
from ..anim.track import Track
from ..conventions import INTERPOLATIONS, TARGET_PATHS
from ..errors import GltfError
from ..scene.graph import Scene
from .accessors import Accessors
from .nodes import UNIT_TOLERANCE
from .schema import MISSING, child, get_enum, get_index, get_list, get_obj, get_str

__all__ = ["read_animations", "PATH_FORMATS"]

_INTERPOLATIONS = frozenset(INTERPOLATIONS)
_PATHS = frozenset(TARGET_PATHS) | {"pointer"}  # "pointer": KHR_animation_pointer (anim.properties)
_FLOAT = {(5126, False)}
_NORM = {(5120, True), (5121, True), (5122, True), (5123, True)}

#: Allowed output (accessor type, (componentType, normalized)) per channel path.
PATH_FORMATS = {
    "translation": ("VEC3", _FLOAT),
    "scale": ("VEC3", _FLOAT),
    "rotation": ("VEC4", _FLOAT | _NORM),
    "weights": ("SCALAR", _FLOAT | _NORM),
}


def read_animations(doc: dict, acc: Accessors, scene: Scene, meshes: list, warn) -> list[tuple[str, list[Track]]]:
    """Decode ``doc["animations"]``.

    Parameters
    ----------
    doc : dict
    acc : Accessors
    scene : Scene
        For node checks (animated matrix nodes are an error) and morph-target counts.
    meshes : list of Mesh
    warn : callable
        ``warn(message, code, pointer, repair=True)`` for skipped channels (``repair=False``: not
        an error under ``strict``), renormalized rotations and repeated key times.

    Returns
    -------
    list of (name, list of Track)
        In file order; unnamed animations are called ``"animation_<i>"``.
    """
    animations = get_list(doc, "animations", "")
    if not animations:
        return []
    acc.prefetch(_sampler_accessors(animations))
    n_nodes = scene.n_nodes
    has_matrix = scene.has_matrix.tolist()  # plain lists: per-channel numpy scalar indexing is slow
    node_mesh = scene.mesh.tolist()
    pending = []  # (name, [(node, path, decoded, cptr)]); Tracks are built once rotations are normalized
    rotations: list[list] = []  # [values, pointer, cubic], normalized together at the end
    for a, anim in enumerate(animations):
        aptr = f"/animations/{a}"
        if not isinstance(anim, dict):
            raise GltfError("TYPE_MISMATCH", aptr, "expected an object")
        samplers = get_list(anim, "samplers", aptr, MISSING, min_items=1)
        n_samplers = len(samplers)
        times_of: dict[int, tuple] = {}  # validated key times (and kept keys) per input accessor
        decoded: dict[tuple, list] = {}
        channels = []
        seen = {}
        pointer_channels = []
        for c, channel in enumerate(get_list(anim, "channels", aptr, MISSING, min_items=1)):
            cptr = f"{aptr}/channels/{c}"
            if not isinstance(channel, dict):
                raise GltfError("TYPE_MISMATCH", cptr, "expected an object")
            s = get_index(channel, "sampler", cptr, n_samplers, "this animation's samplers", default=MISSING)
            target = get_obj(channel, "target", cptr, MISSING)
            tptr = f"{cptr}/target"
            path = get_enum(target, "path", tptr, _PATHS)
            if path == "pointer":  # KHR_animation_pointer: after the node channels (see _pointer_channels)
                pointer_channels.append((c, cptr, s, target))
                continue
            node = get_index(target, "node", tptr, n_nodes, "nodes")
            if node is None or path not in TARGET_PATHS:
                warn(f"{cptr}: channel without target.node (or with an unsupported path) skipped",
                     "ANIMATION_CHANNEL_SKIPPED", cptr, repair=False)
                continue
            if (node, path) in seen:
                raise GltfError("ANIMATION_DUPLICATE_TARGETS", cptr,
                                f"node {node} {path} is already animated by channel {seen[node, path]}")
            seen[node, path] = c
            if path == "weights":
                mesh = node_mesh[node]
                n_comp = meshes[mesh].n_targets if mesh >= 0 else 0
                if n_comp == 0:
                    raise GltfError("ANIMATION_CHANNEL_TARGET_NODE_WEIGHTS_NO_MORPHS", child(tptr, "node"),
                                    f"node {node} has no mesh with morph targets")
            else:
                if has_matrix[node]:
                    raise GltfError("ANIMATION_CHANNEL_TARGET_NODE_MATRIX", child(tptr, "node"),
                                    f"node {node} has a matrix; only TRS nodes can be animated")
                n_comp = 4 if path == "rotation" else 3
            key = (s, path, n_comp)
            entry = decoded.get(key)
            if entry is None:
                entry = decoded[key] = _read_sampler(samplers[s], f"{aptr}/samplers/{s}", acc, path, n_comp,
                                                     times_of, warn)
                if path == "rotation":
                    rotations.append(entry)
            channels.append((node, path, entry, cptr, None))
        if pointer_channels:  # resolved after the node channels (they win a conflict), kept in file order
            channels += _pointer_channels(doc, pointer_channels, samplers, aptr, acc, scene, meshes, seen, decoded,
                                          times_of, rotations, warn)
            channels.sort(key=lambda entry: int(entry[3].rsplit("/", 1)[1]))
        pending.append((get_str(anim, "name", aptr, "") or f"animation_{a}", channels))
    _unit_rotations(rotations, warn)
    return [(name, [Track(node, path, entry[0], entry[1], entry[2], cptr) if target is None
                    else target.track(entry[0], entry[1], entry[2], cptr)
                    for node, path, entry, cptr, target in channels])
            for name, channels in pending]


def _sampler_accessors(animations: list) -> list:
    """Input and output accessor indices of every sampler (unchecked), for Accessors.prefetch."""
    out = []
    for anim in animations:
        samplers = anim.get("samplers") if type(anim) is dict else None
        for sampler in samplers if type(samplers) is list else ():
            if type(sampler) is dict:
                out.append(sampler.get("input"))
                out.append(sampler.get("output"))
    return out


def _read_sampler(sampler, ptr: str, acc: Accessors, path: str, n_comp: int, times_of: dict, warn,
                  formats: tuple | None = None) -> list:
    """[times, values, interpolation, pointer] of one sampler.

    ``formats`` replaces ``PATH_FORMATS[path]`` (pointer channels: the property's type).

    Rotation values are not final: :func:`_unit_rotations` replaces them with normalized ones.
    """
    if not isinstance(sampler, dict):
        raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
    interpolation = get_enum(sampler, "interpolation", ptr, _INTERPOLATIONS, "LINEAR")
    inp = get_index(sampler, "input", ptr, acc.count, "accessors", default=MISSING)
    outp = get_index(sampler, "output", ptr, acc.count, "accessors", default=MISSING)
    read = times_of.get(inp)
    if read is None:
        read = times_of[inp] = _read_times(acc, inp, f"{ptr}/input", warn)
    times, keep = read
    oinfo = acc.info(outp)
    otype, formats = PATH_FORMATS[path] if formats is None else formats
    if oinfo["type"] != otype or (oinfo["componentType"], oinfo["normalized"]) not in formats:
        raise GltfError("ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_FORMAT", f"{ptr}/output",
                        f"{path} expects {otype} floats{' or normalized integers' if len(formats) > 1 else ''}, "
                        f"found {oinfo['type']} / {oinfo['componentType']} normalized={oinfo['normalized']}")
    k = times.shape[0] if keep is None else acc.info(inp)["count"]
    cubic = interpolation == "CUBICSPLINE"
    per_key_elements = (3 if cubic else 1) * (n_comp if otype == "SCALAR" else 1)
    if oinfo["count"] != k * per_key_elements:
        raise GltfError("ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT", f"{ptr}/output",
                        f"expected {k * per_key_elements} elements ({k} keys x {per_key_elements}), "
                        f"found {oinfo['count']}")
    # float64 already: the formats allowed are floats and normalized integers (and for pointer
    # channels plain integers, which KHR_animation_pointer converts to equal floats)
    values = acc.read(outp, f"{ptr}/output")
    if values.dtype != np.float64:
        values = values.astype(np.float64)
        values.flags.writeable = False
    shape = (k, 3, n_comp) if cubic else (k, n_comp)
    if values.shape != shape:
        values = values.reshape(shape)  # a read-only view of the shared, read-only accessor array
    if keep is not None:  # repeated key times: the keys that stay (see _repeated_times)
        values = values[keep]
        values.flags.writeable = False
    return [times, values, interpolation, f"{ptr}/output"]


def _read_times(acc: Accessors, index: int, ptr: str, warn) -> tuple[np.ndarray, np.ndarray | None]:
    """Key times: SCALAR floats, >= 0, increasing (finite is checked by the accessor).

    Returns the times and ``None``, or for repeated key times the repaired times and the
    indices of the keys they keep (:func:`_repeated_times`).
    """
    info = acc.info(index)
    if info["type"] != "SCALAR" or info["componentType"] != 5126 or info["normalized"]:
        raise GltfError("ANIMATION_SAMPLER_INPUT_ACCESSOR_INVALID_FORMAT", ptr,
                        f"expected SCALAR floats, found {info['type']} / {info['componentType']}")
    times = acc.read(index, ptr)
    if times[0] < 0:
        raise GltfError("ACCESSOR_ANIMATION_INPUT_NEGATIVE", ptr, f"key times must be >= 0, found {times[0]}")
    if times.shape[0] > 1 and not (times[1:] > times[:-1]).all():
        _check_increasing(times, times[1:] >= times[:-1], ptr)
        return _repeated_times(times, ptr, warn)
    return times, None


def _check_increasing(times: np.ndarray, ok: np.ndarray, ptr: str) -> None:
    """``ACCESSOR_ANIMATION_INPUT_NON_INCREASING`` at the first key where ``ok`` is False."""
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0]) + 1
        raise GltfError("ACCESSOR_ANIMATION_INPUT_NON_INCREASING", ptr,
                        f"key times must strictly increase: key {k} is {times[k]} after {times[k - 1]}")


def _repeated_times(times: np.ndarray, ptr: str, warn) -> tuple[np.ndarray, np.ndarray]:
    """Repeated key times as the instantaneous jump three.js plays (r187 GLTFLoader + AnimationMixer).

    three.js's interpolants pick the segment whose end is strictly after ``t``, so at a repeated
    time the LAST of the equal keys holds and the motion before it runs into the FIRST one;
    keys between them, and the keys before the last of a run at the very start, are never
    seen.  Those are dropped, and the first key of each remaining pair moves one ulp earlier,
    so the times strictly increase and this library's samplers give the same values (to
    rounding) everywhere.  Keys closer than that are an error.

    Returns
    -------
    times : ndarray, shape (K',), float64, read-only
    keep : ndarray of intp, shape (K',)
        Indices of the kept keys (for the sampler's output values).
    """
    same = times[1:] == times[:-1]
    after = np.concatenate([[False], same])  # equals the key before it
    before = np.concatenate([same, [False]])  # equals the key after it
    keep = np.flatnonzero(~((after & before) | (before & (times == times[0]))))
    out = times[keep]
    pairs = np.flatnonzero(out[1:] == out[:-1])
    out[pairs] = np.nextafter(out[pairs], -np.inf)
    _check_increasing(out, out[1:] > out[:-1], ptr)
    out.flags.writeable = False
    k = int(np.flatnonzero(same)[0]) + 1
    warn(f"{ptr}: {int(same.sum())} repeated key time(s) (first: key {k} at {times[k]}) played as instantaneous "
         "jumps, like three.js", "ANIMATION_INPUT_REPEATED_TIMES", ptr)
    return out, keep


def _unit_rotations(rotations: list, warn) -> None:
    """Check and renormalize every rotation sampler's key values, in one batch.

    ``rotations`` holds the ``[times, values, interpolation, pointer]`` entries of
    :func:`_read_sampler`; their ``values`` are replaced by normalized, read-only arrays (the
    decoded accessor arrays are shared and never written).  For CUBICSPLINE only
    ``values[:, 1]`` (the key values, not the tangents) is normalized.  Zero quaternions raise,
    non-unit ones warn once per sampler.
    """
    if not rotations:
        return
    cubic = [entry[2] == "CUBICSPLINE" for entry in rotations]
    keys = [entry[1][:, 1] if cub else entry[1] for entry, cub in zip(rotations, cubic)]
    lengths = np.array([k.shape[0] for k in keys])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    flat = np.concatenate(keys)
    norms = np.sqrt(np.einsum("ij,ij->i", flat, flat))
    if not norms.all():
        first = int(np.flatnonzero(norms == 0.0)[0])
        which = int(np.searchsorted(starts, first, side="right")) - 1
        raise GltfError("ROTATION_ZERO_QUATERNION", rotations[which][3],
                        f"key {first - starts[which]} is the zero quaternion")
    deviation = np.abs(norms - 1.0)
    off = deviation > UNIT_TOLERANCE
    if off.any():
        counts = np.add.reduceat(off, starts)
        worst = np.maximum.reduceat(deviation, starts)
        for which in np.flatnonzero(counts):
            warn(f"{rotations[which][3]}: {int(counts[which])} rotation key(s) are not unit quaternions "
                 f"(max | |q| - 1 | = {worst[which]:.3g}); renormalized", "ROTATION_NON_UNIT", rotations[which][3])
    flat /= norms[:, None]
    flat.flags.writeable = False
    for entry, cub, a, n in zip(rotations, cubic, starts.tolist(), lengths.tolist()):
        if cub:
            values = entry[1].copy()
            values[:, 1] = flat[a:a + n]
            values.flags.writeable = False
            entry[1] = values
        else:
            entry[1] = flat[a:a + n]


def _pointer_channels(doc, pointer_channels, samplers, aptr, acc, scene, meshes, seen, decoded, times_of,
                      rotations, warn) -> list:
    """Channel entries ``(node, path, entry, cptr, PointerTarget)`` of one animation's pointer channels.

    Each is resolved against the document and its sampler checked against the property's type
    (:mod:`animkit.anim.properties`); an invalid one is skipped with a warning carrying its
    code and the channel's pointer, as is one whose property another channel already animates
    (``seen`` holds the node channels' ``(node, path)``).
    """
    out = []
    for c, cptr, s, target in pointer_channels:
        sptr = f"{aptr}/samplers/{s}"
        try:
            pointer = channel_pointer(target)
            if pointer is None:
                raise PointerProblem("ANIMATION_POINTER_MISSING",
                                     "path 'pointer' without extensions.KHR_animation_pointer.pointer")
            resolved = resolve(doc, pointer, scene, meshes)
            conflicts, taken = resolved.claims()
            if conflicts & seen.keys():
                other = seen[next(iter(conflicts & seen.keys()))]
                raise PointerProblem("ANIMATION_POINTER_DUPLICATE_TARGET",
                                     f"{pointer!r} is already animated by channel {other}")
            sampler = samplers[s]
            if not isinstance(sampler, dict):
                raise GltfError("TYPE_MISMATCH", sptr, "expected an object")
            interpolation = get_enum(sampler, "interpolation", sptr, _INTERPOLATIONS, "LINEAR")
            inp = get_index(sampler, "input", sptr, acc.count, "accessors", default=MISSING)
            outp = get_index(sampler, "output", sptr, acc.count, "accessors", default=MISSING)
            check_output(resolved, acc.info(outp), acc.info(inp)["count"], interpolation)
        except PointerProblem as problem:
            warn(f"{cptr}: {problem.message}; channel skipped", problem.code, cptr, repair=False)
            continue
        for key in taken:
            seen[key] = c
        path = resolved.path if resolved.node >= 0 else "pointer"
        key = (s, path if resolved.node >= 0 else resolved.kind, resolved.n_comp)
        entry = decoded.get(key)
        if entry is None:
            info = acc.info(outp)  # its format passed check_output
            formats = (info["type"], {(info["componentType"], info["normalized"])})
            entry = decoded[key] = _read_sampler(sampler, sptr, acc, path, resolved.n_comp, times_of, warn, formats)
            if path == "rotation":
                rotations.append(entry)
        out.append((resolved.node, path, entry, cptr, resolved))
    return out

"""KHR_animation_pointer: animation channels that target any animatable property by JSON pointer.

A pointer channel (``target.path == "pointer"``, ``target.extensions.KHR_animation_pointer.
pointer``) names one property of the document, e.g. ``/materials/0/pbrMetallicRoughness/
baseColorFactor``.  :func:`resolve` checks it against the glTF 2.0 Asset Object Model (the
table of animatable properties, :data:`OBJECT_MODEL`, with their types) and against the
document (the objects it names exist, indices are in range, the property is present or has a
spec default inside an object that is present), and :func:`check_output` checks the sampler's
output accessor against the property's type.

Resolved channels become :class:`PropertyTrack`\\ s, sampled by the same samplers as node
channels (:mod:`animkit.anim.sampler`: STEP, LINEAR, CUBICSPLINE per glTF's Appendix C):

* ``/nodes/{}/translation|rotation|scale|weights`` feed the pose's ordinary arrays (``path`` is
  the glTF path and ``node`` the node): a rotation by pointer is sampled exactly like one by
  ``path: "rotation"`` (slerp or the chosen rotation ``method``).
* everything else has ``path == "pointer"``; its sampled value goes to
  ``pose.properties[pointer]`` (:func:`write_property`).  Morph weights by pointer
  (``/nodes/{}/weights/{}``, ``/meshes/{}/weights[/{}]``) also write the morph weights of the
  nodes they drive.

Problems are not errors: the loader skips the channel with an :class:`~animkit.errors.
AnimkitWarning` whose message starts with one of the codes of :data:`WARNING_CODES` and names
the channel's JSON pointer; the rest of the clip still plays.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import AnimkitError
from .sampler import Sampler
from .track import Track

__all__ = ["OBJECT_MODEL", "TYPES", "WARNING_CODES", "PropertyTrack", "PointerTarget", "PointerProblem",
           "channel_pointer", "split_pointer", "template_of", "resolve", "check_output", "write_property",
           "PropertyTable"]

#: Object model data types: (accessor type, components per element).  ``float[]`` is SCALAR
#: with one element per array entry (morph weights); ``bool`` is SCALAR unsigned bytes.
TYPES = {"float": ("SCALAR", 1), "float2": ("VEC2", 2), "float3": ("VEC3", 3), "float4": ("VEC4", 4),
         "float[]": ("SCALAR", None), "bool": ("SCALAR", 1)}

_TEXTURE_TRANSFORM = {"offset": ("float2", True), "rotation": ("float", True), "scale": ("float2", True)}


def _object_model() -> dict:
    """Animatable pointer templates -> (type, has a spec default), after the Object Model spec.

    ``{}`` stands for an array index.  A template without a default is valid only where the
    file sets the property (``/cameras/0/perspective/zfar``).
    """
    m = "/materials/{}"
    table = {
        "/cameras/{}/orthographic/xmag": ("float", False),
        "/cameras/{}/orthographic/ymag": ("float", False),
        "/cameras/{}/orthographic/zfar": ("float", False),
        "/cameras/{}/orthographic/znear": ("float", False),
        "/cameras/{}/perspective/aspectRatio": ("float", False),
        "/cameras/{}/perspective/yfov": ("float", False),
        "/cameras/{}/perspective/zfar": ("float", False),
        "/cameras/{}/perspective/znear": ("float", False),
        f"{m}/alphaCutoff": ("float", True),
        f"{m}/emissiveFactor": ("float3", True),
        f"{m}/normalTexture/scale": ("float", True),
        f"{m}/occlusionTexture/strength": ("float", True),
        f"{m}/pbrMetallicRoughness/baseColorFactor": ("float4", True),
        f"{m}/pbrMetallicRoughness/metallicFactor": ("float", True),
        f"{m}/pbrMetallicRoughness/roughnessFactor": ("float", True),
        "/meshes/{}/weights": ("float[]", True),
        "/meshes/{}/weights/{}": ("float", True),
        "/nodes/{}/translation": ("float3", True),
        "/nodes/{}/rotation": ("float4", True),
        "/nodes/{}/scale": ("float3", True),
        "/nodes/{}/weights": ("float[]", True),
        "/nodes/{}/weights/{}": ("float", True),
        "/nodes/{}/extensions/KHR_node_visibility/visible": ("bool", True),
        "/extensions/KHR_lights_punctual/lights/{}/color": ("float3", True),
        "/extensions/KHR_lights_punctual/lights/{}/intensity": ("float", True),
        "/extensions/KHR_lights_punctual/lights/{}/range": ("float", False),
        "/extensions/KHR_lights_punctual/lights/{}/spot/innerConeAngle": ("float", True),
        "/extensions/KHR_lights_punctual/lights/{}/spot/outerConeAngle": ("float", True),
        "/nodes/{}/extensions/EXT_lights_ies/multiplier": ("float", True),
        "/nodes/{}/extensions/EXT_lights_ies/color": ("float3", True),
        "/extensions/EXT_lights_image_based/lights/{}/rotation": ("float4", True),
        "/extensions/EXT_lights_image_based/lights/{}/intensity": ("float", True),
    }
    material_extensions = {
        "KHR_materials_anisotropy": ({"anisotropyStrength": "float", "anisotropyRotation": "float"},
                                     ["anisotropyTexture"]),
        "KHR_materials_clearcoat": ({"clearcoatFactor": "float", "clearcoatRoughnessFactor": "float",
                                     "clearcoatNormalTexture/scale": "float"},
                                    ["clearcoatTexture", "clearcoatRoughnessTexture", "clearcoatNormalTexture"]),
        "KHR_materials_diffuse_transmission": ({"diffuseTransmissionFactor": "float",
                                                "diffuseTransmissionColorFactor": "float3"},
                                               ["diffuseTransmissionTexture", "diffuseTransmissionColorTexture"]),
        "KHR_materials_dispersion": ({"dispersion": "float"}, []),
        "KHR_materials_emissive_strength": ({"emissiveStrength": "float"}, []),
        "KHR_materials_ior": ({"ior": "float"}, []),
        "KHR_materials_iridescence": ({"iridescenceFactor": "float", "iridescenceIor": "float",
                                       "iridescenceThicknessMinimum": "float",
                                       "iridescenceThicknessMaximum": "float"},
                                      ["iridescenceTexture", "iridescenceThicknessTexture"]),
        "KHR_materials_sheen": ({"sheenColorFactor": "float3", "sheenRoughnessFactor": "float"},
                                ["sheenColorTexture", "sheenRoughnessTexture"]),
        "KHR_materials_specular": ({"specularFactor": "float", "specularColorFactor": "float3"},
                                   ["specularTexture", "specularColorTexture"]),
        "KHR_materials_transmission": ({"transmissionFactor": "float"}, ["transmissionTexture"]),
        "KHR_materials_volume": ({"thicknessFactor": "float", "attenuationDistance": "float",
                                  "attenuationColor": "float3"}, ["thicknessTexture"]),
        "ADOBE_materials_clearcoat_specular": ({"clearcoatIor": "float", "clearcoatSpecularFactor": "float"},
                                               ["clearcoatSpecularTexture"]),
        "ADOBE_materials_clearcoat_tint": ({"clearcoatTintFactor": "float3"}, ["clearcoatTintTexture"]),
    }
    textures = [f"{m}/{slot}" for slot in ("normalTexture", "occlusionTexture", "emissiveTexture",
                                            "pbrMetallicRoughness/baseColorTexture",
                                            "pbrMetallicRoughness/metallicRoughnessTexture")]
    for ext, (props, slots) in material_extensions.items():
        for name, kind in props.items():
            # attenuationDistance has no schema default (absent means infinite): only where set
            table[f"{m}/extensions/{ext}/{name}"] = (kind, name != "attenuationDistance")
        textures += [f"{m}/extensions/{ext}/{slot}" for slot in slots]
    for texture in textures:  # KHR_texture_transform applies to every textureInfo
        for name, entry in _TEXTURE_TRANSFORM.items():
            table[f"{texture}/extensions/KHR_texture_transform/{name}"] = entry
    return table


#: Every animatable property of the glTF 2.0 Asset Object Model and its extensions:
#: pointer template (``{}`` for an index) -> (object model type, has a spec default value).
OBJECT_MODEL = _object_model()

#: Warning codes of invalid pointer channels (the channel is skipped, the clip still plays).
WARNING_CODES = {
    "ANIMATION_POINTER_MISSING": "a pointer channel without extensions.KHR_animation_pointer.pointer",
    "ANIMATION_POINTER_SYNTAX": "not an RFC 6901 JSON pointer",
    "ANIMATION_POINTER_UNKNOWN_OBJECT": "names no object of the object model",
    "ANIMATION_POINTER_INDEX_OUT_OF_RANGE": "an index past the end of its array",
    "ANIMATION_POINTER_NOT_ANIMATABLE": "a property the object model does not let animations change",
    "ANIMATION_POINTER_UNDEFINED_PROPERTY": "an animatable property the document does not define",
    "ANIMATION_POINTER_TYPE_MISMATCH": "output accessor type, component type or count, or interpolation, "
                                       "wrong for the property's type",
    "ANIMATION_POINTER_DUPLICATE_TARGET": "a property another channel of the animation already targets",
}

#: Node properties whose pointers feed the pose's ordinary arrays (the pointer's last token is the glTF path).
_NODE_PATHS = {"translation", "rotation", "scale", "weights"}
_COLLECTIONS = ("/cameras/{}", "/materials/{}", "/meshes/{}", "/nodes/{}",
                "/extensions/KHR_lights_punctual/lights/{}", "/extensions/EXT_lights_image_based/lights/{}")
_FLOAT_FORMATS = {(5126, False)} | {(c, n) for c in (5120, 5121, 5122, 5123) for n in (False, True)} | {(5125, False)}
_INDEX = re.compile(r"0|[1-9][0-9]*")


@dataclass(frozen=True)
class PropertyTrack(Track):
    """Keyframes of a channel that targets a property by KHR_animation_pointer.

    Attributes
    ----------
    node, path
        ``/nodes/{n}/translation|rotation|scale|weights``: that node and glTF path (the track
        then works exactly like an ordinary node track).  Any other property: ``node = -1``,
        ``path = "pointer"``.
    times, values, interpolation, pointer
        As :class:`~animkit.anim.track.Track` (``pointer`` is the channel's JSON pointer);
        ``values`` are ``(K, C)`` or ``(K, 3, C)``, ``C`` the property's component count
        (1 for ``float`` and ``bool``).  float64.
    target : str
        The KHR_animation_pointer JSON pointer, exactly as in the file.
    kind : str
        Object model type: ``"float"``, ``"float2"``, ``"float3"``, ``"float4"``, ``"float[]"``,
        ``"bool"``.
    weight_nodes : tuple of int
        Nodes whose morph weights the property drives (``/nodes/{}/weights/{}`` and
        ``/meshes/{}/weights[/{}]``: the mesh's nodes without weights of their own).
    element : int or None
        The weight index of a ``.../weights/{}`` pointer.
    """

    target: str = ""
    kind: str = "float"
    weight_nodes: tuple = ()
    element: int | None = None


@dataclass(frozen=True)
class PointerTarget:
    """What :func:`resolve` found a pointer names.

    Attributes
    ----------
    target : str
        The pointer.
    kind : str
        Object model type (see :data:`TYPES`).
    n_comp : int
        Components per key (the morph-target count for ``float[]``).
    node : int
        Node of a ``/nodes/{}/translation|rotation|scale|weights`` pointer, else -1.
    path : str
        The glTF path of such a pointer, else ``"pointer"``.
    weight_nodes, element
        As :class:`PropertyTrack`.
    """

    target: str
    kind: str
    n_comp: int
    node: int = -1
    path: str = "pointer"
    weight_nodes: tuple = ()
    element: int | None = None

    def track(self, times: np.ndarray, values: np.ndarray, interpolation: str, channel: str) -> PropertyTrack:
        """The :class:`PropertyTrack` of a channel with this target and the sampler's keys."""
        return PropertyTrack(self.node, self.path, times, values, interpolation, channel, self.target, self.kind,
                             self.weight_nodes, self.element)

    def claims(self) -> tuple[set, set]:
        """What the channel animates, for the one-channel-per-property rule of the extension.

        Returns
        -------
        conflicts, taken : set
            Keys that must not be taken yet, and the keys the channel takes.  A node property is
            ``(node, path)``, the key of an ordinary channel too; an array conflicts with its
            elements (``/nodes/0/weights`` vs ``/nodes/0/weights/1``), not elements with each other.
        """
        if self.node >= 0:
            whole = (self.node, self.path)
        elif self.element is None:
            whole = self.target
        else:
            parent = self.target.rsplit("/", 1)[0]
            whole = (self.weight_nodes[0], "weights") if self.target.startswith("/nodes/") else parent
            return {self.target, whole}, {self.target, ("elements of", whole)}
        return {whole, ("elements of", whole)}, {whole}


class PointerProblem(AnimkitError):
    """An invalid pointer channel: ``code`` (a key of :data:`WARNING_CODES`) and ``message``.

    The loader turns it into a warning; :func:`split_pointer` and :func:`resolve` raise it.
    """

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


def channel_pointer(target) -> str | None:
    """``target.extensions.KHR_animation_pointer.pointer`` of a channel target, None where absent."""
    ext = target.get("extensions") if isinstance(target, dict) else None
    ext = ext.get("KHR_animation_pointer") if isinstance(ext, dict) else None
    return ext.get("pointer") if isinstance(ext, dict) else None


def split_pointer(pointer: str) -> tuple[str, ...]:
    """The reference tokens of an RFC 6901 JSON pointer, unescaped (``~1`` -> ``/``, ``~0`` -> ``~``).

    Raises
    ------
    PointerProblem
        ``ANIMATION_POINTER_SYNTAX`` for a pointer not starting with ``/`` or with a ``~`` not
        followed by ``0`` or ``1``.
    """
    if not isinstance(pointer, str) or not pointer.startswith("/"):
        raise PointerProblem("ANIMATION_POINTER_SYNTAX", f"{pointer!r} is not a JSON pointer (must start with '/')")
    tokens = pointer[1:].split("/")
    for token in tokens:
        if re.search(r"~(?![01])", token):
            raise PointerProblem("ANIMATION_POINTER_SYNTAX", f"{pointer!r}: '~' must be followed by 0 or 1")
    return tuple(t.replace("~1", "/").replace("~0", "~") for t in tokens)


def template_of(tokens: tuple[str, ...]) -> str:
    """The object model template of a pointer's tokens: array indices become ``{}``."""
    return "/" + "/".join("{}" if _INDEX.fullmatch(t) else t for t in tokens)


def resolve(doc: dict, pointer, scene, meshes) -> PointerTarget:
    """Check that ``pointer`` names an animatable property the document defines.

    Parameters
    ----------
    doc : dict
        The glTF JSON.
    pointer : str
        The KHR_animation_pointer pointer.
    scene : Scene
        For node matrices and meshes.
    meshes : list of Mesh
        For morph-target counts.

    Returns
    -------
    PointerTarget

    Raises
    ------
    PointerProblem
        With one of the :data:`WARNING_CODES`.
    """
    tokens = split_pointer(pointer)
    template = template_of(tokens)
    entry = OBJECT_MODEL.get(template)
    if entry is None:
        known = next((c for c in _COLLECTIONS if template.startswith(c + "/") or template == c), None)
        if known is None:
            raise PointerProblem("ANIMATION_POINTER_UNKNOWN_OBJECT",
                                 f"{pointer!r} names no object of the glTF object model")
        _walk(doc, tokens[:known.count("/")], pointer)  # an out-of-range object says so first
        raise PointerProblem("ANIMATION_POINTER_NOT_ANIMATABLE",
                             f"{pointer!r} is not an animatable property of the glTF object model")
    kind, has_default = entry
    if tokens[0] in ("nodes", "meshes") and "weights" in tokens:
        return _resolve_weights(doc, tokens, pointer, kind, scene, meshes)
    parent = _walk(doc, tokens[:-1], pointer)
    if not isinstance(parent, dict):
        raise PointerProblem("ANIMATION_POINTER_UNDEFINED_PROPERTY", f"{pointer!r}: its parent is not an object")
    if tokens[-1] not in parent and not has_default:
        raise PointerProblem("ANIMATION_POINTER_UNDEFINED_PROPERTY",
                             f"{pointer!r} has no default value and the file does not set it")
    n_comp = TYPES[kind][1]
    if tokens[0] == "nodes" and len(tokens) == 3 and tokens[2] in _NODE_PATHS:
        node = int(tokens[1])
        if scene.has_matrix[node]:
            raise PointerProblem("ANIMATION_POINTER_NOT_ANIMATABLE",
                                 f"{pointer!r}: node {node} has a matrix; only TRS nodes can be animated")
        return PointerTarget(pointer, kind, n_comp, node, tokens[2])
    return PointerTarget(pointer, kind, n_comp)


def _walk(doc, tokens, pointer):
    """The JSON value at ``tokens`` (every step must exist; indices must be in range)."""
    value = doc
    for k, token in enumerate(tokens):
        if isinstance(value, list):
            if not _INDEX.fullmatch(token):
                raise PointerProblem("ANIMATION_POINTER_UNKNOWN_OBJECT", f"{pointer!r}: {token!r} is not an index")
            if int(token) >= len(value):
                where = "/" + "/".join(tokens[:k])
                raise PointerProblem("ANIMATION_POINTER_INDEX_OUT_OF_RANGE",
                                     f"{pointer!r}: index {token} but {where} has {len(value)} item(s)")
            value = value[int(token)]
        elif isinstance(value, dict) and token in value:
            value = value[token]
        else:
            where = "/" + "/".join(tokens[:k + 1])
            code = "ANIMATION_POINTER_UNKNOWN_OBJECT" if k == 0 else "ANIMATION_POINTER_UNDEFINED_PROPERTY"
            if _INDEX.fullmatch(token):  # an index into an array the file does not have
                code = "ANIMATION_POINTER_INDEX_OUT_OF_RANGE"
            raise PointerProblem(code, f"{pointer!r}: {where} is not in the file")
    return value


def _resolve_weights(doc, tokens, pointer, kind, scene, meshes) -> PointerTarget:
    """``/nodes/{}/weights[/{}]`` and ``/meshes/{}/weights[/{}]``: defined where there are morph targets."""
    owner = _walk(doc, tokens[:2], pointer)
    index = int(tokens[1])
    if not isinstance(owner, dict):
        raise PointerProblem("ANIMATION_POINTER_UNKNOWN_OBJECT", f"{pointer!r}: not an object")
    if tokens[0] == "nodes":
        mesh = int(scene.mesh[index])
        drives = (index,)
    else:
        mesh = index
        has_own = [isinstance(n, dict) and "weights" in n for n in doc.get("nodes", [])]
        drives = tuple(int(n) for n in np.flatnonzero(scene.mesh == mesh) if not has_own[n])
    n_targets = meshes[mesh].n_targets if mesh >= 0 else 0
    if n_targets == 0:
        raise PointerProblem("ANIMATION_POINTER_UNDEFINED_PROPERTY",
                             f"{pointer!r}: {'/'.join(tokens[:2])} has no mesh with morph targets")
    if len(tokens) == 3:
        if tokens[0] == "nodes":
            return PointerTarget(pointer, kind, n_targets, index, "weights")
        return PointerTarget(pointer, kind, n_targets, weight_nodes=drives)
    element = int(tokens[3])
    if element >= n_targets:
        raise PointerProblem("ANIMATION_POINTER_INDEX_OUT_OF_RANGE",
                             f"{pointer!r}: weight {element} but the mesh has {n_targets} morph target(s)")
    return PointerTarget(pointer, kind, 1, weight_nodes=drives, element=element)


def check_output(target: PointerTarget, info: dict, n_keys: int, interpolation: str) -> None:
    """Check a sampler's output accessor against the property's type.

    Parameters
    ----------
    target : PointerTarget
    info : dict
        ``Accessors.info`` of the output accessor (type, componentType, normalized, count).
    n_keys : int
        Count of the input accessor.
    interpolation : str

    Raises
    ------
    PointerProblem
        ``ANIMATION_POINTER_TYPE_MISMATCH``.  Floats, normalized and plain integers are
        accepted for ``float*`` types (integers convert to floats), unsigned bytes with STEP
        interpolation for ``bool``.
    """
    otype = TYPES[target.kind][0]
    fmt = (info["componentType"], info["normalized"])
    if target.kind == "bool":
        ok = fmt == (5121, False) and interpolation == "STEP"
        expected = "SCALAR unsigned bytes with STEP interpolation"
    else:
        ok = fmt in _FLOAT_FORMATS
        expected = f"{otype} floats or integers"
    per_key = (3 if interpolation == "CUBICSPLINE" else 1) * (target.n_comp if otype == "SCALAR" else 1)
    if not ok or info["type"] != otype or info["count"] != n_keys * per_key:
        raise PointerProblem("ANIMATION_POINTER_TYPE_MISMATCH",
                             f"{target.target!r} is {target.kind}: expected {expected}, {n_keys * per_key} "
                             f"element(s) ({n_keys} keys x {per_key}), found {info['type']} / "
                             f"{info['componentType']} normalized={info['normalized']}, {info['count']} "
                             f"element(s), {interpolation}")


def write_property(pose, track: PropertyTrack, value: np.ndarray) -> None:
    """Store a ``path == "pointer"`` track's sampled value in ``pose``.

    ``pose.properties[track.target]`` gets ``value`` (shape ``(..., C)``; ``(...)`` for
    ``float`` and ``bool``, bool values ``value != 0``); morph-weight pointers also write
    the weights of ``track.weight_nodes``.
    """
    if track.kind in ("float", "bool"):
        value = value[..., 0]
        if track.kind == "bool":
            value = value != 0.0
    pose.properties[track.target] = value
    for node in track.weight_nodes:
        if track.element is None:
            pose.weights[node] = value.copy()
        else:
            pose.weights[node][..., track.element] = value


class PropertyTable:
    """A clip's ``path == "pointer"`` tracks, all evaluated at one time in a few array operations.

    Clips exported with KHR_animation_pointer often have dozens of property channels, each with
    its own key times; one :meth:`Sampler.sample` per track per pose would cost a search and a
    gather each.  Here the tracks are grouped by interpolation and component count, their key
    times concatenated: the segment of every track of a group is one comparison and one
    ``reduceat`` (the number of keys at or before ``t``), then one gather and blend over the
    group by the samplers' own tables and formula (:meth:`Sampler.evaluate`).  The values equal
    the samplers' (the same operations on the same numbers).

    Parameters
    ----------
    samplers : list of Sampler
        Samplers of PropertyTracks with ``path == "pointer"`` (no rotations).
    """

    def __init__(self, samplers):
        self.samplers = list(samplers)
        groups: dict[tuple, list] = {}
        for i, sampler in enumerate(self.samplers):
            single = sampler.keys.shape[0] == 1  # constant: the STEP gather does it
            groups.setdefault(("STEP" if single else sampler.interpolation, sampler.keys.shape[-1]), []).append(i)
        self._groups = []
        for (interpolation, _), members in groups.items():
            lengths = np.array([self.samplers[i].times.shape[0] for i in members])
            starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
            flat = np.concatenate([self.samplers[i].times for i in members])
            keys = np.concatenate([self.samplers[i].keys for i in members])
            blend = None
            if interpolation != "STEP":  # one Sampler over the tracks' per-segment tables (K - 1 rows each)
                blend = Sampler._prepared(self.samplers[members[0]].track, flat, keys,
                                          np.concatenate([self.samplers[i]._segments for i in members]))
            self._groups.append((members, starts, lengths, flat, keys, blend))

    def write(self, pose, t) -> None:
        """Write every track's value at ``t`` into ``pose`` (:func:`write_property`).

        Parameters
        ----------
        pose : Pose
        t : float or ndarray
            Seconds (clamped to each track's key range).  Arrays go track by track through the
            samplers (one search per track over all times beats the concatenated comparison).
        """
        if np.ndim(t) != 0:
            for sampler in self.samplers:
                write_property(pose, sampler.track, sampler.sample(t))
            return
        t = float(t)
        for members, starts, lengths, flat, keys, blend in self._groups:
            count = np.add.reduceat(flat <= t, starts)  # keys at or before t, per track
            if blend is None:  # STEP (and single keys): the key at or before t
                values = keys[starts + np.clip(count - 1, 0, lengths - 1)]
            else:  # as locate(): segment [0, K-2], u exactly 0 on its first key and 1 on the last key
                seg = np.clip(count - 1, 0, lengths - 2)
                t0, t1 = flat[starts + seg], flat[starts + seg + 1]
                tc = np.clip(t, flat[starts], flat[starts + lengths - 1])
                values = blend.evaluate(tc, (starts - np.arange(len(members))) + seg, (tc - t0) / (t1 - t0))
            for i, value in zip(members, values):
                write_property(pose, self.samplers[i].track, value)

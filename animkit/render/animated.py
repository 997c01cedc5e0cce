"""The asset's materials, cameras, lights and node visibility at one pose.

:func:`animated_state` is what the frame renderer reads instead of ``asset.materials`` /
``asset.cameras`` / ``asset.lights``: the file's values with the properties animated by
``KHR_animation_pointer`` (``pose.properties``, see :mod:`animkit.anim.properties`) applied,
and ``KHR_node_visibility`` resolved over the hierarchy (a node is visible when its own flag
and every ancestor's are true).

Pointers of the object model that no renderer field stands for (e.g. iridescence factors) stay in
``pose.properties`` only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..anim.properties import PointerProblem, split_pointer
from ..errors import AnimkitError
from ..io.materials import TextureTransform

__all__ = ["AnimatedState", "animated_state", "hierarchy_visible"]

#: Material pointer tails (after ``/materials/{i}``) -> Material field.
_MATERIAL_FIELDS = {
    ("pbrMetallicRoughness", "baseColorFactor"): "base_color_factor",
    ("pbrMetallicRoughness", "metallicFactor"): "metallic_factor",
    ("pbrMetallicRoughness", "roughnessFactor"): "roughness_factor",
    ("emissiveFactor",): "emissive_factor",
    ("alphaCutoff",): "alpha_cutoff",
    ("extensions", "KHR_materials_emissive_strength", "emissiveStrength"): "emissive_strength",
    ("extensions", "KHR_materials_sheen", "sheenColorFactor"): "sheen_color_factor",
    ("extensions", "KHR_materials_sheen", "sheenRoughnessFactor"): "sheen_roughness_factor",
    ("extensions", "KHR_materials_clearcoat", "clearcoatFactor"): "clearcoat_factor",
    ("extensions", "KHR_materials_clearcoat", "clearcoatRoughnessFactor"): "clearcoat_roughness_factor",
    ("extensions", "KHR_materials_transmission", "transmissionFactor"): "transmission_factor",
    ("extensions", "KHR_materials_ior", "ior"): "ior",
    ("extensions", "KHR_materials_specular", "specularFactor"): "specular_factor",
    ("extensions", "KHR_materials_specular", "specularColorFactor"): "specular_color_factor",
    ("extensions", "KHR_materials_volume", "thicknessFactor"): "thickness_factor",
    ("extensions", "KHR_materials_volume", "attenuationDistance"): "attenuation_distance",
    ("extensions", "KHR_materials_volume", "attenuationColor"): "attenuation_color",
    ("extensions", "KHR_materials_dispersion", "dispersion"): "dispersion",
    ("extensions", "KHR_materials_anisotropy", "anisotropyStrength"): "anisotropy_strength",
    ("extensions", "KHR_materials_anisotropy", "anisotropyRotation"): "anisotropy_rotation",
    ("extensions", "KHR_materials_iridescence", "iridescenceFactor"): "iridescence_factor",
    ("extensions", "KHR_materials_iridescence", "iridescenceIor"): "iridescence_ior",
    ("extensions", "KHR_materials_iridescence", "iridescenceThicknessMinimum"): "iridescence_thickness_minimum",
    ("extensions", "KHR_materials_iridescence", "iridescenceThicknessMaximum"): "iridescence_thickness_maximum",
}
#: Texture slots of a material -> Material field holding its TextureRef.
_TEXTURE_SLOTS = {
    ("pbrMetallicRoughness", "baseColorTexture"): "base_color_texture",
    ("pbrMetallicRoughness", "metallicRoughnessTexture"): "metallic_roughness_texture",
    ("normalTexture",): "normal_texture",
    ("occlusionTexture",): "occlusion_texture",
    ("emissiveTexture",): "emissive_texture",
    ("extensions", "KHR_materials_sheen", "sheenColorTexture"): "sheen_color_texture",
    ("extensions", "KHR_materials_sheen", "sheenRoughnessTexture"): "sheen_roughness_texture",
    ("extensions", "KHR_materials_clearcoat", "clearcoatTexture"): "clearcoat_texture",
    ("extensions", "KHR_materials_clearcoat", "clearcoatRoughnessTexture"): "clearcoat_roughness_texture",
    ("extensions", "KHR_materials_clearcoat", "clearcoatNormalTexture"): "clearcoat_normal_texture",
    ("extensions", "KHR_materials_transmission", "transmissionTexture"): "transmission_texture",
    ("extensions", "KHR_materials_specular", "specularTexture"): "specular_texture",
    ("extensions", "KHR_materials_specular", "specularColorTexture"): "specular_color_texture",
    ("extensions", "KHR_materials_volume", "thicknessTexture"): "thickness_texture",
    ("extensions", "KHR_materials_anisotropy", "anisotropyTexture"): "anisotropy_texture",
    ("extensions", "KHR_materials_iridescence", "iridescenceTexture"): "iridescence_texture",
    ("extensions", "KHR_materials_iridescence", "iridescenceThicknessTexture"): "iridescence_thickness_texture",
}
#: Camera pointer tails (after ``/cameras/{i}``) -> Camera field.
_CAMERA_FIELDS = {
    ("perspective", "yfov"): "yfov", ("perspective", "aspectRatio"): "aspect_ratio",
    ("perspective", "znear"): "znear", ("perspective", "zfar"): "zfar",
    ("orthographic", "xmag"): "xmag", ("orthographic", "ymag"): "ymag",
    ("orthographic", "znear"): "znear", ("orthographic", "zfar"): "zfar",
}
#: Light pointer tails (after ``/extensions/KHR_lights_punctual/lights/{i}``) -> Light field.
_LIGHT_FIELDS = {("color",): "color", ("intensity",): "intensity", ("range",): "range",
                 ("spot", "innerConeAngle"): "inner_cone_angle", ("spot", "outerConeAngle"): "outer_cone_angle"}
_LIGHTS = ("extensions", "KHR_lights_punctual", "lights")
_VISIBLE = ("extensions", "KHR_node_visibility", "visible")
_REF_SCALE = "TextureRef.scale"  # normalTexture.scale / occlusionTexture.strength (not the transform's scale)
_IDENTITY_TRANSFORM = TextureTransform(np.zeros(2), 0.0, np.ones(2), None)


@dataclass(frozen=True)
class AnimatedState:
    """Renderable state of an asset at one pose.

    Attributes
    ----------
    materials : list of Material
    default_material : Material
    cameras : list of Camera
    lights : list of Light
    visible : ndarray of bool, shape (n_nodes,)
        False for a node hidden by ``KHR_node_visibility`` or under a hidden ancestor.
    """

    materials: list
    default_material: object
    cameras: list
    lights: list
    visible: np.ndarray

    def material(self, index: int | None):
        """``materials[index]``, or the default material for ``None``."""
        return self.default_material if index is None else self.materials[index]


@lru_cache(maxsize=4096)
def _route(pointer: str):
    """``(collection, index, field, sub)`` of an animated pointer the renderer uses, or None.

    ``collection`` is ``"materials"``, ``"cameras"``, ``"lights"`` or ``"visible"``; ``field`` a
    dataclass field; ``sub`` for texture references: :data:`_REF_SCALE` or a
    KHR_texture_transform field.
    """
    try:
        tokens = split_pointer(pointer)
    except PointerProblem:  # not from the loader: nothing the renderer uses
        return None
    if tokens[:3] == _LIGHTS and len(tokens) > 4 and tokens[3].isdigit():
        field = _LIGHT_FIELDS.get(tokens[4:])
        return None if field is None else ("lights", int(tokens[3]), field, None)
    if len(tokens) < 3 or not tokens[1].isdigit():
        return None
    index, tail = int(tokens[1]), tokens[2:]
    if tokens[0] == "nodes":
        return ("visible", index, None, None) if tail == _VISIBLE else None
    if tokens[0] == "cameras":
        field = _CAMERA_FIELDS.get(tail)
        return None if field is None else ("cameras", index, field, None)
    if tokens[0] != "materials":
        return None
    if tail in _MATERIAL_FIELDS:
        return "materials", index, _MATERIAL_FIELDS[tail], None
    for slot, field in _TEXTURE_SLOTS.items():
        rest = tail[len(slot):]
        if tail[:len(slot)] == slot:
            if rest in (("scale",), ("strength",)):  # normalTexture.scale, occlusionTexture.strength
                return "materials", index, field, _REF_SCALE
            if rest[:2] == ("extensions", "KHR_texture_transform") and len(rest) == 3:
                return "materials", index, field, rest[2]
    return None


def _value(current, value):
    """``value`` in the form of the field it replaces: a float for scalars, else a float64 array.

    Already built objects (an animated TextureRef) pass as they are.
    """
    if dataclasses.is_dataclass(value):
        return value
    if isinstance(current, np.ndarray):
        return np.array(value, dtype=np.float64)
    return float(value)


@lru_cache(maxsize=None)
def _field_names(cls) -> frozenset:
    return frozenset(f.name for f in dataclasses.fields(cls))


def _replace(obj, changes: dict):
    """``dataclasses.replace`` with the changes ``obj`` has fields for (others are ignored)."""
    names = _field_names(type(obj))
    kept = {k: _value(getattr(obj, k), v) for k, v in changes.items() if k in names}
    return dataclasses.replace(obj, **kept) if kept else obj


def _texture(ref, sub: str, value):
    """A TextureRef with its ``scale`` or one KHR_texture_transform field animated."""
    if sub is _REF_SCALE:
        return dataclasses.replace(ref, scale=float(value))
    transform = ref.transform if ref.transform is not None else _IDENTITY_TRANSFORM
    return dataclasses.replace(ref, transform=_replace(transform, {sub: value}))


def hierarchy_visible(scene, own: np.ndarray) -> np.ndarray:
    """Visibility of every node: its own flag and all its ancestors' (KHR_node_visibility).

    Parameters
    ----------
    scene : Scene
    own : ndarray of bool, shape (n_nodes,)

    Returns
    -------
    ndarray of bool, shape (n_nodes,)
    """
    visible = np.array(own, dtype=bool)
    if visible.all():
        return visible
    for level in scene.levels[1:]:  # parents are one level up: resolved before their children
        visible[level] &= visible[scene.parent[level]]
    return visible


def animated_state(asset, pose=None) -> AnimatedState:
    """The asset's materials, cameras, lights and visibility with ``pose``'s animated properties.

    Parameters
    ----------
    asset : Asset
    pose : Pose, optional
        One pose (batch shape ``()``); None gives the file's values.

    Returns
    -------
    AnimatedState
        New lists; animated objects are copies (``dataclasses.replace``), the asset's are never
        changed.

    Raises
    ------
    AnimkitError
        For a batched pose.
    """
    materials, cameras = list(asset.materials), list(asset.cameras)
    lights = list(getattr(asset, "lights", []))
    own = getattr(asset, "visible", None)
    own = np.ones(asset.scene.n_nodes, dtype=bool) if own is None else np.array(own, dtype=bool)
    properties = {} if pose is None else pose.properties
    if properties and pose.batch_shape != ():
        raise AnimkitError(f"animated_state takes one pose, got a batch of shape {pose.batch_shape}")
    changes: dict = {}  # (collection, index) -> {field: value}; texture refs: {field: [(sub, value)]}
    for pointer, value in properties.items():
        route = _route(pointer)
        if route is None:
            continue
        collection, index, field, sub = route
        if collection == "visible":
            own[index] = bool(value)
        elif sub is None:
            changes.setdefault((collection, index), {})[field] = value
        else:
            changes.setdefault((collection, index), {}).setdefault(field, []).append((sub, value))
    targets = {"materials": materials, "cameras": cameras, "lights": lights}
    for (collection, index), fields in changes.items():
        items = targets[collection]
        if index >= len(items):
            continue
        obj = items[index]
        for field, subs in list(fields.items()):
            if isinstance(subs, list):  # a texture reference: scale / transform fields
                ref = getattr(obj, field, None)
                if ref is None:
                    del fields[field]
                    continue
                for sub, value in subs:
                    ref = _texture(ref, sub, value)
                fields[field] = ref
        items[index] = _replace(obj, fields)
    return AnimatedState(materials, asset.default_material, cameras, lights, hierarchy_visible(asset.scene, own))

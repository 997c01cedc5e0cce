"""A loaded glTF asset and :func:`load`.

>>> import animkit
>>> asset = animkit.load("tests/data/BoxAnimated/glTF-Binary/BoxAnimated.glb")  # doctest: +SKIP
>>> asset.scene.world_matrices().shape                                         # doctest: +SKIP
(4, 4, 4)
"""

from __future__ import annotations

import contextvars
import os
import warnings
from contextlib import contextmanager

import numpy as np

from .anim.clip import clips_of
from .errors import AnimkitError, AnimkitWarning, GltfError, LoadWarning
from .io.accessors import Accessors
from .io.animations import read_animations
from .io.container import Budget, read_container
from .io.instancing import read_instances
from .io.lights import node_lights, read_lights
from .io.materials import DEFAULT_MATERIAL, Material, read_images, read_materials, read_textures
from .io.meshes import Mesh, read_meshes
from .io.nodes import read_cameras, read_nodes, read_scenes, read_skins
from .io.schema import get_list, get_obj, get_str
from .io.visibility import read_visibility
from .scene.graph import Scene
from .scene.skin import Skin

__all__ = ["Asset", "load", "strict_loading", "SUPPORTED_EXTENSIONS"]

#: ``strict`` for :func:`load` calls that do not pass it (set by :func:`strict_loading`).
_STRICT = contextvars.ContextVar("animkit_strict_loading", default=False)


@contextmanager
def strict_loading(enabled: bool = True):
    """Within the block, :func:`load` calls that do not pass ``strict`` use ``strict=enabled``
    (what the command line's ``--strict`` does for every file a command loads)."""
    token = _STRICT.set(bool(enabled))
    try:
        yield
    finally:
        _STRICT.reset(token)


#: Extensions animkit implements; any other listed in ``extensionsRequired`` fails the load.
SUPPORTED_EXTENSIONS = frozenset({"KHR_mesh_quantization", "KHR_texture_transform", "KHR_materials_unlit",
                                  "KHR_lights_punctual", "EXT_mesh_gpu_instancing", "KHR_draco_mesh_compression",
                                  "EXT_meshopt_compression", "EXT_texture_webp", "KHR_materials_emissive_strength",
                                  "KHR_materials_sheen", "KHR_materials_clearcoat", "KHR_materials_transmission",
                                  "KHR_materials_ior", "KHR_materials_specular", "KHR_materials_volume",
                                  "KHR_materials_dispersion", "KHR_materials_anisotropy", "KHR_materials_iridescence",
                                  "EXT_materials_bump",
                                  "KHR_animation_pointer",
                                  "KHR_node_visibility"})

#: Ignored extensions that change nothing animkit shows (metadata, or alternatives to data the
#: file also has in core form); any other ignored extension gets an EXTENSION_NOT_IMPLEMENTED warning.
NO_VISIBLE_EFFECT = frozenset({"KHR_xmp_json_ld", "KHR_materials_variants", "MSFT_lod", "KHR_texture_basisu",
                               "EXT_texture_avif", "MSFT_texture_dds", "KHR_meshopt_compression"})


class Asset:
    """Everything :func:`load` decoded from one glTF file.

    Attributes
    ----------
    path : str
    scene : Scene
        Scene graph over ALL glTF nodes, indexed by glTF node index.
    scenes : list of ndarray of int64
        Root nodes of each glTF scene (one made of all roots when the file has none).
    default_scene : int
        Index into ``scenes`` (glTF ``scene``, or the ``scene=`` argument of :func:`load`).
    clips : list of Clip
        One per glTF animation, in file order, over ``scene.rest_pose()``.  Built from
        ``animations`` on first access (the tracks are fully decoded and checked by
        :func:`load`; only the samplers' set-up is deferred).
    animations : list of (str, list of Track)
        The raw tracks of each animation (what the clips are built from).
    meshes : list of Mesh
    materials : list of Material
        ``default_material`` serves primitives whose ``material`` is None.
    textures : list of Texture
    images : Images
        Sequence of ``(h, w, 4)`` uint8 RGBA arrays, top row first, decoded on first access
        (headers, sizes and formats are checked by :func:`load`).
    cameras : list of Camera
    skins : list of Skin
    visible : ndarray of bool, shape (n_nodes,)
        Each node's own KHR_node_visibility ``visible`` flag (True without the extension); a
        hidden node hides its subtree (:func:`animkit.render.animated.animated_state`).
    extensions_used, extensions_ignored : list of str
        ``extensionsUsed`` and the part of it animkit does not implement (ignored).
    warnings : list of LoadWarning
        Every AnimkitWarning issued while loading: strings (the messages) carrying the
        warning's ``code`` and JSON ``pointer``.
    default_material : Material
        The spec's default material.
    lights : list of Light
        KHR_lights_punctual lights in file order (``[]`` without the extension);
        ``scene.light`` gives each node's light index (-1 for none).
    instances : dict[int, ndarray of shape (K, 4, 4)]
        EXT_mesh_gpu_instancing: per instanced node, the K local instance matrices; instance
        ``k`` of node ``n`` is drawn with ``world[n] @ instances[n][k]``.  ``{}`` without it.
    source : Container or None
        The loaded document and GLB bytes (:mod:`animkit.io.container`), kept for
        :func:`animkit.io.writer.write`; None for an asset built in code.
    """

    def __init__(self, path: str, scene: Scene, scenes: list, default_scene: int, animations: list,
                 meshes: list, materials: list, textures: list, images, cameras: list, skins: list,
                 extensions_used: list, extensions_ignored: list, warnings: list | None = None):
        self.path = path
        self.scene = scene
        self.scenes = scenes
        self.default_scene = default_scene
        self.animations = animations
        self.meshes = meshes
        self.materials = materials
        self.textures = textures
        self.images = images
        self.cameras = cameras
        self.skins = skins
        self.extensions_used = extensions_used
        self.extensions_ignored = extensions_ignored
        self.warnings = [] if warnings is None else warnings
        self.default_material = DEFAULT_MATERIAL
        self.source = None
        self.lights = []
        self.instances = {}
        self._clips = None

    @property
    def clips(self) -> list:
        if self._clips is None:
            self._clips = clips_of(self.animations, self.scene.rest_pose())
        return self._clips

    @clips.setter
    def clips(self, value: list) -> None:
        self._clips = list(value)

    def clip(self, name_or_index=None):
        """One clip by name or index, as a command-line ``--animation`` value names it.

        Parameters
        ----------
        name_or_index : str or int, optional
            A clip name, an index, or a string of digits that is no clip's name (taken as an
            index).  ``None`` is the first clip.

        Returns
        -------
        Clip or None
            ``None`` only for ``name_or_index=None`` on a file without animations.

        Raises
        ------
        AnimkitError
            Unknown name or index out of range; the message lists what there is.
        """
        clips = self.clips
        if name_or_index is None:
            return clips[0] if clips else None
        key = name_or_index
        if isinstance(key, str) and key.isdigit() and all(c.name != key for c in clips):
            key = int(key)
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            if not 0 <= key < len(clips):
                raise AnimkitError(f"animation {key} does not exist: the file has {len(clips)} animation(s)")
            return clips[int(key)]
        for clip in clips:
            if clip.name == key:
                return clip
        names = ", ".join(repr(c.name) for c in clips) or "none"
        raise AnimkitError(f"no animation named {key!r}; the file has: {names}")

    def __repr__(self) -> str:
        return (f"Asset({self.path!r}, {self.scene.n_nodes} nodes, {len(self.meshes)} meshes, "
                f"{len(self.animations)} animations)")

    def material(self, index: int | None) -> Material:
        """``materials[index]``, or the default material for ``None``."""
        return self.default_material if index is None else self.materials[index]

    def scene_nodes(self, index: int | None = None) -> np.ndarray:
        """Sorted node indices of glTF scene ``index`` (default: ``default_scene``), roots and descendants."""
        return self.scene.descendants(self.scenes[self.default_scene if index is None else index])

    def summary(self) -> dict:
        """A JSON-ready description (what ``animkit info`` prints); see :mod:`animkit.io.summary`."""
        from .io.summary import summarize

        return summarize(self)


def _check_asset_and_extensions(doc: dict) -> tuple[list[str], list[str]]:
    info = get_obj(doc, "asset", "", None)
    if info is None:
        raise GltfError("UNDEFINED_PROPERTY", "/asset", "required property 'asset' is missing")
    version = get_str(info, "version", "/asset")
    if version.split(".")[0] != "2":
        raise GltfError("UNKNOWN_ASSET_MAJOR_VERSION", "/asset/version", f"expected glTF 2.x, found {version!r}")
    used = get_list(doc, "extensionsUsed", "")
    for k, name in enumerate(used):
        if not isinstance(name, str):
            raise GltfError("TYPE_MISMATCH", f"/extensionsUsed/{k}", "expected a string")
    for k, name in enumerate(get_list(doc, "extensionsRequired", "")):
        if not isinstance(name, str):
            raise GltfError("TYPE_MISMATCH", f"/extensionsRequired/{k}", "expected a string")
        if name not in SUPPORTED_EXTENSIONS:
            raise GltfError("UNSUPPORTED_EXTENSION", f"/extensionsRequired/{k}",
                            f"required extension {name} is not supported (supported: {sorted(SUPPORTED_EXTENSIONS)})")
    return list(used), [name for name in used if name not in SUPPORTED_EXTENSIONS]


def _check_skinned_joints(scene: Scene, meshes: list[Mesh], skins: list[Skin]) -> None:
    """JOINTS_0 values must index the skin the mesh is drawn with."""
    for node in np.flatnonzero(scene.skin >= 0):
        n_joints = skins[scene.skin[node]].joints.shape[0]
        mesh = int(scene.mesh[node])
        for j, prim in enumerate(meshes[mesh].primitives):
            if prim.joints is not None and prim.joints.size and int(prim.joints.max()) >= n_joints:
                raise GltfError("ACCESSOR_JOINTS_INDEX_OOB", f"/meshes/{mesh}/primitives/{j}/attributes/JOINTS_0",
                                f"joint index {int(prim.joints.max())} >= {n_joints} joints of skin "
                                f"{int(scene.skin[node])} (used by node {int(node)})")


def _load(path: str, max_bytes: int, scene_index: int | None, warn) -> Asset:
    budget = Budget(max_bytes)
    container = read_container(path, budget, warn)
    doc = container.document
    used, ignored = _check_asset_and_extensions(doc)
    for name in ignored:
        if name not in NO_VISIBLE_EFFECT:
            warn(f"extension {name} is not implemented: what it changes in geometry or appearance is not shown",
                 "EXTENSION_NOT_IMPLEMENTED", f"/extensionsUsed/{used.index(name)}", repair=False)
    acc = Accessors(container, budget, warn)
    images = read_images(doc, acc, container, budget, warn)  # base_dir resolved only if needed
    textures = read_textures(doc, images, warn)
    materials = read_materials(doc, len(textures))
    meshes = read_meshes(doc, acc, len(materials), "KHR_mesh_quantization" in used, warn)
    cameras = read_cameras(doc, warn)
    n_skins = len(get_list(doc, "skins", ""))
    lights = read_lights(doc)
    scene = read_nodes(doc, meshes, len(cameras), n_skins, warn,
                       node_lights(doc, len(lights)) if "KHR_lights_punctual" in used else None)
    skins = read_skins(doc, acc, scene.n_nodes)
    _check_skinned_joints(scene, meshes, skins)
    scenes, default_scene = read_scenes(doc, scene)
    if scene_index is not None:
        if not 0 <= scene_index < len(scenes):
            raise GltfError("INVALID_INDEX", "/scenes", f"scene={scene_index} but the file has {len(scenes)} scene(s)")
        default_scene = scene_index
    animations = read_animations(doc, acc, scene, meshes, warn)
    asset = Asset(os.fspath(path), scene, scenes, default_scene, animations, meshes, materials, textures, images,
                  cameras, skins, used, ignored)
    asset.lights = lights
    asset.visible = read_visibility(doc) if "KHR_node_visibility" in used else np.ones(scene.n_nodes, dtype=bool)
    asset.instances = read_instances(doc, acc, scene.mesh) if "EXT_mesh_gpu_instancing" in used else {}
    for error, fallback in acc.missing.values():  # absent data that nothing read (reading it raised)
        if not fallback:
            warn(f"{error.message}; nothing reads it", error.code, error.pointer)
    asset.source = container  # the document and bytes as loaded: what io.writer keeps unedited
    return asset


def load(path, *, max_bytes: int = 2**31, scene: int | None = None, strict: bool | None = None) -> Asset:
    """Load a glTF 2.0 file (``.gltf`` with external or embedded data, or binary ``.glb``).

    Parameters
    ----------
    path : str or os.PathLike
        The file; GLB is recognised by its magic, not its extension.  External URIs must stay
        inside the file's folder.
    max_bytes : int, optional
        Budget for file contents, buffers, decoded arrays and image pixels (default 2 GiB),
        checked before anything is allocated.
    scene : int, optional
        Overrides the file's default scene (``asset.default_scene``).
    strict : bool, optional
        Turn every repair (renormalized rotations, repeated key times, trailing GLB bytes, a
        skipped primitive without POSITION, a non-base64 ``data:`` URI ...) and every missing
        image into a :class:`GltfError` with the warning's code and pointer.  Notices that
        repair nothing (an ignored extension, a skipped channel) stay warnings.  ``None`` (the
        default): False, or what an enclosing :func:`strict_loading` says.

    Returns
    -------
    Asset

    Raises
    ------
    GltfError
        With a stable ``code`` (glTF-Validator names where one fits), the JSON ``pointer`` of
        the offending field and a message.  Nothing but :class:`AnimkitError` escapes.

    Warns
    -----
    AnimkitWarning
        For repaired or ignored input, with a ``code`` and a JSON ``pointer``; the messages are
        also in ``asset.warnings`` (:class:`~animkit.errors.LoadWarning` strings carrying both).
    """
    collected: list[LoadWarning] = []
    if strict is None:
        strict = _STRICT.get()

    def warn(message: str, code: str = "REPAIRED", pointer: str = "", *, repair: bool = True) -> None:
        if strict and repair:
            text = message[len(pointer) + 2:] if pointer and message.startswith(f"{pointer}: ") else message
            raise GltfError(code, pointer, f"{text} (refused: strict=True)")
        collected.append(LoadWarning(message, code, pointer))
        warnings.warn(AnimkitWarning(message, code, pointer), stacklevel=3)

    try:
        asset = _load(path, max_bytes, scene, warn)
    except (AnimkitError, AnimkitWarning):  # a warning is raised when the caller turned warnings into errors
        raise
    except RecursionError:
        raise GltfError("INVALID_JSON", "", "document nested too deeply") from None
    except MemoryError:
        raise GltfError("SIZE_LIMIT_EXCEEDED", "", "out of memory while loading") from None
    except Exception as exc:  # the safety net: any slip in validation still surfaces as a GltfError
        raise GltfError("INTERNAL", "", f"{type(exc).__name__}: {exc}") from exc
    asset.warnings = collected
    return asset


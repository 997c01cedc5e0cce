"""The frame renderer: an animated glTF asset at time t -> an image.

This is where the glTF linear workflow lives: base-colour textures are decoded from sRGB,
vertex colours and factors are linear, lighting happens in linear space and the image is
encoded to sRGB at output.  The pipeline per frame:

    clip.sample(t) -> morph -> skin -> world matrices -> camera (glTF or automatic)
    -> one Framebuffer.draw per primitive (opaque and MASK first, BLEND sorted after) -> image
"""

from __future__ import annotations

import weakref

import numpy as np
from PIL import Image

from ..anim.morph import morph
from ..anim.skinning import joint_matrices, skin_vertices
from ..errors import RenderError
from ..spatial import mat4
from .framebuffer import Framebuffer
from .framing import auto_camera, scene_bounds
from .texture import srgb_to_linear

__all__ = ["render_frame", "draw_calls", "select_clip", "camera_matrices", "linear_background",
           "DEFAULT_BACKGROUND", "LIGHT_DIR"]

#: Background colour (sRGB, RGBA in [0, 1]).
DEFAULT_BACKGROUND = (0.11, 0.12, 0.15, 1.0)
#: Direction towards the default light, in eye space: a key light above, left and in front.
LIGHT_DIR = np.array([-0.35, 0.6, 0.72])
_AMBIENT, _DIFFUSE = 0.3, 0.75
_NEAREST = 9728

# Per-asset cache of the automatic camera's bounds (they need the whole clip sampled).
_bounds_cache: dict = {}


def select_clip(asset, animation=None):
    """The Clip to play: by index or name; None gives the first (or None without animations).

    A string of digits that is not the name of a clip is taken as an index, so command-line
    values can be passed as they are.

    Raises
    ------
    RenderError
        Unknown name or index out of range (the message lists what there is).
    """
    if animation is None:
        return asset.clips[0] if asset.clips else None
    if isinstance(animation, str) and animation.isdigit() and all(c.name != animation for c in asset.clips):
        animation = int(animation)
    if isinstance(animation, (int, np.integer)):
        if not 0 <= animation < len(asset.clips):
            raise RenderError(f"animation {animation} does not exist: the file has "
                              f"{len(asset.clips)} animation(s)")
        return asset.clips[int(animation)]
    for clip in asset.clips:
        if clip.name == animation:
            return clip
    names = ", ".join(repr(c.name) for c in asset.clips) or "none"
    raise RenderError(f"no animation named {animation!r}; the file has: {names}")


def _cached_bounds(asset, clip):
    key = (id(asset), None if clip is None else id(clip))
    if key not in _bounds_cache:
        _bounds_cache[key] = scene_bounds(asset, clip)
        weakref.finalize(asset, _bounds_cache.pop, key, None)
    return _bounds_cache[key]


def camera_matrices(asset, pose, aspect, camera=None, clip=None, depth="gl"):
    """View and projection matrices for one frame.

    Parameters
    ----------
    asset : Asset
    pose : Pose
    aspect : float
        Image width / height (glTF cameras use it instead of their stored aspectRatio).
    camera : None, int or "auto"
        None: the first node of the default scene that carries a camera, else automatic.
        int: that glTF camera (``asset.cameras[i]``), seen from the first node using it.
        "auto": frame the scene's bounds over the whole clip from a three-quarter view.
    clip : Clip, optional
        The clip whose whole range the automatic camera frames.
    depth : {"gl", "dx", "reversed"}

    Returns
    -------
    view, proj : ndarray, shape (4, 4)
    """
    scene = asset.scene
    nodes = asset.scene_nodes()
    if camera is None:
        with_cam = nodes[scene.camera[nodes] >= 0]
        camera = int(scene.camera[with_cam[0]]) if len(with_cam) else "auto"
    if camera == "auto":
        lo, hi = _cached_bounds(asset, clip)
        return auto_camera(lo, hi, aspect, depth=depth)
    if not isinstance(camera, (int, np.integer)) or not 0 <= camera < len(asset.cameras):
        raise RenderError(f"camera {camera!r} not found: the file has {len(asset.cameras)} camera(s); "
                          "use an index or 'auto'")
    users = np.flatnonzero(scene.camera == camera)
    in_scene = np.intersect1d(users, nodes)
    if len(users) == 0:
        raise RenderError(f"camera {camera} is not attached to any node")
    node = int(in_scene[0] if len(in_scene) else users[0])
    view = scene.view_matrix(node, pose)
    return view, asset.cameras[camera].projection(aspect=aspect, depth=depth)


def _texture_inputs(asset, material, prim):
    """(texture image, uv, filter, wrap) for the material's base-colour texture, or Nones."""
    ref = material.base_color_texture
    if ref is None or not 0 <= ref.index < len(asset.textures):
        return None, None, "nearest", ("repeat", "repeat")
    transform = ref.transform
    texcoord = ref.texcoord if transform is None or transform.texcoord is None else transform.texcoord
    if texcoord >= len(prim.texcoords):
        return None, None, "nearest", ("repeat", "repeat")
    uv = prim.texcoords[texcoord]
    if transform is not None:
        # KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, rotation per the spec's matrix.
        c, s = np.cos(transform.rotation), np.sin(transform.rotation)
        su = uv * transform.scale
        uv = np.stack([c * su[:, 0] + s * su[:, 1], -s * su[:, 0] + c * su[:, 1]], axis=1) + transform.offset
    tex = asset.textures[ref.index]
    filt = "nearest" if tex.mag_filter == _NEAREST else "linear"
    return tex.image, uv, filt, (tex.wrap_s, tex.wrap_t)


def _deformed(asset, node, prim, pose, world):
    """Morphed and skinned positions and normals of one primitive, and its model matrix."""
    positions, normals = prim.positions, prim.normals
    weights = pose.weights.get(int(node))
    if prim.targets and weights is not None and np.any(weights):
        w = weights[: len(prim.targets)]
        if any("POSITION" in t for t in prim.targets):
            deltas = np.stack([t.get("POSITION", np.zeros_like(positions)) for t in prim.targets])
            positions = morph(positions, deltas, w)
        if normals is not None and any("NORMAL" in t for t in prim.targets):
            deltas = np.stack([t.get("NORMAL", np.zeros_like(normals)) for t in prim.targets])
            normals = morph(normals, deltas, w)
    skin = asset.scene.skin[node]
    if skin >= 0 and prim.joints is not None and prim.weights is not None:
        # glTF: a skinned mesh ignores its node's transform; joint matrices give world space.
        mats = joint_matrices(world, asset.skins[skin])
        positions, normals = skin_vertices(positions, normals, prim.joints, prim.weights, mats)
        return positions, normals, np.eye(4)
    return positions, normals, world[node]


def draw_calls(asset, pose, view, proj, *, interpolation="perspective"):
    """The :meth:`Framebuffer.draw` arguments of every primitive of the default scene.

    Morphed and skinned, with its material's colour, texture, filter, wrap, culling and alpha
    mode, lit by the default light in eye space.

    Parameters
    ----------
    asset : Asset
    pose : Pose
        Single pose.
    view, proj : ndarray, shape (4, 4)
        From :func:`camera_matrices`.
    interpolation : {"perspective", "affine", "span16"}

    Yields
    ------
    dict
        Keyword arguments for ``Framebuffer.draw`` (``positions``, ``indices``, ``mvp``, ...).
    """
    scene = asset.scene
    world = scene.world_matrices(pose)
    nodes = asset.scene_nodes()
    for node in nodes[scene.mesh[nodes] >= 0]:
        for prim in asset.meshes[scene.mesh[node]].primitives:
            if len(prim.indices) == 0:
                continue
            material = asset.material(prim.material)
            positions, normals, model = _deformed(asset, node, prim, pose, world)
            modelview = view @ model
            texture, uv, filt, wrap = _texture_inputs(asset, material, prim)
            shading = "unlit" if material.unlit else ("lambert" if normals is not None else "flat")
            yield dict(positions=positions, indices=prim.indices, mvp=proj @ modelview,
                       colors=prim.colors, uv=uv, texture=texture,
                       normals=normals if shading == "lambert" else None, filter=filt, wrap=wrap,
                       cull=None if material.double_sided else "back", interpolation=interpolation,
                       shading=shading, normal_matrix=mat4.normal_matrix(modelview),
                       light_dir=LIGHT_DIR, ambient=_AMBIENT, diffuse=_DIFFUSE,
                       base_color=material.base_color_factor, alpha_mode=material.alpha_mode,
                       alpha_cutoff=material.alpha_cutoff,
                       model_det_negative=bool(np.linalg.det(modelview[:3, :3]) < 0),
                       srgb_texture=True)


def linear_background(background=None):
    """An sRGB background colour (3 or 4 components in [0, 1]) as the linear RGBA the
    framebuffer clears to; None gives :data:`DEFAULT_BACKGROUND`."""
    bg = np.asarray(DEFAULT_BACKGROUND if background is None else background, dtype=np.float64).reshape(-1)
    if bg.shape == (3,):
        bg = np.append(bg, 1.0)
    if bg.shape != (4,):
        raise RenderError(f"background must have 3 or 4 components, got {bg.shape}")
    return np.concatenate([srgb_to_linear(bg[:3]), bg[3:]])


def render_frame(asset, t, size=(640, 360), camera=None, method="slerp", *, animation=None,
                 background=None, interpolation="perspective", depth_buffer="z", threads=None):
    """Render an animated asset at time ``t``.

    Parameters
    ----------
    asset : Asset
        From :func:`animkit.load`.
    t : float
        Seconds, clamped to the clip's range.
    size : (int, int)
        (width, height) in pixels.
    camera : None, int or "auto"
        See :func:`camera_matrices`: the file's camera when it has one, else an automatic
        three-quarter view that frames the whole clip.
    method : str
        Rotation interpolation of LINEAR rotation channels: "slerp", "nlerp", "matrix-slerp",
        "euler" or "squad".
    animation : int or str, optional
        Which clip (index or name); default the first.
    background : array_like, shape (3,) or (4,), optional
        sRGB colour in [0, 1]; default :data:`DEFAULT_BACKGROUND`.
    interpolation, depth_buffer : str
        Rasterizer variants (see :func:`animkit.render.rasterize`).
    threads : int, optional
        numba threads; the image does not depend on it.

    Returns
    -------
    PIL.Image.Image
        RGBA, sRGB-encoded, top row first.
    """
    width, height = (int(v) for v in size)
    if width <= 0 or height <= 0:
        raise RenderError(f"size must be two positive integers, got {size!r}")
    clip = select_clip(asset, animation)
    pose = asset.scene.rest_pose() if clip is None else clip.sample(float(t), method=method)
    view, proj = camera_matrices(asset, pose, width / height, camera, clip)
    fb = Framebuffer(width, height, background=linear_background(background),
                     depth_buffer=depth_buffer, srgb_output=True, threads=threads)
    for call in draw_calls(asset, pose, view, proj, interpolation=interpolation):
        fb.draw(**call)
    return Image.fromarray(fb.frame().color, "RGBA")

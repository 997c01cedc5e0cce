"""The frame renderer: an animated glTF asset at time t -> an image.

This is where the glTF linear workflow lives: textures are decoded from sRGB where glTF says
so, vertex colours and factors are linear, lighting happens in linear space and the image is
encoded to sRGB at output.  The pipeline per frame:

    clip.sample(t) -> animated properties -> camera (glTF, automatic or given matrices)
    -> :func:`animkit.render.scene_renderer.render_scene` (visibility pass, one shading pass,
    BLEND layers) -> image

:func:`draw_calls` is the older forward path (one :meth:`Framebuffer.draw` per primitive with
a Lambert light) that ``animkit compare-raster`` compares with llvmpipe.
"""

from __future__ import annotations

import weakref

import numpy as np
from PIL import Image

from ..conventions import ROTATION_METHODS
from ..errors import AnimkitError, RenderError, finite_number
from ..spatial import mat4
from .animated import animated_state
from .framing import auto_camera, scene_bounds
from .lighting import resolve_mode
from .scene_renderer import compile_shade_ahead, deformed, render_scene
from .texture import srgb_to_linear
from .visibility import SAMPLE_PATTERNS

__all__ = ["render_frame", "draw_calls", "select_clip", "camera_matrices", "linear_background",
           "DEFAULT_BACKGROUND", "LIGHT_DIR", "AA_SAMPLES"]

#: Background colour (sRGB, RGBA in [0, 1]).
DEFAULT_BACKGROUND = (0.11, 0.12, 0.15, 1.0)
#: Direction towards the default light, in eye space: a key light above, left and in front.
LIGHT_DIR = np.array([-0.35, 0.6, 0.72])
_AMBIENT, _DIFFUSE = 0.3, 0.75
_NEAREST = 9728
#: Samples per pixel ``render_frame(aa=)`` accepts.
AA_SAMPLES = tuple(SAMPLE_PATTERNS)

# Per-asset caches of the automatic camera's bounds (they need the whole clip sampled) and of
# the camera itself (per clip, aspect and depth range: it depends on nothing else).
_bounds_cache: dict = {}
_auto_cache: dict = {}


def select_clip(asset, animation=None):
    """The Clip to play: by index or name; None gives the first (or None without animations).

    A string of digits that is not the name of a clip is taken as an index, so command-line
    values can be passed as they are.

    Raises
    ------
    RenderError
        Unknown name or index out of range (the message lists what there is).
    """
    try:
        return asset.clip(animation)  # Asset.clip holds the rules; here they are render arguments
    except AnimkitError as err:
        raise RenderError(str(err)) from None


def _cached_bounds(asset, clip):
    key = (id(asset), None if clip is None else id(clip))
    if key not in _bounds_cache:
        _bounds_cache[key] = scene_bounds(asset, clip)
        weakref.finalize(asset, _bounds_cache.pop, key, None)
    return _bounds_cache[key]


def _cached_auto_camera(asset, clip, aspect, depth):
    key = (id(asset), None if clip is None else id(clip), float(aspect), depth)
    if key not in _auto_cache:
        lo, hi = _cached_bounds(asset, clip)
        _auto_cache[key] = auto_camera(lo, hi, aspect, depth=depth)
        weakref.finalize(asset, _auto_cache.pop, key, None)
    view, proj = _auto_cache[key]
    return view.copy(), proj.copy()


def camera_matrices(asset, pose, aspect, camera=None, clip=None, depth="gl", *, cameras=None):
    """View and projection matrices for one frame.

    Parameters
    ----------
    asset : Asset
    pose : Pose
    aspect : float
        Image width / height (glTF cameras use it instead of their stored aspectRatio).
    camera : None, int, "auto" or (view, projection)
        None: the first node of the default scene that carries a camera, else automatic.
        int: that glTF camera (``asset.cameras[i]``), seen from the first node using it.
        "auto": frame the scene's bounds over the whole clip from a three-quarter view.
        (view, projection): two (4, 4) column-vector matrices, used as given (threeview's
        frames.json lists are column-major: ``np.reshape(m, (4, 4)).T``).
    clip : Clip, optional
        The clip whose whole range the automatic camera frames.
    depth : {"gl", "dx", "reversed"}
    cameras : list of Camera, optional
        The cameras at this pose (``animated_state(asset, pose).cameras``: yfov, planes and
        magnifications animated by KHR_animation_pointer); default ``asset.cameras``.

    Returns
    -------
    view, proj : ndarray, shape (4, 4)
    """
    if isinstance(camera, (tuple, list)):
        return _camera_pair(camera)
    scene = asset.scene
    nodes = asset.scene_nodes()
    if camera is None:
        with_cam = nodes[scene.camera[nodes] >= 0]
        camera = int(scene.camera[with_cam[0]]) if len(with_cam) else "auto"
    if camera == "auto":
        return _cached_auto_camera(asset, clip, aspect, depth)
    if isinstance(camera, (bool, np.bool_)) or not isinstance(camera, (int, np.integer)) \
            or not 0 <= camera < len(asset.cameras):
        raise RenderError(f"camera {camera!r} not found: the file has {len(asset.cameras)} camera(s); "
                          "use an index or 'auto'")
    users = np.flatnonzero(scene.camera == camera)
    in_scene = np.intersect1d(users, nodes)
    if len(users) == 0:
        raise RenderError(f"camera {camera} is not attached to any node")
    node = int(in_scene[0] if len(in_scene) else users[0])
    view = scene.view_matrix(node, pose)
    return view, (asset.cameras if cameras is None else cameras)[camera].projection(aspect=aspect, depth=depth)


def _camera_pair(camera):
    """A validated (view, projection) pair of finite float64 (4, 4) matrices."""
    try:
        view, proj = (np.array(m, dtype=np.float64) for m in camera)
    except (TypeError, ValueError):
        raise RenderError("camera must be None, an index, 'auto' or a (view, projection) pair of 4x4 "
                          "matrices") from None
    if view.shape != (4, 4) or proj.shape != (4, 4):
        raise RenderError(f"camera matrices must be 4x4, got {view.shape} and {proj.shape}")
    if not (np.all(np.isfinite(view)) and np.all(np.isfinite(proj))):
        raise RenderError("camera matrices must be finite")
    return view, proj


def _texture_inputs(asset, material, prim):
    """(texture image, uv, filter, wrap) for the material's base-colour texture, or Nones."""
    ref = material.base_color_texture
    if ref is None or not 0 <= ref.index < len(asset.textures):
        return None, None, "nearest", ("repeat", "repeat")
    uv = ref.uv(prim.texcoords)
    if uv is None:
        return None, None, "nearest", ("repeat", "repeat")
    tex = asset.textures[ref.index]
    filt = "nearest" if tex.mag_filter == _NEAREST else "linear"
    return tex.image, uv, filt, (tex.wrap_s, tex.wrap_t)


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
            positions, normals, _, model = deformed(asset, node, prim, pose, world)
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


def _check_size(size):
    try:
        width, height = size
    except (TypeError, ValueError):
        raise RenderError(f"size must be two positive integers (width, height), got {size!r}") from None
    if not all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v > 0
               for v in (width, height)):
        raise RenderError(f"size must be two positive integers (width, height), got {size!r}")
    return int(width), int(height)


def _check_time(t):
    if isinstance(t, (bool, np.bool_)):
        raise RenderError(f"t must be a finite number of seconds, got {t!r}")
    return finite_number(t, "t", RenderError, " of seconds")


def render_frame(asset, t, size=(640, 360), camera=None, method="slerp", *, animation=None, lighting=None,
                 aa=1, background=None, threads=None):
    """Render an animated asset at time ``t``.

    Parameters
    ----------
    asset : Asset
        From :func:`animkit.load`.
    t : float
        Seconds, clamped to the clip's range.
    size : (int, int)
        (width, height) in pixels.
    camera : None, int, "auto" or (view, projection)
        See :func:`camera_matrices`: the file's camera when it has one, else an automatic
        three-quarter view that frames the whole clip; or two (4, 4) matrices.
    method : str
        Rotation interpolation of LINEAR rotation channels: "slerp", "nlerp", "matrix-slerp",
        "euler" or "squad".
    animation : int or str, optional
        Which clip (index or name); default the first.
    lighting : {None, "key", "studio", "file", "unlit"}
        See :mod:`animkit.render.lighting`; None: the file's lights when the scene has any,
        else "studio".
    aa : {1, 4, 16}
        Samples per pixel, resolved in linear light (1: OpenGL's rules at pixel centres).
    background : array_like, shape (3,) or (4,), optional
        sRGB colour in [0, 1]; default :data:`DEFAULT_BACKGROUND`.
    threads : int, optional
        numba threads; the image does not depend on it.

    Returns
    -------
    PIL.Image.Image
        RGBA, sRGB-encoded, top row first.

    Raises
    ------
    RenderError
        Bad size, time, method, camera, lighting or aa.
    """
    width, height = _check_size(size)
    t = _check_time(t)
    if method not in ROTATION_METHODS:
        raise RenderError(f"unknown method {method!r}; expected one of {', '.join(ROTATION_METHODS)}")
    if isinstance(aa, (bool, np.bool_)) or aa not in AA_SAMPLES:
        raise RenderError(f"aa must be one of {AA_SAMPLES} samples per pixel, got {aa!r}")
    clip = select_clip(asset, animation)
    compile_shade_ahead(asset, lighting)  # (a cold cache: the shade compiles meanwhile, elsewhere)
    pose = asset.scene.rest_pose() if clip is None else clip.sample(t, method=method)
    state = animated_state(asset, pose)
    mode = resolve_mode(lighting, asset, state, asset.scene_nodes())
    view, proj = camera_matrices(asset, pose, width / height, camera, clip, cameras=state.cameras)
    rgba = render_scene(asset, state, pose, view, proj, width, height, mode=mode, samples=int(aa),
                        background=linear_background(background), threads=threads)
    return Image.fromarray(rgba, "RGBA")

"""Lighting modes of :func:`animkit.render_frame`: what lights a frame and how.

``"key"``
    threeview's ``key`` mode exactly: one directional light of intensity :data:`KEY_INTENSITY`
    towards :data:`KEY_DIRECTION` in view space plus an ambient light of :data:`KEY_AMBIENT`, no
    tone mapping, three r187's Fresnel approximation.  For comparisons with three.js.
``"studio"``
    Image-based lighting from the bundled neutral room (:mod:`animkit.render.environment`),
    Khronos PBR Neutral tone mapping.  The best-looking frame.
``"file"``
    The file's KHR_lights_punctual lights (directional, point, spot; intensity and range per
    the extension) plus a dim ambient light (:data:`FILE_AMBIENT`).
``"unlit"``
    Base colour only (three's MeshBasicMaterial).

``None`` picks ``"file"`` when the default scene has lights, else ``"studio"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import RenderError
from .shading_pass import LIGHT, MODE

__all__ = ["LIGHTING_MODES", "KEY_DIRECTION", "KEY_INTENSITY", "KEY_AMBIENT", "FILE_AMBIENT", "Lighting",
           "resolve_mode", "scene_lights", "lighting"]

LIGHTING_MODES = tuple(MODE)
#: Unit vector towards threeview's key light, in view space (over the viewer's left shoulder).
KEY_DIRECTION = np.array([-0.4, 0.6, 0.7]) / np.linalg.norm([-0.4, 0.6, 0.7])
KEY_INTENSITY = 3.0
KEY_AMBIENT = 0.6
#: Ambient irradiance added to the file's own lights (so unlit sides are not black).
FILE_AMBIENT = 0.3
_TYPES = {"directional": 0.0, "point": 1.0, "spot": 2.0}


@dataclass(frozen=True)
class Lighting:
    """The lighting arrays of the shading pass.

    Attributes
    ----------
    mode : int
        :data:`~animkit.render.shading_pass.MODE` code.
    lights : ndarray, shape (L, LIGHT.SIZE), or None
        View-space punctual lights; None in studio mode, which has none.
    ambient : ndarray, shape (3,)
        Uniform ambient irradiance (linear RGB, no pi).
    env_spec, env_diffuse : ndarray or None
        Prefiltered environment levels and irradiance coefficients (studio; None otherwise).
        numba compiles the shade once for frames with lights and once for frames with the
        environment, each without the other's code.
    env_rot : ndarray, shape (3, 3)
        View -> world rotation (for the environment lookups).
    """

    mode: int
    lights: np.ndarray
    ambient: np.ndarray
    env_spec: np.ndarray
    env_diffuse: np.ndarray
    env_rot: np.ndarray


def scene_lights(asset, state, nodes):
    """``(node, Light)`` pairs of the nodes (of the default scene) that carry a light."""
    light = getattr(asset.scene, "light", None)
    if light is None or not len(state.lights):
        return []
    nodes = np.asarray(nodes)
    with_light = nodes[(light[nodes] >= 0) & state.visible[nodes]]
    return [(int(n), state.lights[int(light[n])]) for n in with_light if 0 <= light[n] < len(state.lights)]


def resolve_mode(lighting, asset, state, nodes):
    """The mode name for ``lighting`` (None: "file" when the scene has lights, else "studio").

    Raises
    ------
    RenderError
        Unknown mode.
    """
    if lighting is None:
        return "file" if scene_lights(asset, state, nodes) else "studio"
    if not isinstance(lighting, str) or lighting not in MODE:
        raise RenderError(f"unknown lighting {lighting!r}; expected one of {', '.join(LIGHTING_MODES)} or None")
    return lighting


def _light_rows(pairs, world, view):
    """View-space rows of the light table for (node, Light) pairs."""
    rows = np.zeros((len(pairs), LIGHT.SIZE))
    for i, (node, light) in enumerate(pairs):
        m = view @ world[node]
        axis = -m[:3, 2]
        axis = axis / max(np.linalg.norm(axis), 1e-300)
        rows[i, LIGHT.TYPE] = _TYPES[light.type]
        rows[i, LIGHT.POS:LIGHT.POS + 3] = m[:3, 3]
        # Directional: the unit vector towards the light; spot: the direction it shines in.
        rows[i, LIGHT.DIR:LIGHT.DIR + 3] = -axis if light.type == "directional" else axis
        rows[i, LIGHT.COLOR:LIGHT.COLOR + 3] = np.asarray(light.color, float) * light.intensity
        rows[i, LIGHT.RANGE] = light.range or 0.0
        if light.type == "spot":
            # KHR_lights_punctual: smooth cone falloff from cos(outer) to cos(inner).
            cos_outer, cos_inner = math.cos(light.outer_cone_angle), math.cos(light.inner_cone_angle)
            scale = 1.0 / max(0.001, cos_inner - cos_outer)
            rows[i, LIGHT.SCALE], rows[i, LIGHT.OFFSET] = scale, -cos_outer * scale
    return rows


def lighting(mode, asset, state, nodes, world, view):
    """The :class:`Lighting` of one frame.

    Parameters
    ----------
    mode : str
        A resolved mode (:func:`resolve_mode`).
    asset, state
        The asset and its :func:`~animkit.render.animated.animated_state`.
    nodes : ndarray of int
        The default scene's nodes.
    world : ndarray, shape (n_nodes, 4, 4)
    view : ndarray, shape (4, 4)
    """
    rot = view[:3, :3].T.copy()
    if mode == "key":
        rows = np.zeros((1, LIGHT.SIZE))
        rows[0, LIGHT.DIR:LIGHT.DIR + 3] = KEY_DIRECTION
        rows[0, LIGHT.COLOR:LIGHT.COLOR + 3] = KEY_INTENSITY
        return Lighting(MODE["key"], rows, np.full(3, KEY_AMBIENT), None, None, rot)
    if mode == "file":
        rows = _light_rows(scene_lights(asset, state, nodes), world, view)
        return Lighting(MODE["file"], rows, np.full(3, FILE_AMBIENT), None, None, rot)
    if mode == "studio":
        from .environment import studio_environment

        spec, diffuse = studio_environment()
        return Lighting(MODE["studio"], None, np.zeros(3), spec, diffuse, rot)
    # unlit: no light is read, but the shade with a lights table is the one key frames use
    return Lighting(MODE["unlit"], np.zeros((0, LIGHT.SIZE)), np.zeros(3), None, None, rot)

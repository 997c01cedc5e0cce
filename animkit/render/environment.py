"""The bundled studio environment: a neutral room, prefiltered for image-based lighting.

The room is generated, not loaded: an equirectangular radiance map of a grey room (darker
floor, lighter ceiling) lit by soft rectangular panels, like three.js's ``RoomEnvironment``.
From it, once per process:

* ``specular``: radiance prefiltered with the GGX lobe for :data:`LEVELS` roughness values
  from 0 to 1 (the split-sum approximation, normal = view = reflection direction), for
  ``prefiltered(R, roughness) * (F0 A + B)`` with the DFG table of :mod:`animkit.render.brdf`;
* ``diffuse``: the irradiance ``E(n) = integral L(l) max(n.l, 0) dl`` (diffuse radiance is
  ``E c_diff / pi``).

Directions map to the maps as in :func:`direction_of`: u = azimuth from -Z towards +X, v =
polar angle from +Y (the image's top row looks up).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["LEVELS", "SIZE", "direction_of", "room_radiance", "prefilter", "studio_environment"]

#: Roughness levels of the prefiltered specular maps (evenly spaced in [0, 1]).
LEVELS = 6
#: (width, height) of every map.
SIZE = (48, 24)


def direction_of(width, height):
    """Unit directions (height, width, 3) of the texel centres and their solid angles (height, width)."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    phi = (u - 0.5) * 2 * np.pi
    theta = v * np.pi
    st = np.sin(theta)[:, None]
    d = np.stack([st * np.sin(phi)[None, :], np.cos(theta)[:, None] * np.ones((1, width)),
                  -st * np.cos(phi)[None, :]], axis=-1)
    omega = (2 * np.pi / width) * (np.pi / height) * np.sin(theta)[:, None] * np.ones((1, width))
    return d, omega


def _panel(d, centre, size, axis_u, axis_v):
    """Mask of directions that see a rectangle on the unit-ish room box (soft edges)."""
    c = np.asarray(centre, float)
    nrm = c / np.linalg.norm(c)
    t = np.einsum("hwi,i->hw", d, nrm)
    with np.errstate(divide="ignore", invalid="ignore"):
        hit = d * (np.dot(c, nrm) / t)[..., None] - c
    a = np.abs(np.einsum("hwi,i->hw", hit, axis_u)) / size[0]
    b = np.abs(np.einsum("hwi,i->hw", hit, axis_v)) / size[1]
    inside = np.clip(1.5 - np.maximum(a, b) * 1.5, 0, 1)
    return np.where(t > 0, inside, 0.0)


def room_radiance(width=SIZE[0], height=SIZE[1]):
    """Linear RGB radiance (height, width, 3) of the neutral room."""
    d, _ = direction_of(width, height)
    y = d[..., 1]
    # Walls: neutral grey, a little darker towards the floor, lighter towards the ceiling.
    base = np.where(y < 0, 0.18 + 0.12 * (1 + y), 0.35 + 0.25 * y)
    rad = np.repeat(base[..., None], 3, axis=-1)
    x, z = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    up = np.array([0, 1.0, 0])
    panels = [((0.0, 1.0, 0.0), (0.5, 0.35), x, z, 9.0),       # overhead softbox
              ((-1.0, 0.25, 0.3), (0.3, 0.25), z, up, 6.0),   # key panel, left
              ((1.0, 0.15, -0.4), (0.25, 0.2), z, up, 3.5),   # fill panel, right
              ((0.2, 0.3, 1.0), (0.3, 0.2), x, up, 2.5)]      # front panel, behind the camera
    for centre, size, au, av, power in panels:
        rad += power * _panel(d, centre, size, au, av)[..., None]
    return rad


def _geometry(radiance):
    h, w = radiance.shape[:2]
    d, omega = direction_of(w, h)
    dirs = d.reshape(-1, 3)
    return dirs @ dirs.T, omega.reshape(1, -1)  # cos between every pair of texel directions


def prefilter(radiance, roughness, geometry=None):
    """GGX-prefiltered radiance (normal = view = R) of an equirectangular map at one roughness."""
    if roughness <= 0.0:
        return radiance.copy()
    cos, omega = _geometry(radiance) if geometry is None else geometry
    a2 = roughness ** 4
    # h = normalize(R + l): (n.h)^2 = (1 + R.l) / 2; weight D(n.h) (n.l) over the l hemisphere.
    nh2 = (1 + cos) * 0.5
    wgt = np.where(cos > 0, a2 / (np.pi * (nh2 * (a2 - 1) + 1) ** 2) * cos, 0.0) * omega
    out = (wgt @ radiance.reshape(-1, 3)) / np.maximum(wgt.sum(axis=1, keepdims=True), 1e-30)
    return out.reshape(radiance.shape)


def irradiance(radiance, geometry=None):
    """``E(n) = sum L(l) max(n.l, 0) dOmega`` for every texel direction n."""
    cos, omega = _geometry(radiance) if geometry is None else geometry
    return (np.maximum(cos, 0.0) * omega @ radiance.reshape(-1, 3)).reshape(radiance.shape)


@functools.lru_cache(maxsize=1)
def studio_environment():
    """``(specular (LEVELS, h, w, 3), diffuse (h, w, 3))`` float64, made once per process.

    Shared: do not modify (they stay writable because numba compiles a separate kernel for
    read-only arrays).
    """
    rad = room_radiance()
    geometry = _geometry(rad)
    spec = np.stack([prefilter(rad, r, geometry) for r in np.linspace(0.0, 1.0, LEVELS)])
    diff = irradiance(rad, geometry)
    return spec, diff

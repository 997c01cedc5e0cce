"""The bundled studio environment: a neutral room, prefiltered for image-based lighting.

The room is generated, not loaded: radiance of a grey room (darker floor, lighter ceiling) lit
by soft rectangular panels, like three.js's ``RoomEnvironment``.  From it, once per process:

* ``specular``: radiance prefiltered with the GGX lobe for :data:`LEVELS` roughness values
  from 0 to 1 (the split-sum approximation, normal = view = reflection direction), for
  ``prefiltered(R, roughness) * (F0 A + B)`` with the DFG table of :mod:`animkit.render.brdf`;
  octahedral maps (:func:`direction_of`), so a lookup needs no trigonometry;
* ``diffuse``: the irradiance ``E(n) = integral L(l) max(n.l, 0) dl`` as 9 spherical-harmonic
  coefficients per channel (Ramamoorthi & Hanrahan 2001: order 2 holds irradiance to a few
  percent), already scaled by the cosine lobe's ``A_l`` so that ``E(n) = sum_k c_k Y_k(n)``
  (diffuse radiance is ``E c_diff / pi``).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["LEVELS", "SIZE", "SH_SCALE", "direction_of", "sh_basis", "room_radiance", "prefilter", "irradiance_sh",
           "studio_environment"]

#: Roughness levels of the prefiltered specular maps (evenly spaced in [0, 1]).
LEVELS = 6
#: Width = height of every octahedral map.
SIZE = 32


def _unfold(a, b, y):
    """The octahedron's lower half folded onto the square's corners (and back: it is its own inverse)."""
    sa, sb = np.where(a >= 0, 1.0, -1.0), np.where(b >= 0, 1.0, -1.0)
    low = y < 0
    return np.where(low, (1 - np.abs(b)) * sa, a), np.where(low, (1 - np.abs(a)) * sb, b)


def direction_of(n=SIZE):
    """Unit directions (n, n, 3) of an octahedral map's texel centres and their solid angles (n, n).

    Texel (row j, column i) at ``(u, v) = ((i + 0.5) / n, (j + 0.5) / n)``: ``a = 2u - 1``,
    ``b = 2v - 1``, ``y = 1 - |a| - |b|`` (the lower half, ``y < 0``, folded to the corners),
    direction ``normalize(a, y, b)``; the shading pass inverts it with
    ``(a, b) = (x, z) / (|x| + |y| + |z|)``, unfolded when ``y < 0``.
    """
    def dirs(u, v):
        a, b = np.meshgrid(2 * u - 1, 2 * v - 1)
        y = 1 - np.abs(a) - np.abs(b)
        a, b = _unfold(a, b, y)
        d = np.stack([a, y, b], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    c = (np.arange(n) + 0.5) / n
    d = dirs(c, c)
    h = 0.5 / n
    du = dirs(c + h, c) - dirs(c - h, c)
    dv = dirs(c, c + h) - dirs(c, c - h)
    omega = np.linalg.norm(np.cross(du, dv), axis=-1)
    return d, omega * (4 * np.pi / omega.sum())


def sh_basis(d):
    """The 9 real spherical harmonics of order <= 2 at unit directions d (..., 3) -> (..., 9)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([0.282095 * np.ones_like(x), 0.488603 * y, 0.488603 * z, 0.488603 * x, 1.092548 * x * y,
                     1.092548 * y * z, 0.315392 * (3 * z * z - 1), 1.092548 * x * z, 0.546274 * (x * x - y * y)], -1)


#: The cosine lobe's convolution weights A_l per coefficient (pi, 2 pi / 3, pi / 4).
SH_SCALE = np.array([np.pi] + [2 * np.pi / 3] * 3 + [np.pi / 4] * 5)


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


def room_radiance(n=SIZE):
    """Linear RGB radiance (n, n, 3) of the neutral room, octahedral."""
    d, _ = direction_of(n)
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
    d, omega = direction_of(radiance.shape[0])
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


def irradiance_sh(radiance):
    """(9, 3) coefficients c with ``E(n) = sum_k c_k Y_k(n)`` (see the module docstring)."""
    d, omega = direction_of(radiance.shape[0])
    proj = np.einsum("hwk,hw,hwc->kc", sh_basis(d), omega, radiance)
    return proj * SH_SCALE[:, None]


@functools.lru_cache(maxsize=1)
def studio_environment():
    """``(specular (LEVELS, n, n, 3), diffuse (9, 3))`` float64, made once per process.

    Shared: do not modify (they stay writable because numba compiles a separate kernel for
    read-only arrays).
    """
    rad = room_radiance()
    geometry = _geometry(rad)
    spec = np.stack([prefilter(rad, r, geometry) for r in np.linspace(0.0, 1.0, LEVELS)])
    diff = irradiance_sh(rad)
    return spec, diff

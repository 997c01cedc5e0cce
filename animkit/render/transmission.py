"""KHR_materials_transmission as three.js r187 renders it: the opaque frame seen through a surface.

three draws the opaque objects a second time into a transmission target (linear, no tone
mapping, mip-mapped) before the transmissive ones, and a transmissive fragment reads that
target where its refracted ray leaves the volume (``transmission_pars_fragment.glsl.js``,
``getIBLVolumeRefraction``).  Without KHR_materials_volume the thickness is 0, so the ray
leaves where it enters: the fragment reads the target at its own pixel.  With a thickness t
(:func:`refracted_exit`) the ray is ``normalize(refract(-v, n, 1 / ior)) t s`` (s the node's
world scale per world axis, three's ``modelScale``), its exit point is projected to the window,
and the colour read there is tinted by Beer's law, ``c^(length / d)`` for the attenuation
colour c and distance d (``volumeAttenuation``).  The read uses three's mipped
bicubic filter (a cubic B-spline, four bilinear taps per level, N8's construction) at
``lod = log2(width) roughness clamp(2 ior - 2, 0, 1)`` (``applyIorToRoughness``).  The diffuse
layer then becomes ``mix(diffuse, (1 - F) c_diff T, transmission)``, ``F`` the split-sum
Fresnel ``F0m A + f90 B`` (``EnvironmentBRDF``); specular, emission, sheen and coat stay.

Here the target is the frame's opaque pass as stored (sRGB bytes decoded back to linear, so
to 8-bit precision where three keeps half floats, and after the studio tone mapping where
three's target has none), bottom row first like a GL texture, with a 2x2 box mip chain
(``glGenerateMipmap``; odd sizes drop their last row or column).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import helper, kernel
from .texture import srgb_to_linear

__all__ = ["behind_image", "behind_sample", "refracted_exit"]

# NumPy integers: a Python-int constant argument is typed as a literal, one compile per value.
_R, _G, _B = (np.int64(c) for c in range(3))
_DECODE = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)


def _half(img):
    """The next mip level: 2x2 box averages (a dimension of 1 stays 1)."""
    h, w = img.shape[:2]
    if h > 1:
        img = 0.5 * (img[0:h - h % 2:2] + img[1:h - h % 2 + 1:2])
    if w > 1:
        img = 0.5 * (img[:, 0:w - w % 2:2] + img[:, 1:w - w % 2 + 1:2])
    return img


def behind_image(out):
    """What a transmissive surface sees: the stored frame as a linear mip chain.

    Parameters
    ----------
    out : ndarray, shape (H, W, 4), uint8
        The frame after its opaque pass (sRGB-encoded, top row first).

    Returns
    -------
    texels : ndarray, shape (N, 3), float32
        Every level's linear RGB, bottom row first, level after level.
    levels : ndarray, shape (L, 3), int64
        Offset (row of ``texels``), width and height of each level, down to 1x1.
    """
    img = _DECODE[out[::-1, :, :3]]
    chain, rows, offset = [], [], 0
    while True:
        h, w = img.shape[:2]
        chain.append(img.reshape(-1, 3))
        rows.append((offset, w, h))
        offset += w * h
        if w == 1 and h == 1:
            break
        img = _half(img)
    return np.ascontiguousarray(np.concatenate(chain), np.float32), np.array(rows, np.int64)


@helper(_nrt=False)
def _bilinear(texels, levels, level, s, t):
    """Linear RGB at texel coordinates (s, t) of a level (texel centres at integers), clamp to
    edge."""
    off, w, h = levels[level, 0], levels[level, 1], levels[level, 2]
    i, j = math.floor(s), math.floor(t)
    a, b = s - i, t - j
    i0, i1 = min(max(i, 0), w - 1), min(max(i + 1, 0), w - 1)
    j0, j1 = min(max(j, 0), h - 1), min(max(j + 1, 0), h - 1)
    r0, r1 = off + j0 * w, off + j1 * w
    return (_lerp2(texels, r0 + i0, r0 + i1, r1 + i0, r1 + i1, _R, a, b),
            _lerp2(texels, r0 + i0, r0 + i1, r1 + i0, r1 + i1, _G, a, b),
            _lerp2(texels, r0 + i0, r0 + i1, r1 + i0, r1 + i1, _B, a, b))


@helper(_nrt=False)
def _lerp2(texels, k00, k10, k01, k11, c, a, b):
    """Bilinear mix of channel c of four texels (rows of ``texels``) with weights a (x), b (y)."""
    top = texels[k00, c] + a * (texels[k10, c] - texels[k00, c])
    bottom = texels[k01, c] + a * (texels[k11, c] - texels[k01, c])
    return top + b * (bottom - top)


@helper
def _spline(a):
    """Amplitudes and offsets of the two bilinear taps that make a cubic B-spline along one
    axis at fraction a: (g0, g1, h0, h1) of three's ``bicubic``."""
    w0 = (a * (a * (-a + 3.0) - 3.0) + 1.0) / 6.0
    w1 = (a * a * (3.0 * a - 6.0) + 4.0) / 6.0
    w2 = (a * (a * (-3.0 * a + 3.0) + 3.0) + 1.0) / 6.0
    w3 = a * a * a / 6.0
    return w0 + w1, w2 + w3, -1.0 + w1 / (w0 + w1), 1.0 + w3 / (w2 + w3)


@helper(_nrt=False)
def _bicubic(texels, levels, level, x, y):
    """three's ``bicubic`` at normalized coordinates (x, y) of one level."""
    ux, uy = x * levels[level, 1] + 0.5, y * levels[level, 2] + 0.5
    ix, iy = math.floor(ux), math.floor(uy)
    g0x, g1x, h0x, h1x = _spline(ux - ix)
    g0y, g1y, h0y, h1y = _spline(uy - iy)
    # the taps at (iuv + h - 0.5) / size, in texel coordinates (centres at integers)
    s0, s1, t0, t1 = ix + h0x - 1.0, ix + h1x - 1.0, iy + h0y - 1.0, iy + h1y - 1.0
    ar, ag, ab = _bilinear(texels, levels, level, s0, t0)
    br, bg, bb = _bilinear(texels, levels, level, s1, t0)
    cr, cg, cb = _bilinear(texels, levels, level, s0, t1)
    dr, dg, db = _bilinear(texels, levels, level, s1, t1)
    return (g0y * (g0x * ar + g1x * br) + g1y * (g0x * cr + g1x * dr),
            g0y * (g0x * ag + g1x * bg) + g1y * (g0x * cg + g1x * dg),
            g0y * (g0x * ab + g1x * bb) + g1y * (g0x * cb + g1x * db))


@kernel(_nrt=False)
def behind_sample(behind, x, y, roughness):
    """Linear RGB behind a transmissive fragment at normalized window coordinates (x, y)
    (``(px + 0.5) / W``, GL rows), blurred for its roughness (already scaled for the ior, three's
    ``applyIorToRoughness``): three's ``getTransmissionSample`` (levels floor(lod) and ceil(lod),
    each clamped to the last, mixed by fract(lod))."""
    texels, levels = behind[0], behind[1]
    top = levels.shape[0] - 1
    lod = math.log2(levels[0, 1]) * roughness
    l0 = math.floor(lod)
    f = lod - l0
    r, g, b = _bicubic(texels, levels, min(l0, top), x, y)
    if f > 0.0 and l0 + 1 <= top:
        r1, g1, b1 = _bicubic(texels, levels, l0 + 1, x, y)
        r, g, b = r + f * (r1 - r), g + f * (g1 - g), b + f * (b1 - b)
    return r, g, b


@kernel(_nrt=False)
def refracted_exit(proj, scale, rot, x, y, z, nx, ny, nz, vx, vy, vz, ior, thickness):
    """Where three's volume ray leaves (``getVolumeTransmissionRay``), seen through ``proj``.

    Parameters
    ----------
    proj : ndarray, shape (4, 4)
        The frame's projection (column vectors).
    scale : ndarray, shape (3,)
        The node's world scale per world axis (the lengths of its world matrix columns).
    rot : ndarray, shape (3, 3)
        View -> world rotation.
    x, y, z, nx, ny, nz, vx, vy, vz : float
        View-space position, unit normal and unit vector towards the eye.
    ior, thickness : float

    Returns
    -------
    (float, float, float)
        Normalized window coordinates of the exit point (GL rows) and the ray's length (world
        units).  Total internal reflection (no refracted ray) gives a ray of length 0.
    """
    eta = 1.0 / ior
    ni = -(nx * vx + ny * vy + nz * vz)  # dot(N, I), I = -v
    k = 1.0 - eta * eta * (1.0 - ni * ni)
    length = 0.0
    if k >= 0.0:
        a = eta * ni + math.sqrt(k)
        rx, ry, rz = -eta * vx - a * nx, -eta * vy - a * ny, -eta * vz - a * nz
        # to world axes, unit length, thickness x world scale per axis, back to view space
        wx = rot[0, 0] * rx + rot[0, 1] * ry + rot[0, 2] * rz
        wy = rot[1, 0] * rx + rot[1, 1] * ry + rot[1, 2] * rz
        wz = rot[2, 0] * rx + rot[2, 1] * ry + rot[2, 2] * rz
        unit = 1.0 / math.sqrt(wx * wx + wy * wy + wz * wz)
        unit *= thickness
        wx, wy, wz = wx * unit * scale[0], wy * unit * scale[1], wz * unit * scale[2]
        length = math.sqrt(wx * wx + wy * wy + wz * wz)
        x += rot[0, 0] * wx + rot[1, 0] * wy + rot[2, 0] * wz
        y += rot[0, 1] * wx + rot[1, 1] * wy + rot[2, 1] * wz
        z += rot[0, 2] * wx + rot[1, 2] * wy + rot[2, 2] * wz
    cx = proj[0, 0] * x + proj[0, 1] * y + proj[0, 2] * z + proj[0, 3]
    cy = proj[1, 0] * x + proj[1, 1] * y + proj[1, 2] * z + proj[1, 3]
    cw = proj[3, 0] * x + proj[3, 1] * y + proj[3, 2] * z + proj[3, 3]
    return (cx / cw + 1.0) * 0.5, (cy / cw + 1.0) * 0.5, length

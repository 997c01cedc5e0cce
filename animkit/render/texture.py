"""Textures: conversion to linear float RGBA, sRGB transfer functions and sampling.

Texture coordinates follow glTF: ``(u, v) = (0, 0)`` is the top-left corner of the image,
``texture[0]`` is its top row, so texel row ``floor(v * h)`` is read directly.  Sampling is
OpenGL's without mipmaps: NEAREST reads texel ``floor(u w)``; LINEAR blends the four texels
around ``(u w - 0.5, v h - 0.5)``.  Wrap modes REPEAT, CLAMP_TO_EDGE and MIRRORED_REPEAT, per
axis, select the same texels as OpenGL's wrapping of texel indices.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

from ..errors import RenderError

__all__ = [
    "FILTERS",
    "WRAPS",
    "prepare_texture",
    "srgb_to_linear",
    "linear_to_srgb",
    "sample",
]

#: Filter names accepted by ``filter=`` and their kernel codes.
FILTERS = {"nearest": 0, "linear": 1, "bilinear": 1}
#: Wrap names (glTF sampler names and short forms) and their kernel codes.
WRAPS = {
    "repeat": 0, "REPEAT": 0, 10497: 0,
    "clamp": 1, "clamp_to_edge": 1, "CLAMP_TO_EDGE": 1, 33071: 1,
    "mirror": 2, "mirrored_repeat": 2, "MIRRORED_REPEAT": 2, 33648: 2,
}


def srgb_to_linear(c):
    """Decode sRGB-encoded values to linear (IEC 61966-2-1).

    Parameters
    ----------
    c : array_like, shape (...,)
        Encoded values in [0, 1].

    Returns
    -------
    numpy.ndarray, shape (...,), float64
    """
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    """Encode linear values with the sRGB transfer function (IEC 61966-2-1).

    Parameters
    ----------
    c : array_like, shape (...,)
        Linear values; clipped to [0, 1] first.

    Returns
    -------
    numpy.ndarray, shape (...,), float64
    """
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1.0 / 2.4) - 0.055)


def prepare_texture(texture, srgb=False):
    """Turn a texture into the RGBA8 array and decode table the kernels sample.

    Texels stay 8-bit (as in an RGBA8 GL texture, and a quarter of the memory traffic of
    floats); a 256-entry table per channel kind maps them to linear values when sampled.

    Parameters
    ----------
    texture : numpy.ndarray or PIL.Image.Image
        ``(h, w)``, ``(h, w, 1|2|3|4)`` uint8 (float in [0, 1] is rounded to 8 bits); a PIL
        image in any mode.  Row 0 is the top of the image.  Grey gives ``(g, g, g)``,
        grey+alpha ``(g, g, g, a)``, missing alpha is 1.
    srgb : bool
        Decode the colour channels from sRGB to linear (alpha stays linear), for glTF
        base-colour textures.

    Returns
    -------
    texels : numpy.ndarray, shape (h, w), uint32
        One RGBA8 texel per word, R in the low byte (one load per texel when sampling).
    lut : numpy.ndarray, shape (2, 256), float32
        Row 0 decodes colour channels, row 1 alpha.
    """
    if hasattr(texture, "convert") and hasattr(texture, "mode"):
        texture = np.asarray(texture.convert("RGBA"))
    t = np.asarray(texture)
    if t.ndim == 2:
        t = t[:, :, None]
    if t.ndim != 3 or t.shape[2] not in (1, 2, 3, 4) or t.shape[0] == 0 or t.shape[1] == 0:
        raise RenderError(f"texture must have shape (h, w, 1|2|3|4), got {t.shape}")
    if np.issubdtype(t.dtype, np.floating):
        t = np.rint(np.clip(t, 0.0, 1.0) * 255.0).astype(np.uint8)
    elif t.dtype != np.uint8:
        raise RenderError(f"texture must be uint8 or float, got {t.dtype}")
    ch = t.shape[2]
    if ch != 4:
        opaque = np.full(t.shape[:2] + (1,), 255, np.uint8)
        if ch in (1, 2):
            t = np.concatenate([t[:, :, :1]] * 3 + [t[:, :, 1:2] if ch == 2 else opaque], axis=2)
        else:
            t = np.concatenate([t, opaque], axis=2)
    levels = np.arange(256) / 255.0
    lut = np.stack([srgb_to_linear(levels) if srgb else levels, levels]).astype(np.float32)
    t = np.ascontiguousarray(t)
    if sys.byteorder == "little":
        packed = t.view(np.uint32)[:, :, 0]
    else:
        t = t.astype(np.uint32)
        packed = t[:, :, 0] | (t[:, :, 1] << 8) | (t[:, :, 2] << 16) | (t[:, :, 3] << 24)
    return np.ascontiguousarray(packed), lut


@njit(cache=True, inline="always")
def _fold(u, mode):
    # Wrap the coordinate itself into [0, 1] (float ops only: an integer modulo in the texel
    # path costs more than the whole nearest lookup).  Folding first and fixing the two
    # neighbour indices afterwards selects the same texels and weights as OpenGL's wrap of
    # integer texel indices.
    if mode == 0:
        return u - math.floor(u)
    if mode == 1:
        return min(max(u, 0.0), 1.0)
    t = u - 2.0 * math.floor(0.5 * u)
    return 2.0 - t if t > 1.0 else t


@njit(cache=True, inline="always")
def _fix(i, n, mode):
    # i is in [-1, n] after folding: one step past either edge.
    if i < 0:
        return n - 1 if mode == 0 else 0
    if i >= n:
        return 0 if mode == 0 else n - 1
    return i


@njit(cache=True, inline="always")
def _ch(p, c):
    return (p >> np.uint32(8 * c)) & np.uint32(255)


@njit(cache=True, inline="always")
def sample(tex, lut, u, v, filt, wrap_s, wrap_t):
    """Sample a prepared texture at one glTF texture coordinate.

    Parameters
    ----------
    tex : numpy.ndarray, shape (h, w), uint32
    lut : numpy.ndarray, shape (2, 256), float32
        Both from :func:`prepare_texture`.
    u, v : float
        Texture coordinates, (0, 0) = top-left corner of the image.
    filt : int
        0 nearest, 1 bilinear.
    wrap_s, wrap_t : int
        0 repeat, 1 clamp to edge, 2 mirrored repeat; for u and v.

    Returns
    -------
    tuple of 4 float
        Filtered RGBA.
    """
    h, w = tex.shape[0], tex.shape[1]
    fu = _fold(u, wrap_s)
    fv = _fold(v, wrap_t)
    if filt == 0:
        i = _fix(int(fu * w), w, wrap_s)
        j = _fix(int(fv * h), h, wrap_t)
        p = tex[j, i]
        return lut[0, _ch(p, 0)], lut[0, _ch(p, 1)], lut[0, _ch(p, 2)], lut[1, _ch(p, 3)]
    # After folding s, t >= -0.5, so truncating s + 1 is the floor (cheaper than floor()).
    s = fu * w + 0.5
    t = fv * h + 0.5
    fs, ft = int(s), int(t)
    a, b = s - fs, t - ft
    i0 = _fix(fs - 1, w, wrap_s)
    i1 = _fix(fs, w, wrap_s)
    j0 = _fix(ft - 1, h, wrap_t)
    j1 = _fix(ft, h, wrap_t)
    p00, p10, p01, p11 = tex[j0, i0], tex[j0, i1], tex[j1, i0], tex[j1, i1]
    w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
    out0 = w00 * lut[0, _ch(p00, 0)] + w10 * lut[0, _ch(p10, 0)] + w01 * lut[0, _ch(p01, 0)] + w11 * lut[0, _ch(p11, 0)]
    out1 = w00 * lut[0, _ch(p00, 1)] + w10 * lut[0, _ch(p10, 1)] + w01 * lut[0, _ch(p01, 1)] + w11 * lut[0, _ch(p11, 1)]
    out2 = w00 * lut[0, _ch(p00, 2)] + w10 * lut[0, _ch(p10, 2)] + w01 * lut[0, _ch(p01, 2)] + w11 * lut[0, _ch(p11, 2)]
    out3 = w00 * lut[1, _ch(p00, 3)] + w10 * lut[1, _ch(p10, 3)] + w01 * lut[1, _ch(p01, 3)] + w11 * lut[1, _ch(p11, 3)]
    return out0, out1, out2, out3

"""Textures: conversion to linear float RGBA, sRGB transfer functions and sampling.

Texture coordinates follow glTF: ``(u, v) = (0, 0)`` is the top-left corner of the image,
``texture[0]`` is its top row, so texel row ``floor(v * h)`` is read directly.  Sampling is
OpenGL's without mipmaps: NEAREST reads texel ``floor(u w)``; LINEAR blends the four texels
around ``(u w - 0.5, v h - 0.5)``.  Wrap modes REPEAT, CLAMP_TO_EDGE and MIRRORED_REPEAT are
applied to texel indices, per axis.
"""

from __future__ import annotations

import math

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
    """Turn a texture into the float32 RGBA array the kernels sample.

    Parameters
    ----------
    texture : numpy.ndarray or PIL.Image.Image
        ``(h, w)``, ``(h, w, 1|2|3|4)`` uint8 (or float in [0, 1]); a PIL image in any mode.
        Row 0 is the top of the image.  Grey gives ``(g, g, g)``, grey+alpha ``(g, g, g, a)``,
        missing alpha is 1.
    srgb : bool
        Decode the colour channels from sRGB to linear (alpha stays linear), for glTF
        base-colour textures.

    Returns
    -------
    numpy.ndarray, shape (h, w, 4), float32, C-contiguous
    """
    if hasattr(texture, "convert") and hasattr(texture, "mode"):
        texture = np.asarray(texture.convert("RGBA"))
    t = np.asarray(texture)
    if t.ndim == 2:
        t = t[:, :, None]
    if t.ndim != 3 or t.shape[2] not in (1, 2, 3, 4) or t.shape[0] == 0 or t.shape[1] == 0:
        raise RenderError(f"texture must have shape (h, w, 1|2|3|4), got {t.shape}")
    if t.dtype == np.uint8:
        f = t.astype(np.float32) / np.float32(255.0)
    elif np.issubdtype(t.dtype, np.floating):
        f = np.clip(t.astype(np.float32), 0.0, 1.0)
    else:
        raise RenderError(f"texture must be uint8 or float, got {t.dtype}")
    ch = f.shape[2]
    if ch in (1, 2):
        rgb = np.repeat(f[:, :, :1], 3, axis=2)
        alpha = f[:, :, 1:2] if ch == 2 else np.ones_like(f[:, :, :1])
    else:
        rgb = f[:, :, :3]
        alpha = f[:, :, 3:4] if ch == 4 else np.ones_like(f[:, :, :1])
    if srgb:
        rgb = srgb_to_linear(rgb).astype(np.float32)
    return np.ascontiguousarray(np.concatenate([rgb, alpha], axis=2), dtype=np.float32)


@njit(cache=True, inline="always")
def _wrap(i, n, mode):
    if mode == 0:
        return i % n
    if mode == 1:
        return min(max(i, 0), n - 1)
    m = i % (2 * n)
    return m if m < n else 2 * n - 1 - m


@njit(cache=True)
def sample(tex, u, v, filt, wrap_s, wrap_t):
    """Sample a prepared texture at one glTF texture coordinate.

    Parameters
    ----------
    tex : numpy.ndarray, shape (h, w, 4), float32
        From :func:`prepare_texture`.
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
    if filt == 0:
        i = _wrap(int(math.floor(u * w)), w, wrap_s)
        j = _wrap(int(math.floor(v * h)), h, wrap_t)
        return tex[j, i, 0], tex[j, i, 1], tex[j, i, 2], tex[j, i, 3]
    s = u * w - 0.5
    t = v * h - 0.5
    fs, ft = math.floor(s), math.floor(t)
    a, b = s - fs, t - ft
    i0 = _wrap(int(fs), w, wrap_s)
    i1 = _wrap(int(fs) + 1, w, wrap_s)
    j0 = _wrap(int(ft), h, wrap_t)
    j1 = _wrap(int(ft) + 1, h, wrap_t)
    w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
    r = w00 * tex[j0, i0, 0] + w10 * tex[j0, i1, 0] + w01 * tex[j1, i0, 0] + w11 * tex[j1, i1, 0]
    g = w00 * tex[j0, i0, 1] + w10 * tex[j0, i1, 1] + w01 * tex[j1, i0, 1] + w11 * tex[j1, i1, 1]
    bl = w00 * tex[j0, i0, 2] + w10 * tex[j0, i1, 2] + w01 * tex[j1, i0, 2] + w11 * tex[j1, i1, 2]
    al = w00 * tex[j0, i0, 3] + w10 * tex[j0, i1, 3] + w01 * tex[j1, i0, 3] + w11 * tex[j1, i1, 3]
    return r, g, bl, al

"""Textures: conversion to linear float RGBA, sRGB transfer functions and sampling.

Texture coordinates follow glTF: ``(u, v) = (0, 0)`` is the top-left corner of the image,
``texture[0]`` is its top row, so texel row ``floor(v * h)`` is read directly.  Sampling is
OpenGL's: NEAREST reads texel ``floor(u w)``; LINEAR blends the four texels around
``(u w - 0.5, v h - 0.5)``; trilinear (LINEAR_MIPMAP_LINEAR) blends LINEAR samples of the two
mip levels around ``lod = log2(rho)``, ``rho`` the larger screen-space derivative length of
``(u w, v h)`` (OpenGL 4.6, 8.14).  Wrap modes REPEAT, CLAMP_TO_EDGE and MIRRORED_REPEAT, per
axis, select the same texels as OpenGL's wrapping of texel indices.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from .._jit import helper, kernel
from ..errors import RenderError

__all__ = [
    "FILTERS",
    "WRAPS",
    "prepare_texture",
    "srgb_to_linear",
    "linear_decode_table",
    "linear_to_srgb",
    "sample",
    "footprint_gl",
    "fetch_gl",
    "MIN_MODES",
]

#: Filter names accepted by ``filter=`` and their kernel codes.
FILTERS = {"nearest": 0, "linear": 1, "bilinear": 1, "trilinear": 2, "linear_mipmap_linear": 2}
#: Wrap names (glTF sampler names and short forms) and their kernel codes.
WRAPS = {
    "repeat": 0, "REPEAT": 0, 10497: 0,
    "clamp": 1, "clamp_to_edge": 1, "CLAMP_TO_EDGE": 1, 33071: 1,
    "mirror": 2, "mirrored_repeat": 2, "MIRRORED_REPEAT": 2, 33648: 2,
}


def linear_decode_table():
    """The decode table of an 8-bit channel without sRGB: ``c * (1 / 255)`` for c = 0 .. 255.

    A multiply, not ``c / 255``: the span kernel (:mod:`.raster`) decodes linear texels by
    this arithmetic instead of a table lookup, and both give the same doubles.

    Returns
    -------
    numpy.ndarray, shape (256,), float64
    """
    return np.arange(256) * (1.0 / 255.0)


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


def _pack(t):
    # (h, w, 4) uint8 -> (h * w,) uint32 with R in the low byte.
    t = np.ascontiguousarray(t)
    if sys.byteorder == "little":
        return t.view(np.uint32)[:, :, 0].reshape(-1)
    t = t.astype(np.uint32)
    return (t[:, :, 0] | (t[:, :, 1] << 8) | (t[:, :, 2] << 16) | (t[:, :, 3] << 24)).reshape(-1)


def _blit_axis(a, n, axis):
    """``a`` resampled to ``n`` texels along ``axis`` by bilinear samples at the new texel
    centres: a linear-filtered blit, how Chromium's WebGL (the three.js oracle) generates
    mipmaps.  For an even size it is exactly the 2x2 box average; an odd one is stretched
    over the whole level instead of losing its last row or column."""
    m = a.shape[axis]
    x = np.clip((np.arange(n) + 0.5) * (m / n) - 0.5, 0.0, m - 1)
    i0 = np.floor(x).astype(np.intp)
    i1 = np.minimum(i0 + 1, m - 1)
    f = (x - i0).reshape((-1,) + (1,) * (a.ndim - 1 - axis))
    return np.take(a, i0, axis=axis) * (1.0 - f) + np.take(a, i1, axis=axis) * f


def _mip_chain(t, srgb):
    # Each level half the last (floor, at least 1) by a linear blit (_blit_axis), filtered in
    # linear light for sRGB colour channels, rounded back to 8 bits.
    out = [t]
    lin = t.astype(np.float64) / 255.0
    if srgb:
        lin[..., :3] = srgb_to_linear(lin[..., :3])
    while lin.shape[0] > 1 or lin.shape[1] > 1:
        h, w = lin.shape[:2]
        lin = _blit_axis(_blit_axis(lin, max(h // 2, 1), 0), max(w // 2, 1), 1)
        enc = lin.copy()
        if srgb:
            enc[..., :3] = linear_to_srgb(enc[..., :3])
        out.append(np.rint(enc * 255.0).astype(np.uint8))
    return out


def prepare_texture(texture, srgb=False, mipmaps=False):
    """Turn a texture into the packed RGBA8 levels and decode table the kernels sample.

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
    mipmaps : bool
        Also build the mipmap chain (2x2 box filter down to 1x1).

    Returns
    -------
    texels : numpy.ndarray, shape (n,), uint32
        Every level row-major, one RGBA8 texel per word, R in the low byte.
    levels : numpy.ndarray, shape (L, 3), int64
        ``(offset into texels, width, height)`` of each level, level 0 first.
    lut : numpy.ndarray, shape (2, 256), float64
        Row 0 decodes colour channels, row 1 alpha.  A linear row is ``c * (1 / 255)``, the
        arithmetic the span kernel decodes linear texels with (:func:`linear_decode_table`).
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
    steps = linear_decode_table()
    lut = np.stack([srgb_to_linear(steps) if srgb else steps, steps])
    chain = _mip_chain(t, srgb) if mipmaps else [t]
    sizes = np.array([[lv.shape[1], lv.shape[0]] for lv in chain], np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes[:, 0] * sizes[:, 1])[:-1]])
    texels = _pack(chain[0]) if len(chain) == 1 else np.concatenate([_pack(lv) for lv in chain])
    return np.ascontiguousarray(texels), np.ascontiguousarray(np.c_[offsets, sizes]), lut


@helper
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


@helper
def _fix(i, n, mode):
    # i is in [-1, n] after folding: one step past either edge.
    if i < 0:
        return n - 1 if mode == 0 else 0
    if i >= n:
        return 0 if mode == 0 else n - 1
    return i


# Bit offsets of the channels in a packed texel (NumPy integers: a Python-int constant
# argument would compile _ch once per channel).
_RED, _GREEN, _BLUE, _ALPHA = (np.uint32(8 * c) for c in range(4))


@helper
def _ch(p, shift):
    return (p >> shift) & np.uint32(255)


@helper
def _nearest_setup(fu, fv, w, h, wrap_s, wrap_t):
    # fu, fv: folded coordinates in [0, 1] -> texel column and row.
    return _fix(int(fu * w), w, wrap_s), _fix(int(fv * h), h, wrap_t)


@helper(inline="always")
def _nearest_fetch(tex, off, w, lut, i, j, alpha=True):
    p = tex[off + j * w + i]
    return lut[0, _ch(p, _RED)], lut[0, _ch(p, _GREEN)], lut[0, _ch(p, _BLUE)], lut[1, _ch(p, _ALPHA)] if alpha else 1.0


@helper
def _bilinear_setup(fu, fv, w, h, wrap_s, wrap_t):
    # fu, fv: folded coordinates in [0, 1] -> the two columns and rows and the weights.
    # After folding s, t >= -0.5, so truncating s + 1 is the floor (cheaper than floor()).
    s = fu * w + 0.5
    t = fv * h + 0.5
    fs, ft = int(s), int(t)
    return (_fix(fs - 1, w, wrap_s), _fix(fs, w, wrap_s), _fix(ft - 1, h, wrap_t), _fix(ft, h, wrap_t),
            s - fs, t - ft)


@helper(inline="always")
def _bilinear_fetch(tex, off, w, lut, i0, i1, j0, j1, a, b, alpha=True):
    r0 = off + j0 * w
    r1 = off + j1 * w
    p00, p10, p01, p11 = tex[r0 + i0], tex[r0 + i1], tex[r1 + i0], tex[r1 + i1]
    w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
    out0 = (w00 * lut[0, _ch(p00, _RED)] + w10 * lut[0, _ch(p10, _RED)]
            + w01 * lut[0, _ch(p01, _RED)] + w11 * lut[0, _ch(p11, _RED)])
    out1 = (w00 * lut[0, _ch(p00, _GREEN)] + w10 * lut[0, _ch(p10, _GREEN)]
            + w01 * lut[0, _ch(p01, _GREEN)] + w11 * lut[0, _ch(p11, _GREEN)])
    out2 = (w00 * lut[0, _ch(p00, _BLUE)] + w10 * lut[0, _ch(p10, _BLUE)]
            + w01 * lut[0, _ch(p01, _BLUE)] + w11 * lut[0, _ch(p11, _BLUE)])
    if not alpha:
        return out0, out1, out2, 1.0
    out3 = (w00 * lut[1, _ch(p00, _ALPHA)] + w10 * lut[1, _ch(p10, _ALPHA)]
            + w01 * lut[1, _ch(p01, _ALPHA)] + w11 * lut[1, _ch(p11, _ALPHA)])
    return out0, out1, out2, out3


@helper(inline="always")
def _sample_level(tex, off, w, h, lut, fu, fv, bilinear, wrap_s, wrap_t, alpha=True):
    # fu, fv: folded coordinates in [0, 1].  Setup and fetch are separate so that the tile
    # kernel can run them as separate passes over a span.  alpha=False: alpha is 1 (not read).
    if not bilinear:
        i, j = _nearest_setup(fu, fv, w, h, wrap_s, wrap_t)
        return _nearest_fetch(tex, off, w, lut, i, j, alpha)
    i0, i1, j0, j1, a, b = _bilinear_setup(fu, fv, w, h, wrap_s, wrap_t)
    return _bilinear_fetch(tex, off, w, lut, i0, i1, j0, j1, a, b, alpha)


@kernel(inline="always")
def sample(tex, levels, lut, u, v, lod, filt, wrap_s, wrap_t):
    """Sample a prepared texture at one glTF texture coordinate.

    Parameters
    ----------
    tex : numpy.ndarray, shape (n,), uint32
    levels : numpy.ndarray, shape (L, 3), int64
    lut : numpy.ndarray, shape (2, 256), float64
        All from :func:`prepare_texture`.
    u, v : float
        Texture coordinates, (0, 0) = top-left corner of the image.
    lod : float
        Level of detail ``log2(rho)`` (texels per pixel), used by trilinear filtering only.
    filt : int
        0 nearest, 1 bilinear, 2 trilinear (bilinear within and linear between mip levels;
        bilinear on level 0 when magnifying, ``lod <= 0``).
    wrap_s, wrap_t : int
        0 repeat, 1 clamp to edge, 2 mirrored repeat; for u and v.

    Returns
    -------
    tuple of 4 float
        Filtered RGBA.
    """
    fu = _fold(u, wrap_s)
    fv = _fold(v, wrap_t)
    # One level (nearest, bilinear, trilinear when magnifying or without mipmaps) or two
    # (trilinear between levels l0 and l0 + 1 with weight f).  The level sampler is inlined
    # (an out-of-line call costs an atomic incref and decref of each array argument and a
    # spill of the pixel loop's registers, per pixel), and a loop keeps it to one copy.
    n_levels = levels.shape[0]
    l0, n, f = 0, 1, 0.0
    if filt == 2 and lod > 0.0 and n_levels > 1:
        d = min(lod, n_levels - 1.0)
        l0 = int(d)
        f = d - l0
        if f != 0.0:
            n = 2
    r = g = b = a = 0.0
    for l in range(l0, l0 + n):
        r1, g1, b1, a1 = _sample_level(tex, levels[l, 0], levels[l, 1], levels[l, 2], lut, fu, fv,
                                       filt != 0, wrap_s, wrap_t)
        if l == l0:
            r, g, b, a = r1, g1, b1, a1
        else:
            r, g, b, a = r + f * (r1 - r), g + f * (g1 - g), b + f * (b1 - b), a + f * (a1 - a)
    return r, g, b, a


#: Minification modes of :func:`footprint_gl` (``min_mode``): glTF/GL minFilter -> (texel filter
#: linear?, mip mode 0 none / 1 nearest level / 2 linear between levels).
MIN_MODES = {9728: (False, 0), 9729: (True, 0), 9984: (False, 1), 9985: (True, 1), 9986: (False, 2),
             9987: (True, 2), None: (True, 2)}


@helper
def _mip_choice(lod, n_levels, mag_linear, min_linear, mip_mode):
    """OpenGL's level selection (OpenGL 4.6, 8.14-8.15): the first level (after level 0), how
    many (1 or 2), the weight of the second and whether texels are filtered (bilinear).

    ``lod <= 0`` magnifies: ``mag_linear`` on level 0.  Otherwise ``min_linear`` selects
    nearest or bilinear texels and ``mip_mode`` the levels: 0 level 0 only, 1 the nearest level
    (``ceil(lod + 0.5) - 1``), 2 both levels around ``lod``, blended.
    """
    l0, n, f, linear = 0, 1, 0.0, mag_linear
    if lod > 0.0:
        linear = min_linear
        top = n_levels - 1.0
        if mip_mode == 1:
            l0 = int(min(math.ceil(lod + 0.5) - 1.0, top))
        elif mip_mode == 2:
            d = min(lod, top)
            l0 = int(d)
            f = d - l0
            if f != 0.0:
                n = 2
    return l0, n, f, linear


@helper(inline="always")
def _level_taps(levels, lv0, l, fu, fv, linear, wrap_s, wrap_t):
    """Where level row ``l`` is read at folded (fu, fv): where its two rows start (texels after
    the first of level row ``lv0``), its two columns and the bilinear weights (nearest: one
    texel, twice)."""
    off, w, h = levels[l, 0] - levels[lv0, 0], levels[l, 1], levels[l, 2]
    if linear:
        i0, i1, j0, j1, a, b = _bilinear_setup(fu, fv, w, h, wrap_s, wrap_t)
    else:
        i0, j0 = _nearest_setup(fu, fv, w, h, wrap_s, wrap_t)
        i1, j1, a, b = i0, j0, 0.0, 0.0
    return off + j0 * w, off + j1 * w, i0, i1, a, b


@helper(inline="always")
def _fetch_level(tex, first, lut, r0, r1, i0, i1, a, b, linear, alpha):
    """RGBA of the texels :func:`_level_taps` chose, in the texture whose level row ``lv0``
    starts at texel ``first`` (the rows are texel indices after it: width 1)."""
    if linear:
        return _bilinear_fetch(tex, first, 1, lut, i0, i1, r0, r1, a, b, alpha)
    return _nearest_fetch(tex, first, 1, lut, i0, r0, alpha)


@kernel
def _mix(r, g, b, a, r1, g1, b1, a1, f):
    return r + f * (r1 - r), g + f * (g1 - g), b + f * (b1 - b), a + f * (a1 - a)


@kernel(_nrt=False)
def footprint_gl(levels, lv0, n_levels, u, v, lod, mag_linear, min_linear, mip_mode, wrap_s, wrap_t, taps, weights):
    """Where a sample with OpenGL's full filter rules (OpenGL 4.6, 8.14-8.15; the levels as
    :func:`_mip_choice` picks them) reads, without reading (:func:`fetch_gl` does).  Textures
    with the same level sizes and sampler, at the same coordinates, read at the same places:
    the shading pass finds them once for all of a material's slots that share them.

    Parameters
    ----------
    levels : numpy.ndarray, shape (L, 3), int64
        As for :func:`sample`; the texture's levels are rows ``lv0 .. lv0 + n_levels - 1``.
    u, v : float
        glTF texture coordinates.
    lod : float
        ``log2`` of the larger screen-space derivative length in texels (level 0).
    mag_linear, min_linear, mip_mode, wrap_s, wrap_t
        The sampler (:data:`MIN_MODES`, :data:`WRAPS`).
    taps : numpy.ndarray, shape (10,), int64
        Out: level count (1 or 2), whether the texels are filtered, then per level
        :func:`_level_taps`' rows and columns.
    weights : numpy.ndarray, shape (5,), float64
        Out: the weight of the second level, then per level the bilinear weights.
    """
    fu = _fold(u, wrap_s)
    fv = _fold(v, wrap_t)
    l0, n, f, linear = _mip_choice(lod, n_levels, mag_linear, min_linear, mip_mode)
    taps[0], taps[1], weights[0] = n, linear, f
    for k in range(n):
        r0, r1, i0, i1, a, b = _level_taps(levels, lv0, lv0 + l0 + k, fu, fv, linear, wrap_s, wrap_t)
        taps[2 + 4 * k], taps[3 + 4 * k], taps[4 + 4 * k], taps[5 + 4 * k] = r0, r1, i0, i1
        weights[1 + 2 * k], weights[2 + 2 * k] = a, b


@kernel(_nrt=False)
def fetch_gl(tex, first, lut, taps, weights, alpha):
    """Filtered RGBA (decoded by ``lut``) of the texels :func:`footprint_gl` chose, in the
    texture whose sampled level row starts at texel ``first`` of ``tex``; ``alpha=False``:
    alpha is not read and comes back 1."""
    linear = taps[1] != 0
    cr = cg = cb = ca = 0.0
    for k in range(taps[0]):
        r1_, g1, b1, a1 = _fetch_level(tex, first, lut, taps[2 + 4 * k], taps[3 + 4 * k], taps[4 + 4 * k],
                                       taps[5 + 4 * k], weights[1 + 2 * k], weights[2 + 2 * k], linear, alpha)
        if k == 0:
            cr, cg, cb, ca = r1_, g1, b1, a1
        else:
            cr, cg, cb, ca = _mix(cr, cg, cb, ca, r1_, g1, b1, a1, weights[0])
    return cr, cg, cb, ca

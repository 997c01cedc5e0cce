"""The tile kernel: coverage, depth test, attribute interpolation, shading, framebuffer writes.

``raster_tiles`` deals screen tiles to threads (plain threads over ``nogil`` kernels,
:mod:`.runs`); ``_draw_tile`` draws one tile.  Every tile is owned by exactly one thread and draws its bin's triangles in submission
order, so the image does not depend on the number of threads.  Per triangle and tile row, the
covered span is solved exactly from the integer edge functions (no per-pixel edge tests), then
each covered pixel goes through the rest of the pipeline.  Everything happens in OpenGL window space (GL row 0 = bottom); the buffers are
stored top row first, so the one flip happens at the store (buffer row ``H - 1 - py``).

Options arrive as two small arrays (``iopt`` ints, ``fopt`` floats) so that one compiled
specialization serves every combination.  The common cases (perspective, z-buffer, unlit or
per-pixel Lambert, no blending or discard, untextured or a nearest/bilinear texture, no debug
buffers; see ``_hoisted``) have their own tile function, ``_draw_tile_hoisted``: the mode
branches are hoisted out of the pixels and each row span runs in stages (coverage and depth,
perspective division, base colour, texel addresses, texel fetches and filtering, light, store),
each a loop the compiler can vectorize where it has no divisions or gathers (it vectorizes no
gathers on x86, so loads get loops of their own).  Spans of a few pixels take one fused loop of
the same helpers.  Its arithmetic is ``_draw_tile``'s operation for operation (a linear texture
is decoded by the arithmetic its decode table holds, :func:`.texture.linear_decode_table`), so the
two produce the same images; the triangle setup and span solver are shared helpers.  Helpers
with array arguments (the span stages, sampling) are inlined by numba (``inline="always"``): an
out-of-line njit call with array arguments costs an atomic incref/decref of each array per
pixel.  Helpers of scalars only are plain compiled functions, which LLVM inlines: numba's IR
inlining copied them at every call site, which cost compile time and gave slower code (the
lit textured quad 1280x720 went from 27.6-30.3 to 23.1-25.5 ms when texture.py's scalar
helpers stopped being IR-inlined).

numba's on-disk cache (``cache=True``) is keyed on this file only: after editing the inlined
helpers in :mod:`animkit.render.texture` alone, delete ``animkit/render/__pycache__/*.nb?``.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import types
from numba.extending import overload

from .._jit import helper, kernel
from .runs import over_chunks, run_count
from .texture import _bilinear_fetch, _bilinear_setup, _fold, _nearest_fetch, _nearest_setup, linear_decode_table, sample

__all__ = ["I", "F", "SHADING", "INTERP", "DEPTH", "ALPHA", "raster_tiles"]

SHADING = {"unlit": 0, "flat": 1, "gouraud": 2, "lambert": 3, "phong": 4}
INTERP = {"perspective": 0, "affine": 1, "span16": 2}
DEPTH = {"z": 0, "w": 1, "reversed": 2}
ALPHA = {None: 0, "OPAQUE": 1, "MASK": 2, "BLEND": 3}


# Slots of the integer option array.
I_SHADING, I_INTERP, I_DEPTH, I_ALPHA, I_FILTER, I_WRAP_S, I_WRAP_T = 0, 1, 2, 3, 4, 5, 6
I_OFF_COLOR, I_OFF_UV, I_OFF_NORMAL, I_OFF_LIGHT = 7, 8, 9, 10
I_HAS_TEX, I_WANT_UV, I_WANT_IDS, I_WANT_COUNT, I_TILES_X, I_TILE, I_SRGB_OUT = 11, 12, 13, 14, 15, 16, 17
I_SIZE = 18
# Slots of the float option array.
F_BASE, F_LIGHT, F_AMBIENT, F_DIFFUSE, F_SPECULAR, F_SHININESS, F_HALF, F_CUTOFF = 0, 4, 7, 8, 9, 10, 11, 14
F_SIZE = 15


class I:
    """Slots of the integer option array (names of the ``I_*`` constants)."""

    SHADING, INTERP, DEPTH, ALPHA, FILTER, WRAP_S, WRAP_T = I_SHADING, I_INTERP, I_DEPTH, I_ALPHA, I_FILTER, I_WRAP_S, I_WRAP_T
    OFF_COLOR, OFF_UV, OFF_NORMAL, OFF_LIGHT = I_OFF_COLOR, I_OFF_UV, I_OFF_NORMAL, I_OFF_LIGHT
    HAS_TEX, WANT_UV, WANT_IDS, WANT_COUNT = I_HAS_TEX, I_WANT_UV, I_WANT_IDS, I_WANT_COUNT
    TILES_X, TILE, SRGB_OUT, SIZE = I_TILES_X, I_TILE, I_SRGB_OUT, I_SIZE


class F:
    """Slots of the float option array (names of the ``F_*`` constants)."""

    BASE, LIGHT, AMBIENT, DIFFUSE, SPECULAR = F_BASE, F_LIGHT, F_AMBIENT, F_DIFFUSE, F_SPECULAR
    SHININESS, HALF, CUTOFF, SIZE = F_SHININESS, F_HALF, F_CUTOFF, F_SIZE


_HALF = 128
_ONE = 256
#: Spans with at most this many visible pixels are shaded in one fused loop.
_SHORT_SPAN = 8

#: The decode table of a texture without sRGB (texture.prepare_texture), which the span path
#: computes by arithmetic instead (:func:`_unorm_decode`).
_LINEAR_LUT = linear_decode_table()


@helper
def _edge_row(xa, ya, xb, yb, py, ox, oy):
    """Row constant and per-pixel step of the edge a->b for the sample points
    (256 px + ox, 256 py + oy) of pixel row py, in 1/256 pixel (fill rule biased)."""
    dx = xb - xa
    dy = yb - ya
    # Top-left rule in GL window space for a CCW triangle: left edges (dy < 0) and
    # horizontal edges with the interior above them (dy == 0, dx > 0) own their samples.
    bias = 0 if (dy < 0 or (dy == 0 and dx > 0)) else 1
    c = dx * (_ONE * py + oy - ya) + dy * (xa - ox) - bias
    return c, -_ONE * dy


@helper
def _span(c, a, inv_a, lo, hi):
    """Narrow [lo, hi] to the pixels with c + a * px >= 0 (exact); inv_a = 1 / a."""
    if a > 0:
        # A float quotient is within one of the bound (|c| < 2**53); integers settle it, with
        # one branch-free step each way (a data-dependent loop mispredicts on every row).
        x = int(math.ceil(-c * inv_a))
        x -= c + a * (x - 1) >= 0
        x += c + a * x < 0
        lo = max(lo, x)
    elif a < 0:
        x = int(math.floor(-c * inv_a))
        x += c + a * (x + 1) >= 0
        x -= c + a * x < 0
        hi = min(hi, x)
    elif c < 0:
        hi = lo - 1
    return lo, hi


@helper
def _unorm8(c, srgb):
    """Quantize like a GL unorm8 store: clamp, optional sRGB encode, round to nearest (an int)."""
    c = min(max(c, 0.0), 1.0)
    if srgb:
        c = c * 12.92 if c <= 0.0031308 else 1.055 * math.pow(c, 1.0 / 2.4) - 0.055
    # c >= 0 here, so truncation is the floor.
    return np.uint32(c * 255.0 + 0.5)


@helper
def _store(c, srgb):
    return np.uint8(_unorm8(c, srgb))


@helper
def _persp(b1, b2, iw0, iw1, iw2):
    """Perspective-correct barycentrics of v1, v2 from screen-space ones (1 / w interpolated);
    with the same w at all three vertices (orthographic views) they are the screen-space ones."""
    if iw0 == iw1 and iw1 == iw2:
        return b1, b2
    r = 1.0 / (iw0 + b1 * (iw1 - iw0) + b2 * (iw2 - iw0))
    return b1 * iw1 * r, b2 * iw2 * r


@helper(inline="always")
def _tri_planes(t, tris, swap, fx, fy, wx, wy):
    """Vertices (counter-clockwise), snapped corners, v0's window position and the screen-space
    barycentric planes of v1 and v2 in (x - x0, y - y0)."""
    v0 = tris[t, 0]
    v1 = tris[t, 1]
    v2 = tris[t, 2]
    if swap[t]:
        v1, v2 = v2, v1
    X0, Y0, X1, Y1, X2, Y2 = fx[v0], fy[v0], fx[v1], fy[v1], fx[v2], fy[v2]
    x0, y0 = wx[v0], wy[v0]
    ex1, ey1 = wx[v1] - x0, wy[v1] - y0
    ex2, ey2 = wx[v2] - x0, wy[v2] - y0
    det = ex1 * ey2 - ex2 * ey1
    if det == 0.0:
        # Float positions collapsed although the snapped ones did not: use those.
        x0, y0 = X0 / _ONE, Y0 / _ONE
        ex1, ey1 = (X1 - X0) / _ONE, (Y1 - Y0) / _ONE
        ex2, ey2 = (X2 - X0) / _ONE, (Y2 - Y0) / _ONE
        det = ex1 * ey2 - ex2 * ey1
    # Screen-space barycentrics of v1 and v2 as planes in (x - x0, y - y0).
    inv_det = 1.0 / det
    b1x, b1y = ey2 * inv_det, -ex2 * inv_det
    b2x, b2y = -ey1 * inv_det, ex1 * inv_det
    return v0, v1, v2, X0, Y0, X1, Y1, X2, Y2, x0, y0, b1x, b1y, b2x, b2y


@helper
def _tile_box(k, tiles_x, tile, width, height):
    """Pixel bounds (x0, y0, x1, y1), inclusive, of tile k (row-major from the lower left)."""
    tx0 = (k % tiles_x) * tile
    ty0 = (k // tiles_x) * tile
    return tx0, ty0, min(tx0 + tile, width) - 1, min(ty0 + tile, height) - 1


@helper(inline="always")
def _plane(val, v0, v1, v2):
    """A per-vertex value at v0 and its differences at v1 and v2 (a screen-space plane)."""
    a = val[v0]
    return a, val[v1] - a, val[v2] - a


@helper(inline="always")
def _tri_rows(t, bbox, ty0, ty1, Y0, Y1, Y2):
    """The triangle's rows within the tile, its column range and the inverted edge steps."""
    ya = max(int(bbox[t, 2]), ty0)
    yb = min(int(bbox[t, 3]), ty1)
    bx0 = max(int(bbox[t, 0]), 0)
    bx1 = int(bbox[t, 1])
    # The per-pixel step of each edge is the same on every row: invert it once.
    a0, a1, a2 = _ONE * (Y1 - Y2), _ONE * (Y2 - Y0), _ONE * (Y0 - Y1)
    ia0 = 1.0 / a0 if a0 != 0 else 0.0
    ia1 = 1.0 / a1 if a1 != 0 else 0.0
    ia2 = 1.0 / a2 if a2 != 0 else 0.0
    return ya, yb, bx0, bx1, ia0, ia1, ia2


@helper
def _row_span(X0, Y0, X1, Y1, X2, Y2, ia0, ia1, ia2, bx0, bx1, py, ox=_HALF, oy=_HALF):
    """The pixels [lo, hi] of row py whose sample point (256 px + ox, 256 py + oy) is covered
    (empty when lo > hi; default: the pixel centre), solved from the edges."""
    c0, a0 = _edge_row(X1, Y1, X2, Y2, py, ox, oy)
    c1, a1 = _edge_row(X2, Y2, X0, Y0, py, ox, oy)
    c2, a2 = _edge_row(X0, Y0, X1, Y1, py, ox, oy)
    lo, hi = _span(c0, a0, ia0, bx0, bx1)
    lo, hi = _span(c1, a1, ia1, lo, hi)
    return _span(c2, a2, ia2, lo, hi)


def _hoisted(iopt):
    # The span-staged path: perspective, z-buffer, unlit or per-pixel Lambert, no blending or
    # discard, no debug buffers, no texture or a nearest/bilinear one (level 0), and a
    # little-endian host (the colour is stored as one 32-bit word per pixel).
    return bool(iopt[I_INTERP] == 0 and iopt[I_DEPTH] == 0 and iopt[I_SHADING] in (0, 3) and iopt[I_ALPHA] <= 1
                and not (iopt[I_HAS_TEX] != 0 and iopt[I_FILTER] == 2) and iopt[I_WANT_UV] == 0
                and iopt[I_WANT_IDS] == 0 and iopt[I_WANT_COUNT] == 0 and sys.byteorder == "little")


@helper(inline="always")
def _span_depth(lo, hi, fy_, x0, b1x, b1y, b2x, b2y, d0, dd1, dd2, depth, row, s_px):
    """Coverage is [lo, hi]: depth test and write (nothing is discarded later), packing the
    visible pixels' columns into s_px (branch-free).  Returns their number."""
    m = 0
    for px in range(lo, hi + 1):
        fx_ = px + 0.5 - x0
        b1 = b1x * fx_ + b1y * fy_
        b2 = b2x * fx_ + b2y * fy_
        d = np.float32(d0 + b1 * dd1 + b2 * dd2)
        d = min(max(d, np.float32(0.0)), np.float32(1.0))
        old = depth[row, px]
        vis = d < old
        depth[row, px] = d if vis else old
        s_px[m] = px
        m += vis
    return m


@helper(inline="always")
def _span_perspective(m, s_px, fy_, x0, b1x, b1y, b2x, b2y, iw0, iw1, iw2, s_q1, s_q2):
    """Perspective-correct barycentrics of v1 and v2 (as :func:`_persp`)."""
    if iw0 == iw1 and iw1 == iw2:
        # As _persp, without the division (and so vectorized).
        for i in range(m):
            fx_ = s_px[i] + 0.5 - x0
            s_q1[i] = b1x * fx_ + b1y * fy_
            s_q2[i] = b2x * fx_ + b2y * fy_
        return
    for i in range(m):
        fx_ = s_px[i] + 0.5 - x0
        s_q1[i], s_q2[i] = _persp(b1x * fx_ + b1y * fy_, b2x * fx_ + b2y * fy_, iw0, iw1, iw2)


@kernel
def _lerp(q1, q2, a0, a1, a2):
    return a0 + q1 * a1 + q2 * a2


@helper(inline="always")
def _base(q1, q2, oc, base, c0, c1, c2, k):
    """Channel k of base_color x the interpolated vertex colour (c0 at v0, c1 and c2 the
    differences to it; no vertex colour when oc < 0)."""
    return base[k] * _lerp(q1, q2, c0[k], c1[k], c2[k]) if oc >= 0 else base[k]


@helper(inline="always")
def _span_base(m, s_q1, s_q2, oc, base, c0, c1, c2, s_rgba):
    """:func:`_base` over the span."""
    for k in range(4):
        if oc >= 0:
            for i in range(m):
                s_rgba[k, i] = _base(s_q1[i], s_q2[i], 0, base, c0, c1, c2, k)
        else:
            for i in range(m):
                s_rgba[k, i] = base[k]


@helper(inline="always")
def _span_texel_addresses(m, s_q1, s_q2, u0, u1, u2, t0, t1, t2, tw0, th0, bilinear, wrap_s, wrap_t, s_i, s_j,
                          s_wa, s_wb):
    """Texel columns and rows (two each when bilinear) and the bilinear weights at the
    interpolated uv: arithmetic only, so that it vectorizes apart from the loads."""
    if bilinear and wrap_s == 0 and wrap_t == 0:
        # The common case (bilinear, repeat) as its own loop: with the modes constant the
        # folds and index fixes are selects, and the loop vectorizes (3% of the lit quad).
        for i in range(m):
            q1 = s_q1[i]
            q2 = s_q2[i]
            fu = _fold(_lerp(q1, q2, u0, u1, u2), 0)
            fv = _fold(_lerp(q1, q2, t0, t1, t2), 0)
            s_i[0, i], s_i[1, i], s_j[0, i], s_j[1, i], s_wa[i], s_wb[i] = _bilinear_setup(fu, fv, tw0, th0, 0, 0)
        return
    for i in range(m):
        q1 = s_q1[i]
        q2 = s_q2[i]
        fu = _fold(_lerp(q1, q2, u0, u1, u2), wrap_s)
        fv = _fold(_lerp(q1, q2, t0, t1, t2), wrap_t)
        if bilinear:
            s_i[0, i], s_i[1, i], s_j[0, i], s_j[1, i], s_wa[i], s_wb[i] = _bilinear_setup(fu, fv, tw0, th0,
                                                                                         wrap_s, wrap_t)
        else:
            s_i[0, i], s_j[0, i] = _nearest_setup(fu, fv, tw0, th0, wrap_s, wrap_t)


@helper(inline="always")
def _span_texel_fetch(m, tex, toff, tw0, lut64, bilinear, s_i, s_j, s_wa, s_wb, s_rgba):
    """Fetch, decode (table lookups) and filter the texels; multiply them into the colour."""
    for i in range(m):
        if bilinear:
            sr_, sg_, sb_, sa_ = _bilinear_fetch(tex, toff, tw0, lut64, s_i[0, i], s_i[1, i], s_j[0, i], s_j[1, i],
                                                 s_wa[i], s_wb[i])
        else:
            sr_, sg_, sb_, sa_ = _nearest_fetch(tex, toff, tw0, lut64, s_i[0, i], s_j[0, i])
        s_rgba[0, i] *= sr_
        s_rgba[1, i] *= sg_
        s_rgba[2, i] *= sb_
        s_rgba[3, i] *= sa_


@helper
def _unorm_decode(p, shift):
    """The channel at bit ``shift`` of a packed RGBA8 texel (int32: signed arithmetic only,
    which vectorizes) as the linear decode table has it, ``c * (1 / 255)``."""
    return np.float64((p >> shift) & np.int32(255)) * (1.0 / 255.0)


@helper(inline="always")
def _span_texel_fetch_linear(m, tex, toff, tw0, bilinear, s_i, s_j, s_wa, s_wb, s_p, s_rgba):
    """:func:`_span_texel_fetch` for a texture without sRGB decoding: the loads in one loop,
    then decoding by arithmetic (what the table holds, :func:`_unorm_decode`) and
    filtering in a loop without loads, which vectorizes."""
    for i in range(m):
        r0 = toff + s_j[0, i] * tw0
        s_p[0, i] = tex[r0 + s_i[0, i]]
        if bilinear:
            r1 = toff + s_j[1, i] * tw0
            s_p[1, i] = tex[r0 + s_i[1, i]]
            s_p[2, i] = tex[r1 + s_i[0, i]]
            s_p[3, i] = tex[r1 + s_i[1, i]]
    for c in range(4):
        sh = np.int32(8 * c)
        if bilinear:
            for i in range(m):
                a = s_wa[i]
                b = s_wb[i]
                # The weights and sum of texture._bilinear_fetch, in its order.
                w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
                s_rgba[c, i] *= (w00 * _unorm_decode(s_p[0, i], sh) + w10 * _unorm_decode(s_p[1, i], sh)
                                 + w01 * _unorm_decode(s_p[2, i], sh) + w11 * _unorm_decode(s_p[3, i], sh))
        else:
            for i in range(m):
                s_rgba[c, i] *= _unorm_decode(s_p[0, i], sh)


def _texture_span(texs, m, s_q1, s_q2, uv0, uv1, uv2, s_i, s_j, s_wa, s_wb, s_p, s_rgba):
    """Multiply the span's colours by the texture at barycentrics (s_q1, s_q2); nothing when
    ``texs`` is None.  Resolved while compiling (see the overload), so an untextured draw
    compiles no sampler; out of line (one call per span), which halves the kernel's compile
    time."""
    raise NotImplementedError  # only called from compiled code


@overload(_texture_span, jit_options={"_nrt": False})
def _texture_span_impl(texs, m, s_q1, s_q2, uv0, uv1, uv2, s_i, s_j, s_wa, s_wb, s_p, s_rgba):
    if isinstance(texs, types.NoneType):
        return lambda texs, m, s_q1, s_q2, uv0, uv1, uv2, s_i, s_j, s_wa, s_wb, s_p, s_rgba: None
    # texs = (texels, texels as int32 or None, float64 decode table or None, ...): a linear
    # texture is decoded by arithmetic, an sRGB one by the table; each compiles on first use.
    linear = not isinstance(texs.types[1], types.NoneType)

    def impl(texs, m, s_q1, s_q2, uv0, uv1, uv2, s_i, s_j, s_wa, s_wb, s_p, s_rgba):
        tex, tex32, lut64, toff, tw0, th0, filt, wrap_s, wrap_t = texs
        _span_texel_addresses(m, s_q1, s_q2, uv0[0], uv1[0], uv2[0], uv0[1], uv1[1], uv2[1], tw0, th0, filt != 0,
                              wrap_s, wrap_t, s_i, s_j, s_wa, s_wb)
        if linear:
            _span_texel_fetch_linear(m, tex32, toff, tw0, filt != 0, s_i, s_j, s_wa, s_wb, s_p, s_rgba)
        else:
            _span_texel_fetch(m, tex, toff, tw0, lut64, filt != 0, s_i, s_j, s_wa, s_wb, s_rgba)

    return impl


@helper
def _lambert(nx, ny, nz, lx, ly, lz, ambient, diffuse):
    """ambient + diffuse * max(n.L, 0) for an unnormalized normal (zero normal: n.L = 0)."""
    nn = nx * nx + ny * ny + nz * nz
    ndl = 0.0
    if nn > 0.0:
        ndl = (nx * lx + ny * ly + nz * lz) * (1.0 / math.sqrt(nn))
    return ambient + diffuse * max(ndl, 0.0)


@helper(inline="always")
def _span_light(m, s_q1, s_q2, n0, n1, n2, lx, ly, lz, ambient, diffuse, s_rgba):
    """Per-pixel Lambert with the interpolated normal (colour channels only)."""
    for i in range(m):
        q1 = s_q1[i]
        q2 = s_q2[i]
        dif = _lambert(_lerp(q1, q2, n0[0], n1[0], n2[0]), _lerp(q1, q2, n0[1], n1[1], n2[1]),
                       _lerp(q1, q2, n0[2], n1[2], n2[2]), lx, ly, lz, ambient, diffuse)
        s_rgba[0, i] *= dif
        s_rgba[1, i] *= dif
        s_rgba[2, i] *= dif


@helper
def _pack_rgba8(r, g, b, a, srgb_out, opaque):
    """Quantize to one little-endian RGBA8 word (alpha is never sRGB-encoded)."""
    a8 = np.uint32(255) if opaque else _unorm8(a, False)
    return _unorm8(r, srgb_out) | (_unorm8(g, srgb_out) << 8) | (_unorm8(b, srgb_out) << 16) | (a8 << 24)


@helper(inline="always")
def _span_store(m, n, lo, s_px, s_rgba, opaque, srgb_out, s_word, color32, row):
    """Quantize (a loop of arithmetic that vectorizes unless sRGB-encoding) and write the
    words: contiguously when every pixel of the span [lo, lo + n) is visible."""
    if srgb_out:
        for i in range(m):
            s_word[i] = _pack_rgba8(s_rgba[0, i], s_rgba[1, i], s_rgba[2, i], s_rgba[3, i], True, opaque)
    else:
        for i in range(m):
            s_word[i] = _pack_rgba8(s_rgba[0, i], s_rgba[1, i], s_rgba[2, i], s_rgba[3, i], False, opaque)
    if m == n:
        for i in range(m):
            color32[row, lo + i] = s_word[i]
    else:
        for i in range(m):
            color32[row, s_px[i]] = s_word[i]


@helper(inline="always")
def _attr4(attrs, v, off, width):
    """Columns off .. off + width - 1 of vertex v as a 4-tuple, zero-padded (zeros if off < 0)."""
    if off < 0:
        return 0.0, 0.0, 0.0, 0.0
    return (attrs[v, off], attrs[v, off + 1] if width > 1 else 0.0, attrs[v, off + 2] if width > 2 else 0.0,
            attrs[v, off + 3] if width > 3 else 0.0)


@helper(inline="always")
def _corner_attrs(attrs, off, width, v0, v1, v2):
    """An attribute's value at v0 and its differences at v1 and v2, as 4-tuples."""
    a0 = _attr4(attrs, v0, off, width)
    a1 = _attr4(attrs, v1, off, width)
    a2 = _attr4(attrs, v2, off, width)
    return (a0, (a1[0] - a0[0], a1[1] - a0[1], a1[2] - a0[2], a1[3] - a0[3]),
            (a2[0] - a0[0], a2[1] - a0[1], a2[2] - a0[2], a2[3] - a0[3]))


@helper(_nrt=False)
def _draw_tile_hoisted(k, tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w, dval, attrs,
                       texs, iopt, fopt, color32, depth, base, s_px, s_q1, s_q2, s_rgba, s_i, s_j, s_wa, s_wb, s_p,
                       s_word):
    """:func:`_draw_tile` for the case :func:`_hoisted` accepts: each row span runs in stages
    (coverage and depth, perspective division, base colour, texture, light, store), each a
    loop over the span's visible pixels with the mode branches outside it; short spans take
    one fused loop.  The arithmetic is the general kernel's, operation for operation.
    ``texs`` is None (untextured: one specialization without the sampler) or the prepared
    texture (see :func:`raster_tiles`); ``base`` the base colour (4,) and ``s_*`` the per-span
    scratch (:func:`_raster_hoisted`).  Compiled without reference counting (it allocates
    nothing): the span stages, inlined with their array arguments, otherwise incremented and
    decremented each array's count atomically on every span, 13% of the lit quad's time."""
    shading, amode = iopt[I_SHADING], iopt[I_ALPHA]
    oc, ou, on = iopt[I_OFF_COLOR], iopt[I_OFF_UV], iopt[I_OFF_NORMAL]
    tiles_x, tile, srgb_out = iopt[I_TILES_X], iopt[I_TILE], iopt[I_SRGB_OUT] != 0
    height, width = color32.shape
    lx, ly, lz = fopt[F_LIGHT], fopt[F_LIGHT + 1], fopt[F_LIGHT + 2]
    ambient, diffuse = fopt[F_AMBIENT], fopt[F_DIFFUSE]
    tx0, ty0, tx1, ty1 = _tile_box(k, tiles_x, tile, width, height)
    for s in range(tile_start[k], tile_start[k + 1]):
        t = tile_tris[s]
        v0, v1, v2, X0, Y0, X1, Y1, X2, Y2, x0, y0, b1x, b1y, b2x, b2y = _tri_planes(t, tris, swap, fx, fy, wx, wy)
        d0, dd1, dd2 = _plane(dval, v0, v1, v2)
        iw0, iw1, iw2 = inv_w[v0], inv_w[v1], inv_w[v2]
        c0, c1, c2 = _corner_attrs(attrs, oc, 4, v0, v1, v2)
        uv0, uv1, uv2 = _corner_attrs(attrs, ou, 2, v0, v1, v2)
        n0, n1, n2 = _corner_attrs(attrs, on, 3, v0, v1, v2)
        ya, yb, bx0, bx1, ia0, ia1, ia2 = _tri_rows(t, bbox, ty0, ty1, Y0, Y1, Y2)
        for py in range(ya, yb + 1):
            lo, hi = _row_span(X0, Y0, X1, Y1, X2, Y2, ia0, ia1, ia2, bx0, bx1, py)
            lo = max(lo, tx0)
            hi = min(hi, tx1)
            if lo > hi:
                continue
            fy_ = py + 0.5 - y0
            row = height - 1 - py
            m = _span_depth(lo, hi, fy_, x0, b1x, b1y, b2x, b2y, d0, dd1, dd2, depth, row, s_px)
            if m == 0:
                continue
            if m <= _SHORT_SPAN:
                # Few pixels (small triangles): fused loops cost less than the stage loops'
                # set-up; the same helpers, so the same results.
                for i in range(m):
                    fx_ = s_px[i] + 0.5 - x0
                    q1, q2 = _persp(b1x * fx_ + b1y * fy_, b2x * fx_ + b2y * fy_, iw0, iw1, iw2)
                    s_q1[i], s_q2[i] = q1, q2
                    for c in range(4):
                        s_rgba[c, i] = _base(q1, q2, oc, base, c0, c1, c2, c)
                _texture_span(texs, m, s_q1, s_q2, uv0, uv1, uv2, s_i, s_j, s_wa, s_wb, s_p, s_rgba)
                for i in range(m):
                    r, g, b, a = s_rgba[0, i], s_rgba[1, i], s_rgba[2, i], s_rgba[3, i]
                    if shading == 3:
                        q1, q2 = s_q1[i], s_q2[i]
                        dif = _lambert(_lerp(q1, q2, n0[0], n1[0], n2[0]), _lerp(q1, q2, n0[1], n1[1], n2[1]),
                                       _lerp(q1, q2, n0[2], n1[2], n2[2]), lx, ly, lz, ambient, diffuse)
                        r, g, b = r * dif, g * dif, b * dif
                    color32[row, s_px[i]] = _pack_rgba8(r, g, b, a, srgb_out, amode == 1)
                continue
            _span_perspective(m, s_px, fy_, x0, b1x, b1y, b2x, b2y, iw0, iw1, iw2, s_q1, s_q2)
            _span_base(m, s_q1, s_q2, oc, base, c0, c1, c2, s_rgba)
            _texture_span(texs, m, s_q1, s_q2, uv0, uv1, uv2, s_i, s_j, s_wa, s_wb, s_p, s_rgba)
            if shading == 3:
                _span_light(m, s_q1, s_q2, n0, n1, n2, lx, ly, lz, ambient, diffuse, s_rgba)
            _span_store(m, hi - lo + 1, lo, s_px, s_rgba, amode == 1, srgb_out, s_word, color32, row)


@helper
def _draw_tile(k, tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w, dval,
               attrs, tri_light, tex, levels, lut, iopt, fopt, color, out_lut, depth, zbuf, uvbuf, idbuf,
               countbuf):
    shading, interp, dmode, amode = iopt[I_SHADING], iopt[I_INTERP], iopt[I_DEPTH], iopt[I_ALPHA]
    filt, wrap_s, wrap_t = iopt[I_FILTER], iopt[I_WRAP_S], iopt[I_WRAP_T]
    oc, ou, on, ol = iopt[I_OFF_COLOR], iopt[I_OFF_UV], iopt[I_OFF_NORMAL], iopt[I_OFF_LIGHT]
    has_tex, want_uv, want_ids, want_count = iopt[I_HAS_TEX], iopt[I_WANT_UV], iopt[I_WANT_IDS], iopt[I_WANT_COUNT]
    tiles_x, tile, srgb_out = iopt[I_TILES_X], iopt[I_TILE], iopt[I_SRGB_OUT]
    height = color.shape[0]
    width = color.shape[1]
    br, bg, bb, ba = fopt[F_BASE], fopt[F_BASE + 1], fopt[F_BASE + 2], fopt[F_BASE + 3]
    lx, ly, lz = fopt[F_LIGHT], fopt[F_LIGHT + 1], fopt[F_LIGHT + 2]
    hx, hy, hz = fopt[F_HALF], fopt[F_HALF + 1], fopt[F_HALF + 2]
    ambient, diffuse, specular, shininess = fopt[F_AMBIENT], fopt[F_DIFFUSE], fopt[F_SPECULAR], fopt[F_SHININESS]
    cutoff = fopt[F_CUTOFF]
    write_depth = amode != 3
    tx0, ty0, tx1, ty1 = _tile_box(k, tiles_x, tile, width, height)
    for s in range(tile_start[k], tile_start[k + 1]):
        t = tile_tris[s]
        v0, v1, v2, X0, Y0, X1, Y1, X2, Y2, x0, y0, b1x, b1y, b2x, b2y = _tri_planes(t, tris, swap, fx, fy, wx, wy)
        d0, dd1, dd2 = _plane(dval, v0, v1, v2)
        z0, dz1, dz2 = _plane(wz, v0, v1, v2)
        iw0, iw1, iw2 = inv_w[v0], inv_w[v1], inv_w[v2]
        p = parent[t]
        fl_d = tri_light[p, 0] if shading == 1 else 0.0
        fl_s = tri_light[p, 1] if shading == 1 else 0.0
        # Attribute values at v0 and differences to v1, v2, hoisted out of the pixels.
        cr0 = cg0 = cb0 = ca0 = cr1 = cg1 = cb1 = ca1 = cr2 = cg2 = cb2 = ca2 = 0.0
        u0 = u1 = u2 = t0 = t1 = t2 = 0.0
        n0x = n0y = n0z = n1x = n1y = n1z = n2x = n2y = n2z = 0.0
        g0d = g1d = g2d = g0s = g1s = g2s = 0.0
        if oc >= 0:
            cr0, cg0, cb0, ca0 = attrs[v0, oc], attrs[v0, oc + 1], attrs[v0, oc + 2], attrs[v0, oc + 3]
            cr1, cg1, cb1, ca1 = attrs[v1, oc] - cr0, attrs[v1, oc + 1] - cg0, attrs[v1, oc + 2] - cb0, attrs[v1, oc + 3] - ca0
            cr2, cg2, cb2, ca2 = attrs[v2, oc] - cr0, attrs[v2, oc + 1] - cg0, attrs[v2, oc + 2] - cb0, attrs[v2, oc + 3] - ca0
        if ou >= 0:
            u0, t0 = attrs[v0, ou], attrs[v0, ou + 1]
            u1, t1 = attrs[v1, ou] - u0, attrs[v1, ou + 1] - t0
            u2, t2 = attrs[v2, ou] - u0, attrs[v2, ou + 1] - t0
        if on >= 0:
            n0x, n0y, n0z = attrs[v0, on], attrs[v0, on + 1], attrs[v0, on + 2]
            n1x, n1y, n1z = attrs[v1, on] - n0x, attrs[v1, on + 1] - n0y, attrs[v1, on + 2] - n0z
            n2x, n2y, n2z = attrs[v2, on] - n0x, attrs[v2, on + 1] - n0y, attrs[v2, on + 2] - n0z
        if ol >= 0:
            g0d, g0s = attrs[v0, ol], attrs[v0, ol + 1]
            g1d, g1s = attrs[v1, ol] - g0d, attrs[v1, ol + 1] - g0s
            g2d, g2s = attrs[v2, ol] - g0d, attrs[v2, ol + 1] - g0s
        ya, yb, bx0, bx1, ia0, ia1, ia2 = _tri_rows(t, bbox, ty0, ty1, Y0, Y1, Y2)
        for py in range(ya, yb + 1):
            lo, hi = _row_span(X0, Y0, X1, Y1, X2, Y2, ia0, ia1, ia2, bx0, bx1, py)
            if lo > hi:
                continue
            row_lo, row_hi = lo, hi
            lo = max(lo, tx0)
            hi = min(hi, tx1)
            fy_ = py + 0.5 - y0
            row = height - 1 - py
            for px in range(lo, hi + 1):
                fx_ = px + 0.5 - x0
                b1 = b1x * fx_ + b1y * fy_
                b2 = b2x * fx_ + b2y * fy_
                if want_count:
                    countbuf[row, px] += 1
                if dmode == 1:
                    d = np.float32(1.0 / (iw0 + b1 * (iw1 - iw0) + b2 * (iw2 - iw0)))
                else:
                    d = np.float32(d0 + b1 * dd1 + b2 * dd2)
                    if dmode == 0:
                        d = min(max(d, np.float32(0.0)), np.float32(1.0))
                    else:
                        d = min(max(d, np.float32(-1.0)), np.float32(0.0))
                if not d < depth[row, px]:
                    continue
                if interp == 0:
                    q1, q2 = _persp(b1, b2, iw0, iw1, iw2)
                elif interp == 1:
                    q1, q2 = b1, b2
                else:
                    # Quake-style spans: exact at the row's ends and at every 16th
                    # column, linear in between.
                    sl = max(row_lo, px - px % 16)
                    sr = min(row_hi, px - px % 16 + 16)
                    fl = sl + 0.5 - x0
                    l1, l2 = _persp(b1x * fl + b1y * fy_, b2x * fl + b2y * fy_, iw0, iw1, iw2)
                    if sr == sl:
                        q1, q2 = l1, l2
                    else:
                        fr = sr + 0.5 - x0
                        r1, r2 = _persp(b1x * fr + b1y * fy_, b2x * fr + b2y * fy_, iw0, iw1, iw2)
                        f = (px - sl) / (sr - sl)
                        q1, q2 = l1 + f * (r1 - l1), l2 + f * (r2 - l2)
                cr, cg, cb, ca = br, bg, bb, ba
                if oc >= 0:
                    cr *= cr0 + q1 * cr1 + q2 * cr2
                    cg *= cg0 + q1 * cg1 + q2 * cg2
                    cb *= cb0 + q1 * cb1 + q2 * cb2
                    ca *= ca0 + q1 * ca1 + q2 * ca2
                u = u0 + q1 * u1 + q2 * u2
                v = t0 + q1 * t1 + q2 * t2
                if has_tex:
                    lod = 0.0
                    if filt == 2:
                        # Screen-space derivatives of uv from the neighbours' barycentrics.
                        if interp == 1:
                            x1, x2, y1, y2 = b1 + b1x, b2 + b2x, b1 + b1y, b2 + b2y
                        else:
                            x1, x2 = _persp(b1 + b1x, b2 + b2x, iw0, iw1, iw2)
                            y1, y2 = _persp(b1 + b1y, b2 + b2y, iw0, iw1, iw2)
                        tw, th = levels[0, 1], levels[0, 2]
                        dux = (u0 + x1 * u1 + x2 * u2 - u) * tw
                        dvx = (t0 + x1 * t1 + x2 * t2 - v) * th
                        duy = (u0 + y1 * u1 + y2 * u2 - u) * tw
                        dvy = (t0 + y1 * t1 + y2 * t2 - v) * th
                        rho2 = max(dux * dux + dvx * dvx, duy * duy + dvy * dvy)
                        if rho2 > 0.0:
                            lod = 0.5 * math.log2(rho2)
                    sr_, sg_, sb_, sa_ = sample(tex, levels, lut, u, v, lod, filt, wrap_s, wrap_t)
                    cr *= sr_
                    cg *= sg_
                    cb *= sb_
                    ca *= sa_
                if shading != 0:
                    if shading == 1:
                        dif, spec = fl_d, fl_s
                    elif shading == 2:
                        dif = g0d + q1 * g1d + q2 * g2d
                        spec = g0s + q1 * g1s + q2 * g2s
                    else:
                        nx = n0x + q1 * n1x + q2 * n2x
                        ny = n0y + q1 * n1y + q2 * n2y
                        nz = n0z + q1 * n1z + q2 * n2z
                        nn = nx * nx + ny * ny + nz * nz
                        ndl = 0.0
                        ndh = 0.0
                        if nn > 0.0:
                            inn = 1.0 / math.sqrt(nn)
                            ndl = (nx * lx + ny * ly + nz * lz) * inn
                            ndh = (nx * hx + ny * hy + nz * hz) * inn
                        dif = ambient + diffuse * max(ndl, 0.0)
                        spec = 0.0
                        if shading == 4 and ndl > 0.0:
                            spec = specular * max(ndh, 0.0) ** shininess
                    cr = cr * dif + spec
                    cg = cg * dif + spec
                    cb = cb * dif + spec
                if amode == 2:
                    if ca < cutoff:
                        continue
                    ca = 1.0
                elif amode == 1:
                    ca = 1.0
                if amode == 3:
                    k1 = 1.0 - ca
                    cr = cr * ca + out_lut[color[row, px, 0]] * k1
                    cg = cg * ca + out_lut[color[row, px, 1]] * k1
                    cb = cb * ca + out_lut[color[row, px, 2]] * k1
                    ca = ca + color[row, px, 3] * (1.0 / 255.0) * k1
                color[row, px, 0] = _store(cr, srgb_out)
                color[row, px, 1] = _store(cg, srgb_out)
                color[row, px, 2] = _store(cb, srgb_out)
                color[row, px, 3] = _store(ca, 0)
                if write_depth:
                    depth[row, px] = d
                    if dmode != 0:
                        zbuf[row, px] = min(max(np.float32(z0 + b1 * dz1 + b2 * dz2), np.float32(0.0)), np.float32(1.0))
                if want_uv:
                    uvbuf[row, px, 0] = u
                    uvbuf[row, px, 1] = v
                if want_ids:
                    idbuf[row, px] = p + 1


@kernel(nogil=True)
def _raster_general(lo, hi, order, tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w,
                    dval, attrs, tri_light, tex, levels, lut, iopt, fopt, color, out_lut, depth, zbuf, uvbuf,
                    idbuf, countbuf):
    for k in range(lo, hi):
        _draw_tile(order[k], tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz,
                   inv_w, dval, attrs, tri_light, tex, levels, lut, iopt, fopt, color, out_lut, depth, zbuf,
                   uvbuf, idbuf, countbuf)


@kernel(nogil=True)
def _raster_hoisted(lo, hi, order, tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w, dval, attrs,
                    texs, iopt, fopt, color32, depth):
    tile = iopt[I_TILE]
    base = fopt[F_BASE:F_BASE + 4].copy()
    # Per-span scratch (a span lies within one tile row), one set for the run's tiles.
    s_px = np.empty(tile, np.int64)
    s_q1 = np.empty(tile, np.float64)
    s_q2 = np.empty(tile, np.float64)
    s_rgba = np.empty((4, tile), np.float64)
    s_i = np.empty((2, tile), np.int64)
    s_j = np.empty((2, tile), np.int64)
    s_wa = np.empty(tile, np.float64)
    s_wb = np.empty(tile, np.float64)
    s_p = np.empty((4, tile), np.int32)
    s_word = np.empty(tile, np.uint32)
    for k in range(lo, hi):
        _draw_tile_hoisted(order[k], tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w,
                           dval, attrs, texs, iopt, fopt, color32, depth, base, s_px, s_q1, s_q2, s_rgba, s_i, s_j,
                           s_wa, s_wb, s_p, s_word)


def raster_tiles(tile_start, tile_tris, tris, parent, swap, bbox,
                 fx, fy, wx, wy, wz, inv_w, dval, attrs, tri_light, tex, levels, lut, iopt, fopt,
                 color, out_lut, depth, zbuf, uvbuf, idbuf, countbuf, order):
    """Rasterize binned triangles into the framebuffer arrays (in place).

    Parameters
    ----------
    tile_start, tile_tris, swap, bbox
        From :func:`animkit.render.triangle.bin_triangles`.
    tris : (M, 3) int64
        Vertex indices.
    parent : (M,) int64
        Input triangle of each triangle (for ids and flat shading).
    fx, fy : (N,) int64
        Snapped window coordinates, 1/256 pixel.
    wx, wy, wz, inv_w : (N,) float64
        Unsnapped window x, y, window depth and ``1 / w_clip``.
    dval : (N,) float64
        Per-vertex value of the tested depth for plane depth modes (window z, or minus the
        reversed depth); unused for the W-buffer, which interpolates ``1 / w``.
    attrs : (N, K) float64
        Varyings; the column offsets are in ``iopt``.
    tri_light : (P, 2) float64
        Flat shading: diffuse factor and specular term per input triangle.
    tex : (n,) uint32, levels : (L, 3) int64, lut : (2, 256) float64
        Prepared texture levels and decode table (any arrays when ``iopt[I.HAS_TEX] == 0``).
    iopt : (I.SIZE,) int64, fopt : (F.SIZE,) float64
        Options.
    color : (H, W, 4) uint8
        RGBA8, like a GL unorm8 colour buffer: written as ``round(clamp(c) * 255)`` (sRGB
        encoded first when ``iopt[I.SRGB_OUT]``).
    out_lut : (256,) float32
        Decodes stored colour bytes to linear values, for blending.
    depth : (H, W) float32
        The depth buffer tested with LESS.
    zbuf : (H, W) float32
        Window z of the visible fragment when the tested buffer is not window z.
    uvbuf : (H, W, 2) float32
        Interpolated uv of the visible fragment when ``iopt[I.WANT_UV]``.
    idbuf : (H, W) uint32
        Input triangle index + 1 of the visible fragment when ``iopt[I.WANT_IDS]``.
    countbuf : (H, W) int32
        Covered-fragment count (before the depth test) when ``iopt[I.WANT_COUNT]``.
    order : (n_tiles,) int64
        The order tiles are handed out in (a permutation; with dynamic scheduling, one tile at
        a time, neighbouring tiles of similar cost go to different threads).
    """
    # Two separately compiled kernels: each is compiled on its first use only.  Tiles go to
    # the threads one at a time, as they finish (:func:`.runs.over_chunks`).
    n_tiles = len(tile_start) - 1
    n_runs = run_count(n_tiles, 1)
    if _hoisted(iopt):
        color32 = color.view(np.uint32).reshape(color.shape[:2])
        texs = None
        if iopt[I_HAS_TEX]:
            # (texels, as int32 when the decode table is linear so arithmetic can decode, else
            # the table in float64 (exact), level 0's offset, width and height, filter, wraps)
            linear = bool(np.array_equal(lut[0], _LINEAR_LUT) and np.array_equal(lut[1], _LINEAR_LUT))
            texs = (tex, tex.view(np.int32) if linear else None, None if linear else lut,
                    int(levels[0, 0]), int(levels[0, 1]), int(levels[0, 2]), int(iopt[I_FILTER]),
                    int(iopt[I_WRAP_S]), int(iopt[I_WRAP_T]))
        over_chunks(lambda lo, hi: _raster_hoisted(lo, hi, order, tile_start, tile_tris, tris, swap, bbox, fx, fy,
                                                   wx, wy, inv_w, dval, attrs, texs, iopt, fopt, color32, depth),
                    n_tiles, n_runs)
    else:
        over_chunks(lambda lo, hi: _raster_general(lo, hi, order, tile_start, tile_tris, tris, parent, swap, bbox, fx,
                                                   fy, wx, wy, wz, inv_w, dval, attrs, tri_light, tex, levels, lut,
                                                   iopt, fopt, color, out_lut, depth, zbuf, uvbuf, idbuf, countbuf),
                    n_tiles, n_runs)

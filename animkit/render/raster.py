"""The tile kernel: coverage, depth test, attribute interpolation, shading, framebuffer writes.

``raster_tiles`` deals screen tiles to threads (numba ``prange``); ``_draw_tile`` draws one
tile.  Every tile is owned by exactly one thread and draws its bin's triangles in submission
order, so the image does not depend on the number of threads.  Per triangle and tile row, the covered span is solved exactly from the integer
edge functions (no per-pixel edge tests), then each covered pixel goes through the rest of the
pipeline.  Everything happens in OpenGL window space (GL row 0 = bottom); the buffers are
stored top row first, so the one flip happens at the store (buffer row ``H - 1 - py``).

Options arrive as two small arrays (``iopt`` ints, ``fopt`` floats) so that one compiled
specialization serves every combination.  The most common textured case (perspective, z-buffer,
unlit, no blending, nearest or bilinear, no debug buffers; see ``_hoisted``) has its own tile
function, ``_draw_tile_hoisted``, with the mode branches hoisted out of the pixels and each row
span run in passes (coverage + depth, divides, texel addresses, fetches + stores) so that
independent pixels overlap.  Its arithmetic is ``_draw_tile``'s operation for operation, so
the two produce identical images; the triangle setup and span solver are shared helpers.
Sampling must stay inlined: an out-of-line njit call with array arguments costs an atomic
incref/decref of each array per pixel.

numba's on-disk cache (``cache=True``) is keyed on this file only: after editing the inlined
helpers in :mod:`animkit.render.texture` alone, delete ``animkit/render/__pycache__/*.nb?``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .texture import _bilinear_fetch, _bilinear_setup, _fold, _nearest_fetch, _nearest_setup, sample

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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _span(c, a, inv_a, lo, hi):
    """Narrow [lo, hi] to the pixels with c + a * px >= 0 (exact); inv_a = 1 / a."""
    if a > 0:
        # A float quotient is within one of the bound (|c| < 2**53); integers settle it.
        x = int(math.ceil(-c * inv_a))
        while c + a * (x - 1) >= 0:
            x -= 1
        while c + a * x < 0:
            x += 1
        lo = max(lo, x)
    elif a < 0:
        x = int(math.floor(-c * inv_a))
        while c + a * (x + 1) >= 0:
            x += 1
        while c + a * x < 0:
            x -= 1
        hi = min(hi, x)
    elif c < 0:
        hi = lo - 1
    return lo, hi


@njit(cache=True, inline="always")
def _store(c, srgb):
    """Quantize like a GL unorm8 store: clamp, optional sRGB encode, round to nearest."""
    c = min(max(c, 0.0), 1.0)
    if srgb:
        c = c * 12.92 if c <= 0.0031308 else 1.055 * math.pow(c, 1.0 / 2.4) - 0.055
    # c >= 0 here, so truncation is the floor.
    return np.uint8(c * 255.0 + 0.5)


@njit(cache=True, inline="always")
def _persp(b1, b2, iw0, iw1, iw2):
    iw = iw0 + b1 * (iw1 - iw0) + b2 * (iw2 - iw0)
    return b1 * iw1 / iw, b2 * iw2 / iw


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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
    # The hoisted path: perspective, z-buffer, unlit, no blending, no debug buffers, a nearest
    # or bilinear texture (level 0).
    return bool(iopt[I_INTERP] == 0 and iopt[I_DEPTH] == 0 and iopt[I_SHADING] == 0 and iopt[I_ALPHA] <= 1
                and iopt[I_HAS_TEX] != 0 and iopt[I_FILTER] != 2 and iopt[I_WANT_UV] == 0
                and iopt[I_WANT_IDS] == 0 and iopt[I_WANT_COUNT] == 0)


@njit(cache=True)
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
    tx0 = (k % tiles_x) * tile
    ty0 = (k // tiles_x) * tile
    tx1 = min(tx0 + tile, width) - 1
    ty1 = min(ty0 + tile, color.shape[0]) - 1
    for s in range(tile_start[k], tile_start[k + 1]):
        t = tile_tris[s]
        v0, v1, v2, X0, Y0, X1, Y1, X2, Y2, x0, y0, b1x, b1y, b2x, b2y = _tri_planes(t, tris, swap, fx, fy, wx, wy)
        d0 = dval[v0]
        dd1, dd2 = dval[v1] - d0, dval[v2] - d0
        z0 = wz[v0]
        dz1, dz2 = wz[v1] - z0, wz[v2] - z0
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


@njit(cache=True)
def _draw_tile_hoisted(k, tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w, dval, attrs,
                       tex, levels, lut, iopt, fopt, color, depth):
    """:func:`_draw_tile` for the case :func:`_hoisted` accepts, with the mode branches hoisted
    and each row span run in stages (coverage and depth, the perspective divides, texel
    addresses, texel fetches and stores) so that independent pixels overlap.  The arithmetic
    is the general kernel's, operation for operation: the output is identical."""
    amode, filt, wrap_s, wrap_t = iopt[I_ALPHA], iopt[I_FILTER], iopt[I_WRAP_S], iopt[I_WRAP_T]
    oc, ou = iopt[I_OFF_COLOR], iopt[I_OFF_UV]
    tiles_x, tile, srgb_out = iopt[I_TILES_X], iopt[I_TILE], iopt[I_SRGB_OUT]
    height = color.shape[0]
    width = color.shape[1]
    br, bg, bb, ba = fopt[F_BASE], fopt[F_BASE + 1], fopt[F_BASE + 2], fopt[F_BASE + 3]
    toff, tw0, th0 = levels[0, 0], levels[0, 1], levels[0, 2]
    bilinear = filt != 0
    # The decode table in float64 (exact): the filter works in float64 anyway.
    lut64 = lut.astype(np.float64)
    # Per-span scratch (a span lies within one tile row).
    s_px = np.empty(tile, np.int64)
    s_b1 = np.empty(tile, np.float64)
    s_b2 = np.empty(tile, np.float64)
    s_u = np.empty(tile, np.float64)
    s_v = np.empty(tile, np.float64)
    s_i0 = np.empty(tile, np.int64)
    s_i1 = np.empty(tile, np.int64)
    s_j0 = np.empty(tile, np.int64)
    s_j1 = np.empty(tile, np.int64)
    tx0 = (k % tiles_x) * tile
    ty0 = (k // tiles_x) * tile
    tx1 = min(tx0 + tile, width) - 1
    ty1 = min(ty0 + tile, height) - 1
    for s in range(tile_start[k], tile_start[k + 1]):
        t = tile_tris[s]
        v0, v1, v2, X0, Y0, X1, Y1, X2, Y2, x0, y0, b1x, b1y, b2x, b2y = _tri_planes(t, tris, swap, fx, fy, wx, wy)
        d0 = dval[v0]
        dd1, dd2 = dval[v1] - d0, dval[v2] - d0
        iw0, iw1, iw2 = inv_w[v0], inv_w[v1], inv_w[v2]
        cr0 = cg0 = cb0 = ca0 = cr1 = cg1 = cb1 = ca1 = cr2 = cg2 = cb2 = ca2 = 0.0
        u0 = u1 = u2 = t0 = t1 = t2 = 0.0
        if oc >= 0:
            cr0, cg0, cb0, ca0 = attrs[v0, oc], attrs[v0, oc + 1], attrs[v0, oc + 2], attrs[v0, oc + 3]
            cr1, cg1, cb1, ca1 = attrs[v1, oc] - cr0, attrs[v1, oc + 1] - cg0, attrs[v1, oc + 2] - cb0, attrs[v1, oc + 3] - ca0
            cr2, cg2, cb2, ca2 = attrs[v2, oc] - cr0, attrs[v2, oc + 1] - cg0, attrs[v2, oc + 2] - cb0, attrs[v2, oc + 3] - ca0
        if ou >= 0:
            u0, t0 = attrs[v0, ou], attrs[v0, ou + 1]
            u1, t1 = attrs[v1, ou] - u0, attrs[v1, ou + 1] - t0
            u2, t2 = attrs[v2, ou] - u0, attrs[v2, ou + 1] - t0
        ya, yb, bx0, bx1, ia0, ia1, ia2 = _tri_rows(t, bbox, ty0, ty1, Y0, Y1, Y2)
        for py in range(ya, yb + 1):
            lo, hi = _row_span(X0, Y0, X1, Y1, X2, Y2, ia0, ia1, ia2, bx0, bx1, py)
            if lo > hi:
                continue
            lo = max(lo, tx0)
            hi = min(hi, tx1)
            fy_ = py + 0.5 - y0
            row = height - 1 - py
            # Coverage and depth test (no fragment is discarded later, so depth is written here).
            n = 0
            for px in range(lo, hi + 1):
                fx_ = px + 0.5 - x0
                b1 = b1x * fx_ + b1y * fy_
                b2 = b2x * fx_ + b2y * fy_
                d = np.float32(d0 + b1 * dd1 + b2 * dd2)
                d = min(max(d, np.float32(0.0)), np.float32(1.0))
                if d < depth[row, px]:
                    depth[row, px] = d
                    s_px[n] = px
                    s_b1[n] = b1
                    s_b2[n] = b2
                    n += 1
            # The perspective divides (as in _persp), then uv.
            for i in range(n):
                b1 = s_b1[i]
                b2 = s_b2[i]
                iw = iw0 + b1 * (iw1 - iw0) + b2 * (iw2 - iw0)
                q1 = b1 * iw1 / iw
                q2 = b2 * iw2 / iw
                s_b1[i] = q1
                s_b2[i] = q2
                s_u[i] = u0 + q1 * u1 + q2 * u2
                s_v[i] = t0 + q1 * t1 + q2 * t2
            # Texel addresses and weights, then fetches: the loads of many pixels in flight.
            if bilinear:
                for i in range(n):
                    c0_, c1_, r0_, r1_, wa, wb = _bilinear_setup(_fold(s_u[i], wrap_s), _fold(s_v[i], wrap_t),
                                                               tw0, th0, wrap_s, wrap_t)
                    s_i0[i] = c0_
                    s_i1[i] = c1_
                    s_j0[i] = r0_
                    s_j1[i] = r1_
                    s_u[i] = wa
                    s_v[i] = wb
            else:
                for i in range(n):
                    c0_, r0_ = _nearest_setup(_fold(s_u[i], wrap_s), _fold(s_v[i], wrap_t), tw0, th0, wrap_s, wrap_t)
                    s_i0[i] = c0_
                    s_j0[i] = r0_
            for i in range(n):
                px = s_px[i]
                if bilinear:
                    sr_, sg_, sb_, sa_ = _bilinear_fetch(tex, toff, tw0, lut64, s_i0[i], s_i1[i], s_j0[i], s_j1[i],
                                                         s_u[i], s_v[i])
                else:
                    sr_, sg_, sb_, sa_ = _nearest_fetch(tex, toff, tw0, lut64, s_i0[i], s_j0[i])
                cr, cg, cb, ca = br, bg, bb, ba
                if oc >= 0:
                    q1 = s_b1[i]
                    q2 = s_b2[i]
                    cr *= cr0 + q1 * cr1 + q2 * cr2
                    cg *= cg0 + q1 * cg1 + q2 * cg2
                    cb *= cb0 + q1 * cb1 + q2 * cb2
                    ca *= ca0 + q1 * ca1 + q2 * ca2
                cr *= sr_
                cg *= sg_
                cb *= sb_
                ca *= sa_
                if amode == 1:
                    ca = 1.0
                color[row, px, 0] = _store(cr, srgb_out)
                color[row, px, 1] = _store(cg, srgb_out)
                color[row, px, 2] = _store(cb, srgb_out)
                color[row, px, 3] = _store(ca, 0)


@njit(cache=True, parallel=True)
def _raster_general(tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w, dval,
                    attrs, tri_light, tex, levels, lut, iopt, fopt, color, out_lut, depth, zbuf, uvbuf,
                    idbuf, countbuf, order):
    for k in prange(tile_start.shape[0] - 1):
        _draw_tile(order[k], tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz,
                   inv_w, dval, attrs, tri_light, tex, levels, lut, iopt, fopt, color, out_lut, depth, zbuf,
                   uvbuf, idbuf, countbuf)


@njit(cache=True, parallel=True)
def _raster_hoisted(tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w, dval, attrs, tex,
                    levels, lut, iopt, fopt, color, depth, order):
    for k in prange(tile_start.shape[0] - 1):
        _draw_tile_hoisted(order[k], tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w,
                           dval, attrs, tex, levels, lut, iopt, fopt, color, depth)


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
    tex : (n,) uint32, levels : (L, 3) int64, lut : (2, 256) float32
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
    # Two separately compiled kernels: each is compiled on its first use only.
    if _hoisted(iopt):
        _raster_hoisted(tile_start, tile_tris, tris, swap, bbox, fx, fy, wx, wy, inv_w, dval, attrs, tex,
                        levels, lut, iopt, fopt, color, depth, order)
    else:
        _raster_general(tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w, dval,
                        attrs, tri_light, tex, levels, lut, iopt, fopt, color, out_lut, depth, zbuf, uvbuf,
                        idbuf, countbuf, order)

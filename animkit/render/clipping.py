"""Clipping in homogeneous clip coordinates.

Triangles are clipped against the near plane (``z >= -w``), the far plane (``z <= w``), a
``w > 0`` plane and a guard band on x and y (``|x|, |y| <= g w``).  The guard band is wide
(window coordinates stay within about +-2**16 pixels) so that almost every triangle that
crosses the screen border is *not* clipped — its pixels are cut by the bounding-box scan
instead, as in GPUs — yet the fixed-point edge functions can never overflow.  Triangles that
cross a plane are cut with Sutherland–Hodgman; the new vertices' clip coordinates and
attributes are interpolated linearly in clip space (where they are affine), and the polygon
is fanned back into triangles that keep the parent's winding and submission position.

With ``barycentric=True`` every new vertex also carries its barycentrics ``(b1, b2)`` relative
to the corners of the input triangle it was cut from (corner 0 is ``1 - b1 - b2``), so that a
piece can report where on the original triangle a sample lies.  Barycentrics are affine in
clip space like any attribute, hence interpolated the same way.
"""

from __future__ import annotations

import numpy as np

from .._jit import helper, kernel
from .runs import over_ranges, run_count

__all__ = ["clip_triangles", "guard_band"]

#: Number of clip planes (near, far, w > 0, and four guard-band planes).
N_PLANES = 7
#: Smallest w kept; only matters for vertices exactly on the eye plane.
W_MIN = 1e-30
#: Largest |window coordinate| in pixels that the guard band lets through.
GUARD_PIXELS = 65536.0


def guard_band(width, height):
    """Guard-band factor ``g``: the clip planes ``|x|, |y| <= g w`` for a viewport.

    Parameters
    ----------
    width, height : int
        Viewport size in pixels.

    Returns
    -------
    float
        ``g`` such that window coordinates inside the band lie within ``GUARD_PIXELS``.
    """
    return GUARD_PIXELS / (0.5 * max(width, height)) - 1.0


@helper(inline="always")
def _plane_dist(c, i, k, g):
    """Signed distance (inside >= 0) of row i of c (x, y, z, w, ...) to clip plane k."""
    x, y, z, w = c[i, 0], c[i, 1], c[i, 2], c[i, 3]
    if k == 0:
        return z + w
    if k == 1:
        return w - z
    if k == 2:
        return w - W_MIN
    if k == 3:
        return g * w + x
    if k == 4:
        return g * w - x
    if k == 5:
        return g * w + y
    return g * w - y


@helper(inline="always")
def _lerp_row(dst, m, src, i, j, s):
    """Row m of dst = row i + s (row j - row i) of src (element by element)."""
    for c in range(src.shape[1]):
        dst[m, c] = src[i, c] + s * (src[j, c] - src[i, c])


@kernel(nogil=True)
def _outcodes_run(lo, hi, clip, g, oc):
    # Bit k of oc[i]: vertex i is outside clip plane k; vertices lo .. hi - 1.
    for i in range(lo, hi):
        code = 0
        for k in range(N_PLANES):
            if _plane_dist(clip, i, k, g) < 0.0:
                code |= 1 << k
        oc[i] = code


def _outcodes(clip, g):
    oc = np.zeros(clip.shape[0], np.int32)
    over_ranges(lambda lo, hi: _outcodes_run(lo, hi, clip, g, oc), clip.shape[0], run_count(clip.shape[0]))
    return oc


@kernel
def _count_outside(oc, tris):
    n_cross = 0
    n_out = 0
    for t in range(tris.shape[0]):
        o0, o1, o2 = oc[tris[t, 0]], oc[tris[t, 1]], oc[tris[t, 2]]
        if (o0 | o1 | o2) != 0:
            if (o0 & o1 & o2) == 0:
                n_cross += 1
            else:
                n_out += 1
    return n_cross, n_out


@kernel
def _clip_kernel(clip, attrs, tris, oc, n_cross, g):
    n_in = tris.shape[0]
    n_attr = attrs.shape[1]
    max_poly = 3 + N_PLANES
    new_clip = np.empty((n_cross * max_poly, 4))
    new_attr = np.empty((n_cross * max_poly, n_attr))
    new_bary = np.empty((n_cross * max_poly, 2))
    out_tris = np.empty((n_in + n_cross * (max_poly - 3), 3), np.int64)
    out_parent = np.empty(n_in + n_cross * (max_poly - 3), np.int64)
    # Two ping-pong polygon buffers, each row = 4 clip coords, the attributes, then the
    # barycentrics (b1, b2) relative to the input triangle's corners.
    nb = 4 + n_attr
    poly_a = np.empty((max_poly, nb + 2))
    poly_b = np.empty((max_poly, nb + 2))
    n_vert = clip.shape[0]
    nv_new = 0
    nt = 0
    for t in range(n_in):
        o0, o1, o2 = oc[tris[t, 0]], oc[tris[t, 1]], oc[tris[t, 2]]
        if (o0 & o1 & o2) != 0:
            continue
        if (o0 | o1 | o2) == 0:
            out_tris[nt, 0] = tris[t, 0]
            out_tris[nt, 1] = tris[t, 1]
            out_tris[nt, 2] = tris[t, 2]
            out_parent[nt] = t
            nt += 1
            continue
        for j in range(3):
            v = tris[t, j]
            for c in range(4):
                poly_a[j, c] = clip[v, c]
            for c in range(n_attr):
                poly_a[j, 4 + c] = attrs[v, c]
            poly_a[j, nb] = 1.0 if j == 1 else 0.0
            poly_a[j, nb + 1] = 1.0 if j == 2 else 0.0
        cnt = 3
        src, dst = poly_a, poly_b
        mask = o0 | o1 | o2
        for k in range(N_PLANES):
            if cnt == 0:
                break
            if not (mask >> k) & 1:
                continue
            m = 0
            for i in range(cnt):
                j = (i + 1) % cnt
                da = _plane_dist(src, i, k, g)
                db = _plane_dist(src, j, k, g)
                if da >= 0.0:
                    for c in range(src.shape[1]):
                        dst[m, c] = src[i, c]
                    m += 1
                if (da >= 0.0) != (db >= 0.0):
                    # Interpolate from the inside vertex so an edge shared by two triangles
                    # gets bit-identical new vertices whichever way it is walked.
                    if da >= 0.0:
                        _lerp_row(dst, m, src, i, j, da / (da - db))
                    else:
                        _lerp_row(dst, m, src, j, i, db / (db - da))
                    m += 1
            cnt = m
            src, dst = dst, src
        if cnt < 3:
            continue
        base = nv_new
        for i in range(cnt):
            for c in range(4):
                new_clip[nv_new, c] = src[i, c]
            for c in range(n_attr):
                new_attr[nv_new, c] = src[i, 4 + c]
            new_bary[nv_new, 0] = src[i, nb]
            new_bary[nv_new, 1] = src[i, nb + 1]
            nv_new += 1
        for i in range(1, cnt - 1):
            out_tris[nt, 0] = n_vert + base
            out_tris[nt, 1] = n_vert + base + i
            out_tris[nt, 2] = n_vert + base + i + 1
            out_parent[nt] = t
            nt += 1
    return new_clip[:nv_new], new_attr[:nv_new], new_bary[:nv_new], out_tris[:nt], out_parent[:nt]


def clip_triangles(clip, attrs, tris, width, height, *, barycentric=False):
    """Clip triangles to the view volume (near, far) and the guard band.

    Parameters
    ----------
    clip : numpy.ndarray, shape (N, 4), float64
        Clip coordinates of the vertices.
    attrs : numpy.ndarray, shape (N, K), float64
        Per-vertex attributes (varyings), interpolated linearly in clip space at new vertices.
    tris : numpy.ndarray, shape (M, 3), int64
        Vertex indices of the triangles.
    width, height : int
        Viewport size, for the guard band.
    barycentric : bool
        Also return the barycentrics of the new vertices (module docstring).

    Returns
    -------
    clip : numpy.ndarray, shape (N', 4)
        The input vertices followed by the vertices made by clipping.
    attrs : numpy.ndarray, shape (N', K)
    tris : numpy.ndarray, shape (M', 3), int64
        Surviving triangles in submission order (pieces of a clipped triangle replace it).
    parent : numpy.ndarray, shape (M',), int64
        Index of the input triangle each output triangle comes from.
    bary : numpy.ndarray, shape (N' - N, 2), float64
        Only with ``barycentric=True``: ``(b1, b2)`` of each new vertex ``N + i`` relative to
        its parent's corners.  An output triangle is a piece of a clipped one exactly when its
        vertices are new (``tris[t, 0] >= N``); the others are input triangles unchanged.
    """
    g = guard_band(width, height)
    oc = _outcodes(clip, g)
    n_cross, n_out = _count_outside(oc, tris)
    if n_cross == 0 and n_out == 0:
        out = clip, attrs, tris, np.arange(len(tris), dtype=np.int64)
        return out + (np.zeros((0, 2)),) if barycentric else out
    nc, na, nb, tris, parent = _clip_kernel(clip, attrs, tris, oc, n_cross, g)
    if len(nc):
        clip = np.concatenate([clip, nc])
        attrs = np.concatenate([attrs, na])
    return (clip, attrs, tris, parent, nb) if barycentric else (clip, attrs, tris, parent)

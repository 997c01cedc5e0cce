"""Visibility pass: per-sample depth, triangle id and barycentrics, for deferred shading.

A :class:`VisibilityBuffer` is the first half of a deferred renderer: :meth:`~VisibilityBuffer.draw`
runs triangles through the rasterizer's own pipeline stages (:func:`~.clipping.clip_triangles`,
:func:`~.viewport.window_coords`, :func:`~.triangle.bin_triangles`, then the tile kernel's exact
integer coverage, top-left rule and depth plane from :mod:`.raster`) and keeps, per *sample*, the
nearest fragment: nothing is shaded.  A shading pass then evaluates the material once per visible
sample from the triangle id and the barycentrics, however many triangles covered it.

Buffers (all top row first, like :class:`~.framebuffer.Framebuffer`; layout ``(S, H, W)``,
sample plane first, so ``buf.tri[0]`` is a plain image for ``samples=1``):

``depth`` : (S, H, W) float32
    Window z in [0, 1] of the visible fragment (``0.5 z_ndc + 0.5``, clamped like GL's depth
    write), cleared to 1.0; the test is LESS, as in ``rasterize(depth_buffer="z")``.
``tri`` : (S, H, W) int32
    Global triangle id of the visible fragment: ``tri_base + i`` for row ``i`` of the ``tris``
    passed to ``draw`` (clipping never changes it); -1 where nothing was drawn.
``bary`` : (S, H, W, 2) float32
    Perspective-correct barycentrics ``(b1, b2)`` of the sample relative to the *input*
    triangle's corners ``tris[i, 1]`` and ``tris[i, 2]`` (corner 0 weighs ``1 - b1 - b2``), also
    for the pieces of a triangle cut by the near plane or the guard band: an attribute ``A``
    given per vertex is ``A[t0] + b1 (A[t1] - A[t0]) + b2 (A[t2] - A[t0])`` at the sample, as in
    OpenGL's perspective-correct interpolation.  Undefined (0) where ``tri == -1``.

Sample positions, in 1/16 pixel from the pixel centre, x right and y *down* the image (the
convention Direct3D documents them in; :data:`SAMPLE_PATTERNS`):

``samples=1``
    The pixel centre: exactly today's rules, so coverage, depth and ids equal
    ``rasterize(..., return_ids=True)`` pixel for pixel.
``samples=4``
    The standard D3D10+/GL rotated grid ``(-2, -6), (6, -2), (-6, 2), (2, 6)``.
``samples=16``
    The D3D11 standard 16-sample pattern.

Samples are snapped to 1/256 pixel like the vertices, so coverage stays an exact integer edge
function per sample (no sample is ever covered twice by two triangles sharing an edge).  The
depth plane and barycentrics are evaluated at the sample position.

Alpha-tested (glTF MASK) draws pass an :class:`AlphaMask`: the fragment's base-colour alpha
(``base_alpha x vertex alpha x texture alpha``, sampled at the sample's own uv) is compared with
the cutoff and fragments below it are discarded before the depth test writes anything.

BLEND draws: composite one layer per draw, back to front.  For each draw, take
``layer = opaque.layer()`` (a new buffer whose depth starts as a *copy* of the opaque depth, so
the opaque buffer is left untouched) and ``layer.draw(...)``: each sample then holds the draw's
nearest fragment in front of the opaque surface (``tri == -1`` where none).  ``draw(...,
depth_write=False)`` tests against the depth without writing it: every passing fragment
overwrites ``tri`` and ``bary``, the last in submission order wins (GL with depth writes off).

Example
-------
>>> vb = VisibilityBuffer(640, 360, samples=4)                  # doctest: +SKIP
>>> vb.draw(clip, tris, 0, cull=CULL_BACK, front_ccw=True)     # doctest: +SKIP
>>> covered = vb.tri >= 0                     # doctest: +SKIP   (4, 360, 640) bool

Every tile belongs to one thread and draws its triangles in submission order, so the buffers do
not depend on the number of threads.  :attr:`VisibilityBuffer.points` gives the sample positions
within the pixel (x right, y down, in pixels from its top-left corner) for resolving.

numba's on-disk cache is keyed on this file; the inlined helpers come from :mod:`.raster` and
:mod:`.texture` (after editing only those, delete ``animkit/render/__pycache__/*.nb?``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import types
from numba.extending import overload

from .._jit import helper, kernel
from ..errors import RenderError
from .clipping import clip_triangles
from .framebuffer import _threads, _tile_order
from .raster import _ONE, _persp, _plane, _row_span, _tile_box, _tri_planes, _tri_rows
from .runs import over_chunks, run_count
from .texture import FILTERS, WRAPS, sample
from .triangle import CULL_BACK, CULL_FRONT, CULL_NONE, TILE, bin_triangles
from .viewport import window_coords

__all__ = ["VisibilityBuffer", "AlphaMask", "SAMPLE_PATTERNS", "CULL_NONE", "CULL_BACK", "CULL_FRONT"]

#: Sample offsets per pixel, ``(dx, dy)`` in 1/16 pixel from the centre, y down the image.
SAMPLE_PATTERNS = {
    1: ((0, 0),),
    4: ((-2, -6), (6, -2), (-6, 2), (2, 6)),
    16: ((1, 1), (-1, -3), (-3, 2), (4, -1), (-5, -2), (2, 5), (5, 3), (3, -5),
         (-2, 6), (0, -7), (-4, -6), (-6, 4), (-8, 0), (7, -4), (6, 7), (-7, -8)),
}


def _sample_points(samples):
    # (S, 2) int64 offsets from the pixel's lower-left corner in 1/256 pixel, GL window space
    # (y up): the image's y-down offsets flip sign.
    pat = np.array(SAMPLE_PATTERNS[samples], np.int64)
    return np.ascontiguousarray(np.stack([128 + 16 * pat[:, 0], 128 - 16 * pat[:, 1]], axis=1))


@dataclass
class AlphaMask:
    """Alpha test of a glTF MASK material, evaluated per sample in the visibility pass.

    Attributes
    ----------
    cutoff : float
        ``alphaCutoff``: fragments with alpha < cutoff are discarded.
    base_alpha : float
        ``baseColorFactor[3]``.
    vertex_alpha : numpy.ndarray, shape (N,), optional
        COLOR_0 alpha per vertex (None: 1).
    uv : numpy.ndarray, shape (N, 2), optional
        Base-colour texture coordinates (glTF convention), after any texture transform.
    texture : tuple, optional
        ``(texels, levels, lut)`` from :func:`animkit.render.texture.prepare_texture` (None: no
        texture; then ``uv`` is unused).  Only alpha is read.
    filter : {"nearest", "linear", "trilinear"}
        As in :func:`animkit.render.rasterize` (trilinear needs mipmapped levels).
    wrap : (str, str)
        Wrap modes for u and v (names or glTF codes).
    """

    cutoff: float = 0.5
    base_alpha: float = 1.0
    vertex_alpha: np.ndarray | None = None
    uv: np.ndarray | None = None
    texture: tuple | None = None
    filter: str = "linear"
    wrap: tuple = ("repeat", "repeat")


# --- stages of the tile kernel -------------------------------------------------------------

@helper(inline="always")
def _corner_bary(v, n_in, vbary):
    """(b1, b2) of vertex v relative to its input triangle (pieces of clipped triangles)."""
    return vbary[v - n_in, 0], vbary[v - n_in, 1]


@helper(inline="always")
def _corners(t, tris, swap, n_in, vbary):
    """Barycentrics of the kernel's corners (v0, v1, v2: counter-clockwise order) relative to
    the input triangle's corners 0, 1, 2."""
    if tris[t, 0] >= n_in:
        a0, c0 = _corner_bary(tris[t, 0], n_in, vbary)
        a1, c1 = _corner_bary(tris[t, 1], n_in, vbary)
        a2, c2 = _corner_bary(tris[t, 2], n_in, vbary)
    else:
        a0, c0, a1, c1, a2, c2 = 0.0, 0.0, 1.0, 0.0, 0.0, 1.0
    if swap[t]:
        a1, c1, a2, c2 = a2, c2, a1, c1
    return a0, c0, a1 - a0, c1 - c0, a2 - a0, c2 - c0


@kernel
def _interpolate(b1, b2, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2):
    """Perspective-correct barycentrics of the input triangle at screen barycentrics (b1, b2)."""
    q1, q2 = _persp(b1, b2, iw0, iw1, iw2)
    return a0 + q1 * da1 + q2 * da2, c0 + q1 * dc1 + q2 * dc2


@helper
def _depth(d0, dd1, dd2, b1, b2):
    """Window z of the plane at screen barycentrics (b1, b2), float32, clamped to [0, 1]."""
    d = np.float32(d0 + b1 * dd1 + b2 * dd2)
    return min(max(d, np.float32(0.0)), np.float32(1.0))


@helper(inline="always")
def _lerp3(x, i0, i1, i2, r1, r2, col):
    return x[i0, col] + r1 * (x[i1, col] - x[i0, col]) + r2 * (x[i2, col] - x[i0, col])


@kernel(inline="always")
def _alpha_passes(r1, r2, n1, n2, m1, m2, i0, i1, i2, muv, malpha, tex, levels, lut, mopt, mfopt):
    """The alpha test: base x vertex x texture alpha >= cutoff at input barycentrics (r1, r2);
    (n1, n2) and (m1, m2) are the barycentrics one pixel to the right and up (for the lod)."""
    a = mfopt[0] * _lerp3(malpha, i0, i1, i2, r1, r2, 0)
    if mopt[0]:
        u = _lerp3(muv, i0, i1, i2, r1, r2, 0)
        v = _lerp3(muv, i0, i1, i2, r1, r2, 1)
        lod = 0.0
        if mopt[1] == 2:
            tw, th = levels[0, 1], levels[0, 2]
            dux = (_lerp3(muv, i0, i1, i2, n1, n2, 0) - u) * tw
            dvx = (_lerp3(muv, i0, i1, i2, n1, n2, 1) - v) * th
            duy = (_lerp3(muv, i0, i1, i2, m1, m2, 0) - u) * tw
            dvy = (_lerp3(muv, i0, i1, i2, m1, m2, 1) - v) * th
            rho2 = max(dux * dux + dvx * dvx, duy * duy + dvy * dvy)
            if rho2 > 0.0:
                lod = 0.5 * math.log2(rho2)
        a *= sample(tex, levels, lut, u, v, lod, mopt[1], mopt[2], mopt[3])[3]
    return a >= mfopt[1]


def _alpha_test(mask, b1, b2, b1x, b1y, b2x, b2y, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2, r1, r2, i0, i1, i2):
    """Does the fragment at screen barycentrics (b1, b2), input barycentrics (r1, r2), pass the
    alpha test?  Always, when ``mask`` is None (resolved while compiling, see the overload)."""
    if mask is None:
        return True
    muv, malpha, tex, levels, lut, mopt, mfopt = mask
    # The input barycentrics one pixel to the right and up, for the texture's lod.
    n1, n2 = _interpolate(b1 + b1x, b2 + b2x, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2)
    m1, m2 = _interpolate(b1 + b1y, b2 + b2y, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2)
    return _alpha_passes(r1, r2, n1, n2, m1, m2, i0, i1, i2, muv, malpha, tex, levels, lut, mopt, mfopt)


def _wants_barycentrics(mask, bary):
    """Whether the fragment's input barycentrics are needed: for the alpha test or to store
    them.  A constant of the specialization (see the overload), so a buffer without
    barycentrics and without a mask computes none."""
    return not (mask is None and bary is None)


def _store_barycentrics(bary, smp, row, px, r1, r2):
    """``bary[smp, row, px] = (r1, r2)``; nothing when the buffer keeps no barycentrics."""
    if bary is not None:
        bary[smp, row, px, 0] = r1
        bary[smp, row, px, 1] = r2


# The three helpers above, specialized on whether their optional arguments are None: the None
# cases compile to constants (no sampler, no barycentric arithmetic), the others to the
# functions themselves (numba prunes their ``is None`` branches for typed arguments).

@overload(_alpha_test, inline="always")
def _alpha_test_impl(mask, b1, b2, b1x, b1y, b2x, b2y, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2, r1, r2, i0, i1,
                     i2):
    if isinstance(mask, types.NoneType):
        return lambda mask, b1, b2, b1x, b1y, b2x, b2y, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2, r1, r2, i0, i1, i2: True
    return _alpha_test


@overload(_wants_barycentrics, inline="always")
def _wants_barycentrics_impl(mask, bary):
    needed = not (isinstance(mask, types.NoneType) and isinstance(bary, types.NoneType))
    return lambda mask, bary: needed


@overload(_store_barycentrics, inline="always")
def _store_barycentrics_impl(bary, smp, row, px, r1, r2):
    if isinstance(bary, types.NoneType):
        return lambda bary, smp, row, px, r1, r2: None
    return _store_barycentrics


@helper
def _vis_tile(k, tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w, n_in, vbary,
              points, tri_base, write_depth, otris, mask, depth, tri_buf, bary):
    """Draw one tile's bin.  ``mask`` is None or the alpha test's arrays: two specializations,
    so that draws without an alpha test do not compile the texture sampler; ``bary`` None
    (a buffer without barycentrics) is a specialization too."""
    n_samples, height, width = depth.shape
    tx0, ty0, tx1, ty1 = _tile_box(k, (width + TILE - 1) // TILE, TILE, width, height)
    for s in range(tile_start[k], tile_start[k + 1]):
        t = tile_tris[s]
        v0, v1, v2, X0, Y0, X1, Y1, X2, Y2, x0, y0, b1x, b1y, b2x, b2y = _tri_planes(t, tris, swap, fx, fy, wx, wy)
        d0, dd1, dd2 = _plane(wz, v0, v1, v2)
        iw0, iw1, iw2 = inv_w[v0], inv_w[v1], inv_w[v2]
        a0, c0, da1, dc1, da2, dc2 = _corners(t, tris, swap, n_in, vbary)
        p = parent[t]
        gid = np.int32(tri_base + p)
        i0, i1, i2 = otris[p, 0], otris[p, 1], otris[p, 2]
        ya, yb, bx0, bx1, ia0, ia1, ia2 = _tri_rows(t, bbox, ty0, ty1, Y0, Y1, Y2)
        for py in range(ya, yb + 1):
            row = height - 1 - py
            for smp in range(n_samples):
                ox, oy = points[smp, 0], points[smp, 1]
                # Coverage: the exact span of this sample point on this row.
                lo, hi = _row_span(X0, Y0, X1, Y1, X2, Y2, ia0, ia1, ia2, bx0, bx1, py, ox, oy)
                lo = max(lo, tx0)
                hi = min(hi, tx1)
                fy_ = py + oy / _ONE - y0
                for px in range(lo, hi + 1):
                    fx_ = px + ox / _ONE - x0
                    b1 = b1x * fx_ + b1y * fy_
                    b2 = b2x * fx_ + b2y * fy_
                    # Depth test (LESS).
                    d = _depth(d0, dd1, dd2, b1, b2)
                    if not d < depth[smp, row, px]:
                        continue
                    if _wants_barycentrics(mask, bary):
                        r1, r2 = _interpolate(b1, b2, iw0, iw1, iw2, a0, c0, da1, dc1, da2, dc2)
                        # Alpha test (MASK materials).
                        if not _alpha_test(mask, b1, b2, b1x, b1y, b2x, b2y, iw0, iw1, iw2, a0, c0, da1, dc1, da2,
                                           dc2, r1, r2, i0, i1, i2):
                            continue
                        _store_barycentrics(bary, smp, row, px, r1, r2)
                    # Store.
                    if write_depth:
                        depth[smp, row, px] = d
                    tri_buf[smp, row, px] = gid


@kernel(nogil=True)
def _vis_tiles(lo, hi, order, tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w, n_in,
               vbary, points, tri_base, write_depth, otris, mask, depth, tri_buf, bary):
    # Tiles order[lo:hi], each drawing its bin in submission order (one thread per call).
    for k in range(lo, hi):
        _vis_tile(order[k], tile_start, tile_tris, tris, parent, swap, bbox, fx, fy, wx, wy, wz, inv_w, n_in,
                  vbary, points, tri_base, write_depth, otris, mask, depth, tri_buf, bary)


def _code(table, value, what):
    try:
        return table[value]
    except (KeyError, TypeError):
        raise RenderError(f"unknown {what} {value!r}; expected one of {sorted(map(str, table))}") from None


def _mask_inputs(mask, n):
    """The alpha test's kernel arrays ``(uv, vertex alpha, texels, levels, lut, mopt, mfopt)``
    from an AlphaMask, checked."""
    # mopt: has texture, filter, wrap s, wrap t.  mfopt: base alpha, cutoff.
    mopt = np.zeros(4, np.int64)
    mfopt = np.zeros(2)
    muv = np.zeros((1, 2))
    malpha = np.ones((max(n, 1), 1))
    tex, levels, lut = np.zeros(1, np.uint32), np.array([[0, 1, 1]], np.int64), np.zeros((2, 256))
    mfopt[:] = float(mask.base_alpha), float(mask.cutoff)
    if mask.vertex_alpha is not None:
        malpha = np.asarray(mask.vertex_alpha, np.float64).reshape(-1, 1)
        if malpha.shape[0] != n:
            raise RenderError(f"mask.vertex_alpha must have shape (N={n},), got {malpha.shape[:1]}")
    if mask.texture is not None:
        if mask.uv is None:
            raise RenderError("an AlphaMask with a texture needs uv")
        muv = np.ascontiguousarray(mask.uv, np.float64)
        if muv.shape != (n, 2):
            raise RenderError(f"mask.uv must have shape (N={n}, 2), got {muv.shape}")
        tex, levels, lut = mask.texture
        wrap = (mask.wrap, mask.wrap) if isinstance(mask.wrap, (str, int)) else mask.wrap
        mopt[:4] = 1, _code(FILTERS, mask.filter, "filter"), _code(WRAPS, wrap[0], "wrap"), _code(WRAPS, wrap[1], "wrap")
    return muv, np.ascontiguousarray(malpha), tex, levels, lut, mopt, mfopt


class VisibilityBuffer:
    """Per-sample depth, triangle id and barycentrics (see the module docstring).

    Parameters
    ----------
    width, height : int
        Size in pixels.
    samples : {1, 4, 16}
        Samples per pixel (:data:`SAMPLE_PATTERNS`).
    threads : int, optional
        numba threads for the tile kernel (None: numba's setting); results do not depend on it.
    barycentrics : bool
        Keep :attr:`bary`.  False: depth and ids only (``bary`` is None), for a shading pass
        that evaluates barycentrics from the triangles itself, as animkit's does; the tile
        kernel then computes none (unless an alpha test needs them).

    Attributes
    ----------
    depth : numpy.ndarray, shape (S, H, W), float32
    tri : numpy.ndarray, shape (S, H, W), int32
    bary : numpy.ndarray, shape (S, H, W, 2), float32, or None
    points : numpy.ndarray, shape (S, 2), float64
        Sample positions within the pixel, in pixels from its top-left corner, x right, y down.
    """

    def __init__(self, width, height, samples=1, *, threads=None, barycentrics=True):
        width, height = int(width), int(height)
        if width <= 0 or height <= 0 or width * height > 1 << 28:
            raise RenderError(f"bad visibility buffer size {width}x{height}")
        if samples not in SAMPLE_PATTERNS:
            raise RenderError(f"samples must be one of {sorted(SAMPLE_PATTERNS)}, got {samples!r}")
        self.width, self.height, self.samples = width, height, int(samples)
        self.threads = threads
        self._points = _sample_points(self.samples)
        self.points = 0.5 + np.array(SAMPLE_PATTERNS[self.samples], np.float64) / 16.0
        self.depth = np.ones((self.samples, height, width), np.float32)
        self.tri = np.full((self.samples, height, width), -1, np.int32)
        self.bary = np.zeros((self.samples, height, width, 2), np.float32) if barycentrics else None

    def clear(self):
        """Reset every sample to empty (depth 1, id -1, barycentrics 0), as a new buffer starts:
        a frame loop reuses one buffer instead of faulting in fresh pages every frame."""
        self.depth.fill(1.0)
        self.tri.fill(-1)
        if self.bary is not None:
            self.bary.fill(0.0)

    def layer(self):
        """A new buffer of the same size and samples whose depth starts as a copy of this one's
        (for one BLEND draw in front of the opaque surface; this buffer is not changed)."""
        out = VisibilityBuffer(self.width, self.height, self.samples, threads=self.threads,
                               barycentrics=self.bary is not None)
        out.depth[...] = self.depth
        return out

    def draw(self, clip, tris, tri_base=0, *, cull=CULL_NONE, front_ccw=True, depth_write=True, mask=None):
        """Rasterize triangles into the buffer (nearest fragment per sample wins).

        Parameters
        ----------
        clip : array_like, shape (N, 4)
            Clip coordinates (OpenGL clip space, ``clip = mvp @ [x, y, z, 1]``).
        tris : array_like, shape (M, 3), int
            Vertex indices.
        tri_base : int
            Added to the row index of ``tris`` to give the ids written to :attr:`tri` (so many
            draws can share one buffer with distinct ids).
        cull : int or {None, "none", "back", "front"}
            Face culling (:data:`CULL_NONE`, :data:`CULL_BACK`, :data:`CULL_FRONT`).
        front_ccw : bool
            Counter-clockwise window-space triangles are front faces (glTF); False for
            clockwise (a mirroring model matrix).
        depth_write : bool
            False: test against :attr:`depth` without writing it (the last passing fragment
            overwrites ``tri`` and ``bary``).
        mask : AlphaMask, optional
            Discard fragments whose alpha is below the cutoff (glTF MASK).
        """
        clip = np.ascontiguousarray(clip, np.float64)
        if clip.ndim != 2 or clip.shape[1] != 4 or not np.all(np.isfinite(clip)):
            raise RenderError(f"clip must be a finite (N, 4) array, got shape {clip.shape}")
        n = clip.shape[0]
        tris = np.asarray(tris)
        if tris.size == 0:
            return
        if tris.ndim != 2 or tris.shape[1] != 3 or not np.issubdtype(tris.dtype, np.integer):
            raise RenderError(f"tris must be an (M, 3) integer array, got {tris.shape} {tris.dtype}")
        tris = np.ascontiguousarray(tris, np.int64)
        if tris.min() < 0 or tris.max() >= n:
            raise RenderError(f"tris must lie in [0, {n}), found [{tris.min()}, {tris.max()}]")
        if isinstance(cull, str) or cull is None:
            cull = _code({None: CULL_NONE, "none": CULL_NONE, "back": CULL_BACK, "front": CULL_FRONT}, cull, "cull")
        if int(tri_base) < 0 or int(tri_base) + len(tris) >= 2**31:
            raise RenderError(f"tri_base {tri_base} + {len(tris)} triangles does not fit int32 ids")
        W, H = self.width, self.height
        if mask is not None:
            _mask_inputs(mask, n)  # check it before anything is drawn
        clip2, _, tris2, parent, vbary = clip_triangles(clip, np.zeros((n, 0)), tris, W, H, barycentric=True)
        wv = window_coords(clip2, W, H)
        tile_start, tile_tris, swap, bbox = bin_triangles(tris2, wv.fx, wv.fy, W, H, int(cull), bool(front_ccw),
                                                          multisample=self.samples > 1)
        n_tiles = len(tile_start) - 1
        args = (_tile_order(n_tiles), tile_start, tile_tris, tris2, parent, swap, bbox, wv.fx, wv.fy, wv.x, wv.y,
                wv.z, wv.inv_w, n, np.ascontiguousarray(vbary, np.float64), self._points, int(tri_base),
                bool(depth_write), tris, None if mask is None else _mask_inputs(mask, n), self.depth, self.tri,
                self.bary)
        # Without a mask the kernel is specialized on None (compiled on first use, no sampler).
        # Tiles are dealt to threads one at a time, as they finish.
        with _threads(self.threads):
            over_chunks(lambda lo, hi: _vis_tiles(lo, hi, *args), n_tiles, run_count(n_tiles, 1))

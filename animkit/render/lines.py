"""Line and point primitives: one-pixel GL lines and points over the shaded surfaces.

glTF's POINTS, LINES, LINE_LOOP and LINE_STRIP primitives (decoded by the loader into
``Primitive.points`` and ``Primitive.lines``) are drawn after the opaque surfaces are shaded, as
three.js's GLTFLoader draws them: unlit (``LineBasicMaterial`` / ``PointsMaterial`` with
``sizeAttenuation`` off), coloured by the material's base colour factor times COLOR_0, one
pixel wide or large, depth-tested (LESS) against the visibility buffer and writing their depth
into it, so BLEND layers drawn later are hidden behind them too.  Alpha is 1 unless the
material is BLEND; then the colour is blended over the surface by it.

Rasterization (OpenGL 4.6, 14.4-14.5, without smoothing):

points
    Size 1: the pixel whose centre is within half a pixel of the point, with the left and top
    edges of that square inclusive (``(ceil(x) - 1, floor(y))`` in window coordinates); a
    point outside the near or far plane is dropped.
lines
    Clipped to the near and far planes in clip space, then the diamond-exit rule reduced to
    the columns (rows, for y-major lines) whose pixel centre lies in ``[start, end)`` along the
    major axis: one fragment per column, at the row the line crosses the column's centre in.
    Depth is interpolated linearly in window space (as GL does for lines), the colour
    perspective-correctly.

With several samples per pixel a fragment covers every sample that passes the depth test, and
the pixel is blended towards the line colour by the share of them (in linear light).  A
base-colour texture is not sampled on lines and points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .texture import linear_to_srgb, srgb_to_linear

__all__ = ["LineDraw", "draw_lines"]

_NEAR_EPS = 1e-12


@dataclass(frozen=True)
class LineDraw:
    """One line or point primitive (all its instances) ready to draw.

    Attributes
    ----------
    clip : ndarray, shape (N, 4)
        OpenGL clip coordinates.
    rgba : ndarray, shape (N, 4)
        Linear colour per vertex (base colour factor x COLOR_0; alpha 1 unless BLEND).
    segments : ndarray, shape (L, 2), int64
    points : ndarray, shape (P,), int64
    """

    clip: np.ndarray
    rgba: np.ndarray
    segments: np.ndarray
    points: np.ndarray


@njit(cache=True)
def _window(c, width, height):
    """Window x, y, z of a clip-space point (w > 0)."""
    iw = 1.0 / c[3]
    return (0.5 * c[0] * iw + 0.5) * width, (0.5 * c[1] * iw + 0.5) * height, 0.5 * c[2] * iw + 0.5


@njit(cache=True)
def _clip_segment(a, b):
    """Parameters (t0, t1) of the part of clip-space segment a -> b inside the near and far
    planes (-w <= z <= w, w > 0); t0 > t1 when none is."""
    t0, t1 = 0.0, 1.0
    for sign in (1.0, -1.0):
        da = a[3] + sign * a[2]  # >= 0 inside
        db = b[3] + sign * b[2]
        if da < 0.0 and db < 0.0:
            return 1.0, 0.0
        if da < 0.0:
            t0 = max(t0, da / (da - db))
        elif db < 0.0:
            t1 = min(t1, da / (da - db))
    return t0, t1


@njit(cache=True)
def _column(x):
    """The pixel column a point at window x covers: centres in [x - 1/2, x + 1/2), the left
    edge inclusive (GL's top-left rule), so a point on a pixel boundary takes the left one."""
    return int(np.ceil(x)) - 1


@njit(cache=True)
def _row(y):
    """The pixel row (window, y up) a point at window y covers: centres in (y - 1/2, y + 1/2],
    the top edge inclusive."""
    return int(np.floor(y))


@njit(cache=True)
def _fragment(px, py, z, r, g, b, a, depth, layer):
    """Depth-test one fragment at window pixel (px, py) on every sample and write the depth
    where it passes; the layer pixel takes its colour and the passing share of the samples
    (a later fragment there passed a nearer depth test, so it replaces the earlier one)."""
    n_samples, height, width = depth.shape
    if px < 0 or py < 0 or px >= width or py >= height:
        return
    row = height - 1 - py
    zf = np.float32(min(max(z, 0.0), 1.0))
    passed = 0
    for s in range(n_samples):
        if zf < depth[s, row, px]:
            depth[s, row, px] = zf
            passed += 1
    if passed:
        layer[row, px, 0], layer[row, px, 1], layer[row, px, 2], layer[row, px, 3] = r, g, b, a
        layer[row, px, 4] = passed / n_samples


@njit(cache=True)
def _segment(a, b, ca0, ca1, depth, layer):
    """One clipped segment from clip-space a to b (w > 0), colour ca0 at a and ca1 at b."""
    n_samples, height, width = depth.shape
    xa, ya, za = _window(a, width, height)
    xb, yb, zb = _window(b, width, height)
    iwa, iwb = 1.0 / a[3], 1.0 / b[3]
    dx, dy = xb - xa, yb - ya
    x_major = abs(dx) >= abs(dy)
    start, span = (xa, dx) if x_major else (ya, dy)
    if span == 0.0:
        return
    size = width if x_major else height
    # Pixel centres i + 0.5 in [start, end) along the major axis, inside the image, walked
    # from the start (later fragments win ties, as in GL's order).
    if span > 0:
        first, last, step = max(int(np.ceil(start - 0.5)), 0), min(int(np.ceil(start + span - 0.5)) - 1, size - 1), 1
    else:
        first, last, step = min(int(np.floor(start - 0.5)), size - 1), max(int(np.floor(start + span - 0.5)) + 1, 0), -1
    for i in range(first, last + step, step):
        t = (i + 0.5 - start) / span
        q = t * iwb / ((1.0 - t) * iwa + t * iwb)  # perspective-correct share of the far end
        z = za + t * (zb - za)
        r, g, bl, al = (ca0[0] + q * (ca1[0] - ca0[0]), ca0[1] + q * (ca1[1] - ca0[1]),
                        ca0[2] + q * (ca1[2] - ca0[2]), ca0[3] + q * (ca1[3] - ca0[3]))
        if x_major:
            _fragment(i, _row(ya + t * dy), z, r, g, bl, al, depth, layer)
        else:
            _fragment(_column(xa + t * dx), i, z, r, g, bl, al, depth, layer)


@njit(cache=True, nogil=True)
def _rasterize(clip, rgba, segments, points, depth, layer):
    """Every point, then every segment, in order, into ``layer`` (H, W, 5): linear RGBA and
    the covered share of the pixel's samples (0: nothing drawn)."""
    n_samples, height, width = depth.shape
    for k in range(points.shape[0]):
        v = points[k]
        c = clip[v]
        if c[3] <= _NEAR_EPS or c[2] < -c[3] or c[2] > c[3]:
            continue
        x, y, z = _window(c, width, height)
        _fragment(_column(x), _row(y), z, rgba[v, 0], rgba[v, 1], rgba[v, 2], rgba[v, 3], depth, layer)
    for k in range(segments.shape[0]):
        ia, ib = segments[k, 0], segments[k, 1]
        a, b = clip[ia], clip[ib]
        t0, t1 = _clip_segment(a, b)
        if t0 > t1:
            continue
        ca, cb = a + t0 * (b - a), a + t1 * (b - a)
        if ca[3] <= _NEAR_EPS or cb[3] <= _NEAR_EPS:
            continue
        # the colour at the clipped ends: linear in the clip-space parameter
        _segment(ca, cb, rgba[ia] + t0 * (rgba[ib] - rgba[ia]), rgba[ia] + t1 * (rgba[ib] - rgba[ia]), depth, layer)


def draw_lines(lines, depth, out):
    """Draw line and point primitives onto a shaded frame (in place).

    Parameters
    ----------
    lines : list of LineDraw
    depth : ndarray, shape (S, H, W), float32
        The visibility buffer's depth (window z, top row first); fragments that pass write it.
    out : ndarray, shape (H, W, 4), uint8
        The shaded, sRGB-encoded frame.
    """
    if not lines:
        return
    layer = np.zeros(out.shape[:2] + (5,))
    for d in lines:
        _rasterize(d.clip, d.rgba, d.segments, d.points, depth, layer)
    rows, cols = np.nonzero(layer[..., 4] > 0)
    f = layer[rows, cols]
    # over the shaded pixel by the covered share times alpha (1 unless the material blends)
    w = f[:, 4:5] * np.clip(f[:, 3:4], 0.0, 1.0)
    old = out[rows, cols].astype(np.float64) / 255.0
    old[:, :3] = srgb_to_linear(old[:, :3])
    rgb = np.clip(f[:, :3], 0.0, 1.0) * w + old[:, :3] * (1.0 - w)
    alpha = w + old[:, 3:] * (1.0 - w)
    out[rows, cols, :3] = np.floor(linear_to_srgb(rgb) * 255.0 + 0.5).astype(np.uint8)
    out[rows, cols, 3] = np.floor(alpha[:, 0] * 255.0 + 0.5).astype(np.uint8)

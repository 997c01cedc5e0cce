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
    Size 1: the pixel whose centre is within half a pixel of the point, with the left and
    lower edges of that square inclusive (``(ceil(x) - 1, ceil(y) - 1)`` in window
    coordinates, y up); a point outside the near or far plane is dropped.
lines
    Clipped to the near and far planes in clip space, taken to window space like triangle
    corners (:func:`~animkit.render.viewport.window_coords`), then the diamond-exit rule
    reduced to the columns (rows, for y-major lines) whose pixel centre lies in ``[start,
    end)`` along the major axis: one fragment per column, at the row the line crosses the
    column's centre in (the points' rule for that row).  Depth is interpolated linearly in
    window space (as GL does for lines), the colour perspective-correctly.

Line ends and points are snapped to 1/16 pixel (:data:`_SUBPIXELS`).  With several samples
per pixel a fragment covers every sample that passes the depth test, and the pixel is blended
towards the line colour by the share of them (in linear light).  A base-colour texture is not
sampled on lines and points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import helper, kernel
from .texture import linear_to_srgb, srgb_to_linear
from .viewport import window_coords

__all__ = ["LineDraw", "draw_lines"]

#: Sub-pixel grid of line and point positions: 1/16 pixel, what Chromium's WebGL
#: (SwiftShader, three.js's reference here) snaps them to; GL leaves it to the implementation.
_SUBPIXELS = 16.0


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


def _clip_segments(clip, rgba, segments):
    """The parts of the segments inside the near and far planes (-w <= z <= w), in clip space.

    Returns ``(ends, colours)``: ``(L', 2, 4)`` clip coordinates of the kept parts' ends and
    their colours (linear in the clip-space parameter, like the position).
    """
    a, b = clip[segments[:, 0]], clip[segments[:, 1]]
    t0, t1 = np.zeros(len(segments)), np.ones(len(segments))
    for sign in (1.0, -1.0):  # near (w + z >= 0), far (w - z >= 0)
        da, db = a[:, 3] + sign * a[:, 2], b[:, 3] + sign * b[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            cut = da / (da - db)
        t0 = np.where((da < 0) & (db >= 0), np.maximum(t0, cut), t0)
        t1 = np.where((db < 0) & (da >= 0), np.minimum(t1, cut), t1)
        t1 = np.where((da < 0) & (db < 0), -1.0, t1)
    keep = t0 <= t1
    t = np.stack([t0[keep], t1[keep]], axis=1)[..., None]  # (L', 2, 1)
    a, b = a[keep][:, None], b[keep][:, None]
    ca, cb = rgba[segments[keep, 0]][:, None], rgba[segments[keep, 1]][:, None]
    ends, colours = a + t * (b - a), ca + t * (cb - ca)
    ok = (ends[..., 3] > 0).all(axis=1)
    return np.ascontiguousarray(ends[ok]), np.ascontiguousarray(colours[ok])


def _window_points(clip, width, height):
    """``(N, 4)`` window x, y (snapped to :data:`_SUBPIXELS`), z and 1 / w."""
    wv = window_coords(clip, width, height)
    return np.ascontiguousarray(np.stack([np.rint(wv.x * _SUBPIXELS) / _SUBPIXELS,
                                          np.rint(wv.y * _SUBPIXELS) / _SUBPIXELS, wv.z, wv.inv_w], axis=1))


@helper
def _column(x):
    """The pixel column a point at window x covers: centres in [x - 1/2, x + 1/2), the left
    edge inclusive, so a point on a pixel boundary takes the pixel on its left."""
    return int(np.ceil(x)) - 1


@helper
def _row(y):
    """The pixel row (window, y up) a point at window y covers: centres in [y - 1/2, y + 1/2),
    the lower edge inclusive (the top edge of the image's y-down rows)."""
    return int(np.ceil(y)) - 1


@helper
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


@helper
def _segment(a, b, ca0, ca1, depth, layer):
    """One segment between window points a and b (x, y, z, 1 / w), colour ca0 at a, ca1 at b."""
    n_samples, height, width = depth.shape
    xa, ya, za, iwa = a[0], a[1], a[2], a[3]
    dx, dy, dz = b[0] - xa, b[1] - ya, b[2] - za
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
        q = t * b[3] / ((1.0 - t) * iwa + t * b[3])  # perspective-correct share of the far end
        r, g, bl, al = (ca0[0] + q * (ca1[0] - ca0[0]), ca0[1] + q * (ca1[1] - ca0[1]),
                        ca0[2] + q * (ca1[2] - ca0[2]), ca0[3] + q * (ca1[3] - ca0[3]))
        if x_major:
            _fragment(i, _row(ya + t * dy), za + t * dz, r, g, bl, al, depth, layer)
        else:
            _fragment(_column(xa + t * dx), i, za + t * dz, r, g, bl, al, depth, layer)


@kernel(nogil=True)
def _rasterize(points, point_rgba, ends, end_rgba, depth, layer):
    """Every point, then every segment, in order, into ``layer`` (H, W, 5): linear RGBA and
    the covered share of the pixel's samples (0: nothing drawn).  ``points`` (P, 4) and
    ``ends`` (L, 2, 4) are window x, y, z and 1 / w."""
    for k in range(points.shape[0]):
        p = points[k]
        if p[2] < 0.0 or p[2] > 1.0 or not p[3] > 0.0:
            continue  # outside the near or far plane, or behind the eye
        _fragment(_column(p[0]), _row(p[1]), p[2], point_rgba[k, 0], point_rgba[k, 1], point_rgba[k, 2],
                  point_rgba[k, 3], depth, layer)
    for k in range(ends.shape[0]):
        _segment(ends[k, 0], ends[k, 1], end_rgba[k, 0], end_rgba[k, 1], depth, layer)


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
    n_samples, height, width = depth.shape
    layer = np.zeros(out.shape[:2] + (5,))
    for d in lines:
        ends, end_rgba = _clip_segments(d.clip, d.rgba, d.segments)
        points = _window_points(d.clip[d.points], width, height)
        ends = _window_points(ends.reshape(-1, 4), width, height).reshape(-1, 2, 4)
        _rasterize(points, np.ascontiguousarray(d.rgba[d.points]), ends, end_rgba, depth, layer)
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

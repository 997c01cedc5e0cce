"""Perspective divide, viewport transform and sub-pixel snapping.

Window space is OpenGL's: origin at the lower left, pixel centres at half-integers, depth
``z_w = 0.5 z_ndc + 0.5`` in [0, 1].  The arithmetic follows Mesa llvmpipe so the two agree
pixel for pixel: float32 ``x * (1 / w)``, then one fused ``x_ndc * scale + offset`` rounded
once to float32, then snapping to 1/256 pixel with round-half-even.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SUBPIXEL_BITS", "WindowVertices", "window_coords"]

#: Sub-pixel precision of the snapped vertex positions (1/256 pixel).
SUBPIXEL_BITS = 8


@dataclass
class WindowVertices:
    """Window-space vertices, shape (N,) each.

    Attributes
    ----------
    x, y : numpy.ndarray, float64
        Unsnapped window coordinates (float32 values), used for the depth and attribute planes.
    z : numpy.ndarray, float64
        Window depth ``0.5 z_ndc + 0.5`` (a float32 value).
    inv_w : numpy.ndarray, float64
        ``1 / w_clip``, for perspective-correct interpolation.
    fx, fy : numpy.ndarray, int64
        Snapped coordinates in 1/256 pixel, for the exact integer edge functions.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    inv_w: np.ndarray
    fx: np.ndarray
    fy: np.ndarray


def _fused(a32, scale, offset):
    # float32 * float32 is exact in float64, so one rounding to float32 emulates an FMA.
    return (a32.astype(np.float64) * scale + offset).astype(np.float32)


def window_coords(clip, width, height):
    """Divide by w, map NDC to the viewport ``(0, 0, width, height)`` and snap.

    Parameters
    ----------
    clip : numpy.ndarray, shape (N, 4), float64
        Clip coordinates.  Vertices with ``w <= 0`` or far outside the guard band give
        meaningless (but finite) values; clipping guarantees no triangle uses them.
    width, height : int
        Viewport size in pixels.

    Returns
    -------
    WindowVertices
    """
    c = clip.astype(np.float32)
    w = c[:, 3]
    with np.errstate(all="ignore"):
        inv = np.float32(1.0) / w
        nx, ny, nz = c[:, 0] * inv, c[:, 1] * inv, c[:, 2] * inv
        xw = _fused(nx, 0.5 * width, 0.5 * width)
        yw = _fused(ny, 0.5 * height, 0.5 * height)
        zw = _fused(nz, 0.5, 0.5)
        ok = np.isfinite(xw) & np.isfinite(yw) & np.isfinite(zw) & (clip[:, 3] > 0)
        ok &= (np.abs(xw) < 2.0**20) & (np.abs(yw) < 2.0**20)
        xw = np.where(ok, xw, 0.0).astype(np.float64)
        yw = np.where(ok, yw, 0.0).astype(np.float64)
        zw = np.where(ok, zw, 0.0).astype(np.float64)
        inv_w = np.where(ok, 1.0 / np.where(ok, clip[:, 3], 1.0), 0.0)
    one = float(1 << SUBPIXEL_BITS)
    fx = np.rint(xw * one).astype(np.int64)
    fy = np.rint(yw * one).astype(np.int64)
    return WindowVertices(xw, yw, zw, inv_w, fx, fy)

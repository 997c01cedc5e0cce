"""Perspective divide, viewport transform and sub-pixel snapping.

Window space is OpenGL's: origin at the lower left, pixel centres at half-integers, depth
``z_w = 0.5 z_ndc + 0.5`` in [0, 1].  The arithmetic follows Mesa llvmpipe so the two agree
pixel for pixel: float32 ``x * (1 / w)``, then one fused ``x_ndc * scale + offset`` rounded
once to float32, then snapping to 1/256 pixel with round-half-even.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from .runs import over_ranges, run_count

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


@kernel(nogil=True)
def _window_run(lo, hi, clip, width, height, xw, yw, zw, inv_w, fx, fy):
    # Vertices lo .. hi - 1; the outputs start zeroed (w <= 0 or far outside stay zero).
    sx, sy = 0.5 * width, 0.5 * height
    one = float(1 << SUBPIXEL_BITS)
    for i in range(lo, hi):
        w64 = clip[i, 3]
        if not w64 > 0.0:
            continue
        w = np.float32(w64)
        inv = np.float32(1.0) / w
        nx = np.float32(clip[i, 0]) * inv
        ny = np.float32(clip[i, 1]) * inv
        nz = np.float32(clip[i, 2]) * inv
        # float32 * float32 is exact in float64, so one rounding to float32 emulates an FMA.
        x = np.float64(np.float32(np.float64(nx) * sx + sx))
        y = np.float64(np.float32(np.float64(ny) * sy + sy))
        z = np.float64(np.float32(np.float64(nz) * 0.5 + 0.5))
        if not (abs(x) < 2.0**20 and abs(y) < 2.0**20 and abs(z) < 2.0**20):
            continue
        xw[i], yw[i], zw[i] = x, y, z
        inv_w[i] = 1.0 / w64
        fx[i] = np.int64(np.rint(x * one))
        fy[i] = np.int64(np.rint(y * one))


def window_coords(clip, width, height):
    """Divide by w, map NDC to the viewport ``(0, 0, width, height)`` and snap.

    Parameters
    ----------
    clip : numpy.ndarray, shape (N, 4), float64
        Clip coordinates.  Vertices with ``w <= 0`` or far outside the guard band get zeros;
        clipping guarantees that no drawn triangle uses them.
    width, height : int
        Viewport size in pixels.

    Returns
    -------
    WindowVertices
    """
    clip = np.ascontiguousarray(clip, np.float64)
    n = clip.shape[0]
    out = [np.zeros(n) for _ in range(4)] + [np.zeros(n, np.int64) for _ in range(2)]
    over_ranges(lambda lo, hi: _window_run(lo, hi, clip, float(width), float(height), *out), n, run_count(n))
    return WindowVertices(*out)

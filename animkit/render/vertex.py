"""Vertex stage: object-space positions to OpenGL clip coordinates.

Column vectors (``clip = mvp @ [x, y, z, 1]``), OpenGL clip space (z in [-w, w]).
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..errors import RenderError
from .runs import over_ranges, run_count

__all__ = ["clip_coords"]


def clip_coords(positions, mvp):
    """Transform positions to homogeneous clip coordinates.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Object-space vertex positions.
    mvp : array_like, shape (4, 4)
        Model-view-projection matrix, column-vector convention ``clip = mvp @ [x, y, z, 1]``,
        indexed ``mvp[row, col]``.

    Returns
    -------
    numpy.ndarray, shape (N, 4), float64
        Clip coordinates ``(x, y, z, w)``.
    """
    p = np.asarray(positions, dtype=np.float64)
    m = np.asarray(mvp, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise RenderError(f"positions must have shape (N, 3), got {p.shape}")
    if m.shape != (4, 4):
        raise RenderError(f"mvp must have shape (4, 4), got {m.shape}")
    if not np.all(np.isfinite(p)) or not np.all(np.isfinite(m)):
        raise RenderError("positions and mvp must be finite")
    p, m = np.ascontiguousarray(p), np.ascontiguousarray(m)
    out = np.empty((p.shape[0], 4))
    over_ranges(lambda lo, hi: _transform(lo, hi, p, m, out), p.shape[0], run_count(p.shape[0]))
    return out


@kernel(nogil=True)
def _transform(lo, hi, p, m, out):
    # Rows lo .. hi - 1.
    for i in range(lo, hi):
        x, y, z = p[i, 0], p[i, 1], p[i, 2]
        for r in range(4):
            out[i, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]

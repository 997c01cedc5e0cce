"""Triangle setup: face culling, pixel bounding boxes and binning to screen tiles.

Works on the snapped window coordinates (1/256 pixel, OpenGL window space, origin lower
left).  The signed snapped area decides both degeneracy (zero area: not drawn, as in GL) and
winding: positive area is counter-clockwise.  Each kept triangle is recorded in the bin of
every tile its pixel bounding box touches, in submission order, so that the tile kernel can
draw a tile's triangles in the same order a sequential rasterizer would.  Big meshes are set up
and binned in parallel (consecutive runs of triangles, one per thread, with per-run offsets in
each bin), with the same output as a serial pass.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .runs import in_parallel, run_count

__all__ = ["TILE", "CULL_NONE", "CULL_BACK", "CULL_FRONT", "bin_triangles"]

#: Tile edge in pixels.  A multiple of 16 so that "span16" anchors never straddle a tile.
TILE = 64
CULL_NONE, CULL_BACK, CULL_FRONT = 0, 1, 2

_HALF = 128  # pixel centre offset in 1/256 pixel
_ONE = 256
#: Fewest triangles per parallel run of the binner.
_CHUNK_MIN = 16384


@kernel(inline="always")
def _setup(t, tris, fx, fy, cull, front_ccw, width, height, reach, bbox, swap):
    """Cull one triangle and store its pixel bounding box and winding; False when not drawn."""
    a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
    x0, y0, x1, y1, x2, y2 = fx[a], fy[a], fx[b], fy[b], fx[c], fy[c]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if area == 0:
        return False
    ccw = area > 0
    front = ccw == front_ccw
    if (cull == CULL_BACK and not front) or (cull == CULL_FRONT and front):
        return False
    # Pixel px is a candidate when one of its sample points 256 px + [lo, hi] lies within
    # [min, max] (lo = hi = 128: the centre).
    lo, hi = reach
    px0 = max(-((hi - min(x0, x1, x2)) // _ONE), 0)
    px1 = min((max(x0, x1, x2) - lo) // _ONE, width - 1)
    py0 = max(-((hi - min(y0, y1, y2)) // _ONE), 0)
    py1 = min((max(y0, y1, y2) - lo) // _ONE, height - 1)
    if px0 > px1 or py0 > py1:
        return False
    bbox[t, 0], bbox[t, 1], bbox[t, 2], bbox[t, 3] = px0, px1, py0, py1
    swap[t] = 0 if ccw else 1
    return True


@kernel(nogil=True)
def _count_run(lo, hi, tris, fx, fy, cull, front_ccw, width, height, reach, bbox, swap, kept, counts):
    """Set up triangles lo .. hi - 1 and count them in every tile their box touches."""
    tiles_x = (width + TILE - 1) // TILE
    for t in range(lo, hi):
        if _setup(t, tris, fx, fy, cull, front_ccw, width, height, reach, bbox, swap):
            kept[t] = True
            for ty in range(bbox[t, 2] // TILE, bbox[t, 3] // TILE + 1):
                for tx in range(bbox[t, 0] // TILE, bbox[t, 1] // TILE + 1):
                    counts[ty * tiles_x + tx] += 1


@kernel(nogil=True)
def _fill_run(lo, hi, width, bbox, kept, fill, tile_tris):
    """Write triangles lo .. hi - 1 into their tiles' slots from ``fill`` on, in order."""
    tiles_x = (width + TILE - 1) // TILE
    for t in range(lo, hi):
        if not kept[t]:
            continue
        for ty in range(bbox[t, 2] // TILE, bbox[t, 3] // TILE + 1):
            for tx in range(bbox[t, 0] // TILE, bbox[t, 1] // TILE + 1):
                k = ty * tiles_x + tx
                tile_tris[fill[k]] = t
                fill[k] += 1


@kernel
def _run_offsets(counts):
    """Exclusive prefix sums over (tile, run): bin k holds runs 0, 1, ... in order.  Turns
    counts into each run's first slot per tile; returns tile_start."""
    n_runs, n_tiles = counts.shape
    tile_start = np.zeros(n_tiles + 1, np.int64)
    total = 0
    for k in range(n_tiles):
        tile_start[k] = total
        for r in range(n_runs):
            c = counts[r, k]
            counts[r, k] = total
            total += c
    tile_start[n_tiles] = total
    return tile_start


def bin_triangles(tris, fx, fy, width, height, cull=CULL_NONE, front_ccw=True, *, multisample=False):
    """Cull triangles and bin the survivors to screen tiles.

    Parameters
    ----------
    tris : numpy.ndarray, shape (M, 3), int64
        Vertex indices.
    fx, fy : numpy.ndarray, shape (N,), int64
        Snapped window coordinates in 1/256 pixel (OpenGL window space, y up).
    width, height : int
        Framebuffer size.
    cull : int
        ``CULL_NONE``, ``CULL_BACK`` or ``CULL_FRONT``.
    front_ccw : bool
        True when counter-clockwise window-space triangles are front faces (glTF), False
        for clockwise (``front_face="cw"`` or a model matrix with negative determinant).
    multisample : bool
        Bounding boxes cover every pixel with a point of the triangle anywhere in its square
        (for sample positions off the centre), instead of the pixels whose centre it may cover.

    Returns
    -------
    tile_start : numpy.ndarray, shape (n_tiles + 1,), int64
        Bin ``k`` is ``tile_tris[tile_start[k]:tile_start[k + 1]]``; tiles are row-major from
        the lower left.
    tile_tris : numpy.ndarray, int32
        Triangle indices, ascending (submission order) within each bin.
    swap : numpy.ndarray, shape (M,), uint8
        1 when vertices 1 and 2 must be swapped to make the triangle counter-clockwise.
    bbox : numpy.ndarray, shape (M, 4), int32
        Pixel bounding box ``(x0, x1, y0, y1)``, inclusive, clamped to the framebuffer
        (only meaningful for binned triangles).
    """
    reach = (0, _ONE - 1) if multisample else (_HALF, _HALF)
    # One run per thread for big meshes; small ones are not worth waking threads for.
    n_runs = run_count(len(tris), _CHUNK_MIN)
    return _bin(tris, fx, fy, int(cull), bool(front_ccw), int(width), int(height), reach, n_runs)


def _bin(tris, fx, fy, cull, front_ccw, width, height, reach, n_runs):
    """The binner, with the triangles cut into ``n_runs`` consecutive runs.

    Each run (a task of its own) sets up its triangles and counts them per tile; the counts
    become per-run offsets in every bin (runs in order), and each run fills its slots in
    order — so every bin lists its triangles in submission order, however many runs.
    """
    tris = np.ascontiguousarray(tris, np.int64)
    n = len(tris)
    n_tiles = ((width + TILE - 1) // TILE) * ((height + TILE - 1) // TILE)
    bbox = np.zeros((n, 4), np.int32)
    swap = np.zeros(n, np.uint8)
    kept = np.zeros(n, np.bool_)
    counts = np.zeros((n_runs, n_tiles), np.int64)
    step = -(-n // n_runs)
    in_parallel(lambda r: _count_run(r * step, min(n, (r + 1) * step), tris, fx, fy, cull, front_ccw, width,
                                     height, reach, bbox, swap, kept, counts[r]), n_runs)
    tile_start = _run_offsets(counts)
    tile_tris = np.empty(tile_start[-1], np.int32)
    in_parallel(lambda r: _fill_run(r * step, min(n, (r + 1) * step), width, bbox, kept, counts[r], tile_tris),
                n_runs)
    return tile_start, tile_tris, swap, bbox

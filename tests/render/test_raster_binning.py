"""Triangle setup and binning: the parallel binner against a plain NumPy oracle, for any
number of parallel runs; the other parallel runs (vertex, outcodes, window) against one run."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from animkit.render.clipping import _outcodes, guard_band
from animkit.render.triangle import CULL_BACK, CULL_NONE, TILE, _bin
from animkit.render.vertex import clip_coords
from animkit.render.viewport import window_coords


def _oracle(tris, fx, fy, cull, width, height):
    # Signed snapped area, culling, pixel-centre bounding boxes, then every overlapped tile's
    # list in submission order.
    x, y = fx[tris], fy[tris]
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    keep = area != 0
    if cull == CULL_BACK:
        keep &= area > 0
    px0 = np.maximum(np.ceil((x.min(1) - 128) / 256), 0).astype(int)
    px1 = np.minimum(np.floor((x.max(1) - 128) / 256), width - 1).astype(int)
    py0 = np.maximum(np.ceil((y.min(1) - 128) / 256), 0).astype(int)
    py1 = np.minimum(np.floor((y.max(1) - 128) / 256), height - 1).astype(int)
    keep &= (px0 <= px1) & (py0 <= py1)
    tiles_x = -(-width // TILE)
    bins = [[] for _ in range(tiles_x * -(-height // TILE))]
    for t in np.flatnonzero(keep):
        for ty in range(py0[t] // TILE, py1[t] // TILE + 1):
            for tx in range(px0[t] // TILE, px1[t] // TILE + 1):
                bins[ty * tiles_x + tx].append(t)
    return bins, keep, np.stack([px0, px1, py0, py1], 1), (area < 0).astype(np.uint8)


@pytest.mark.parametrize("n_chunks", [1, 2, 3, 7])
@pytest.mark.parametrize("cull", [CULL_NONE, CULL_BACK])
def test_bins_list_triangles_in_submission_order_whatever_the_runs(n_chunks, cull):
    rng = np.random.default_rng(n_chunks + 10 * cull)
    W, H, n = 300, 200, 1500
    centre = rng.uniform([-20, -20], [W + 20, H + 20], (n, 1, 2))
    pts = centre + rng.normal(0, 15, (n, 3, 2))
    pts[::17] = pts[::17, :1]  # some degenerate (zero-area) triangles
    fx = np.rint(pts[..., 0].reshape(-1) * 256).astype(np.int64)
    fy = np.rint(pts[..., 1].reshape(-1) * 256).astype(np.int64)
    tris = np.arange(3 * n, dtype=np.int64).reshape(n, 3)
    tile_start, tile_tris, swap, bbox = _bin(tris, fx, fy, cull, True, W, H, (128, 128), n_chunks)
    bins, keep, box, cw = _oracle(tris, fx, fy, cull, W, H)
    assert len(tile_start) == len(bins) + 1
    for k, expected in enumerate(bins):
        np.testing.assert_array_equal(tile_tris[tile_start[k]:tile_start[k + 1]], expected)
    np.testing.assert_array_equal(bbox[keep], box[keep])
    np.testing.assert_array_equal(swap[keep], cw[keep])
    assert keep.sum() > n // 3 and sum(map(len, bins)) > keep.sum()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_vertex_runs_give_the_same_arrays_on_one_and_two_threads():
    rng = np.random.default_rng(5)
    pos = rng.normal(0, 2, (150_000, 3))  # > 2 runs' minimum, so two threads split it
    mvp = np.array([[1.2, 0, 0.1, 0], [0, 1.5, 0, 0.2], [0, 0, -1.1, -0.3], [0, 0, -1, 3]])
    old = numba.get_num_threads()
    results = []
    try:
        for n in (1, 2):
            numba.set_num_threads(n)
            clip = clip_coords(pos, mvp)
            wv = window_coords(clip, 640, 360)
            results.append([clip, _outcodes(clip, guard_band(640, 360)), wv.x, wv.y, wv.z, wv.inv_w, wv.fx, wv.fy])
    finally:
        numba.set_num_threads(old)
    for a, b in zip(*results):
        np.testing.assert_array_equal(a, b)
    # The transform itself, independently.
    np.testing.assert_allclose(results[0][0], np.c_[pos, np.ones(len(pos))] @ mvp.T, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dtype", [np.uint32, np.int64, np.int16])
def test_indices_are_widened_and_range_checked_over_every_run(dtype):
    # 300k triangles: one run per thread (several where there are cores), the bad index in the last.
    from animkit.errors import RenderError
    from animkit.render import rasterize
    from animkit.render.framebuffer import _int64_indices

    rng = np.random.default_rng(5)
    n = 3000
    tris = rng.integers(0, n, (300_000, 3)).astype(dtype)
    wide, lo, hi = _int64_indices(tris)
    assert wide.dtype == np.int64 and np.array_equal(wide, tris.astype(np.int64))
    assert (lo, hi) == (int(tris.min()), int(tris.max()))
    assert _int64_indices(np.zeros((0, 3), dtype))[1:] == (0, -1)
    pos = rng.uniform(-1, 1, (n, 3))
    for bad in (n, -1) if np.issubdtype(dtype, np.signedinteger) else (n,):
        t = tris.copy()
        t[-1, 2] = bad
        with pytest.raises(RenderError, match=rf"indices must lie in \[0, {n}\)"):
            rasterize(positions=pos, indices=t, mvp=np.eye(4), width=32, height=32, threads=2)

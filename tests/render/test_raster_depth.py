"""Depth buffers: window z, W-buffer eye depth, reversed-Z precision."""

from __future__ import annotations

import numpy as np

from animkit.render import Framebuffer, rasterize
from raster_scenes import perspective, pixel_rays

W, H = 64, 48


def _tilted_plane():
    # A plane through (0, 0, -5) tilted about x and y, filling the view.
    n = np.array([0.3, 0.4, 1.0])
    n /= np.linalg.norm(n)
    u = np.cross(n, [0, 1, 0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    c = np.array([0, 0, -5.0])
    pos = np.array([c + 8 * (-u - v), c + 8 * (u - v), c + 8 * (u + v), c + 8 * (-u + v)])
    return pos, np.array([[0, 1, 2], [0, 2, 3]]), n, c


def _eye_depth(mvp, n, c):
    o, d = pixel_rays(mvp, W, H)
    t = ((c - o) @ n) / (d @ n)
    return -(o + t[..., None] * d)[..., 2]  # view = identity: eye depth is -z


def test_z_buffer_is_window_depth_of_the_visible_surface():
    near, far = 0.5, 50.0
    mvp = perspective(np.radians(60), W / H, near, far)
    pos, idx, n, c = _tilted_plane()
    f = rasterize(pos, idx, mvp, W, H)
    ze = -_eye_depth(mvp, n, c)
    z_ndc = ((far + near) / (near - far) * ze + 2 * far * near / (near - far)) / -ze
    np.testing.assert_allclose(f.depth, 0.5 * z_ndc + 0.5, atol=2e-6)
    np.testing.assert_array_equal(f.depth_raw, f.depth)


def test_w_buffer_holds_eye_depth():
    mvp = perspective(np.radians(60), W / H, 0.5, 50.0)
    pos, idx, n, c = _tilted_plane()
    f = rasterize(pos, idx, mvp, W, H, depth_buffer="w")
    np.testing.assert_allclose(f.depth_raw, _eye_depth(mvp, n, c), rtol=1e-5)
    ref = rasterize(pos, idx, mvp, W, H)
    np.testing.assert_allclose(f.depth, ref.depth, atol=1e-7)  # frame.depth stays window z


def test_empty_pixels_per_depth_mode():
    pos = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0, 0.5, 0]], float)
    for mode, empty in (("z", 1.0), ("w", np.inf), ("reversed", 0.0)):
        f = rasterize(pos, np.array([[0, 1, 2]]), np.eye(4), W, H, depth_buffer=mode)
        assert f.depth[0, 0] == 1.0 and f.depth_raw[0, 0] == empty
        assert f.depth[H // 2, W // 2] == np.float32(0.5)


def _two_planes(depth_buffer, d=1000.0, gap=1e-4):
    # Far plane (red) first, then a plane 1e-4 nearer (green), in one batch.
    mvp = perspective(np.radians(40), W / H, 0.1, None)
    s = d  # big enough to fill the view
    quad = np.array([[-s, -s, 0], [s, -s, 0], [s, s, 0], [-s, s, 0]], float)
    far_q = quad + [0, 0, -d]
    near_q = quad + [0, 0, -(d - gap)]
    pos = np.concatenate([far_q, near_q])
    idx = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    col = np.array([[1, 0, 0]] * 4 + [[0, 1, 0]] * 4, float)
    return rasterize(pos, idx, mvp, W, H, colors=col, depth_buffer=depth_buffer)


def test_reversed_z_resolves_planes_1e4_apart_at_1000_units():
    rev = _two_planes("reversed")
    assert np.all(rev.color[..., 1] == 255) and np.all(rev.color[..., 0] == 0)
    # The tested buffer holds 1 - z_window ~ near / depth, with float precision near 0.
    np.testing.assert_allclose(rev.depth_raw, 0.1 / (1000 - 1e-4), rtol=1e-6)
    z = _two_planes("z")
    # The float z-buffer cannot tell them apart: both round to the same value, LESS fails.
    assert np.mean(z.color[..., 0] == 255) > 0.99


def test_depth_test_is_less_and_order_independent_for_distinct_depths():
    tri = np.array([[-0.8, -0.8, 0], [0.8, -0.8, 0], [0, 0.8, 0]], float)
    pos = np.concatenate([tri + [0, 0, 0.2], tri + [0, 0, -0.2]])  # second is nearer (z_ndc)
    col = np.array([[1, 0, 0]] * 3 + [[0, 0, 1]] * 3, float)
    for order in ([[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]):
        f = rasterize(pos, np.array(order), np.eye(4), W, H, colors=col)
        drawn = f.depth < 1
        assert np.all(f.color[drawn][:, 2] == 255)
        np.testing.assert_allclose(f.depth[drawn], 0.5 * -0.2 + 0.5, atol=1e-7)
    # Equal depth: the first one drawn stays (LESS, not LEQUAL).
    f = rasterize(np.concatenate([tri, tri]), np.array([[0, 1, 2], [3, 4, 5]]), np.eye(4), W, H,
                  colors=col)
    assert np.all(f.color[f.depth < 1][:, 0] == 255)


def test_framebuffer_batches_share_the_depth_buffer():
    tri = np.array([[-0.8, -0.8, 0], [0.8, -0.8, 0], [0, 0.8, 0]], float)
    fb = Framebuffer(W, H)
    fb.draw(tri + [0, 0, -0.5], np.array([[0, 1, 2]]), np.eye(4), colors=np.tile([0, 1, 0], (3, 1)))
    fb.draw(tri + [0.3, 0, 0.5], np.array([[0, 1, 2]]), np.eye(4), colors=np.tile([1, 0, 0], (3, 1)))
    f = fb.frame()
    green = rasterize(tri + [0, 0, -0.5], np.array([[0, 1, 2]]), np.eye(4), W, H).depth < 1
    assert np.all(f.color[green][:, 1] == 255)
    assert np.any(f.color[..., 0] == 255)

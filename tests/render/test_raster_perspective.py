"""Interpolation: perspective-correct uv against the analytic ray-plane intersection."""

from __future__ import annotations

import numpy as np
import pytest

from animkit.render import rasterize
from raster_scenes import look_at, perspective, pixel_rays

W, H = 128, 96
# Ground plane y = -1, one big triangle seen at a grazing angle, entirely in front of the eye.
TRI = np.array([[-3.0, -1.0, -1.5], [3.0, -1.0, -1.5], [0.0, -1.0, -60.0]])
UV = TRI[:, [0, 2]] * [0.1, -0.02]  # u = x / 10, v = -z / 50
# Rolled camera: depth varies along every scanline, so span16 differs from exact.
MVP = perspective(np.radians(60), W / H, 0.1, 100.0) @ look_at((0, 0, 0), (0, -0.3, -1), up=(0.4, 1, 0))


def _analytic_uv():
    o, d = pixel_rays(MVP, W, H)
    t = (-1.0 - o[..., 1]) / d[..., 1]
    hit = o + t[..., None] * d
    return np.stack([hit[..., 0] * 0.1, hit[..., 2] * -0.02], -1)


def _render(mode):
    return rasterize(TRI, np.array([[0, 1, 2]]), MVP, W, H, uv=UV, interpolation=mode, return_uv=True)


def test_perspective_uv_matches_ray_plane_intersection():
    f = _render("perspective")
    cov = ~np.isnan(f.uv[..., 0])
    assert cov.sum() > 3000
    err = np.abs(f.uv - _analytic_uv())[cov]
    assert err.max() < 1e-4


def _screen_barycentric_uv():
    # Affine oracle: barycentrics of the window-space triangle, linear in screen space.
    c = np.c_[TRI, np.ones(3)] @ MVP.T
    win = np.stack([(c[:, 0] / c[:, 3] + 1) * W / 2, (c[:, 1] / c[:, 3] + 1) * H / 2], 1)
    gx, gy = np.meshgrid(np.arange(W) + 0.5, (H - 1 - np.arange(H)) + 0.5)
    (x0, y0), (x1, y1), (x2, y2) = win
    det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    b1 = ((gx - x0) * (y2 - y0) - (gy - y0) * (x2 - x0)) / det
    b2 = ((x1 - x0) * (gy - y0) - (y1 - y0) * (gx - x0)) / det
    b0 = 1 - b1 - b2
    return b0[..., None] * UV[0] + b1[..., None] * UV[1] + b2[..., None] * UV[2]


def test_affine_is_linear_in_screen_space_and_visibly_wrong():
    f = _render("affine")
    cov = ~np.isnan(f.uv[..., 0])
    np.testing.assert_allclose(f.uv[cov], _screen_barycentric_uv()[cov], atol=1e-4)
    # The hyperbolic error of affine mapping on this plane is large (tens of percent of v).
    assert np.abs(f.uv - _analytic_uv())[cov][:, 1].max() > 0.1


def test_span16_exact_at_anchors_and_linear_between():
    f = _render("span16")
    exact = _analytic_uv()
    cov = ~np.isnan(f.uv[..., 0])
    n_anchor = 0
    for row in range(H):
        xs = np.flatnonzero(cov[row])
        if len(xs) == 0:
            continue
        lo, hi = xs[0], xs[-1]
        anchors = sorted({lo, hi} | {x for x in range(lo, hi + 1) if x % 16 == 0})
        np.testing.assert_allclose(f.uv[row, anchors], exact[row, anchors], atol=1e-4)
        n_anchor += len(anchors)
        # Between anchors: linear interpolation of the exact values at the anchors.
        for a, b in zip(anchors[:-1], anchors[1:]):
            x = np.arange(a, b + 1)
            t = ((x - a) / (b - a))[:, None]
            np.testing.assert_allclose(f.uv[row, a:b + 1], (1 - t) * exact[row, a] + t * exact[row, b], atol=1e-4)
    assert n_anchor > 100
    # And it is not the perspective result everywhere.
    assert np.abs(f.uv - exact)[cov].max() > 1e-3


@pytest.mark.parametrize("mode", ["perspective", "affine", "span16"])
def test_interpolation_modes_agree_under_orthographic_projection(mode):
    # w = 1 everywhere: all three modes are the same linear interpolation.
    pos = np.array([[-0.9, -0.8, 0.0], [0.7, -0.9, 0.0], [0.1, 0.9, 0.0]])
    uv = np.array([[0.0, 0.0], [1.0, 0.2], [0.3, 1.0]])
    ref = rasterize(pos, np.array([[0, 1, 2]]), np.eye(4), 40, 30, uv=uv, return_uv=True).uv
    got = rasterize(pos, np.array([[0, 1, 2]]), np.eye(4), 40, 30, uv=uv, return_uv=True,
                    interpolation=mode).uv
    np.testing.assert_allclose(got, ref, atol=1e-6)

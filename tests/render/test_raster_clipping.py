"""Clipping: near plane, behind the eye, w = 0, far plane; nothing outside the view volume."""

from __future__ import annotations

import numpy as np

from animkit.render import rasterize
from raster_scenes import look_at, perspective, pixel_rays

W, H = 120, 90
NEAR, FAR = 0.5, 40.0
VIEW = look_at((0, 1.0, 0), (0, 0.6, -1))
MVP = perspective(np.radians(70), W / H, NEAR, FAR) @ VIEW


def _ground_oracle(x0, x1, z0, z1):
    """Per pixel: does the ray hit the ground y = 0 inside [x0, x1] x [z0, z1] within the
    view volume (NEAR <= eye depth <= FAR), and the distance of that hit to the region's
    boundary (in pixels, roughly) so that edge pixels can be left out."""
    o, d = pixel_rays(MVP, W, H)
    t = -o[..., 1] / d[..., 1]
    p = o + t[..., None] * d
    eye = np.c_[p.reshape(-1, 3), np.ones(W * H)] @ VIEW.T
    depth = -eye[:, 2].reshape(H, W)
    hit = (t > 0) & (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 2] >= z0) & (p[..., 2] <= z1)
    hit &= (depth >= NEAR) & (depth <= FAR)
    return hit, p, depth


def _ground(x0, x1, z0, z1):
    pos = np.array([[x0, 0, z1], [x1, 0, z1], [x1, 0, z0], [x0, 0, z0]], float)
    uv = pos[:, [0, 2]] * 0.01
    return pos, np.array([[0, 1, 2], [0, 2, 3]]), uv


def _interior(mask):
    # Pixels whose 4-neighbours all agree: away from any boundary of the oracle region.
    m = mask.copy()
    core = m[1:-1, 1:-1] & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
    empty = ~m[1:-1, 1:-1] & ~m[:-2, 1:-1] & ~m[2:, 1:-1] & ~m[1:-1, :-2] & ~m[1:-1, 2:]
    out = np.zeros_like(m)
    out[1:-1, 1:-1] = core | empty
    return out


def test_ground_crossing_near_plane_and_behind_eye():
    # The ground quad reaches 20 units behind the eye and 60 beyond the far plane.
    pos, idx, uv = _ground(-6, 6, -100, 20)
    f = rasterize(pos, idx, MVP, W, H, uv=uv, return_uv=True)
    hit, p, depth = _ground_oracle(-6, 6, -100, 20)
    drawn = f.depth < 1.0
    sure = _interior(hit)
    assert hit.sum() > 1000 and np.any(~hit)
    np.testing.assert_array_equal(drawn[sure], hit[sure])
    both = sure & hit
    np.testing.assert_allclose(f.uv[both], p[both][:, [0, 2]] * 0.01, atol=1e-4)
    assert np.all(np.isfinite(f.depth)) and f.depth.min() >= 0.0


def test_vertex_exactly_on_the_eye_plane():
    # One vertex at w = 0 (in the plane of the eye), two in front.
    eye_pt = np.linalg.inv(VIEW) @ [0.0, -1.0, 0.0, 1.0]
    pos = np.array([eye_pt[:3], [-3, 0, -8], [3, 0, -8]])
    clip = np.c_[pos, np.ones(3)] @ MVP.T
    assert abs(clip[0, 3]) < 1e-12
    f = rasterize(pos, np.array([[0, 1, 2]]), MVP, W, H, count=True)
    assert f.count.max() == 1 and f.count.sum() > 200
    # Oracle: the ray hits the triangle (in the ground plane y = 0) in front of the near plane.
    o, d = pixel_rays(MVP, W, H)
    t = -o[..., 1] / d[..., 1]
    q = o + t[..., None] * d
    a, b, c = pos[:, [0, 2]]
    qq = q[..., [0, 2]]

    def side(u, v):
        return (v[0] - u[0]) * (qq[..., 1] - u[1]) - (v[1] - u[1]) * (qq[..., 0] - u[0])

    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    inside = ((s1 > 0) & (s2 > 0) & (s3 > 0)) | ((s1 < 0) & (s2 < 0) & (s3 < 0))
    eye = np.c_[q.reshape(-1, 3), np.ones(W * H)] @ VIEW.T
    inside &= (t > 0) & (-eye[:, 2].reshape(H, W) >= NEAR)
    sure = _interior(inside)
    np.testing.assert_array_equal((f.count > 0)[sure], inside[sure])


def test_nothing_outside_the_view_volume_is_drawn():
    behind = np.array([[-1, 0, 5], [1, 0, 5], [0, 1, 5]], float)  # behind the eye
    beyond = np.array([[-50, 0, -90], [50, 0, -90], [0, 30, -90]], float)  # past the far plane
    side = np.array([[200, 0, -5], [210, 0, -5], [205, 5, -5]], float)  # far off to the right
    pos = np.concatenate([behind, beyond, side])
    f = rasterize(pos, np.arange(9).reshape(3, 3), MVP, W, H, count=True)
    assert f.count.sum() == 0


def test_huge_triangle_w_near_zero_everywhere_finite():
    # Vertices almost in the eye plane and far to the side: clipped, nothing non-finite.
    pos = np.array([[-1e6, 0.0, -1e-9], [1e6, 0.0, -1e-9], [0.0, 0.0, -30.0]])
    f = rasterize(pos, np.array([[0, 1, 2]]), MVP, W, H, count=True, uv=pos[:, [0, 2]], return_uv=True)
    assert f.count.max() == 1
    drawn = f.count > 0
    assert drawn.sum() > 100
    assert np.all(np.isfinite(f.uv[drawn])) and np.all(np.isfinite(f.depth))

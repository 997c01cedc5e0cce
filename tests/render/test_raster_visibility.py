"""Visibility pass: per-sample coverage, depth, ids and barycentrics against the forward
rasterizer, Mesa llvmpipe's golden images, analytic sample counts and ray casting."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

from animkit.errors import RenderError
from animkit.render import rasterize
from animkit.render.texture import prepare_texture
from animkit.render.vertex import clip_coords
from animkit.render.visibility import SAMPLE_PATTERNS, AlphaMask, VisibilityBuffer
from raster_scenes import golden_scenes, icosphere, look_at, perspective, pixel_rays

GOLDEN = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "golden")
_CULL = {"none": 0, "back": 1, "front": 2}


def _vis(sc, samples=1, **kw):
    W, H = int(sc["width"]), int(sc["height"])
    vb = VisibilityBuffer(W, H, samples)
    vb.draw(clip_coords(sc["positions"], sc["mvp"]), sc["indices"].astype(np.int64), 0,
            cull=_CULL[str(sc.get("cull", "none"))], **kw)
    return vb


def _lerp(attr, tris, tri, bary):
    # An attribute at the samples from the input triangle's corners and (b1, b2).
    c = tris[tri]
    a0 = attr[c[:, 0]]
    return a0 + bary[:, :1] * (attr[c[:, 1]] - a0) + bary[:, 1:] * (attr[c[:, 2]] - a0)


@pytest.mark.parametrize("name", sorted(golden_scenes()))
def test_one_sample_equals_forward_rasterizer_and_llvmpipe(name):
    sc = golden_scenes()[name]
    W, H = int(sc["width"]), int(sc["height"])
    cull = None if str(sc.get("cull", "none")) == "none" else str(sc["cull"])
    f = rasterize(sc["positions"], sc["indices"], sc["mvp"], W, H, cull=cull, return_ids=True)
    vb = _vis(sc)
    np.testing.assert_array_equal(vb.tri[0].astype(np.int64) + 1, f.ids)
    np.testing.assert_array_equal(vb.depth[0], f.depth)
    ref = np.asarray(Image.open(os.path.join(GOLDEN, f"raster_{name}.png")).convert("RGBA"))
    # llvmpipe's coverage (the golden scenes draw alpha 1 over a clear alpha of 0).
    assert np.mean((vb.tri[0] >= 0) == (ref[..., 3] > 0)) >= 0.999


@pytest.mark.parametrize("name", ["quad", "ground"])
def test_barycentrics_reproduce_a_linear_attribute(name):
    # "ground" reaches behind the eye: its triangles are clipped, and the pieces must still
    # report barycentrics of the input triangles.
    sc = golden_scenes()[name]
    W, H = int(sc["width"]), int(sc["height"])
    attr = np.random.default_rng(7).uniform(-3, 3, (len(sc["positions"]), 2))
    f = rasterize(sc["positions"], sc["indices"], sc["mvp"], W, H, uv=attr, return_uv=True)
    vb = _vis(sc)
    m = vb.tri[0] >= 0
    got = _lerp(attr, sc["indices"].astype(np.int64), vb.tri[0][m], vb.bary[0][m].astype(np.float64))
    np.testing.assert_allclose(got, f.uv[m], rtol=0, atol=2e-6 * np.abs(attr).max())


def test_clipped_triangle_barycentrics_match_ray_casting():
    # One big triangle crossing the near plane and reaching behind the eye: per pixel, the
    # ray's hit on the triangle's plane gives its barycentrics (Moller-Trumbore).
    W, H = 64, 48
    mvp = perspective(np.radians(70), W / H, 0.5, 50.0) @ look_at((0, 1, 0), (0, 0.7, -1))
    tri = np.array([[-30.0, 0.0, 8.0], [30.0, 0.0, 8.0], [0.0, 0.0, -40.0]])
    vb = VisibilityBuffer(W, H)
    vb.draw(clip_coords(tri, mvp), np.array([[0, 1, 2]]), 5)
    o, d = pixel_rays(mvp, W, H)
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    pv = np.cross(d, e2)
    det = pv @ e1
    tv = o - tri[0]
    b1 = np.sum(tv * pv, -1) / det
    b2 = np.sum(np.cross(tv, e1) * d, -1) / det
    covered = vb.tri[0] == 5
    assert covered.mean() > 0.4 and set(np.unique(vb.tri[0])) == {-1, 5}
    np.testing.assert_allclose(vb.bary[0][covered], np.stack([b1, b2], -1)[covered], atol=2e-4)


def _sample_xy(samples, W, H):
    # GL window coordinates (y up) of every sample: (S, H, W) each, top row first.
    pat = np.array(SAMPLE_PATTERNS[samples], float) / 16.0
    col = np.arange(W) + 0.5
    gl_row = (H - 1 - np.arange(H)) + 0.5
    x = col[None, None, :] + pat[:, 0, None, None]
    y = gl_row[None, :, None] - pat[:, 1, None, None]
    return np.broadcast_to(x, (samples, H, W)), np.broadcast_to(y, (samples, H, W))


def _on_grid(p):
    return np.round(np.asarray(p, float) * 256) / 256


def _window_clip(win, W, H):
    # Clip coordinates (w = 1) of GL window-space points (x, y[, z]).
    win = np.asarray(win, float)
    z = 2 * win[:, 2] - 1 if win.shape[1] > 2 else np.zeros(len(win))
    return np.c_[2 * win[:, 0] / W - 1, 2 * win[:, 1] / H - 1, z, np.ones(len(win))]


@pytest.mark.parametrize("samples", [4, 16])
@pytest.mark.parametrize("seed", range(3))
def test_multisample_coverage_counts_samples_in_the_half_plane(samples, seed):
    # A huge triangle whose one edge crosses the image: each pixel's covered-sample count is
    # the number of its sample points on the inner side of that line.  All vertices lie on
    # the 1/256 grid and on the line exactly, so snapping moves nothing; sample points nearer
    # than 1/1000 pixel to the line are left out (ties are the fill rule's).
    W, H = 24, 20
    rng = np.random.default_rng(seed)
    p, q = _on_grid(rng.uniform(2, 18, 2)), _on_grid(rng.uniform(2, 18, 2))
    back, far = p - 60 * (q - p), q + 60 * (q - p)
    nrm = np.array([-(q - p)[1], (q - p)[0]]) / np.linalg.norm(q - p)
    apex = _on_grid(0.5 * (p + q) + 1000 * nrm)
    vb = VisibilityBuffer(W, H, samples)
    vb.draw(_window_clip([back, far, apex], W, H), np.array([[0, 1, 2]]), 0)
    x, y = _sample_xy(samples, W, H)
    side = (x - p[0]) * nrm[0] + (y - p[1]) * nrm[1]
    sure = np.all(np.abs(side) > 1e-3, axis=0)
    count = (vb.tri >= 0).sum(axis=0)
    np.testing.assert_array_equal(count[sure], (side > 0).sum(axis=0)[sure])
    assert ((count > 0) & (count < samples)).sum() >= 10


@pytest.mark.parametrize("samples", [1, 4, 16])
def test_fan_covers_every_sample_once(samples):
    # Triangles sharing edges and one vertex: per sample (top-left rule at each sample point),
    # the fan covers every sample inside its polygon exactly once and none outside.
    W, H = 40, 36
    rng = np.random.default_rng(samples)
    n = 13
    c = _on_grid(rng.uniform(18, 22, 2))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    ring = _on_grid(c + 15 * np.stack([np.cos(ang), np.sin(ang)], 1))
    clip = _window_clip(np.concatenate([[c], ring]), W, H)
    count = np.zeros((samples, H, W), int)
    for i in range(n):
        vb = VisibilityBuffer(W, H, samples)
        vb.draw(clip, np.array([[0, 1 + i, 1 + (i + 1) % n]]), 0)
        count += vb.tri >= 0
    assert count.max() == 1
    x, y = _sample_xy(samples, W, H)
    inside = np.ones(count.shape, bool)
    margin = np.full(count.shape, np.inf)
    for i in range(n):
        a, b = ring[i], ring[(i + 1) % n]
        d = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) / np.hypot(*(b - a))
        inside &= d > 0
        margin = np.minimum(margin, np.abs(d))
    sure = margin > 1e-3
    np.testing.assert_array_equal(count[sure], inside[sure])
    assert inside.mean() > 0.2


@pytest.mark.parametrize("samples", [1, 4])
def test_buffers_do_not_depend_on_the_number_of_threads(samples):
    # Overlapping triangles over many tiles, some at equal depth (submission order decides),
    # drawn without depth writes too: every thread count gives the same buffers, bit for bit.
    W, H = 300, 200
    rng = np.random.default_rng(11)
    n = 400
    centre = rng.uniform([0, 0], [W, H], (n, 1, 2))
    xy = centre + rng.uniform(-60, 60, (n, 3, 2))
    z = np.repeat(rng.choice([-0.5, 0.0, 0.25], n), 3)  # many equal depths
    clip = _window_clip(xy.reshape(-1, 2), W, H)
    clip[:, 2] = z
    tris = np.arange(3 * n).reshape(n, 3)
    results = []
    for threads in (1, 2, 3):
        vb = VisibilityBuffer(W, H, samples, threads=threads)
        vb.draw(clip, tris[: n // 2], 0)
        vb.draw(clip, tris[n // 2:], n // 2, depth_write=False)
        results.append((vb.tri.copy(), vb.depth.copy(), vb.bary.copy()))
    assert (results[0][0] >= 0).mean() > 0.5
    for other in results[1:]:
        for a, b in zip(results[0], other):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", ["quad", "ground"])
def test_a_buffer_without_barycentrics_has_the_same_depth_and_ids(name):
    # (what render_frame uses: its shading pass evaluates barycentrics from the triangles)
    sc = golden_scenes()[name]
    full = _vis(sc, 4)
    W, H = int(sc["width"]), int(sc["height"])
    lean = VisibilityBuffer(W, H, 4, barycentrics=False)
    lean.draw(clip_coords(sc["positions"], sc["mvp"]), sc["indices"].astype(np.int64), 0,
              cull=_CULL[str(sc.get("cull", "none"))])
    assert lean.bary is None and lean.layer().bary is None
    assert (full.tri >= 0).any()
    np.testing.assert_array_equal(lean.tri, full.tri)
    np.testing.assert_array_equal(lean.depth, full.depth)


def test_a_cleared_buffer_draws_like_a_new_one():
    # (render_frame reuses one buffer per asset and size across frames)
    sc = golden_scenes()["ground"]
    W, H = int(sc["width"]), int(sc["height"])
    clip, tris = clip_coords(sc["positions"], sc["mvp"]), sc["indices"].astype(np.int64)
    new = VisibilityBuffer(W, H, 4)
    new.draw(clip, tris, 0)
    used = VisibilityBuffer(W, H, 4)
    used.draw(clip[:, [1, 0, 2, 3]], tris, 7)  # something else first
    used.clear()
    np.testing.assert_array_equal(used.depth, VisibilityBuffer(W, H, 4).depth)
    used.draw(clip, tris, 0)
    for a, b in ((used.tri, new.tri), (used.depth, new.depth), (used.bary, new.bary)):
        np.testing.assert_array_equal(a, b)


def test_multisample_depth_is_the_plane_at_each_sample():
    # A tilted plane with identity mvp: window z = 0.5 z_ndc + 0.5 is linear in x and y.
    W, H = 16, 12
    win = np.array([[-50.0, -50.0, 0.1], [80.0, -50.0, 0.7], [-50.0, 80.0, 0.4]])
    vb = VisibilityBuffer(W, H, 4)
    vb.draw(_window_clip(win, W, H), np.array([[0, 1, 2]]), 0)
    x, y = _sample_xy(4, W, H)
    A = np.c_[win[:, :2], np.ones(3)]
    a, b, c = np.linalg.solve(A, win[:, 2])
    np.testing.assert_allclose(vb.depth, a * x + b * y + c, atol=1e-6)
    assert np.all(vb.tri == 0)


def test_alpha_mask_discards_like_the_forward_mask_mode():
    sc = golden_scenes()["quad"]
    W, H = int(sc["width"]), int(sc["height"])
    tex = sc["texture"].copy()
    tex[..., 3] = np.where((np.arange(tex.shape[1]) // 3) % 2 == 0, 40, 230)[None, :]
    valpha = np.linspace(0.6, 1.0, len(sc["positions"]))
    colors = np.c_[np.ones((len(valpha), 3)), valpha]
    f = rasterize(sc["positions"], sc["indices"], sc["mvp"], W, H, uv=sc["uv"], texture=tex,
                  colors=colors, filter="nearest", alpha_mode="MASK", alpha_cutoff=0.4,
                  base_color=(1, 1, 1, 0.9), return_ids=True)
    mask = AlphaMask(cutoff=0.4, base_alpha=0.9, vertex_alpha=valpha, uv=sc["uv"],
                     texture=prepare_texture(tex), filter="nearest")
    vb = _vis(sc, mask=mask)
    np.testing.assert_array_equal(vb.tri[0].astype(np.int64) + 1, f.ids)
    np.testing.assert_array_equal(vb.depth[0], f.depth)
    unmasked = (_vis(sc).tri[0] >= 0).mean()
    assert 0.1 < (vb.tri[0] >= 0).mean() < 0.8 * unmasked


def test_blend_layer_keeps_the_draws_nearest_fragment_in_front_of_the_opaque_depth():
    W, H = 40, 30
    v, f = icosphere(1)
    mvp = perspective(np.radians(50), W / H, 0.1, 20.0) @ look_at((0, 0, 3), (0, 0, 0))
    opaque = VisibilityBuffer(W, H, 4)
    # A tilted wall through the sphere: it hides parts of the front faces and shows back faces.
    wall = np.array([[-3, -3, -2.4], [3, -3, 2.4], [3, 3, 2.4], [-3, 3, -2.4]], float)
    opaque.draw(clip_coords(wall, mvp), np.array([[0, 1, 2], [0, 2, 3]]), 0)
    before = opaque.depth.copy()
    layer = opaque.layer()
    clip = clip_coords(v, mvp)
    layer.draw(clip, f, 100)
    np.testing.assert_array_equal(opaque.depth, before)
    # Oracle: the sphere alone, nearest per sample, kept where it is in front of the wall.
    alone = VisibilityBuffer(W, H, 4)
    alone.draw(clip, f, 100)
    front = alone.depth < before
    np.testing.assert_array_equal(layer.tri, np.where(front, alone.tri, -1))
    assert front.any() and (~front & (alone.tri >= 0)).any()
    # Depth writes off: the depth stays, and the last passing fragment in submission order wins.
    last = opaque.layer()
    last.draw(clip, f, 100, depth_write=False)
    np.testing.assert_array_equal(last.depth, before)
    expected = np.full_like(last.tri, -1)
    for i in range(len(f)):
        one = opaque.layer()
        one.draw(clip, f[i:i + 1], 100 + i)
        expected = np.where(one.tri >= 0, one.tri, expected)
    np.testing.assert_array_equal(last.tri, expected)
    assert ((last.tri != layer.tri) & front).any()


def test_bad_arguments_raise_render_errors():
    with pytest.raises(RenderError):
        VisibilityBuffer(8, 8, samples=3)
    vb = VisibilityBuffer(8, 8)
    with pytest.raises(RenderError):
        vb.draw(np.zeros((3, 3)), np.array([[0, 1, 2]]))
    with pytest.raises(RenderError):
        vb.draw(np.ones((3, 4)), np.array([[0, 1, 3]]))

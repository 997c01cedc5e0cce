"""Coverage: watertightness, the fill rule, culling and winding."""

from __future__ import annotations

import numpy as np
import pytest

from animkit.errors import RenderError
from animkit.render import Framebuffer, rasterize
from raster_scenes import icosphere, look_at, perspective, window_shift

W, H = 96, 80


def _sphere_mvp():
    return perspective(np.radians(50), W / H, 0.1, 20.0) @ look_at((0.3, 0.4, 2.6), (0, 0, 0))


@pytest.mark.parametrize("seed", range(4))
def test_closed_mesh_is_covered_twice_inside_and_never_once(seed):
    # A closed convex mesh: every pixel centre inside the silhouette lies on exactly one front
    # and one back face, also on shared edges and silhouette folds.
    rng = np.random.default_rng(seed)
    v, f = icosphere(2)
    mvp = window_shift(_sphere_mvp(), *rng.uniform(-0.5, 0.5, 2), W, H)
    both = rasterize(v, f, mvp, W, H, count=True).count
    assert set(np.unique(both)) == {0, 2}
    front = rasterize(v, f, mvp, W, H, count=True, cull="back").count
    back = rasterize(v, f, mvp, W, H, count=True, cull="front").count
    assert set(np.unique(front)) == {0, 1}
    np.testing.assert_array_equal(front, back)
    np.testing.assert_array_equal(both, 2 * front)


@pytest.mark.parametrize("seed", range(6))
def test_fan_around_one_vertex_covers_each_pixel_once(seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(5, 40))
    cx, cy = rng.uniform(30, 50, 2)
    r = 25.0
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    # Window coordinates -> NDC with an identity mvp (w = 1).
    ring = np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], 1)
    pts = np.concatenate([[[cx, cy]], ring])
    pos = np.zeros((n + 1, 3))
    pos[:, 0] = 2 * pts[:, 0] / W - 1
    pos[:, 1] = 2 * pts[:, 1] / H - 1
    idx = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    count = rasterize(pos, idx, np.eye(4), W, H, count=True).count
    assert count.max() == 1
    # Oracle: pixel centres inside the fan's polygon by a margin (snapping moves <= 1/512 px).
    gx, gy = np.meshgrid(np.arange(W) + 0.5, (H - 1 - np.arange(H)) + 0.5)
    inside = np.ones((H, W), bool)
    margin = np.full((H, W), np.inf)
    for i in range(n):
        a, b = ring[i], ring[(i + 1) % n]
        e = (b[0] - a[0]) * (gy - a[1]) - (b[1] - a[1]) * (gx - a[0])
        d = e / np.hypot(*(b - a))
        inside &= d > 0
        margin = np.minimum(margin, np.abs(d))
    sure = margin > 0.01
    np.testing.assert_array_equal(count[sure], inside[sure].astype(count.dtype))


def _window_tri(pts):
    """Positions for an identity mvp from window-space (x, y) points (GL, y up)."""
    p = np.asarray(pts, float)
    return np.stack([2 * p[:, 0] / W - 1, 2 * p[:, 1] / H - 1, np.zeros(len(p))], 1)


def test_fill_rule_owns_left_and_bottom_edges_through_pixel_centres():
    # Square with corners on pixel centres (2.5, 2.5) .. (6.5, 6.5), split on the diagonal
    # (which passes through centres too).  Top-left rule in GL window space: the left edge
    # x = 2.5 and the bottom edge y = 2.5 are owned, the right and top edges are not.
    pos = _window_tri([(2.5, 2.5), (6.5, 2.5), (6.5, 6.5), (2.5, 6.5)])
    for idx in ([[0, 1, 2], [0, 2, 3]], [[1, 2, 3], [1, 3, 0]]):
        c = rasterize(pos, np.array(idx), np.eye(4), W, H, count=True).count
        expected = np.zeros((H, W), int)
        expected[H - 1 - 5:H - 1 - 2 + 1, 2:6] = 1  # GL rows 2..5 -> image rows H-6..H-3
        np.testing.assert_array_equal(c, expected)


def test_fill_rule_shared_edge_any_direction_drawn_once():
    rng = np.random.default_rng(7)
    for _ in range(20):
        # Two triangles sharing an edge whose end points are pixel centres, any slope.
        a = rng.integers(5, 40, 2) + 0.5
        b = rng.integers(5, 40, 2) + 0.5
        if np.all(a == b):
            continue
        d = b - a
        nrm = np.array([-d[1], d[0]])
        c1, c2 = (a + b) / 2 + nrm * 0.8, (a + b) / 2 - nrm * 0.8
        pos = _window_tri([a, b, c1, c2])
        c = rasterize(pos, np.array([[0, 1, 2], [1, 0, 3]]), np.eye(4), W, H, count=True).count
        assert c.max() == 1


def test_cull_and_winding():
    pos = _window_tri([(10, 10), (40, 10), (10, 40), (60, 60), (90, 60), (60, 30)])
    ccw, cw = [0, 1, 2], [3, 4, 5]  # window-space winding: (3,4,5) turns clockwise
    idx = np.array([ccw, cw])

    def drawn(**kw):
        ids = rasterize(pos, idx, np.eye(4), W, H, return_ids=True, **kw).ids
        return set(np.unique(ids)) - {0}

    assert drawn() == {1, 2}
    assert drawn(cull="back") == {1}
    assert drawn(cull="front") == {2}
    assert drawn(cull="back", front_face="cw") == {2}
    assert drawn(cull="back", model_det_negative=True) == {2}
    assert drawn(cull="back", front_face="cw", model_det_negative=True) == {1}


def test_mirrored_model_matrix_needs_the_flag():
    # Mirroring x reverses the window-space winding; the flag restores glTF's front faces.
    v, f = icosphere(1)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    mvp = _sphere_mvp()
    ref = rasterize(v, f, mvp, W, H, cull="back", count=True).count
    bad = rasterize(v, f, mvp @ mirror, W, H, cull="back", count=True).count
    good = rasterize(v, f, mvp @ mirror, W, H, cull="back", count=True, model_det_negative=True).count
    assert good.sum() == ref.sum() > 0
    assert bad.sum() == ref.sum()  # the back half of a sphere shows the same silhouette...
    ids_good = rasterize(v, f, mvp @ mirror, W, H, cull="back", model_det_negative=True, return_ids=True).ids
    ids_bad = rasterize(v, f, mvp @ mirror, W, H, cull="back", return_ids=True).ids
    assert not np.array_equal(ids_good, ids_bad)  # ...but from the other side's triangles


def test_degenerate_and_offscreen_triangles_draw_nothing():
    pos = _window_tri([(10, 10), (20, 20), (30, 30), (-50, -50), (-40, -50), (-50, -40)])
    c = rasterize(pos, np.array([[0, 1, 2], [3, 4, 5]]), np.eye(4), W, H, count=True).count
    assert c.sum() == 0


def test_bad_arguments_raise_render_error():
    pos = _window_tri([(10, 10), (20, 10), (10, 20)])
    with pytest.raises(RenderError):
        rasterize(pos, np.array([[0, 1, 3]]), np.eye(4), W, H)
    with pytest.raises(RenderError):
        rasterize(pos[:, :2], np.array([[0, 1, 2]]), np.eye(4), W, H)
    with pytest.raises(RenderError):
        rasterize(pos, np.array([[0, 1, 2]]), np.eye(4), W, H, cull="sideways")
    with pytest.raises(RenderError):
        rasterize(pos, np.array([[0, 1, 2]]), np.eye(4), W, H, shading="lambert")
    with pytest.raises(RenderError):
        Framebuffer(0, 10)


def test_empty_batch_gives_background():
    f = rasterize(np.zeros((0, 3)), np.zeros((0, 3), int), np.eye(4), 8, 6, background=(1, 0, 0, 1))
    assert np.all(f.color == [255, 0, 0, 255]) and np.all(f.depth == 1.0)

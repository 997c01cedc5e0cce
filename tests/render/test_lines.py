"""Line and point primitives: GL's one-pixel rules (OpenGL 4.6, 14.4-14.5) checked on random
segments, depth against surfaces, and whole frames of MeshPrimitiveModes in test_threeview."""

from __future__ import annotations

import numpy as np
import pytest

from animkit.render.lines import LineDraw, draw_lines

W, H = 80, 60


def _clip(win, z=0.0):
    # Clip coordinates (w = 1) of window-space points (x, y up).
    win = np.asarray(win, float)
    return np.c_[2 * win[:, 0] / W - 1, 2 * win[:, 1] / H - 1, np.full(len(win), z), np.ones(len(win))]


def _draw(clip, segments=(), points=(), depth=None, colour=(1.0, 1.0, 1.0, 1.0)):
    out = np.zeros((H, W, 4), np.uint8)
    if depth is None:
        depth = np.ones((1, H, W), np.float32)
    rgba = np.tile(np.asarray(colour, float), (len(clip), 1))
    d = LineDraw(np.ascontiguousarray(clip), rgba, np.asarray(segments, np.int64).reshape(-1, 2),
                 np.asarray(points, np.int64))
    draw_lines([d], depth, out)
    return out, depth


@pytest.mark.parametrize("seed", range(6))
def test_a_segment_has_one_fragment_per_major_axis_centre_within_half_a_pixel(seed):
    rng = np.random.default_rng(seed)
    a, b = np.rint(rng.uniform([2, 2], [W - 2, H - 2], (2, 2)) * 16) / 16  # on the 1/16 pixel grid
    out, _ = _draw(_clip([a, b]), [[0, 1]])
    lit = out[..., 0] == 255
    rows, cols = np.nonzero(lit)
    x, y = cols + 0.5, (H - 1 - rows) + 0.5  # window centres of the drawn pixels
    major = 0 if abs(b[0] - a[0]) >= abs(b[1] - a[1]) else 1
    lo, hi = sorted((a[major], b[major]))
    centres = np.arange(np.floor(lo), np.ceil(hi)) + 0.5
    expected = centres[(centres >= lo) & (centres < hi)] if a[major] <= b[major] else \
        centres[(centres > lo) & (centres <= hi)]
    along = (x, y)[major]
    # one fragment per pixel centre the segment spans along its major axis ...
    np.testing.assert_array_equal(np.sort(along), expected)
    # ... on the pixel the line crosses that centre line in (within half a pixel of it)
    d = b - a
    t = (along - a[major]) / d[major]
    minor = (y, x)[major] - ((a + t[:, None] * d)[:, 1 - major])
    assert np.abs(minor).max() <= 0.5 + 1e-9


def test_points_take_the_pixel_their_square_covers_left_and_lower_edges_inclusive():
    # three.js (Chromium's WebGL) on Mesh_PrimitiveMode_00 agrees pixel for pixel with this rule
    # on points 1/16 pixel apart, 65 of them on a column boundary (test_threeview checks frames).
    pts = np.array([[10.25, 10.75], [20.0, 30.5], [40.5, 12.0], [0.5, 0.5], [33.0, 44.0]])
    out, _ = _draw(_clip(pts), points=np.arange(len(pts)))
    # and a point off the 1/16 grid is snapped first: 7.97 -> 8.0 -> column 7
    off, _ = _draw(_clip([[7.97, 5.03]]), points=[0])
    assert list(zip(*np.nonzero(off[..., 0] == 255))) == [(H - 1 - 4, 7)]
    rows, cols = np.nonzero(out[..., 0] == 255)
    got = sorted(zip(cols.tolist(), (H - 1 - rows).tolist()))
    # the pixel whose centre (c + 1/2, r + 1/2) satisfies x - 1/2 <= cx < x + 1/2, y - 1/2 <= cy < y + 1/2
    want = sorted((int(np.ceil(x)) - 1, int(np.ceil(y)) - 1) for x, y in pts)
    assert got == want


def test_lines_are_depth_tested_against_surfaces_and_write_depth():
    # A surface at window depth 0.5 over the left half: a line behind it (z = 0.8) shows on
    # the right only; one in front (z = 0.2) everywhere, and its depth is written.
    depth = np.ones((1, H, W), np.float32)
    depth[:, :, : W // 2] = 0.5
    behind, _ = _draw(_clip([[1.5, 20.5], [W - 1.5, 20.5]], z=2 * 0.8 - 1), [[0, 1]], depth=depth.copy())
    cols = np.nonzero(behind[..., 0].any(axis=0))[0]
    assert cols.min() == W // 2 and cols.max() == W - 3  # centres 1.5 .. 77.5: [start, end)
    front, written = _draw(_clip([[1.5, 20.5], [W - 1.5, 20.5]], z=2 * 0.2 - 1), [[0, 1]], depth=depth.copy())
    cols = np.nonzero(front[..., 0].any(axis=0))[0]
    assert cols.min() == 1 and cols.max() == W - 3
    np.testing.assert_allclose(written[0, H - 1 - 20, 1:W - 2], 0.2, atol=1e-6)


def test_segments_through_the_near_plane_are_clipped_not_dropped():
    # From in front of the camera (w = 1) to behind it (w = -1): the visible part is drawn,
    # with finite window coordinates, and nothing behind the eye wraps around.
    clip = np.array([[0.0, 0.0, 0.0, 1.0], [4.0, 0.5, -3.0, -1.0]])
    out, _ = _draw(clip, [[0, 1]])
    lit = np.nonzero(out[..., 0] == 255)
    assert len(lit[0]) > 0
    assert lit[1].min() >= W // 2 - 1  # only the part from the centre towards +x

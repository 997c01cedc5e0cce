"""projection: matrices against the course's / OpenGL's / glTF's formulas written out here,
plane mappings after the divide, and depth precision against a brute-force quantization."""

import numpy as np
import pytest

from animkit.spatial import projection

NDC_RANGE = {"gl": (-1.0, 1.0), "dx": (0.0, 1.0), "reversed": (1.0, 0.0)}


def _ndc_z(m, z_eye):
    clip = m @ np.array([0.0, 0.0, z_eye, 1.0])
    return clip[2] / clip[3]


def _random_frustum(rng):
    l, b = rng.uniform(-3, -0.1, 2)
    r, t = rng.uniform(0.1, 3, 2)
    n = rng.uniform(0.05, 2)
    f = n + rng.uniform(1, 500)
    return l, r, b, t, n, f


def test_frustum_gl_entries_course_formula():
    rng = np.random.default_rng(0)
    for _ in range(20):
        l, r, b, t, n, f = _random_frustum(rng)
        want = np.array([
            [2 * n / (r - l), 0, (r + l) / (r - l), 0],
            [0, 2 * n / (t - b), (t + b) / (t - b), 0],
            [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
            [0, 0, -1, 0],
        ])
        np.testing.assert_allclose(projection.frustum(l, r, b, t, n, f), want, rtol=1e-15, atol=0)


def test_frustum_infinite_far_course_formula():
    l, r, b, t, n = -1.5, 2.0, -0.75, 1.0, 0.3
    want = np.array([
        [2 * n / (r - l), 0, (r + l) / (r - l), 0],
        [0, 2 * n / (t - b), (t + b) / (t - b), 0],
        [0, 0, -1, -2 * n],
        [0, 0, -1, 0],
    ])
    np.testing.assert_allclose(projection.frustum(l, r, b, t, n, None), want, rtol=1e-15, atol=0)
    np.testing.assert_allclose(projection.frustum(l, r, b, t, n, np.inf), want, rtol=1e-15, atol=0)
    # it is the limit f -> inf of the finite matrix
    np.testing.assert_allclose(projection.frustum(l, r, b, t, n, 1e12), want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("depth", ["gl", "dx", "reversed"])
def test_frustum_planes_after_divide(depth):
    rng = np.random.default_rng(1)
    lo, hi = NDC_RANGE[depth]
    for _ in range(10):
        l, r, b, t, n, f = _random_frustum(rng)
        m = projection.frustum(l, r, b, t, n, f, depth=depth)
        assert _ndc_z(m, -n) == pytest.approx(lo, abs=1e-12)
        assert _ndc_z(m, -f) == pytest.approx(hi, abs=1e-12)
        # near-plane window corners land on the NDC square
        for x, y, ex, ey in ((l, b, -1, -1), (r, t, 1, 1), (l, t, -1, 1)):
            clip = m @ np.array([x, y, -n, 1.0])
            np.testing.assert_allclose(clip[:2] / clip[3], [ex, ey], atol=1e-12)
        # the far plane too, scaled by f/n
        clip = m @ np.array([r * f / n, b * f / n, -f, 1.0])
        np.testing.assert_allclose(clip[:2] / clip[3], [1, -1], atol=1e-12)
        inf_m = projection.frustum(l, r, b, t, n, None, depth=depth)
        assert _ndc_z(inf_m, -n) == pytest.approx(lo, abs=1e-12)
        assert _ndc_z(inf_m, -1e15) == pytest.approx(hi, abs=1e-12)


def test_dx_and_reversed_are_remaps_of_gl():
    rng = np.random.default_rng(2)
    l, r, b, t, n, f = _random_frustum(rng)
    gl = projection.frustum(l, r, b, t, n, f)
    z = -rng.uniform(n, f, 50)
    gl_z = np.array([_ndc_z(gl, zi) for zi in z])
    dx_z = np.array([_ndc_z(projection.frustum(l, r, b, t, n, f, depth="dx"), zi) for zi in z])
    rev_z = np.array([_ndc_z(projection.frustum(l, r, b, t, n, f, depth="reversed"), zi) for zi in z])
    np.testing.assert_allclose(dx_z, (gl_z + 1) / 2, atol=1e-12)
    np.testing.assert_allclose(rev_z, (1 - gl_z) / 2, atol=1e-12)
    # explicit third rows (D3D's PerspectiveOffCenterRH and its reversed form, column-vector)
    np.testing.assert_allclose(projection.frustum(l, r, b, t, n, f, "dx")[2, 2:], [-f / (f - n), -f * n / (f - n)])
    np.testing.assert_allclose(projection.frustum(l, r, b, t, n, f, "reversed")[2, 2:], [n / (f - n), f * n / (f - n)])
    np.testing.assert_array_equal(projection.frustum(l, r, b, t, n, None, "reversed")[2, 2:], [0.0, n])
    np.testing.assert_array_equal(projection.frustum(l, r, b, t, n, None, "dx")[2, 2:], [-1.0, -n])


def test_perspective_gltf_spec_formulas():
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = rng.uniform(0.1, 3.0)
        a = rng.uniform(0.5, 2.5)
        n = rng.uniform(0.01, 1.0)
        f = n + rng.uniform(1.0, 1000.0)
        # glTF 2.0, section 3.10.3 "Projection Matrices": finite and infinite perspective
        finite = np.array([
            [1 / (a * np.tan(0.5 * y)), 0, 0, 0],
            [0, 1 / np.tan(0.5 * y), 0, 0],
            [0, 0, (f + n) / (n - f), 2 * f * n / (n - f)],
            [0, 0, -1, 0],
        ])
        infinite = np.array([
            [1 / (a * np.tan(0.5 * y)), 0, 0, 0],
            [0, 1 / np.tan(0.5 * y), 0, 0],
            [0, 0, -1, -2 * n],
            [0, 0, -1, 0],
        ])
        np.testing.assert_allclose(projection.perspective(y, a, n, f), finite, rtol=1e-14, atol=0)
        np.testing.assert_allclose(projection.perspective(y, a, n), infinite, rtol=1e-14, atol=0)
        # the symmetric frustum with top = n tan(y/2), right = aspect * top
        top = n * np.tan(0.5 * y)
        np.testing.assert_allclose(projection.perspective(y, a, n, f, depth="reversed"),
                                   projection.frustum(-a * top, a * top, -top, top, n, f, depth="reversed"),
                                   rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("depth", ["gl", "dx", "reversed"])
def test_perspective_planes_after_divide(depth):
    lo, hi = NDC_RANGE[depth]
    m = projection.perspective(0.8, 1.6, 0.1, 250.0, depth=depth)
    assert _ndc_z(m, -0.1) == pytest.approx(lo, abs=1e-12)
    assert _ndc_z(m, -250.0) == pytest.approx(hi, abs=1e-12)
    m_inf = projection.perspective(0.8, 1.6, 0.1, None, depth=depth)
    assert _ndc_z(m_inf, -0.1) == pytest.approx(lo, abs=1e-12)
    assert _ndc_z(m_inf, -1e14) == pytest.approx(hi, abs=1e-12)


def test_perspective_batched_with_mixed_far():
    near = np.array([0.1, 0.5, 1.0])
    far = np.array([100.0, np.inf, 10.0])
    m = projection.perspective(1.0, 1.5, near, far)
    assert m.shape == (3, 4, 4)
    for i in range(3):
        np.testing.assert_allclose(m[i], projection.perspective(1.0, 1.5, near[i], None if np.isinf(far[i]) else far[i]),
                                   rtol=1e-15)
    assert projection.frustum(-1, 1, -1, 1, near[:, None], far[None, :]).shape == (3, 3, 4, 4)


@pytest.mark.parametrize("depth", ["gl", "dx", "reversed"])
def test_orthographic_maps_box_to_ndc_cube(depth):
    l, r, b, t, n, f = -2.0, 3.0, -1.0, 4.0, 0.5, 20.0
    m = projection.orthographic(l, r, b, t, n, f, depth=depth)
    lo, hi = NDC_RANGE[depth]
    for i, x in enumerate((l, r)):
        for j, y in enumerate((b, t)):
            for k, d in enumerate((n, f)):
                p = m @ np.array([x, y, -d, 1.0])
                assert p[3] == 1.0
                np.testing.assert_allclose(p[:3], [2 * i - 1, 2 * j - 1, (lo, hi)[k]], atol=1e-14)
    if depth == "gl":  # glOrtho, written out
        want = np.array([
            [2 / (r - l), 0, 0, -(r + l) / (r - l)],
            [0, 2 / (t - b), 0, -(t + b) / (t - b)],
            [0, 0, -2 / (f - n), -(f + n) / (f - n)],
            [0, 0, 0, 1],
        ])
        np.testing.assert_allclose(m, want, rtol=1e-15)


def test_orthographic_needs_finite_far():
    with pytest.raises(ValueError):
        projection.orthographic(-1, 1, -1, 1, 0.1, None)
    with pytest.raises(ValueError):
        projection.orthographic(-1, 1, -1, 1, 0.1, np.inf)
    with pytest.raises(ValueError):
        projection.frustum(-1, 1, -1, 1, 0.1, 10, depth="vulkan")


@pytest.mark.parametrize("depth", ["gl", "dx", "reversed"])
def test_viewport_maps_ndc_corners_to_pixel_corners(depth):
    x, y, w, h = 10.0, 20.0, 640.0, 480.0
    v = projection.viewport(x, y, w, h, depth=depth)
    lo, hi = NDC_RANGE[depth]
    for nx, ny, wx, wy in ((-1, -1, x, y), (1, 1, x + w, y + h), (1, -1, x + w, y), (0, 0, x + w / 2, y + h / 2)):
        p = v @ np.array([nx, ny, lo, 1.0])
        np.testing.assert_allclose(p, [wx, wy, 0.0 if depth != "reversed" else 1.0, 1.0], atol=1e-12)
    # glViewport formula: x_w = x + w (x_ndc + 1) / 2
    p = v @ np.array([0.3, -0.4, hi, 1.0])
    np.testing.assert_allclose(p[:2], [x + w * 1.3 / 2, y + h * 0.6 / 2])
    # near plane -> 0 and far plane -> 1 in window depth, except reversed keeps 1 .. 0
    assert (v @ [0, 0, lo, 1])[2] == pytest.approx(0.0 if depth != "reversed" else 1.0)
    assert (v @ [0, 0, hi, 1])[2] == pytest.approx(1.0 if depth != "reversed" else 0.0)


def test_viewport_depth_range():
    v = projection.viewport(0, 0, 100, 50, near=0.25, far=0.75)
    # glDepthRange: z_w = n + (f - n)(z_ndc + 1)/2
    for z in (-1.0, 0.0, 0.5, 1.0):
        assert (v @ [0, 0, z, 1])[2] == pytest.approx(0.25 + 0.5 * (z + 1) / 2)
    vd = projection.viewport(0, 0, 100, 50, near=0.25, far=0.75, depth="dx")
    assert (vd @ [0, 0, 0.5, 1])[2] == pytest.approx(0.5)


def _window_depths(d, n, f, depth):
    """Window depth of eye distances d through the projection matrix, divide and viewport."""
    m = projection.viewport(0, 0, 1, 1, depth=depth) @ projection.frustum(-n, n, -n, n, n, f, depth=depth)
    pts = np.stack([np.zeros_like(d), np.zeros_like(d), -d, np.ones_like(d)], -1)
    clip = pts @ m.T
    return clip[:, 2] / clip[:, 3]


def _measured_step(d0, n, f, bits, depth, expected):
    """Brute force: sample eye distances around d0, store their window depth in the buffer's
    format, and measure the eye-space distance between the stored value's changes."""
    d = np.linspace(d0 - 6 * expected, d0 + 6 * expected, 50021)
    zw = _window_depths(d, n, f, depth)
    if bits == 32:
        stored = zw.astype(np.float32)
    else:
        stored = np.round(zw * (2**bits - 1))
    changes = d[1:][stored[1:] != stored[:-1]]
    assert len(changes) >= 4
    return np.median(np.diff(changes))


@pytest.mark.parametrize(
    "d0, n, f, bits, depth",
    [
        (10.0, 0.1, 100.0, 16, "gl"),
        (50.0, 0.5, 1000.0, 24, "gl"),
        (20.0, 0.1, 200.0, 24, "reversed"),
        (900.0, 0.1, 1000.0, 32, "gl"),
        (900.0, 0.1, 1000.0, 32, "reversed"),
        (30.0, 0.1, 100.0, 32, "dx"),
        (5e3, 0.1, None, 24, "dx"),
        (5e3, 0.1, None, 32, "reversed"),
    ],
)
def test_depth_resolution_matches_brute_force(d0, n, f, bits, depth):
    got = projection.depth_resolution(d0, n, f, bits, depth=depth)
    measured = _measured_step(d0, n, np.inf if f is None else f, bits, depth, got)
    assert got == pytest.approx(measured, rel=0.02)


def test_depth_resolution_integer_course_formula():
    # one 24-bit step is Δd = (f - n) d² / (f n (2^24 - 1)), the same in every depth mode
    d = np.array([1.0, 10.0, 100.0])
    n, f = 0.1, 1000.0
    want = (f - n) * d**2 / (f * n * (2**24 - 1))
    for depth in ("gl", "dx", "reversed"):
        np.testing.assert_allclose(projection.depth_resolution(d, n, f, 24, depth=depth), want, rtol=1e-12)
    # precision falls with the square of the distance
    r = projection.depth_resolution(d, n, f, 16)
    np.testing.assert_allclose(r[1:] / r[:-1], 100.0, rtol=1e-12)


def test_reversed_float_beats_gl_float_far_away():
    n, f = 0.1, 1000.0
    d = np.array([100.0, 500.0, 900.0])
    gl = projection.depth_resolution(d, n, f, 32, depth="gl")
    rev = projection.depth_resolution(d, n, f, 32, depth="reversed")
    assert np.all(rev * 1000 < gl)
    # a gl float buffer is no better than a 24-bit integer one at far distances
    assert np.all(gl >= 0.4 * projection.depth_resolution(d, n, f, 24, depth="gl"))
    # with reversed-Z and an infinite far plane a float buffer is still sub-millimetre at 1 km
    assert projection.depth_resolution(1000.0, 0.1, None, 32, depth="reversed") < 1e-3


def test_w_buffer_is_linear():
    n, f = 0.1, 1000.0
    d = np.array([1.0, 100.0, 900.0])
    np.testing.assert_allclose(projection.depth_resolution(d, n, f, 24, depth_buffer="w"),
                               (f - n) / (2**24 - 1), rtol=1e-12)
    # brute force for the float32 W-buffer at 500: stored (d - n)/(f - n) as float32
    d0 = 500.0
    got = projection.depth_resolution(d0, n, f, 32, depth_buffer="w")
    dd = np.linspace(d0 - 6 * got, d0 + 6 * got, 50021)
    stored = ((dd - n) / (f - n)).astype(np.float32)
    changes = dd[1:][stored[1:] != stored[:-1]]
    assert got == pytest.approx(np.median(np.diff(changes)), rel=0.02)
    with pytest.raises(ValueError):
        projection.depth_resolution(10.0, n, None, 24, depth_buffer="w")
    with pytest.raises(ValueError):
        projection.depth_resolution(10.0, n, f, 64)

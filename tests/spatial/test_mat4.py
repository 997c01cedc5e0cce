"""mat4: transforms against hand-built matrices, scipy rotations and np.linalg.inv."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from animkit.spatial import mat4


def _random_trs(rng, n):
    t = rng.normal(scale=5.0, size=(n, 3))
    q = Rotation.random(n, random_state=int(rng.integers(1 << 30))).as_quat()  # x, y, z, w
    s = rng.uniform(0.2, 3.0, size=(n, 3))
    return t, q, s


def _manual(t, q, s):
    """T @ R @ S built entry by entry, with the rotation from scipy."""
    n = len(t)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = t
    R = np.tile(np.eye(4), (n, 1, 1))
    R[:, :3, :3] = Rotation.from_quat(q).as_matrix()
    S = np.zeros((n, 4, 4))
    S[:, 0, 0], S[:, 1, 1], S[:, 2, 2], S[:, 3, 3] = s[:, 0], s[:, 1], s[:, 2], 1.0
    return T @ R @ S


def test_translation_scaling_rotation():
    rng = np.random.default_rng(0)
    t, q, s = _random_trs(rng, 10)
    p = rng.normal(size=(10, 3))
    ph = np.concatenate([p, np.ones((10, 1))], -1)
    np.testing.assert_allclose((mat4.translation(t) @ ph[..., None])[:, :3, 0], p + t, atol=1e-14)
    np.testing.assert_allclose((mat4.scaling(s) @ ph[..., None])[:, :3, 0], p * s, atol=1e-14)
    rot = mat4.rotation(q)
    np.testing.assert_allclose(rot[:, :3, :3], Rotation.from_quat(q).as_matrix(), atol=1e-14)
    np.testing.assert_array_equal(rot[:, 3], np.tile([0.0, 0, 0, 1], (10, 1)))
    np.testing.assert_array_equal(rot[:, :3, 3], 0.0)


def test_trs_matches_manual_product():
    rng = np.random.default_rng(1)
    t, q, s = _random_trs(rng, 40)
    np.testing.assert_allclose(mat4.trs(t, q, s), _manual(t, q, s), atol=1e-13)


def test_trs_broadcasts():
    rng = np.random.default_rng(2)
    t, q, s = _random_trs(rng, 5)
    m = mat4.trs(t[:, None], q[None, :], s[0])
    assert m.shape == (5, 5, 4, 4)
    np.testing.assert_allclose(m[2, 3], _manual(t[2:3], q[3:4], s[:1])[0], atol=1e-13)


def _same_rotation(q1, q2, atol):
    dot = np.abs(np.sum(q1 * q2, axis=-1))
    np.testing.assert_allclose(dot, 1.0, atol=atol)


def test_decompose_round_trip():
    rng = np.random.default_rng(3)
    t, q, s = _random_trs(rng, 60)
    t2, q2, s2 = mat4.decompose(mat4.trs(t, q, s))
    np.testing.assert_allclose(t2, t, atol=1e-13)
    np.testing.assert_allclose(s2, s, atol=1e-13)
    _same_rotation(q2, q, 1e-13)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_decompose_negative_scale(axis):
    rng = np.random.default_rng(4 + axis)
    t, q, s = _random_trs(rng, 30)
    s[:, axis] *= -1.0
    m = _manual(t, q, s)
    t2, q2, s2 = mat4.decompose(m)
    # one negative scale, always on x, magnitudes kept
    assert np.all(s2[:, 0] < 0) and np.all(s2[:, 1:] > 0)
    np.testing.assert_allclose(np.abs(s2), np.abs(s), atol=1e-13)
    np.testing.assert_allclose(t2, t, atol=1e-13)
    np.testing.assert_allclose(mat4.trs(t2, q2, s2), m, atol=1e-12)
    if axis == 0:
        _same_rotation(q2, q, 1e-13)


def test_decompose_zero_scale_still_composes():
    rng = np.random.default_rng(7)
    t, q, s = _random_trs(rng, 10)
    s[:, 1] = 0.0
    m = _manual(t, q, s)
    t2, q2, s2 = mat4.decompose(m)
    np.testing.assert_allclose(np.linalg.norm(q2, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(s2, s, atol=1e-13)
    np.testing.assert_allclose(mat4.trs(t2, q2, s2), m, atol=1e-12)


def test_normal_matrix_keeps_normals_perpendicular():
    rng = np.random.default_rng(8)
    t, q, _ = _random_trs(rng, 50)
    s = np.tile([4.0, 0.5, 1.0], (50, 1))  # strongly non-uniform
    m = _manual(t, q, s)
    tangent = rng.normal(size=(50, 3))
    normal = np.cross(tangent, rng.normal(size=(50, 3)))
    a = m[:, :3, :3]
    t_new = (a @ tangent[..., None])[..., 0]
    n_good = (mat4.normal_matrix(m) @ normal[..., None])[..., 0]
    n_bad = (a @ normal[..., None])[..., 0]
    cos_good = np.sum(t_new * n_good, -1) / np.linalg.norm(t_new, axis=-1) / np.linalg.norm(n_good, axis=-1)
    cos_bad = np.sum(t_new * n_bad, -1) / np.linalg.norm(t_new, axis=-1) / np.linalg.norm(n_bad, axis=-1)
    assert np.abs(cos_good).max() < 1e-12
    assert np.abs(cos_bad).max() > 0.1


def test_normal_matrix_is_inverse_transpose():
    rng = np.random.default_rng(9)
    m = rng.normal(size=(30, 4, 4))
    np.testing.assert_allclose(mat4.normal_matrix(m), np.swapaxes(np.linalg.inv(m[:, :3, :3]), -1, -2),
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(mat4.normal_matrix(m[:, :3, :3]), mat4.normal_matrix(m), atol=0)
    r = Rotation.random(5, random_state=10).as_matrix()
    np.testing.assert_allclose(mat4.normal_matrix(r), r, atol=1e-14)


def test_cofactor_is_adjugate_transpose_and_det():
    rng = np.random.default_rng(11)
    m = rng.normal(size=(7, 5, 4, 4))
    c, det = mat4.cofactor(m)
    a = m[..., :3, :3]
    np.testing.assert_allclose(det, np.linalg.det(a), rtol=1e-12, atol=1e-12)
    # C = det(A) (A^-1)^T, and Cᵀ A = det(A) I
    np.testing.assert_allclose(c, det[..., None, None] * np.swapaxes(np.linalg.inv(a), -1, -2), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.swapaxes(c, -1, -2) @ a, det[..., None, None] * np.eye(3), atol=1e-12)
    n, d = mat4.normal_matrix(m, return_det=True)
    np.testing.assert_array_equal(n, mat4.normal_matrix(m))
    np.testing.assert_allclose(d, np.linalg.det(a), rtol=1e-12, atol=1e-12)


def test_normal_matrix_mirror_and_singular():
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(mat4.normal_matrix(mirror), np.diag([-1.0, 1.0, 1.0]))
    flat = np.diag([2.0, 3.0, 0.0, 1.0])  # z collapsed: no inverse
    n = mat4.normal_matrix(flat)
    assert np.all(np.isfinite(n))
    # the cofactor matrix: z normals stay along z, in-plane normals collapse
    np.testing.assert_allclose(n, np.diag([0.0, 0.0, 6.0]))


def test_rigid_inverse_matches_linalg_inv():
    rng = np.random.default_rng(11)
    t, q, _ = _random_trs(rng, 40)
    m = _manual(t, q, np.ones((40, 3)))
    np.testing.assert_allclose(mat4.rigid_inverse(m), np.linalg.inv(m), atol=1e-13)
    np.testing.assert_allclose(mat4.rigid_inverse(m) @ m, np.broadcast_to(np.eye(4), m.shape), atol=1e-13)


def test_change_of_basis_maps_axes():
    rng = np.random.default_rng(12)
    frame = Rotation.random(8, random_state=13).as_matrix()
    s, t, u = frame[..., 0], frame[..., 1], frame[..., 2]
    o = rng.normal(size=(8, 3))
    m = mat4.change_of_basis(o, s, t, u)

    def apply(mm, p):
        return (mm @ np.concatenate([p, np.ones(p.shape[:-1] + (1,))], -1)[..., None])[..., :3, 0]

    np.testing.assert_allclose(apply(m, np.zeros((8, 3))), o, atol=1e-14)
    for k, axis in enumerate((s, t, u)):
        e = np.zeros((8, 3))
        e[:, k] = 1.0
        np.testing.assert_allclose(apply(m, e), o + axis, atol=1e-14)
    abc = rng.normal(size=(8, 3))
    np.testing.assert_allclose(apply(m, abc), o + abc[:, :1] * s + abc[:, 1:2] * t + abc[:, 2:] * u, atol=1e-13)
    inv = mat4.change_of_basis(o, s, t, u, inverse=True)
    np.testing.assert_allclose(inv[:, :3, :3], np.swapaxes(m[:, :3, :3], -1, -2), atol=0)
    np.testing.assert_allclose(inv, np.linalg.inv(m), atol=1e-13)
    np.testing.assert_allclose(apply(inv, apply(m, abc)), abc, atol=1e-13)


def test_look_at_frame():
    rng = np.random.default_rng(14)
    eye = rng.normal(scale=5, size=(20, 3))
    target = rng.normal(scale=5, size=(20, 3))
    up = np.array([0.0, 1.0, 0.0])
    v = mat4.look_at(eye, target, up)

    def apply(mm, p):
        return (mm[..., :3, :3] @ p[..., None])[..., 0] + mm[..., :3, 3]

    np.testing.assert_allclose(apply(v, eye), 0.0, atol=1e-13)
    dist = np.linalg.norm(target - eye, axis=-1)
    np.testing.assert_allclose(apply(v, target), np.stack([0 * dist, 0 * dist, -dist], -1), atol=1e-12)
    up_cam = (v[:, :3, :3] @ up)
    np.testing.assert_allclose(up_cam[:, 0], 0.0, atol=1e-14)  # up stays in the YZ plane
    assert np.all(up_cam[:, 1] > 0)
    np.testing.assert_allclose(np.linalg.det(v), 1.0, atol=1e-13)


def test_look_at_matches_glu_formula():
    # gluLookAt (Mesa): F = center - eye, f = F/|F|, s = f x up', u = s' x f, M = [s'; u; -f], then
    # translate by -eye.  Written here in full for a single hand-picked camera.
    eye, center, up = np.array([1.0, 2.0, 3.0]), np.array([-2.0, 0.5, -1.0]), np.array([0.1, 1.0, 0.2])
    f = (center - eye) / np.linalg.norm(center - eye)
    s = np.cross(f, up / np.linalg.norm(up))
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    rot = np.eye(4)
    rot[0, :3], rot[1, :3], rot[2, :3] = s, u, -f
    tr = np.eye(4)
    tr[:3, 3] = -eye
    np.testing.assert_allclose(mat4.look_at(eye, center, up), rot @ tr, atol=1e-14)


def test_look_at_degenerate_raises():
    with pytest.raises(ValueError):
        mat4.look_at([0, 0, 0], [0, 0, 0], [0, 1, 0])
    with pytest.raises(ValueError):
        mat4.look_at([0, 0, 0], [0, 5, 0], [0, 1, 0])


def test_homogeneous():
    rng = np.random.default_rng(15)
    p = rng.normal(size=(4, 6, 3))
    ph = mat4.to_homogeneous(p)
    assert ph.shape == (4, 6, 4)
    np.testing.assert_array_equal(ph[..., 3], 1.0)
    np.testing.assert_array_equal(mat4.from_homogeneous(ph), p)
    w = rng.uniform(0.5, 2.0, size=(4, 6))
    scaled = np.concatenate([p * w[..., None], w[..., None]], -1)
    np.testing.assert_allclose(mat4.from_homogeneous(scaled), p, atol=1e-15)
    d = mat4.to_homogeneous(p, w=0.0)
    np.testing.assert_array_equal(d[..., 3], 0.0)
    # w == 0 rows are directions: xyz comes back unchanged
    np.testing.assert_array_equal(mat4.from_homogeneous(d), p)
    # directions ignore translation, points do not
    T = mat4.translation([1.0, 2.0, 3.0])
    np.testing.assert_array_equal((T @ d[..., None])[..., :3, 0], p)
    np.testing.assert_allclose((T @ ph[..., None])[..., :3, 0], p + [1.0, 2.0, 3.0], atol=1e-15)


def test_transform_points_and_vectors():
    rng = np.random.default_rng(16)
    m = rng.normal(size=(3, 4, 4))
    p = rng.normal(size=(3, 7, 3))
    ph = np.concatenate([p, np.ones((3, 7, 1))], -1)
    want = np.empty_like(p)
    for i in range(3):
        for j in range(7):
            h = m[i] @ ph[i, j]
            want[i, j] = h[:3] / h[3]
    np.testing.assert_allclose(mat4.transform_points(m, p), want, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(mat4.transform_vectors(m, p),
                               np.einsum("bij,bnj->bni", m[:, :3, :3], p), atol=1e-13)
    # one matrix over many point sets
    np.testing.assert_allclose(mat4.transform_points(m[0], p)[2], np.stack(
        [(m[0] @ h)[:3] / (m[0] @ h)[3] for h in ph[2]]), rtol=1e-10, atol=1e-12)

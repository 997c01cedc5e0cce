"""rotmat: Rodrigues exp/log against scipy's rotation vectors, matrix slerp against the
defining properties (endpoints, constant angular velocity) and scipy's Slerp, and
orthonormalize against the polar decomposition of a known product."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from animkit.spatial import rotmat


def _unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _angle_between(a, b):
    """Geodesic angle of the relative rotation aᵀb, from its trace (an independent formula)."""
    c = (np.trace(np.swapaxes(a, -1, -2) @ b, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def test_hat_is_cross_product():
    rng = np.random.default_rng(0)
    w, v = rng.normal(size=(2, 20, 3))
    np.testing.assert_allclose((rotmat.hat(w) @ v[..., None])[..., 0], np.cross(w, v), atol=1e-14)


def test_exp_matches_scipy_random():
    rng = np.random.default_rng(1)
    w = _unit(rng, 200) * rng.uniform(0.0, np.pi, size=(200, 1))
    np.testing.assert_allclose(rotmat.exp(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-14)


def test_exp_batched_shape_and_identity():
    rng = np.random.default_rng(2)
    w = rng.normal(size=(4, 5, 3))
    r = rotmat.exp(w)
    assert r.shape == (4, 5, 3, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-14)
    assert np.array_equal(rotmat.exp(np.zeros(3)), np.eye(3))


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-6, 9.99e-4, 1e-3, 1.001e-3, 1e-2])
def test_exp_near_zero_matches_first_order_and_scipy(angle):
    rng = np.random.default_rng(3)
    w = _unit(rng, 50) * angle
    r = rotmat.exp(w)
    np.testing.assert_allclose(r, Rotation.from_rotvec(w).as_matrix(), atol=4e-16, rtol=0)
    # the second-order expansion I + K + K²/2 is exact to O(θ³)
    k = np.zeros((50, 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    k = k - np.swapaxes(k, -1, -2)
    np.testing.assert_allclose(r, np.eye(3) + k + k @ k / 2.0, atol=angle**3 + 1e-17, rtol=0)


def test_log_matches_scipy_random():
    rng = np.random.default_rng(4)
    w = _unit(rng, 300) * rng.uniform(0.0, np.pi - 1e-3, size=(300, 1))
    np.testing.assert_allclose(rotmat.log(Rotation.from_rotvec(w).as_matrix()), w, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-14, 1e-10, 1e-7, 9.99e-4, 1e-3, 1.001e-3])
def test_log_near_zero(angle):
    rng = np.random.default_rng(5)
    w = _unit(rng, 50) * angle
    got = rotmat.log(Rotation.from_rotvec(w).as_matrix())
    np.testing.assert_allclose(got, w, atol=1e-16 + 1e-12 * angle, rtol=0)
    np.testing.assert_allclose(got, Rotation.from_rotvec(w).as_rotvec(), atol=1e-16 + 1e-12 * angle, rtol=0)


@pytest.mark.parametrize("delta", [1e-7, 3e-8, 1e-9, 1e-12, 1e-3, 0.5])
def test_log_near_pi(delta):
    rng = np.random.default_rng(6)
    u = _unit(rng, 100)
    w = u * (np.pi - delta)
    got = rotmat.log(Rotation.from_rotvec(w).as_matrix())
    np.testing.assert_allclose(got, w, atol=1e-12)
    np.testing.assert_allclose(got, Rotation.from_rotvec(w).as_rotvec(), atol=1e-12)


def test_log_at_pi_up_to_sign():
    rng = np.random.default_rng(7)
    u = _unit(rng, 100)
    # R = 2 u uᵀ - I is the half turn about u (Rodrigues at θ = π)
    r = 2.0 * u[:, :, None] * u[:, None, :] - np.eye(3)
    got = rotmat.log(r)
    err = np.minimum(np.linalg.norm(got - np.pi * u, axis=-1), np.linalg.norm(got + np.pi * u, axis=-1))
    assert err.max() < 1e-12
    np.testing.assert_allclose(rotmat.exp(got), r, atol=1e-14)


def test_exp_log_round_trip_all_ranges():
    rng = np.random.default_rng(8)
    angles = np.concatenate([rng.uniform(0, np.pi, 200), np.pi - 10.0 ** rng.uniform(-9, -1, 50),
                             10.0 ** rng.uniform(-12, -2, 50)])
    w = _unit(rng, angles.size) * angles[:, None]
    np.testing.assert_allclose(rotmat.log(rotmat.exp(w)), w, atol=1e-12)
    r = Rotation.random(100, random_state=9).as_matrix()
    np.testing.assert_allclose(rotmat.exp(rotmat.log(r)), r, atol=1e-13)


def test_slerp_endpoints_and_broadcasting():
    q = Rotation.random(6, random_state=10).as_matrix()
    r = Rotation.random(6, random_state=11).as_matrix()
    np.testing.assert_allclose(rotmat.slerp(q, r, 0.0), q, atol=1e-14)
    np.testing.assert_allclose(rotmat.slerp(q, r, 1.0), r, atol=1e-13)
    t = np.linspace(0, 1, 7)[:, None]
    out = rotmat.slerp(q, r, t)
    assert out.shape == (7, 6, 3, 3)
    per_matrix_t = rotmat.slerp(q, r, np.linspace(0, 1, 6))
    assert per_matrix_t.shape == (6, 3, 3)
    np.testing.assert_allclose(per_matrix_t[3], rotmat.slerp(q[3], r[3], 0.6), atol=1e-15)


def test_slerp_constant_angular_velocity():
    q = Rotation.random(20, random_state=12).as_matrix()
    r = Rotation.random(20, random_state=13).as_matrix()
    t = np.linspace(0.0, 1.0, 11)
    path = rotmat.slerp(q[None], r[None], t[:, None])  # (11, 20, 3, 3)
    steps = _angle_between(path[:-1], path[1:])
    total = _angle_between(q, r)
    np.testing.assert_allclose(steps, np.broadcast_to(total / 10.0, steps.shape), atol=1e-10)
    # and it stays on the one rotation axis: every step is the same relative rotation
    rel = np.swapaxes(path[:-1], -1, -2) @ path[1:]
    np.testing.assert_allclose(rel, np.broadcast_to(rel[:1], rel.shape), atol=1e-12)


def test_slerp_matches_scipy_slerp():
    rng = np.random.default_rng(14)
    for _ in range(5):
        key = Rotation.random(2, random_state=int(rng.integers(1 << 30)))
        t = rng.uniform(0, 1, 9)
        want = Slerp([0.0, 1.0], key)(t).as_matrix()
        km = key.as_matrix()
        np.testing.assert_allclose(rotmat.slerp(km[0], km[1], t), want, atol=1e-12)


def test_orthonormalize_recovers_polar_factor():
    rng = np.random.default_rng(15)
    r0 = Rotation.random(50, random_state=16).as_matrix()
    a = rng.normal(scale=0.05, size=(50, 3, 3))
    sym = np.eye(3) + 0.5 * (a + np.swapaxes(a, -1, -2))  # symmetric positive definite
    m = r0 @ sym  # polar decomposition: the orthogonal factor is r0
    got = rotmat.orthonormalize(m)
    np.testing.assert_allclose(got, r0, atol=1e-13)


def test_orthonormalize_drifted_and_reflected():
    rng = np.random.default_rng(17)
    r0 = Rotation.random(50, random_state=18).as_matrix()
    m = r0 + rng.normal(scale=1e-3, size=r0.shape)
    got = rotmat.orthonormalize(m)
    eye = np.broadcast_to(np.eye(3), got.shape)
    np.testing.assert_allclose(np.swapaxes(got, -1, -2) @ got, eye, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-14)
    assert np.abs(got - r0).max() < 1e-2
    # the nearest rotation is at least as close to m as the rotation m drifted from
    assert np.all(np.linalg.norm(got - m, axis=(-2, -1)) <= np.linalg.norm(r0 - m, axis=(-2, -1)) + 1e-15)
    mirrored = r0 @ np.diag([1.0, 1.0, -1.0])
    np.testing.assert_allclose(np.linalg.det(rotmat.orthonormalize(mirrored)), 1.0, atol=1e-14)
    np.testing.assert_allclose(rotmat.orthonormalize(r0), r0, atol=1e-14)

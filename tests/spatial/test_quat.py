"""animkit.spatial.quat against scipy's Rotation/Slerp, the course's formulas written out here,
rotmat's matrix slerp and algebraic identities.  Quaternions are (x, y, z, w) like scipy's."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from animkit.spatial import quat, rotmat

N = 2000
HYP = settings(max_examples=60, deadline=None, derandomize=True)


def rng(seed=0):
    return np.random.default_rng(seed)


def random_quats(n, seed=0):
    return Rotation.random(n, random_state=seed).as_quat()


def same_rotation(a, b):
    """max |1 - |a·b|| over a batch: 0 when a = ±b."""
    return np.max(np.abs(1.0 - np.abs(np.sum(a * b, axis=-1))))


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def rot_angle(A, B):
    """Angle between rotation matrices from the Frobenius distance |A - B| = 2√2 sin(θ/2)."""
    d = np.linalg.norm(A - B, axis=(-2, -1))
    return 2.0 * np.arcsin(np.minimum(d / (2.0 * np.sqrt(2.0)), 1.0))


quat_strategy = st.tuples(*[st.floats(-1.0, 1.0) for _ in range(4)]).filter(
    lambda c: sum(x * x for x in c) > 1e-3
).map(lambda c: np.array(c) / np.linalg.norm(c))


# --- algebra -----------------------------------------------------------------------------------

def test_mul_composes_like_scipy():
    a, b = random_quats(N, 1), random_quats(N, 2)
    ref = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    assert same_rotation(quat.mul(a, b), ref) < 1e-14
    # Hamilton's rules i j = k, j k = i, k i = j and i² = -1, spelled out in (x, y, z, w).
    i, j, k, one = np.eye(4)
    np.testing.assert_array_equal(quat.mul(i, j), k)
    np.testing.assert_array_equal(quat.mul(j, k), i)
    np.testing.assert_array_equal(quat.mul(k, i), j)
    np.testing.assert_array_equal(quat.mul(i, i), -one)


def test_mul_broadcasts():
    a, b = random_quats(3, 1), random_quats(5, 2)
    out = quat.mul(a[:, None, :], b[None, :, :])
    assert out.shape == (3, 5, 4)
    np.testing.assert_allclose(out[2, 4], quat.mul(a[2], b[4]), atol=1e-15)


def test_conj_inv_normalize():
    q = rng(3).normal(size=(N, 4)) * 3.0
    np.testing.assert_allclose(quat.mul(q, quat.inv(q)), np.tile([0, 0, 0, 1.0], (N, 1)), atol=1e-13)
    np.testing.assert_array_equal(quat.conj(q)[:, :3], -q[:, :3])
    np.testing.assert_array_equal(quat.conj(q)[:, 3], q[:, 3])
    n = quat.normalize(q)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(n * np.linalg.norm(q, axis=-1, keepdims=True), q, atol=1e-13)
    with pytest.raises(ValueError, match="zero quaternion"):
        quat.normalize([[0, 0, 0, 1.0], [0, 0, 0, 0]])
    with pytest.raises(ValueError, match="zero quaternion"):
        quat.inv(np.zeros(4))


def test_exp_log_match_the_definition():
    g = rng(4)
    u = unit(g.normal(size=(N, 3)))
    phi = g.uniform(0.0, np.pi, N)
    q = np.concatenate([u * np.sin(phi)[:, None], np.cos(phi)[:, None]], axis=-1)
    np.testing.assert_allclose(quat.log(q), phi[:, None] * u, atol=1e-12)
    np.testing.assert_allclose(quat.exp(phi[:, None] * u), q, atol=1e-15)
    # Rotation vector of the rotation is twice the quaternion log (scipy's rotvec, |θ| <= π).
    qs = random_quats(N, 5)
    qs = qs * np.sign(qs[:, 3:4])
    np.testing.assert_allclose(2.0 * quat.log(qs), Rotation.from_quat(qs).as_rotvec(), atol=1e-12)


def test_exp_log_at_the_identity_and_minus_identity():
    np.testing.assert_array_equal(quat.exp(np.zeros(3)), [0, 0, 0, 1.0])
    np.testing.assert_array_equal(quat.log([0, 0, 0, 1.0]), [0, 0, 0])
    v = quat.log([0, 0, 0, -1.0])
    assert np.linalg.norm(v) == pytest.approx(np.pi)
    np.testing.assert_allclose(quat.exp(v), [0, 0, 0, -1.0], atol=1e-15)
    tiny = np.array([1e-12, -2e-12, 3e-12])
    np.testing.assert_allclose(quat.exp(tiny)[:3], tiny, rtol=1e-15)
    np.testing.assert_allclose(quat.log(quat.exp(tiny)), tiny, rtol=1e-12)


def test_pow_scales_the_angle():
    g = rng(6)
    u = unit(g.normal(size=(N, 3)))
    theta = g.uniform(0.0, 2 * np.pi, N)
    t = g.uniform(-2.0, 3.0, N)
    q = np.concatenate([u * np.sin(theta / 2)[:, None], np.cos(theta / 2)[:, None]], axis=-1)
    expect = np.concatenate([u * np.sin(t * theta / 2)[:, None], np.cos(t * theta / 2)[:, None]], axis=-1)
    np.testing.assert_allclose(quat.pow(q, t), expect, atol=1e-12)
    np.testing.assert_allclose(quat.pow(q, 2.0), quat.mul(q, q), atol=1e-12)


def test_rotate_matches_matrix_and_scipy():
    q = random_quats(N, 7)
    v = rng(7).normal(size=(N, 3))
    out = quat.rotate(q, v)
    np.testing.assert_allclose(out, Rotation.from_quat(q).apply(v), atol=1e-13)
    np.testing.assert_allclose(out, np.einsum("nij,nj->ni", quat.to_matrix(q), v), atol=1e-13)
    # one rotation, many vectors
    many = quat.rotate(q[0], v)
    np.testing.assert_allclose(many, v @ quat.to_matrix(q[0]).T, atol=1e-13)


def test_axis_angle_round_trip_and_ranges():
    g = rng(8)
    axis = g.normal(size=(N, 3))
    ang = g.uniform(-np.pi, np.pi, N)
    q = quat.from_axis_angle(axis, ang)
    np.testing.assert_allclose(q, Rotation.from_rotvec(unit(axis) * ang[:, None]).as_quat(), atol=1e-15)
    a2, ang2 = quat.to_axis_angle(q)
    assert np.all((ang2 >= 0) & (ang2 <= np.pi))
    np.testing.assert_allclose(np.linalg.norm(a2, axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(a2 * ang2[:, None], unit(axis) * ang[:, None], atol=1e-12)
    # -q is the same rotation: w < 0 is flipped, so the angle still lands in [0, π].
    a3, ang3 = quat.to_axis_angle(-q)
    np.testing.assert_allclose(a3 * ang3[:, None], unit(axis) * ang[:, None], atol=1e-12)
    ident_axis, ident_angle = quat.to_axis_angle([0, 0, 0, 1.0])
    assert ident_angle == 0.0 and np.linalg.norm(ident_axis) == 1.0
    with pytest.raises(ValueError, match="zero length"):
        quat.from_axis_angle([0, 0, 0], 1.0)


def test_from_axis_angle_broadcasts_angle():
    out = quat.from_axis_angle([0, 0, 2.0], np.array([0.0, np.pi / 2, np.pi]))
    s = np.sqrt(0.5)
    np.testing.assert_allclose(out, [[0, 0, 0, 1], [0, 0, s, s], [0, 0, 1, 0]], atol=1e-16)


# --- matrices ----------------------------------------------------------------------------------

def course_matrix(q):
    """The course's quaternion-to-matrix formula (column vectors), entry by entry."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def test_to_matrix_is_the_course_formula_and_scipys():
    q = random_quats(N, 9)
    m = quat.to_matrix(q)
    np.testing.assert_allclose(m, course_matrix(q), atol=1e-15)
    np.testing.assert_allclose(m, Rotation.from_quat(q).as_matrix(), atol=1e-14)
    # The same matrix from R = (w² - u·u) I + 2 u uᵀ + 2 w [u]×.
    u, w = q[:, :3], q[:, 3]
    ux = np.zeros((N, 3, 3))
    ux[:, 0, 1], ux[:, 0, 2], ux[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
    ux = ux - np.swapaxes(ux, 1, 2)
    alt = (w * w - np.sum(u * u, -1))[:, None, None] * np.eye(3) + 2 * u[:, :, None] * u[:, None, :]
    np.testing.assert_allclose(m, alt + 2 * w[:, None, None] * ux, atol=1e-14)


def test_to_matrix_orthonormal_det_one():
    m = quat.to_matrix(random_quats(N, 10))
    np.testing.assert_allclose(m @ np.swapaxes(m, 1, 2), np.broadcast_to(np.eye(3), m.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-14)


def test_matrix_round_trip_random():
    q = random_quats(N, 11)
    m = Rotation.from_quat(q).as_matrix()
    back = quat.from_matrix(m)
    assert same_rotation(back, q) < 1e-15
    assert np.all(back[:, 3] >= 0)
    np.testing.assert_allclose(quat.to_matrix(back), m, atol=1e-14)


def half_turns(n, seed):
    axis = unit(rng(seed).normal(size=(n, 3)))
    # R = 2 u uᵀ - I: a rotation by π, trace -1, built without any quaternion.
    return axis, 2 * axis[:, :, None] * axis[:, None, :] - np.eye(3)


def test_from_matrix_half_turns():
    axis, m = half_turns(N, 12)
    np.testing.assert_allclose(np.trace(m, axis1=1, axis2=2), -1.0, atol=1e-14)
    q = quat.from_matrix(m)
    assert same_rotation(q, np.concatenate([axis, np.zeros((N, 1))], -1)) < 1e-15
    np.testing.assert_allclose(quat.to_matrix(q), m, atol=1e-14)
    # Half turns about the coordinate axes: the diagonal has two -1s.
    for k, e in enumerate(np.eye(3)):
        m3 = 2 * np.outer(e, e) - np.eye(3)
        expect = np.zeros(4)
        expect[k] = 1.0
        assert same_rotation(quat.from_matrix(m3), expect) < 1e-16


@pytest.mark.parametrize("eps", [1e-7, 1e-9, 1e-12])
def test_from_matrix_near_half_turns(eps):
    axis = unit(rng(13).normal(size=(N, 3)))
    rotvec = axis * (np.pi - eps)
    m = Rotation.from_rotvec(rotvec).as_matrix()
    q = quat.from_matrix(m)
    assert same_rotation(q, Rotation.from_rotvec(rotvec).as_quat()) < 1e-15
    np.testing.assert_allclose(quat.to_matrix(q), m, atol=1e-14)
    _, ang = quat.to_axis_angle(q)
    np.testing.assert_allclose(ang, np.pi - eps, atol=1e-13)


def test_from_matrix_identity_and_batch_shape():
    np.testing.assert_array_equal(quat.from_matrix(np.eye(3)), [0, 0, 0, 1.0])
    m = Rotation.random(12, random_state=14).as_matrix().reshape(3, 4, 3, 3)
    assert quat.from_matrix(m).shape == (3, 4, 4)


# --- between -----------------------------------------------------------------------------------

def test_between_random_pairs():
    g = rng(15)
    s, t = g.normal(size=(N, 3)) * 5, g.normal(size=(N, 3)) * 0.1
    q = quat.between(s, t)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(quat.rotate(q, unit(s)), unit(t), atol=1e-14)
    # Shortest: the rotation angle is the angle between s and t, about an axis normal to both.
    _, ang = quat.to_axis_angle(q)
    between_angle = np.arctan2(np.linalg.norm(np.cross(s, t), axis=-1), np.sum(s * t, -1))
    np.testing.assert_allclose(ang, between_angle, atol=1e-13)
    np.testing.assert_allclose(np.sum(q[:, :3] * s, -1), 0.0, atol=1e-13)
    np.testing.assert_allclose(np.sum(q[:, :3] * t, -1), 0.0, atol=1e-13)


@HYP
@given(quat_strategy, st.floats(0.01, 100.0), st.floats(-np.pi, np.pi))
def test_between_property(q0, scale, spin):
    s = np.array([1.0, -2.0, 0.5])
    t = quat.rotate(q0, s) * scale
    q = quat.between(s, t)
    np.testing.assert_allclose(quat.rotate(q, unit(s)), unit(t), atol=1e-12)


def test_between_parallel_and_antiparallel():
    s = rng(16).normal(size=(200, 3))
    np.testing.assert_allclose(quat.between(s, 3 * s), np.tile([0, 0, 0, 1.0], (200, 1)), atol=1e-15)
    q = quat.between(s, -0.5 * s)
    np.testing.assert_allclose(q[:, 3], 0.0, atol=1e-15)  # a half turn ...
    np.testing.assert_allclose(np.sum(q[:, :3] * s, -1), 0.0, atol=1e-14)  # ... about an axis ⟂ s
    np.testing.assert_allclose(quat.rotate(q, unit(s)), -unit(s), atol=1e-14)
    for e in np.eye(3):
        np.testing.assert_allclose(quat.rotate(quat.between(e, -e), e), -e, atol=1e-15)


@pytest.mark.parametrize("gap", [1e-6, 1e-9, 1e-12])
def test_between_nearly_antiparallel(gap):
    s = unit(rng(17).normal(size=(200, 3)))
    axis = unit(np.cross(s, rng(18).normal(size=(200, 3))))
    t = Rotation.from_rotvec(axis * (np.pi - gap)).apply(s)
    q = quat.between(s, t)
    np.testing.assert_allclose(quat.rotate(q, s), t, atol=1e-13)


def test_between_zero_length_raises():
    with pytest.raises(ValueError, match="source direction s has zero length"):
        quat.between([0, 0, 0], [1, 0, 0])
    with pytest.raises(ValueError, match="target direction t has zero length"):
        quat.between([[1, 0, 0], [0, 1, 0]], [[0, 0, 1], [0, 0, 0]])


# --- slerp / nlerp / angle ---------------------------------------------------------------------

def test_angle_matches_scipy_and_sign_invariance():
    q, r = random_quats(N, 19), random_quats(N, 20)
    ref = (Rotation.from_quat(q).inv() * Rotation.from_quat(r)).magnitude()
    np.testing.assert_allclose(quat.angle(q, r), ref, atol=1e-13)
    np.testing.assert_array_equal(quat.angle(q, -r), quat.angle(q, r))
    a = quat.angle(q, r)
    assert np.all((a >= 0) & (a <= np.pi))


def test_angle_is_accurate_for_tiny_and_half_turns():
    q = random_quats(200, 21)
    axis = unit(rng(21).normal(size=(200, 3)))
    for small in (1e-12, 1e-8):
        r = quat.mul(q, quat.from_axis_angle(axis, small))
        # r itself is rounded to ~1e-16 per component, which bounds how well its angle is
        # defined; 2 acos|q·r| would be off by ~1e-8 here.
        np.testing.assert_allclose(quat.angle(q, r), small, rtol=0, atol=5e-16)
    r = quat.mul(q, quat.from_axis_angle(axis, np.pi - 1e-9))
    np.testing.assert_allclose(quat.angle(q, r), np.pi - 1e-9, atol=1e-14)


def test_slerp_endpoints_exact():
    q, r = random_quats(N, 22), random_quats(N, 23)
    np.testing.assert_array_equal(quat.slerp(q, r, 0.0), q)
    flip = np.where(np.sum(q * r, -1) < 0, -1.0, 1.0)[:, None]
    np.testing.assert_array_equal(quat.slerp(q, r, 1.0), flip * r)
    # also for nearly equal keys (the normalized-lerp branch)
    r2 = quat.mul(q, quat.from_axis_angle([0, 0, 1.0], 1e-9))
    np.testing.assert_array_equal(quat.slerp(q, r2, 0.0), q)
    np.testing.assert_array_equal(quat.slerp(q, r2, 1.0), r2)


def test_slerp_shortest_path_and_unit_norm():
    g = rng(24)
    q, r = random_quats(N, 24), random_quats(N, 25)
    t = g.uniform(-0.5, 1.5, N)
    out = quat.slerp(q, r, t)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(quat.slerp(q, -r, t), out, atol=1e-15)
    # The path is the shorter rotation, angle(q, r) <= π, never the 2π - θ of the long way;
    # extrapolated far enough the turn wraps past π and the geodesic angle comes back down.
    turned = np.abs(t) * quat.angle(q, r)
    np.testing.assert_allclose(quat.angle(q, out), np.pi - np.abs(np.pi - turned), atol=1e-12)


def test_slerp_flips_on_animated_cube_keys():
    # AnimatedCube's rotation keys (float32 from the sample's output accessor): identity, then a
    # half turn about +y stored as (0, 1, 0, cos(π/2) in float32).  q·r = -4.37e-8 < 0, so the
    # spec (and three.js) negate r: the cube turns through -90° about y, not +90°.
    q = np.array([0.0, 0.0, 0.0, 1.0])
    r = np.array([0.0, 1.0, 0.0, np.float32(-4.37113883e-08)])
    assert np.dot(q, r) < 0
    mid = quat.slerp(q, r, 0.5)
    s = np.sqrt(0.5)
    np.testing.assert_allclose(mid, [0.0, -s, 0.0, s], atol=1e-7)
    np.testing.assert_allclose(quat.nlerp(q, r, 0.5), [0.0, -s, 0.0, s], atol=1e-7)


@HYP
@given(quat_strategy, quat_strategy, st.floats(-0.5, 1.5), st.floats(-0.5, 1.5))
def test_slerp_constant_angular_velocity(q, r, a, b):
    qa, qb = quat.slerp(q, r, a), quat.slerp(q, r, b)
    # |a - b| <= 2 can turn past π; the geodesic angle then comes back down.
    turned = abs(a - b) * quat.angle(q, r)
    assert quat.angle(qa, qb) == pytest.approx(np.pi - abs(np.pi - turned), abs=1e-10)


def test_slerp_is_q_times_relative_power():
    g = rng(26)
    q, r = random_quats(N, 26), random_quats(N, 27)
    t = g.uniform(-1.0, 2.0, N)
    r_short = r * np.where(np.sum(q * r, -1) < 0, -1.0, 1.0)[:, None]
    closed = quat.mul(q, quat.pow(quat.mul(quat.conj(q), r_short), t))
    np.testing.assert_allclose(quat.slerp(q, r, t), closed, atol=1e-12)


def test_slerp_matches_scipy_slerp():
    keys = random_quats(1000, 28)
    times = np.sort(rng(28).uniform(0.0, 10.0, 1000))
    # 40,000 samples span several of slerp's internal blocks.
    samples = rng(29).uniform(times[0], times[-1], 40_000)
    i = np.clip(np.searchsorted(times, samples, side="right") - 1, 0, len(times) - 2)
    u = (samples - times[i]) / (times[i + 1] - times[i])
    ours = quat.slerp(keys[i], keys[i + 1], u)
    ref = Slerp(times, Rotation.from_quat(keys))(samples).as_quat()
    assert same_rotation(ours, ref) < 1e-13


def test_slerp_matches_matrix_slerp():
    g = rng(30)
    q, r = random_quats(N, 30), random_quats(N, 31)
    t = g.uniform(0.0, 1.0, N)
    Q, R = quat.to_matrix(q), quat.to_matrix(r)
    err = rot_angle(quat.to_matrix(quat.slerp(q, r, t)), rotmat.slerp(Q, R, t))
    assert err.max() < 1e-9


def test_slerp_broadcasts_t():
    q, r = random_quats(5, 32), random_quats(5, 33)
    t = np.linspace(0, 1, 7)[:, None]
    out = quat.slerp(q, r, t)
    assert out.shape == (7, 5, 4)
    for a in range(7):
        for b in range(5):
            np.testing.assert_allclose(out[a, b], quat.slerp(q[b], r[b], t[a, 0]), atol=1e-15)
    assert quat.slerp(q[0], r[0], np.zeros((2, 3))).shape == (2, 3, 4)


def test_slerp_nearly_parallel_keys():
    q = random_quats(500, 34)
    axis = unit(rng(34).normal(size=(500, 3)))
    t = rng(35).uniform(0, 1, 500)
    for small in (0.0, 1e-12, 1e-7, 3e-5, 1e-4):
        r = quat.mul(q, quat.from_axis_angle(axis, small))
        out = quat.slerp(q, r, t)
        assert np.all(np.isfinite(out))
        np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-15)
        np.testing.assert_allclose(quat.angle(q, out), t * small, atol=1e-15)
        # -r is the same rotation: flipped onto q's side it takes the same near branch.
        np.testing.assert_allclose(quat.slerp(q, -r, t), out, atol=1e-15)


def test_nlerp_blend():
    g = rng(36)
    n = 40_000  # several of nlerp's internal blocks
    q, r = random_quats(n, 36), random_quats(n, 37)
    t = g.uniform(0, 1, n)
    r_short = r * np.where(np.sum(q * r, -1) < 0, -1.0, 1.0)[:, None]
    blend = (1 - t)[:, None] * q + t[:, None] * r_short
    np.testing.assert_allclose(quat.nlerp(q, r, t), unit(blend), atol=1e-15)
    np.testing.assert_allclose(quat.nlerp(q, -r, t), quat.nlerp(q, r, t), atol=1e-15)
    # By symmetry the two paths cross at the midpoint.
    np.testing.assert_allclose(quat.nlerp(q, r, 0.5), quat.slerp(q, r, 0.5), atol=1e-14)
    np.testing.assert_allclose(quat.nlerp(q, r, 0.0), q, atol=1e-15)


# --- sign helpers: align, continuous, canonical -------------------------------------------------


def signed_quats(n, seed):
    """Unit quaternions with random signs and exact zeros in some components (the tie cases)."""
    g = rng(seed)
    q = random_quats(n, seed) * g.choice([-1.0, 1.0], size=(n, 1))
    # A quarter of them on the w = 0 plane, some of those also with x = 0 or x = y = 0.
    ties = g.integers(0, 4, size=n) == 0
    q[ties, 3] = 0.0
    q[ties & (g.integers(0, 2, size=n) == 0), 0] = 0.0
    q[ties & (g.integers(0, 3, size=n) == 0), :2] = 0.0
    q[ties] = unit(q[ties])
    return q


@pytest.mark.parametrize("seed", range(3))
def test_canonical_equals_scipy_canonical(seed):
    q = signed_quats(N, seed)
    expected = Rotation.from_quat(q).as_quat(canonical=True)
    got = quat.canonical(q)
    assert np.allclose(got, expected, atol=1e-12)
    # It only ever picks a sign: bitwise q or -q.
    assert np.all((got == q).all(-1) | (got == -q).all(-1))


def test_canonical_batched_shape_and_sign_invariance():
    q = signed_quats(60, 7).reshape(3, 4, 5, 4)
    assert quat.canonical(q).shape == q.shape
    assert np.array_equal(quat.canonical(q), quat.canonical(-q))


@pytest.mark.parametrize("seed", range(3))
def test_align_picks_the_sign_on_the_reference_hemisphere(seed):
    q = signed_quats(N, seed)
    ref = signed_quats(N, seed + 10)
    got = quat.align(q, ref)
    dots = np.sum(q * ref, axis=-1)
    assert np.all(np.sum(got * ref, axis=-1) >= 0.0)
    assert np.array_equal(got[dots >= 0], q[dots >= 0])
    assert np.array_equal(got[dots < 0], -q[dots < 0])
    assert np.allclose(Rotation.from_quat(got).as_matrix(), Rotation.from_quat(q).as_matrix(), atol=1e-12)


def test_align_broadcasts_one_reference():
    q = signed_quats(24, 3).reshape(2, 12, 4)
    ref = np.array([0.0, 0.0, 0.0, 1.0])
    got = quat.align(q, ref)
    assert got.shape == q.shape
    assert np.all(got[..., 3] >= 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_continuous_keeps_rotations_and_removes_every_flip(seed):
    q = signed_quats(3 * 200, seed).reshape(3, 200, 4)
    got = quat.continuous(q)
    assert np.all(np.sum(got[:, 1:] * got[:, :-1], axis=-1) >= 0.0)
    assert np.array_equal(got[:, 0], q[:, 0])
    assert np.all((got == q).all(-1) | (got == -q).all(-1))
    flat = lambda a: Rotation.from_quat(a.reshape(-1, 4)).as_matrix()
    assert np.allclose(flat(got), flat(q), atol=1e-12)


@given(st.lists(quat_strategy, min_size=2, max_size=12))
@HYP
def test_continuous_matches_a_key_by_key_loop(keys):
    q = unit(np.array(keys))
    # An exactly orthogonal pair may keep either sign; the loop and the parity rule differ there.
    assume(np.all(np.sum(q[1:] * q[:-1], axis=-1) != 0.0))
    expected = q.copy()
    for k in range(1, len(q)):
        if np.dot(expected[k - 1], q[k]) < 0:
            expected[k] = -q[k]
    assert np.array_equal(quat.continuous(q), expected)

"""animkit.spatial.euler against scipy's Rotation (all 24 sequences), elementary rotation
matrices written out here, and the course's E(h, p, r) entry by entry."""

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from animkit.errors import AnimkitWarning
from animkit.spatial import euler, quat

N = 1000
EXTRINSIC = ["".join(p) for p in itertools.product("xyz", repeat=3) if p[0] != p[1] and p[1] != p[2]]
SEQS = EXTRINSIC + [s.upper() for s in EXTRINSIC]
assert len(SEQS) == 24


def is_proper(seq):
    return seq[0].lower() == seq[2].lower()


def elementary(axis, a):
    """Column-vector rotation matrices by angles ``a`` (N,) about basis axis 'x', 'y' or 'z'."""
    c, s = np.cos(a), np.sin(a)
    o, l = np.zeros_like(a), np.ones_like(a)
    rows = {
        "x": [[l, o, o], [o, c, -s], [o, s, c]],
        "y": [[c, o, s], [o, l, o], [-s, o, c]],
        "z": [[c, -s, o], [s, c, o], [o, o, l]],
    }[axis]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def valid_angles(seq, n, seed, margin=1e-3):
    """Angles in the decomposition's ranges, at least ``margin`` away from gimbal lock."""
    g = np.random.default_rng(seed)
    a = g.uniform(-np.pi, np.pi, (n, 3))
    if is_proper(seq):
        a[:, 1] = g.uniform(margin, np.pi - margin, n)
    else:
        a[:, 1] = g.uniform(-np.pi / 2 + margin, np.pi / 2 - margin, n)
    return a


def locked_angles(seq, n, seed):
    a = valid_angles(seq, n, seed)
    if is_proper(seq):
        a[:, 1] = np.where(np.arange(n) % 2 == 0, 0.0, np.pi)
    else:
        a[:, 1] = np.where(np.arange(n) % 2 == 0, np.pi / 2, -np.pi / 2)
    return a


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("seq", SEQS)
def test_to_matrix_and_to_quat_match_scipy(seq):
    a = np.random.default_rng(1).uniform(-2 * np.pi, 2 * np.pi, (N, 3))
    ref = Rotation.from_euler(seq, a)
    np.testing.assert_allclose(euler.to_matrix(a, seq), ref.as_matrix(), atol=1e-14)
    q = euler.to_quat(a, seq)
    np.testing.assert_allclose(np.abs(np.sum(q * ref.as_quat(), -1)), 1.0, atol=1e-14)


@pytest.mark.parametrize("seq", SEQS)
def test_to_matrix_is_the_product_of_elementary_rotations(seq):
    a = np.random.default_rng(2).uniform(-np.pi, np.pi, (N, 3))
    m = [elementary(c, a[:, n]) for n, c in enumerate(seq.lower())]
    # intrinsic: about the moving axes, R = R1 R2 R3; extrinsic: about the fixed ones, R3 R2 R1.
    expect = m[0] @ m[1] @ m[2] if seq.isupper() else m[2] @ m[1] @ m[0]
    np.testing.assert_allclose(euler.to_matrix(a, seq), expect, atol=1e-14)


@pytest.mark.parametrize("seq", EXTRINSIC)
def test_intrinsic_is_extrinsic_reversed(seq):
    a = np.random.default_rng(3).uniform(-np.pi, np.pi, (N, 3))
    np.testing.assert_allclose(
        euler.to_matrix(a, seq.upper()[::-1]), euler.to_matrix(a[:, ::-1], seq), atol=1e-14
    )


@pytest.mark.parametrize("seq", SEQS)
def test_from_matrix_and_from_quat_match_scipy(seq, no_warnings):
    m = Rotation.random(N, random_state=4).as_matrix()
    ref = Rotation.from_matrix(m).as_euler(seq)
    np.testing.assert_allclose(euler.from_matrix(m, seq), ref, atol=1e-12)
    q = Rotation.from_matrix(m).as_quat()
    np.testing.assert_allclose(euler.from_quat(q, seq), ref, atol=1e-12)
    np.testing.assert_allclose(euler.from_quat(-q, seq), ref, atol=1e-12)


@pytest.mark.parametrize("seq", SEQS)
def test_round_trip_away_from_gimbal_lock(seq, no_warnings):
    a = valid_angles(seq, N, 5)
    np.testing.assert_allclose(euler.from_matrix(euler.to_matrix(a, seq), seq), a, atol=1e-11)
    np.testing.assert_allclose(euler.from_quat(euler.to_quat(a, seq), seq), a, atol=1e-11)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.sampled_from(SEQS), st.tuples(*[st.floats(-10.0, 10.0)] * 3))
def test_any_angles_reproduce_the_rotation(seq, angles):
    m = euler.to_matrix(np.array(angles), seq)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        back = euler.from_matrix(m, seq)
    np.testing.assert_allclose(euler.to_matrix(back, seq), m, atol=1e-6)
    lo = 0.0 if is_proper(seq) else -np.pi / 2
    assert lo - 1e-12 <= back[1] <= lo + np.pi + 1e-12
    assert np.all(np.abs(back) <= np.pi + 1e-12)


@pytest.mark.parametrize("seq", SEQS)
def test_gimbal_lock_gives_a_valid_decomposition(seq):
    a = locked_angles(seq, 200, 6)
    m = Rotation.from_euler(seq, a).as_matrix()
    with pytest.warns(AnimkitWarning, match="gimbal lock") as record:
        back = euler.from_matrix(m, seq)
    assert len([w for w in record if issubclass(w.category, AnimkitWarning)]) == 1
    np.testing.assert_array_equal(back[:, 2], 0.0)
    np.testing.assert_allclose(euler.to_matrix(back, seq), m, atol=1e-14)
    with pytest.warns(AnimkitWarning, match="gimbal lock"):
        back_q = euler.from_quat(euler.to_quat(a, seq), seq)
    np.testing.assert_array_equal(back_q[:, 2], 0.0)
    np.testing.assert_allclose(euler.to_matrix(back_q, seq), m, atol=1e-14)


def test_no_warning_for_rotations_clear_of_the_lock(no_warnings):
    a = valid_angles("ZYX", N, 7, margin=1e-5)
    euler.from_matrix(euler.to_matrix(a, "ZYX"), "ZYX")


@pytest.mark.parametrize("bad", ["XyZ", "xxy", "XYY", "abc", "XY", "xyzx", 3])
def test_bad_sequences_raise(bad):
    with pytest.raises(ValueError, match="Euler sequence"):
        euler.to_matrix(np.zeros(3), bad)


def test_batch_shapes():
    a = np.zeros((2, 5, 3))
    assert euler.to_matrix(a, "XYZ").shape == (2, 5, 3, 3)
    assert euler.to_quat(a, "zxz").shape == (2, 5, 4)
    assert euler.from_matrix(np.broadcast_to(np.eye(3), (4, 3, 3)), "YXZ").shape == (4, 3)


# --- the course's head, pitch, roll -------------------------------------------------------------

def course_E(h, p, r):
    """The course's row-vector E(h, p, r) = Ry(h) Rx(p) Rz(r) (v' = v E), entry by entry."""
    ch, sh, cp, sp, cr, sr = np.cos(h), np.sin(h), np.cos(p), np.sin(p), np.cos(r), np.sin(r)
    e11 = cr * ch - sr * sp * sh
    e12 = sr * ch + cr * sp * sh
    e13 = -cp * sh
    e21 = -sr * cp
    e22 = cr * cp
    e23 = sp
    e31 = cr * sh + sr * sp * ch
    e32 = sr * sh - cr * sp * ch
    e33 = cp * ch
    return np.moveaxis(np.array([[e11, e12, e13], [e21, e22, e23], [e31, e32, e33]]), (0, 1), (-2, -1))


def row_vector_rotations(h, p, r):
    """Ry(h) Rx(p) Rz(r) from the row-vector elementary matrices (v' = v R)."""
    c, s = np.cos, np.sin
    ry = np.array([[c(h), 0, -s(h)], [0, 1, 0], [s(h), 0, c(h)]])
    rx = np.array([[1, 0, 0], [0, c(p), s(p)], [0, -s(p), c(p)]])
    rz = np.array([[c(r), s(r), 0], [-s(r), c(r), 0], [0, 0, 1]])
    return ry @ rx @ rz


def hpr_samples(n, seed):
    g = np.random.default_rng(seed)
    return g.uniform(-np.pi, np.pi, n), g.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, n), g.uniform(-np.pi, np.pi, n)


def test_head_pitch_roll_is_the_course_matrix_transposed():
    h, p, r = hpr_samples(N, 8)
    m = euler.head_pitch_roll(h, p, r)
    np.testing.assert_allclose(m, np.swapaxes(course_E(h, p, r), -1, -2), atol=1e-15)
    for k in range(0, N, 97):
        np.testing.assert_allclose(m[k], row_vector_rotations(h[k], p[k], r[k]).T, atol=1e-15)
    # Head about y first, then pitch about the fixed x, then roll about the fixed z.
    np.testing.assert_allclose(m, Rotation.from_euler("yxz", np.stack([h, p, r], -1)).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(m, euler.to_matrix(np.stack([h, p, r], -1), "yxz"), atol=1e-14)


def test_head_pitch_roll_row_vector_action():
    h, p, r = 0.3, -0.7, 1.1
    v = np.array([0.2, -1.5, 0.8])
    np.testing.assert_allclose(euler.head_pitch_roll(h, p, r) @ v, v @ course_E(h, p, r), atol=1e-15)


def test_head_pitch_roll_broadcasts():
    assert euler.head_pitch_roll(np.zeros((4, 1)), np.zeros(3), 0.0).shape == (4, 3, 3, 3)
    np.testing.assert_array_equal(euler.head_pitch_roll(0.0, 0.0, 0.0), np.eye(3))


def test_to_head_pitch_roll_round_trip(no_warnings):
    h, p, r = hpr_samples(N, 9)
    h2, p2, r2 = euler.to_head_pitch_roll(euler.head_pitch_roll(h, p, r))
    np.testing.assert_allclose(h2, h, atol=1e-12)
    np.testing.assert_allclose(p2, p, atol=1e-12)
    np.testing.assert_allclose(r2, r, atol=1e-12)
    m = Rotation.random(N, random_state=10).as_matrix()
    np.testing.assert_allclose(euler.head_pitch_roll(*euler.to_head_pitch_roll(m)), m, atol=1e-14)


def test_to_head_pitch_roll_at_gimbal_lock():
    h, _, r = hpr_samples(200, 11)
    p = np.where(np.arange(200) % 2 == 0, np.pi / 2, -np.pi / 2)
    m = euler.head_pitch_roll(h, p, r)
    with pytest.warns(AnimkitWarning, match="gimbal lock"):
        h2, p2, r2 = euler.to_head_pitch_roll(m)
    np.testing.assert_array_equal(r2, 0.0)
    np.testing.assert_allclose(p2, p, atol=1e-8)
    np.testing.assert_allclose(euler.head_pitch_roll(h2, p2, r2), m, atol=1e-14)


def test_from_quat_of_unnormalized_quaternions(no_warnings):
    q = quat.normalize(np.random.default_rng(12).normal(size=(N, 4)))
    np.testing.assert_allclose(euler.from_quat(3.5 * q, "XYZ"), euler.from_quat(q, "XYZ"), atol=1e-13)


@pytest.mark.parametrize("seq", ["XYZ", "zxz"])
def test_inside_the_lock_tolerance(seq):
    # Within 1e-7 rad of the lock the third angle is still zeroed; the dropped part of the
    # rotation is at most (offset × π), so the matrix is reproduced to that.
    a = locked_angles(seq, 200, 13)
    a[:, 1] += 1e-9
    m = euler.to_matrix(a, seq)
    with pytest.warns(AnimkitWarning, match="gimbal lock"):
        back = euler.from_matrix(m, seq)
    np.testing.assert_array_equal(back[:, 2], 0.0)
    np.testing.assert_allclose(euler.to_matrix(back, seq), m, atol=1e-8)

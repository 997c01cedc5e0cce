"""The five rotation methods, checked with scipy's Rotation and formulas written in the test."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from animkit.anim.sampler import Sampler
from animkit.anim.track import Track
from gltf_raw import same_rotation

METHODS = ["slerp", "nlerp", "matrix-slerp", "euler", "squad"]


def random_keys(rng, n, max_step=1.2):
    """Unit quaternion keys whose consecutive rotations differ by less than max_step radians."""
    rots = [Rotation.random(random_state=rng)]
    for _ in range(n - 1):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rots.append(rots[-1] * Rotation.from_rotvec(axis * rng.uniform(0.2, max_step)))
    q = np.array([r.as_quat() for r in rots])
    # Random signs: the methods must not depend on which of q, -q a file stores.
    return q * rng.choice([-1.0, 1.0], size=(n, 1))


def geodesic(q, r):
    """Angle (radians) of the rotation between q and r, by scipy."""
    return (Rotation.from_quat(q).inv() * Rotation.from_quat(r)).magnitude()


def sampler(times, keys):
    return Sampler(Track(0, "rotation", np.asarray(times, float), np.asarray(keys, float), "LINEAR"))


TIMES = np.array([0.0, 0.3, 1.2, 1.5, 2.6, 3.0])


@pytest.fixture
def keys():
    return random_keys(np.random.default_rng(7), TIMES.size)


@pytest.mark.parametrize("method", METHODS)
def test_every_method_passes_through_the_keys(method, keys):
    got = sampler(TIMES, keys).sample(TIMES, method)
    np.testing.assert_allclose(same_rotation(got, keys), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-12)


def test_slerp_constant_angular_velocity_per_segment(keys):
    s = sampler(TIMES, keys)
    for k in range(TIMES.size - 1):
        t = np.linspace(TIMES[k], TIMES[k + 1], 41)
        q = s.sample(t)
        steps = geodesic(q[:-1], q[1:])
        total = geodesic(keys[k], keys[k + 1])
        np.testing.assert_allclose(steps, total / 40, atol=1e-9)


def test_matrix_slerp_equals_slerp(keys):
    s = sampler(TIMES, keys)
    t = np.linspace(-0.5, 3.5, 801)
    assert np.max(geodesic(s.sample(t, "slerp"), s.sample(t, "matrix-slerp"))) < 1e-9


def test_nlerp_agrees_at_ends_and_midpoints_and_deviates_elsewhere(keys):
    s = sampler(TIMES, keys)
    mids = 0.5 * (TIMES[:-1] + TIMES[1:])
    ends = TIMES
    for t in (mids, ends):
        assert np.max(geodesic(s.sample(t, "slerp"), s.sample(t, "nlerp"))) < 1e-9
    quarter = TIMES[:-1] + 0.25 * np.diff(TIMES)
    deviation = geodesic(s.sample(quarter, "slerp"), s.sample(quarter, "nlerp"))
    # Both move on the same great circle; with Ω the 4-D angle between the keys, slerp is at
    # uΩ and nlerp at atan2(u sin Ω, (1 - u) + u cos Ω); rotation angles are twice those.
    half = geodesic(keys[:-1], keys[1:]) / 2
    expect = 2 * (half / 4 - np.arctan2(0.25 * np.sin(half), 0.75 + 0.25 * np.cos(half)))
    np.testing.assert_allclose(deviation, np.abs(expect), atol=1e-9)
    assert np.all(deviation > 1e-5)


def test_euler_is_linear_in_unwrapped_angles():
    # Rotations about Z by 170° and 190°: as Euler angles (-π, π] the second is -170°, and
    # without unwrapping the midpoint would be 0° instead of 180°.
    keys = Rotation.from_euler("Z", [[170.0], [190.0], [200.0]], degrees=True).as_quat()
    s = sampler([0.0, 1.0, 2.0], keys)
    got = s.sample([0.5, 1.5], "euler")
    expect = Rotation.from_euler("Z", [[180.0], [195.0]], degrees=True).as_quat()
    np.testing.assert_allclose(same_rotation(got, expect), 1.0, atol=1e-12)


def test_euler_matches_lerp_of_scipy_euler_angles(keys):
    s = sampler(TIMES, keys)
    angles = np.unwrap(Rotation.from_quat(keys).as_euler("XYZ"), axis=0)
    t = np.linspace(0.0, 3.0, 97)
    expect = Rotation.from_euler("XYZ", np.stack([np.interp(t, TIMES, angles[:, i]) for i in range(3)], -1)).as_quat()
    np.testing.assert_allclose(same_rotation(s.sample(t, "euler"), expect), 1.0, atol=1e-9)


# --- squad: Shoemake's formula, written here from quaternion algebra ---

def qmul(a, b):
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], -1)


def qlog(q):
    """Half-angle vector φu of (u sin φ, cos φ), for w >= 0 (hemisphere-aligned neighbours)."""
    assert np.all(q[..., 3] >= 0)
    return Rotation.from_quat(q).as_rotvec() / 2


def qexp(v):
    return Rotation.from_rotvec(2 * v).as_quat()


def textbook_slerp(a, b, h):
    d = np.sum(a * b, -1, keepdims=True)
    th = np.arccos(np.clip(d, -1, 1))
    return (np.sin((1 - h) * th) * a + np.sin(h * th) * b) / np.sin(th)


def test_squad_equals_shoemake_for_uniform_keys():
    rng = np.random.default_rng(3)
    keys = random_keys(rng, 5, max_step=0.9)
    q = keys.copy()
    for i in range(1, len(q)):  # common hemisphere, as Shoemake assumes
        if np.dot(q[i - 1], q[i]) < 0:
            q[i] = -q[i]
    conj = q * [-1, -1, -1, 1]
    s = q.copy()
    for i in range(1, len(q) - 1):
        s[i] = qmul(q[i], qexp(-(qlog(qmul(conj[i], q[i + 1])) + qlog(qmul(conj[i], q[i - 1]))) / 4))
    times = np.arange(5.0) * 0.5
    smp = sampler(times, keys)
    for k in range(4):
        for h in (0.1, 0.35, 0.5, 0.8):
            expect = textbook_slerp(textbook_slerp(q[k], q[k + 1], h), textbook_slerp(s[k], s[k + 1], h), 2 * h * (1 - h))
            got = smp.sample(times[k] + h * 0.5, "squad")
            assert same_rotation(got, expect) == pytest.approx(1.0, abs=1e-12)


def angular_velocity(s, t, method, side, h=1e-6):
    """Body angular velocity (rad/s) by a one-sided difference at time t."""
    a, b = (t - h, t) if side == "left" else (t, t + h)
    ra, rb = Rotation.from_quat(s.sample(a, method)), Rotation.from_quat(s.sample(b, method))
    return (ra.inv() * rb).as_rotvec() / h


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_squad_is_c1_at_interior_keys_and_slerp_is_not(seed):
    keys = random_keys(np.random.default_rng(seed), TIMES.size)
    s = sampler(TIMES, keys)
    for t in TIMES[1:-1]:
        wl, wr = angular_velocity(s, t, "squad", "left"), angular_velocity(s, t, "squad", "right")
        assert np.linalg.norm(wl - wr) < 1e-4 * max(1.0, np.linalg.norm(wl))
        sl, sr = angular_velocity(s, t, "slerp", "left"), angular_velocity(s, t, "slerp", "right")
        assert np.linalg.norm(sl - sr) > 0.05


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_squad_stays_smooth_for_keys_far_apart(seed):
    # Keys 115-166 degrees apart (like the tumbling_die clip): the control-point paths drift
    # more than 90 degrees apart on S3, where a shortest-arc flip inside squad would spin the
    # body by nearly a full turn within one sample.
    rng = np.random.default_rng(seed)
    keys = random_keys(rng, TIMES.size, max_step=2.9)
    s = sampler(TIMES, keys)
    for t in TIMES[1:-1]:
        wl, wr = angular_velocity(s, t, "squad", "left"), angular_velocity(s, t, "squad", "right")
        assert np.linalg.norm(wl - wr) < 1e-4 * max(1.0, np.linalg.norm(wl))
    ts = np.linspace(TIMES[0], TIMES[-1], 6001)
    q = np.array([s.sample(t, "squad") for t in ts])
    speed = np.array([geodesic(a, b) for a, b in zip(q[:-1], q[1:])]) / np.diff(ts)
    assert np.abs(np.diff(speed)).max() < 0.05 * speed.max()


@pytest.mark.parametrize("interpolation", ["STEP", "CUBICSPLINE"])
def test_step_and_cubic_ignore_method(interpolation, keys):
    values = keys if interpolation == "STEP" else np.stack([keys * 0.1, keys, -keys * 0.2], axis=1)
    s = Sampler(Track(0, "rotation", TIMES, values, interpolation))
    t = np.linspace(-1, 4, 53)
    ref = s.sample(t, "slerp")
    for method in METHODS[1:]:
        np.testing.assert_array_equal(s.sample(t, method), ref)


def test_unknown_method_is_a_value_error_listing_methods(keys):
    with pytest.raises(ValueError) as info:
        sampler(TIMES, keys).sample(0.5, "cubic")
    for m in METHODS:
        assert repr(m) in str(info.value)


@pytest.mark.parametrize("seq", ["ZYX", "xyz", "ZXZ"])
def test_euler_sequence_parameter(seq, keys):
    s = sampler(TIMES, keys)
    angles = np.unwrap(Rotation.from_quat(keys).as_euler(seq), axis=0)
    t = np.linspace(0.0, 3.0, 31)
    expect = Rotation.from_euler(seq, np.stack([np.interp(t, TIMES, angles[:, i]) for i in range(3)], -1)).as_quat()
    np.testing.assert_allclose(same_rotation(s.sample(t, "euler", euler_seq=seq), expect), 1.0, atol=1e-9)
    # Different sequences give different in-between paths (the method's known weakness).
    assert np.max(np.abs(s.sample(t, "euler", euler_seq=seq) - s.sample(t, "euler"))) > 1e-3

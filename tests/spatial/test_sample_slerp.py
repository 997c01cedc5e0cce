"""quat.sample_slerp (fused search + gather + slerp) against scipy's Slerp, quat.slerp on the
segments found by searchsorted, and the keyframe definition (keys hit exactly, clamping)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from animkit.spatial import quat


def track(n_keys, seed):
    rng = np.random.default_rng(seed)
    keys = Rotation.random(n_keys, random_state=seed).as_quat()
    times = np.sort(rng.uniform(0.0, 10.0, n_keys))
    if n_keys > 3:  # a cluster of close keys and a long gap: uneven buckets
        times[1:4] = times[0] + np.array([1e-6, 2e-6, 3e-6])
        times = np.sort(times)
    return times, keys


@pytest.mark.parametrize("n_keys, seed", [(2, 0), (3, 1), (17, 2), (400, 3)])
@pytest.mark.parametrize("order", ["sorted", "random"])
def test_matches_scipy_slerp_in_any_order(n_keys, seed, order):
    times, keys = track(n_keys, seed)
    rng = np.random.default_rng(seed + 100)
    t = np.sort(rng.uniform(times[0], times[-1], 5000))
    if order == "random":
        t = rng.permutation(t)
    got = quat.sample_slerp(times, keys, t)
    ref = Slerp(times, Rotation.from_quat(keys))(t).as_quat()
    assert got.shape == (5000, 4)
    assert np.max(quat.angle(got, ref)) < 1e-9
    assert np.allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-14)


def test_equals_quat_slerp_on_searchsorted_segments():
    times, keys = track(300, 7)
    rng = np.random.default_rng(7)
    t = rng.uniform(times[0] - 1.0, times[-1] + 1.0, 20000)  # some outside: clamped
    tc = np.clip(t, times[0], times[-1])
    seg = np.searchsorted(times[1:-1], tc, side="right")
    u = (tc - times[seg]) / (times[seg + 1] - times[seg])
    ref = quat.slerp(keys[seg], keys[seg + 1], u)
    got = quat.sample_slerp(times, keys, t)
    # same rotation and, since both take q0's hemisphere, the same sign
    assert np.max(np.abs(got - ref)) < 1e-12


def test_keys_hit_exactly_and_clamping():
    times, keys = track(50, 3)
    got = quat.sample_slerp(times, keys, np.concatenate([times, [times[0] - 5.0, times[-1] + 5.0]]))
    # a key time starts the segment after it (its first end, same sign), the last key ends the
    # last one; weights sin((1-u)θ)/sin θ are 1 and 0 to rounding there
    assert np.max(np.abs(got[:-3] - keys[:-1])) < 1e-15
    assert np.max(np.abs(np.abs(np.sum(got[-3] * keys[-1])) - 1.0)) < 1e-15
    assert np.array_equal(got[-2], got[0])
    assert np.array_equal(got[-1], got[-3])


def test_shapes_single_key_and_nan():
    times, keys = track(5, 4)
    t = np.linspace(times[0], times[-1], 12).reshape(3, 4)
    assert quat.sample_slerp(times, keys, t).shape == (3, 4, 4)
    assert quat.sample_slerp(times, keys, 1.0).shape == (4,)
    out = quat.sample_slerp(times, keys, np.array([np.nan, times[0]]))
    assert np.isnan(out[0]).all() and np.max(np.abs(out[1] - keys[0])) < 1e-15
    one = quat.sample_slerp(times[:1], keys[:1], np.array([-1.0, 0.0, 3.0]))
    assert np.array_equal(one, np.tile(keys[0], (3, 1)))
    with pytest.raises(ValueError):
        quat.sample_slerp(times, keys[:3], 1.0)

"""rotation_methods() metrics against scipy's Rotation and closed forms derived here."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from animkit.anim.clip import Clip
from animkit.anim.pose import Pose
from animkit.anim.track import Track
from animkit.compare import rotation_methods

METHODS = ("slerp", "nlerp", "matrix-slerp", "euler", "squad")


def one_node_clip(times, keys):
    rest = Pose(np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]]), np.ones((1, 3)))
    track = Track(0, "rotation", np.asarray(times, float), np.asarray(keys, float), "LINEAR", "/animations/0/channels/0")
    return Clip("test", [track], rest)


def random_keys(rng, n, lo=0.4, hi=1.4):
    rots = [Rotation.random(random_state=rng)]
    for _ in range(n - 1):
        axis = rng.normal(size=3)
        rots.append(rots[-1] * Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(lo, hi)))
    # Random stored signs: nothing may depend on which of q, -q the file holds.
    return np.array([r.as_quat() for r in rots]) * rng.choice([-1.0, 1.0], size=(n, 1))


def channel(table):
    assert len(table.channels) == 1
    return table.channels[0]


TIMES = np.array([0.0, 0.4, 1.3, 1.6, 2.8])


@pytest.fixture
def keys():
    return random_keys(np.random.default_rng(7), TIMES.size)


def world_velocity(keys, times):
    """Slerp's constant world-frame angular velocity per segment, by scipy: rotvec(R1 R0⁻¹)/Δt."""
    r = Rotation.from_quat(keys)
    return np.array([(r[k + 1] * r[k].inv()).as_rotvec() / (times[k + 1] - times[k])
                     for k in range(len(times) - 1)])


def test_slerp_speed_constant_per_segment_and_equal_to_scipy(keys):
    ch = channel(rotation_methods(one_node_clip(TIMES, keys), ("slerp",), 16, timing=False))
    m = ch.methods["slerp"]
    speed = m.velocity.reshape(TIMES.size - 1, 16)
    spread = (speed.max(axis=1) - speed.min(axis=1)) / speed.mean(axis=1)
    assert np.all(spread < 1e-9)
    assert m.max_velocity_spread < 1e-9
    np.testing.assert_allclose(speed[:, 0], np.linalg.norm(world_velocity(keys, TIMES), axis=1), rtol=1e-9)


def test_velocity_jumps_at_keys_match_scipy_for_slerp(keys):
    m = channel(rotation_methods(one_node_clip(TIMES, keys), ("slerp",), 8, timing=False)).methods["slerp"]
    w = world_velocity(keys, TIMES)
    np.testing.assert_allclose(m.velocity_jumps, np.linalg.norm(w[1:] - w[:-1], axis=1), rtol=1e-6)


def test_arc_length_of_slerp_is_the_geodesic(keys):
    ch = channel(rotation_methods(one_node_clip(TIMES, keys), METHODS, 32, timing=False))
    r = Rotation.from_quat(keys)
    geodesic = sum((r[k].inv() * r[k + 1]).magnitude() for k in range(len(keys) - 1))
    assert ch.geodesic_length == pytest.approx(geodesic, rel=1e-12)
    assert ch.methods["slerp"].arc_length == pytest.approx(geodesic, rel=1e-12)
    # The geodesic is the shortest path through the keys: no method's path is shorter.
    for m in ch.methods.values():
        assert m.arc_length >= geodesic * (1 - 1e-12)


def test_nlerp_speed_varies_and_its_180_degree_lag_matches_the_closed_form():
    # Identity to a half turn about z: the 4-vectors are 90° apart on S³.
    keys = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]])
    s = 4000
    m = channel(rotation_methods(one_node_clip([0.0, 1.0], keys), ("nlerp",), s, timing=False)).methods["nlerp"]
    # nlerp's point (1-u) q0 + u q1 sits at S³ angle atan(u / (1 - u)), slerp's at u π/2; the
    # rotation angles differ by twice that.  The gap peaks where d/du atan(u/(1-u)) =
    # 1 / (u² + (1-u)²) equals π/2, i.e. u = (1 - sqrt(4/π - 1)) / 2.
    u = (1.0 - np.sqrt(4.0 / np.pi - 1.0)) / 2.0
    expected = np.degrees(2.0 * abs(np.arctan(u / (1.0 - u)) - u * np.pi / 2.0))
    assert expected == pytest.approx(8.1, abs=0.05)
    assert m.max_deviation_deg == pytest.approx(expected, abs=1e-5)
    assert m.max_velocity_spread > 0.5
    # At u = 1/2 the unnormalized nlerp point has norm |q0 + q1| / 2 = cos 45°.
    assert m.max_norm_error == pytest.approx(1.0 - np.sqrt(0.5), rel=1e-12)


def test_matrix_slerp_traces_slerp(keys):
    m = channel(rotation_methods(one_node_clip(TIMES, keys), ("matrix-slerp",), 32, timing=False)).methods["matrix-slerp"]
    assert np.radians(m.max_deviation_deg) < 1e-9


def test_euler_deviates_on_composite_rotations_only():
    single = Rotation.from_euler("x", [[0.0], [70.0], [150.0]], degrees=True).as_quat()
    m = channel(rotation_methods(one_node_clip([0.0, 1.0, 2.0], single), ("euler",), 32, timing=False)).methods["euler"]
    assert np.radians(m.max_deviation_deg) < 1e-9
    composite = Rotation.from_euler("XYZ", [[0, 0, 0], [80, 60, 30]], degrees=True).as_quat()
    m = channel(rotation_methods(one_node_clip([0.0, 1.0], composite), ("euler",), 32, timing=False)).methods["euler"]
    assert m.max_deviation_deg > 1.0


def test_squad_has_no_velocity_jump_at_interior_keys():
    keys = random_keys(np.random.default_rng(3), TIMES.size, 0.3, 0.9)
    ch = channel(rotation_methods(one_node_clip(TIMES, keys), ("slerp", "squad"), 8, timing=False))
    slerp_jumps = ch.methods["slerp"].velocity_jumps
    assert slerp_jumps.min() > 0.05
    assert np.all(ch.methods["squad"].velocity_jumps < 1e-6 * slerp_jumps.max())


def test_table_api_shapes_timing_and_json(keys):
    table = rotation_methods(one_node_clip(TIMES, keys), METHODS, 10, names=["arm"])
    ch = channel(table)
    assert ch.label == "arm (node 0)"
    assert ch.sample_times.shape == ((TIMES.size - 1) * 11,)
    assert ch.velocity_times.shape == ((TIMES.size - 1) * 10,)
    rows = table.rows()
    assert [r["method"] for r in rows] == list(METHODS)
    assert all(np.isfinite(r["ns_per_sample"]) and r["ns_per_sample"] > 0 for r in rows)
    data = json.loads(json.dumps(table.to_dict()))
    assert data["channels"][0]["methods"]["nlerp"]["max_deviation_deg"] == ch.methods["nlerp"].max_deviation_deg
    assert len(data["channels"][0]["methods"]["slerp"]["velocity"]) == ch.velocity_times.size


def test_only_linear_rotation_tracks_and_node_filter():
    rest = Pose(np.zeros((2, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)), np.ones((2, 3)))
    q = Rotation.from_euler("y", [[0], [60]], degrees=True).as_quat()
    tracks = [Track(0, "rotation", np.array([0.0, 1.0]), q, "LINEAR"),
              Track(1, "rotation", np.array([0.0, 1.0]), q, "STEP"),
              Track(1, "translation", np.array([0.0, 1.0]), np.zeros((2, 3)), "LINEAR")]
    clip = Clip("mixed", tracks, rest)
    assert [c.node for c in rotation_methods(clip, timing=False).channels] == [0]
    assert rotation_methods(clip, nodes=[1], timing=False).channels == []
    with pytest.raises(ValueError):
        rotation_methods(clip, ("cubic",))

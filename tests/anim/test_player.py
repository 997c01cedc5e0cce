"""Player: loop modes, speed, crossfades, weights and additive clips (oracles written here)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from animkit.anim.clip import Clip
from animkit.anim.player import Action, Player, wrap_time
from animkit.anim.pose import Pose
from animkit.anim.track import Track
from gltf_raw import same_rotation


def rest_pose(n=2):
    return Pose(np.zeros((n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), np.ones((n, 3)),
                {1: np.array([0.0, 0.0])})


def walk():
    """Node 0 moves +x 0 -> 2 over 0..2 s and turns about Y by 0 -> 90°."""
    return Clip("walk", [
        Track(0, "translation", np.array([0.0, 2.0]), np.array([[0.0, 0, 0], [2.0, 0, 0]]), "LINEAR"),
        Track(0, "rotation", np.array([0.0, 2.0]), Rotation.from_euler("y", [[0.0], [90.0]], degrees=True).as_quat(), "LINEAR"),
    ], rest_pose())


def wave():
    """Node 0 moves +y 0 -> 4 over 1..3 s; node 1's morph weights go (0,0) -> (1,0.5)."""
    return Clip("wave", [
        Track(0, "translation", np.array([1.0, 3.0]), np.array([[0.0, 0, 0], [0.0, 4, 0]]), "LINEAR"),
        Track(1, "weights", np.array([1.0, 3.0]), np.array([[0.0, 0.0], [1.0, 0.5]]), "LINEAR"),
    ], rest_pose())


@pytest.mark.parametrize("loop, local, expect", [
    ("once", [-1.0, 0.0, 1.999, 2.0, 2.5, 10.0], [0.0, 0.0, 1.999, 2.0, 2.0, 2.0]),
    ("repeat", [-0.5, 0.0, 1.999, 2.0, 2.5, 6.25], [1.5, 0.0, 1.999, 0.0, 0.5, 0.25]),
    ("pingpong", [-0.5, 1.999, 2.0, 2.5, 4.0, 4.5], [0.5, 1.999, 2.0, 1.5, 0.0, 0.5]),
])
def test_loop_modes_at_and_around_the_end(loop, local, expect):
    np.testing.assert_allclose(wrap_time(local, 2.0, loop), expect, atol=1e-12)


def test_unknown_loop_mode():
    with pytest.raises(ValueError, match="once.*repeat.*pingpong"):
        Action(walk(), loop="bounce")


def test_clip_time_uses_clip_start_speed_and_offset():
    clip = wave()  # runs 1..3 s
    a = Action(clip, loop="repeat", speed=2.0, offset=0.5, start=10.0)
    # wall 10 -> local 0.5 -> clip 1.5; wall 10.5 -> local 1.5 -> 2.5; wall 11 -> local 2.5 -> wraps to 0.5 -> 1.5
    np.testing.assert_allclose(a.clip_time([10.0, 10.5, 11.0]), [1.5, 2.5, 1.5])


def test_negative_speed_plays_backwards():
    clip = walk()
    once = Action(clip, loop="once", speed=-1.0, offset=clip.duration)
    np.testing.assert_allclose(once.clip_time([0.0, 0.5, 1.5, 2.0, 5.0]), [2.0, 1.5, 0.5, 0.0, 0.0])
    rep = Action(clip, loop="repeat", speed=-0.5)
    np.testing.assert_allclose(rep.clip_time([0.0, 1.0, 3.0]), [0.0, 1.5, 0.5])
    player = Player(clip.rest)
    player.play(clip, loop="once", speed=-1.0, offset=clip.duration)
    np.testing.assert_allclose(player.pose(0.5).translation[0], [1.5, 0, 0], atol=1e-12)


def test_single_full_weight_action_is_the_clip():
    clip = walk()
    player = Player(clip.rest)
    player.play(clip, loop="pingpong")
    for wall, ct in [(0.5, 0.5), (2.0, 2.0), (3.0, 1.0)]:
        got, ref = player.pose(wall), clip.sample(ct)
        np.testing.assert_allclose(got.translation, ref.translation, atol=1e-12)
        np.testing.assert_allclose(same_rotation(got.rotation, ref.rotation), 1.0, atol=1e-12)


def test_partial_weight_blends_with_rest():
    clip = walk()
    player = Player(clip.rest)
    player.play(clip, loop="once", weight=0.25)
    np.testing.assert_allclose(player.pose(2.0).translation[0], [0.5, 0, 0], atol=1e-12)
    # Rotation: normalized 0.75·identity + 0.25·q(90° about y), written out here.
    q = Rotation.from_euler("y", 90, degrees=True).as_quat()
    expect = 0.75 * np.array([0, 0, 0, 1.0]) + 0.25 * q
    expect /= np.linalg.norm(expect)
    assert same_rotation(player.pose(2.0).rotation[0], expect) == pytest.approx(1.0, abs=1e-12)


def test_crossfade_weights_sum_to_one_and_blend_linearly():
    a_clip, b_clip = walk(), wave()
    player = Player(a_clip.rest)
    a = player.play(a_clip, loop="repeat")
    b = player.play(b_clip, loop="repeat", start=1.0)
    player.crossfade(a, b, seconds=2.0, at=1.0)
    walls = np.linspace(0.0, 4.0, 41)
    wa, wb = a.effective_weight(walls), b.effective_weight(walls)
    np.testing.assert_allclose(wa + wb, 1.0, atol=1e-12)
    np.testing.assert_allclose(wb, np.clip((walls - 1.0) / 2.0, 0, 1), atol=1e-12)
    # Halfway (wall 2): walk at clip time 0 (repeat wraps 2 -> 0), wave at clip 1 + 1 = 2.
    pose = player.pose(2.0)
    pa, pb = a_clip.sample(0.0), b_clip.sample(2.0)
    np.testing.assert_allclose(pose.translation, 0.5 * pa.translation + 0.5 * pb.translation, atol=1e-12)
    np.testing.assert_allclose(pose.weights[1], 0.5 * pa.weights[1] + 0.5 * pb.weights[1], atol=1e-12)


def test_rotation_blend_aligns_hemispheres():
    # The same rotation stored as q and -q must blend to itself, not cancel out.
    q = Rotation.from_euler("x", 60, degrees=True).as_quat()
    clips = [Clip(f"c{s}", [Track(0, "rotation", np.array([0.0]), s * q[None], "STEP")], rest_pose()) for s in (1, -1)]
    player = Player(rest_pose())
    for c in clips:
        player.play(c, weight=0.5)
    assert same_rotation(player.pose(0.0).rotation[0], q) == pytest.approx(1.0, abs=1e-12)


def test_additive_clip_adds_its_change_since_the_first_frame():
    base, add = walk(), wave()
    player = Player(base.rest)
    player.play(base, loop="once")
    player.play(add, loop="once", additive=True, weight=0.5)
    # wall 1: base at 1 s (x = 1, 45° about y), wave's local 1 -> clip time 2 (y = 2 vs y = 0 at start).
    pose = player.pose(1.0)
    np.testing.assert_allclose(pose.translation[0], [1.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(pose.weights[1], [0.25, 0.125], atol=1e-12)
    assert same_rotation(pose.rotation[0], Rotation.from_euler("y", 45, degrees=True).as_quat()) == pytest.approx(1.0)


def test_additive_rotation_is_a_local_delta():
    turn = Clip("turn", [Track(0, "rotation", np.array([0.0, 1.0]),
                               Rotation.from_euler("x", [[30.0], [90.0]], degrees=True).as_quat(), "LINEAR")], rest_pose())
    player = Player(walk().rest)
    player.play(walk(), loop="once")
    player.play(turn, loop="once", additive=True, weight=0.5)
    got = Rotation.from_quat(player.pose(1.0).rotation[0])
    # base(45° about y) · (delta 60° about x)^0.5
    expect = Rotation.from_euler("y", 45, degrees=True) * Rotation.from_euler("x", 30, degrees=True)
    assert (got.inv() * expect).magnitude() < 1e-12


def test_batched_wall_times_equal_scalar_calls():
    a_clip, b_clip = walk(), wave()
    player = Player(a_clip.rest)
    a = player.play(a_clip, loop="pingpong", speed=1.3)
    b = player.play(b_clip, loop="repeat", speed=-0.7)
    player.crossfade(a, b, 1.5, at=0.5)
    player.play(b_clip, additive=True, weight=0.3)
    walls = np.linspace(-1.0, 5.0, 13)
    batch = player.pose(walls, method="squad")
    assert batch.batch_shape == (13,)
    for i, w in enumerate(walls):
        one = player.pose(w, method="squad")
        np.testing.assert_allclose(batch.translation[i], one.translation, atol=1e-12)
        np.testing.assert_allclose(batch.rotation[i], one.rotation, atol=1e-12)
        np.testing.assert_allclose(batch.weights[1][i], one.weights[1], atol=1e-12)


def test_blend_keeps_pointer_animated_properties():
    # Two actions of one KHR_animation_pointer clip: float properties blend like translations,
    # booleans (node visibility) come from the heavier action.
    import animkit
    from pathlib import Path

    data = Path(__file__).resolve().parents[1] / "data" / "pointer"
    for name, wa in (("color_step.gltf", 0.25), ("visibility.gltf", 0.75)):
        clip = animkit.load(data / name).clips[0]
        player = Player(clip.rest)
        player.play(clip, weight=wa, offset=0.0)
        player.play(clip, weight=1.0 - wa, offset=clip.duration * 0.6)
        pose = player.pose(0.1)
        pa, pb = clip.sample(clip.start + 0.1), clip.sample(clip.start + 0.1 + clip.duration * 0.6)
        assert pose.properties.keys() == pa.properties.keys() and pa.properties
        for key, va in pa.properties.items():
            vb = pb.properties[key]
            if np.issubdtype(np.asarray(va).dtype, np.floating):
                np.testing.assert_allclose(pose.properties[key], wa * va + (1.0 - wa) * vb, atol=1e-12)
            else:
                np.testing.assert_array_equal(pose.properties[key], va if wa > 0.5 else vb)

"""Scene graph: world matrices against a second implementation written here from the JSON."""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.anim.pose import Pose
from animkit.errors import AnimkitWarning
from animkit.scene.graph import Scene

DATA = Path(__file__).resolve().parents[1] / "data"


def quat_matrix(q):
    """Rotation matrix of a unit quaternion (x, y, z, w), the textbook formula."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def local_oracle(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], dtype=float).reshape((4, 4), order="F")
    m = np.eye(4)
    q = np.array(node.get("rotation", [0, 0, 0, 1]), dtype=float)
    m[:3, :3] = quat_matrix(q / np.linalg.norm(q)) * np.array(node.get("scale", [1, 1, 1]), dtype=float)
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def world_oracle(doc: dict) -> np.ndarray:
    """World matrices by walking the JSON children lists from each root (small files only)."""
    nodes = doc["nodes"]
    world = np.zeros((len(nodes), 4, 4))
    children = {c for n in nodes for c in n.get("children", [])}

    def visit(i, parent):
        world[i] = parent @ local_oracle(nodes[i])
        for c in nodes[i].get("children", []):
            visit(c, world[i])

    for i in range(len(nodes)):
        if i not in children:
            visit(i, np.eye(4))
    return world


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path)


@pytest.mark.parametrize("rel", [
    "RiggedSimple/glTF/RiggedSimple.gltf",
    "NegativeScaleTest/glTF/NegativeScaleTest.gltf",
    "MultipleScenes/glTF/MultipleScenes.gltf",
    "SimpleInstancing/glTF/SimpleInstancing.gltf",
    "Cameras/glTF/Cameras.gltf",
    "OrientationTest/glTF/OrientationTest.gltf",
    "Box/glTF/Box.gltf",
    "BoxAnimated/glTF/BoxAnimated.gltf",
])
def test_rest_world_matrices_match_the_json(rel):
    doc = json.loads((DATA / rel).read_text())
    np.testing.assert_allclose(load(DATA / rel).scene.world_matrices(), world_oracle(doc), rtol=1e-12, atol=1e-12)


def test_box_matrix_node_hand_checked():
    # Box's node 0 matrix [1,0,0,0, 0,0,-1,0, 0,1,0,0, 0,0,0,1] is column-major: columns (1,0,0),
    # (0,0,-1), (0,1,0) -> rows below (Z-up to Y-up).
    w = load(DATA / "Box/glTF/Box.gltf").scene.world_matrices()
    np.testing.assert_array_equal(w[1], [[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])


def test_cameras_hand_checked():
    scene = load(DATA / "Cameras/glTF/Cameras.gltf").scene
    # node 0 rotation (-0.383, 0, 0, 0.92375): about X by 2*atan2(-0.383, 0.92375)
    a = 2 * np.arctan2(-0.383, 0.92375)
    c, s = np.cos(a), np.sin(a)
    n = np.hypot(0.383, 0.92375) ** 2  # the file's quaternion is slightly non-unit
    assert abs(n - 1) < 1e-3
    np.testing.assert_allclose(scene.world_matrices()[0, :3, :3], [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-12)
    view = scene.view_matrix(1)
    np.testing.assert_allclose(view @ [0.5, 0.5, 3.0, 1.0], [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(view @ [0.5, 0.5, 2.0, 1.0], [0, 0, -1, 1], atol=1e-12)  # looks down -Z


def test_rigged_simple_hand_checked():
    w = load(DATA / "RiggedSimple/glTF/RiggedSimple.gltf").scene.world_matrices()
    # Z_UP (rows (1,0,0), (0,0,1), (0,-1,0)) @ Armature (~90 deg about Z: rows (0,1,0), (-1,0,0),
    # (0,0,1)) gives rows (0,1,0), (0,0,1), (1,0,0); Bone's matrix translation (0, ~0, -4.18033)
    # then lands at world (~0, -4.18033, 0).
    np.testing.assert_allclose(w[1, :3, :3], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-7)
    np.testing.assert_allclose(w[3, :3, 3], [0, -4.1803297996521, 0], atol=1e-6)
    np.testing.assert_allclose(w[2], w[1], atol=0)  # the mesh node has an identity local transform


def random_tree_scene(rng, n):
    parent = np.array([-1] + [int(rng.integers(-1, i)) for i in range(1, n)])
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    has_matrix = rng.random(n) < 0.2
    matrix = np.tile(np.eye(4), (n, 1, 1))
    matrix[has_matrix, :3, :] = rng.normal(size=(has_matrix.sum(), 3, 4))
    return Scene(parent, [""] * n, -np.ones(n), -np.ones(n), -np.ones(n), rng.normal(size=(n, 3)), q,
                 rng.uniform(0.5, 2, size=(n, 3)), matrix, has_matrix, {})


def oracle_from_arrays(parent, t, q, s, matrix, has_matrix):
    n = len(parent)
    world = [None] * n
    for i in range(n):  # parents precede children in random_tree_scene
        local = matrix[i] if has_matrix[i] else local_oracle({"translation": t[i], "rotation": q[i], "scale": s[i]})
        world[i] = local if parent[i] < 0 else world[parent[i]] @ local
    return np.array(world)


def test_batched_pose_equals_each_pose():
    rng = np.random.default_rng(3)
    scene = random_tree_scene(rng, 40)
    T = 6
    q = rng.normal(size=(T, 40, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    pose = Pose(rng.normal(size=(T, 40, 3)), q, rng.uniform(0.5, 2, size=(T, 40, 3)))
    world = scene.world_matrices(pose)
    assert world.shape == (T, 40, 4, 4)
    for k in range(T):
        expected = oracle_from_arrays(scene.parent, pose.translation[k], pose.rotation[k], pose.scale[k],
                                      scene.matrix, scene.has_matrix)
        np.testing.assert_allclose(world[k], expected, rtol=1e-10, atol=1e-10)
    single = Pose(pose.translation[2], pose.rotation[2], pose.scale[2])
    np.testing.assert_allclose(scene.world_matrices(single), world[2], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(scene.local_matrices(pose)[1, 5],
                               scene.matrix[5] if scene.has_matrix[5] else local_oracle(
                                   {"translation": pose.translation[1, 5], "rotation": pose.rotation[1, 5],
                                    "scale": pose.scale[1, 5]}), atol=1e-12)


def test_levels_are_a_topological_order():
    scene = random_tree_scene(np.random.default_rng(5), 200)
    seen = np.zeros(200, dtype=bool)
    for d, lvl in enumerate(scene.levels):
        assert np.all(scene.depth[lvl] == d)
        parents = scene.parent[lvl]
        assert np.all(parents < 0) if d == 0 else np.all(seen[parents])
        seen[lvl] = True
    assert seen.all()


def test_rest_pose_is_a_fresh_copy_and_caches_are_read_only():
    scene = load(DATA / "RiggedSimple/glTF/RiggedSimple.gltf").scene
    pose = scene.rest_pose()
    pose.translation[:] = 99
    assert not np.any(scene.rest_pose().translation == 99)
    w = scene.world_matrices()
    assert not w.flags.writeable and not scene.parent.flags.writeable
    with pytest.raises(ValueError):
        w[0, 0, 0] = 1
    np.testing.assert_allclose(scene.world_matrices(scene.rest_pose()), w, atol=1e-12)


def test_view_matrix_removes_scale(tmp_path):
    doc = {"asset": {"version": "2.0"},
           "cameras": [{"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.1}}],
           "nodes": [{"scale": [2, 2, 2], "translation": [1, 0, 0], "children": [1]},
                     {"translation": [0, 0, 5], "rotation": [0, 0.38268343236509, 0, 0.923879532511287], "camera": 0}]}
    (tmp_path / "cam.gltf").write_text(json.dumps(doc))
    scene = animkit.load(tmp_path / "cam.gltf").scene
    view = scene.view_matrix(1)
    np.testing.assert_allclose(view[:3, :3] @ view[:3, :3].T, np.eye(3), atol=1e-12)
    eye = scene.world_matrices()[1] @ [0, 0, 0, 1]
    np.testing.assert_allclose(eye, [1, 0, 10, 1], atol=1e-12)
    np.testing.assert_allclose(view @ eye, [0, 0, 0, 1], atol=1e-12)
    # 45 degrees about +Y: the camera's -Z axis points to world (-sin45, 0, -cos45)
    forward = eye[:3] + np.array([-np.sqrt(0.5), 0, -np.sqrt(0.5)])
    np.testing.assert_allclose(view @ np.append(forward, 1), [0, 0, -1, 1], atol=1e-12)


def test_descendants():
    scene = Scene([-1, 0, 1, -1, 3], [""] * 5, [-1] * 5, [-1] * 5, [-1] * 5, np.zeros((5, 3)),
                  np.tile([0, 0, 0, 1.0], (5, 1)), np.ones((5, 3)), np.tile(np.eye(4), (5, 1, 1)),
                  np.zeros(5, bool), {})
    np.testing.assert_array_equal(scene.descendants([1]), [1, 2])
    np.testing.assert_array_equal(scene.descendants([3]), [3, 4])


def test_100000_deep_chain(tmp_path):
    n = 100_000
    a = 2 * np.pi / 1000
    q = [0.0, 0.0, float(np.sin(a / 2)), float(np.cos(a / 2))]
    nodes = [{"translation": [1, 0, 0], "rotation": q, "children": [i + 1]} for i in range(n - 1)]
    nodes.append({"translation": [1, 0, 0], "rotation": q})
    path = tmp_path / "chain.gltf"
    path.write_text(json.dumps({"asset": {"version": "2.0"}, "nodes": nodes, "scenes": [{"nodes": [0]}]}))
    limit = sys.getrecursionlimit()
    scene = animkit.load(path).scene
    assert sys.getrecursionlimit() == limit and len(scene.levels) == n
    w = scene.world_matrices()
    # node k: rotation (k+1)a about Z, origin at sum_{j=0..k} (cos ja, sin ja, 0)
    for k in (0, 1, 999, 12_345, n - 1):
        j = np.arange(k + 1) * a
        np.testing.assert_allclose(w[k, :3, 3], [np.cos(j).sum(), np.sin(j).sum(), 0], atol=1e-6)
        b = (k + 1) * a
        np.testing.assert_allclose(w[k, :2, :2], [[np.cos(b), -np.sin(b)], [np.sin(b), np.cos(b)]], atol=1e-9)


def test_batched_view_matrix():
    scene = load(DATA / "Cameras/glTF/Cameras.gltf").scene
    rest = scene.rest_pose()
    pose = rest.broadcast_to((3,))
    pose.translation[:, 1] = [[0, 0, 1], [0, 0, 2], [0, 0, 3]]
    views = scene.view_matrix(1, pose)
    assert views.shape == (3, 4, 4)
    for k in range(3):
        np.testing.assert_allclose(views[k] @ [0, 0, k + 1, 1], [0, 0, 0, 1], atol=1e-12)


def test_world_matrices_any_node_order_batch_shape_and_array_layout():
    """Parents after their children in index order, a (2, 3) batch of poses given as read-only,
    non-contiguous views: the compiled pass must still walk parents first."""
    rng = np.random.default_rng(11)
    base = random_tree_scene(rng, 30)
    perm = rng.permutation(30)  # new index of old node i is inv[i]
    inv = np.argsort(perm)
    parent = np.array([-1 if base.parent[p] < 0 else inv[base.parent[p]] for p in perm])
    scene = Scene(parent, [""] * 30, -np.ones(30), -np.ones(30), -np.ones(30), base.translation[perm],
                  base.rotation[perm], base.scale[perm], base.matrix[perm], base.has_matrix[perm], {})
    assert any(parent[i] > i for i in range(30))
    q = rng.normal(size=(3, 2, 30, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    t = rng.normal(size=(3, 2, 30, 3))
    s = rng.uniform(0.5, 2.0, size=(3, 2, 30, 3))
    views = [np.swapaxes(a, 0, 1) for a in (t, q, s)]  # (2, 3, 30, k), not C-contiguous
    for a in views:
        a.flags.writeable = False
    world = scene.world_matrices(Pose(*views))
    assert world.shape == (2, 3, 30, 4, 4)
    for b in range(2):
        for k in range(3):
            # the oracle walks the original index order (parents first) on the same poses
            expect = oracle_from_arrays(base.parent, t[k, b][inv], q[k, b][inv], s[k, b][inv],
                                        base.matrix, base.has_matrix)
            np.testing.assert_allclose(world[b, k], expect[perm], rtol=1e-12, atol=1e-12)


def test_world_matrices_into_out():
    """``out=`` gets the matrices the oracle gives (over whatever it held) and is returned; a wrong
    shape, dtype, layout or a read-only array is refused with an AnimationError."""
    from animkit.errors import AnimationError

    rng = np.random.default_rng(5)
    scene = random_tree_scene(rng, 25)
    q = rng.normal(size=(4, 25, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    pose = Pose(rng.normal(size=(4, 25, 3)), q, rng.uniform(0.5, 2, size=(4, 25, 3)))
    out = np.full((4, 25, 4, 4), np.nan)
    assert scene.world_matrices(pose, out=out) is out
    for k in range(4):
        expect = oracle_from_arrays(scene.parent, pose.translation[k], pose.rotation[k], pose.scale[k],
                                    scene.matrix, scene.has_matrix)
        np.testing.assert_allclose(out[k], expect, rtol=1e-10, atol=1e-10)
    rest = np.full((25, 4, 4), np.nan)
    assert scene.world_matrices(out=rest) is rest
    np.testing.assert_allclose(rest, oracle_from_arrays(scene.parent, scene.translation, scene.rotation, scene.scale,
                                                        scene.matrix, scene.has_matrix), rtol=1e-10, atol=1e-10)
    frozen = np.empty((4, 25, 4, 4))
    frozen.flags.writeable = False
    for bad in (np.empty((3, 25, 4, 4)), np.empty((4, 25, 4, 4), dtype=np.float32),
                np.empty((4, 25, 4, 8))[..., :4], frozen):
        with pytest.raises(AnimationError):
            scene.world_matrices(pose, out=bad)

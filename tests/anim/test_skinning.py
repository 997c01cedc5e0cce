"""Joint matrices, world matrices from batched poses, and linear blend skinning, against a naive
per-node / per-vertex oracle computed here from the raw glTF data."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import animkit
from animkit.anim.skinning import joint_matrices, skin_vertices
from animkit.errors import AnimationError
from gltf_raw import DATA, Raw, spec_sample

MODELS = {
    "RiggedSimple": DATA / "RiggedSimple" / "glTF" / "RiggedSimple.gltf",
    "RiggedFigure": DATA / "RiggedFigure" / "glTF" / "RiggedFigure.gltf",
    "CesiumMan": DATA / "CesiumMan" / "glTF" / "CesiumMan.gltf",
    "Fox": DATA / "Fox" / "glTF" / "Fox.gltf",
}


def oracle_world(raw: Raw, animation: int, t: float) -> np.ndarray:
    """World matrices at time t: spec sampling of every raw track, naive recursive composition."""
    rest = raw.rest_pose()
    trs = [rest.translation.copy(), rest.rotation.copy(), rest.scale.copy()]
    tracks = raw.tracks(animation)
    start = min(tr.times[0] for tr in tracks)
    end = max(tr.times[-1] for tr in tracks)
    for tr in tracks:
        if tr.path != "weights":
            trs[("translation", "rotation", "scale").index(tr.path)][tr.node] = spec_sample(tr, min(max(t, start), end))
    return raw.world(*trs)


def oracle_joints(raw: Raw, world: np.ndarray, skin: int, mesh_node: int) -> np.ndarray:
    s = raw.gltf.skins[skin]
    ibm = raw.accessor(s.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    inv_mesh = np.linalg.inv(world[mesh_node])
    return np.stack([inv_mesh @ world[j] @ ibm[i] for i, j in enumerate(s.joints)])


def skinned_node(raw: Raw) -> tuple[int, int]:
    node = next(i for i, n in enumerate(raw.gltf.nodes) if n.skin is not None and n.mesh is not None)
    return node, raw.gltf.nodes[node].skin


@pytest.mark.parametrize("model", MODELS)
def test_joint_matrices_of_loaded_clips_match_naive_oracle(model):
    raw = Raw(MODELS[model])
    asset = animkit.load(MODELS[model])
    mesh_node, skin = skinned_node(raw)
    for a, clip in enumerate(asset.clips[:2]):
        times = np.linspace(clip.start, clip.end, 4) + [0.0, 0.013, -0.021, 0.0]
        worlds = asset.scene.world_matrices(clip.sample_many(times))
        got = joint_matrices(worlds, asset.skins[skin], mesh_node)
        assert got.shape == (times.size, len(raw.gltf.skins[skin].joints), 4, 4)
        for i, t in enumerate(times):
            expect = oracle_joints(raw, oracle_world(raw, a, float(t)), skin, mesh_node)
            np.testing.assert_allclose(got[i], expect, atol=1e-5, err_msg=f"{model} clip {a} t={t}")
            # The single-pose path agrees with the batched one.
            one = joint_matrices(asset.scene.world_matrices(clip.sample(t)), asset.skins[skin], mesh_node)
            np.testing.assert_allclose(one, got[i], atol=1e-12)


def test_world_matrices_of_batched_poses_match_naive_oracle():
    raw = Raw(MODELS["CesiumMan"])
    asset = animkit.load(MODELS["CesiumMan"])
    clip = asset.clips[0]
    times = np.linspace(clip.start - 0.5, clip.end + 0.5, 7)
    worlds = asset.scene.world_matrices(clip.sample_many(times))
    for i, t in enumerate(times):
        np.testing.assert_allclose(worlds[i], oracle_world(raw, 0, float(t)), atol=1e-5)


def test_joint_matrices_without_mesh_node_are_world_space():
    rng = np.random.default_rng(0)
    world = rng.normal(size=(3, 6, 4, 4))

    class Skin:
        joints = np.array([4, 1, 5])
        inverse_bind_matrices = rng.normal(size=(3, 4, 4))

    got = joint_matrices(world, Skin)
    for b in range(3):
        for i, j in enumerate(Skin.joints):
            np.testing.assert_allclose(got[b, i], world[b, j] @ Skin.inverse_bind_matrices[i], atol=1e-12)


def oracle_skin(pos, nrm, joints, weights, mats):
    """Per-vertex LBS with the inverse-transpose normal matrix, one vertex at a time."""
    out_p, out_n = np.empty_like(pos), np.empty_like(nrm)
    for v in range(pos.shape[0]):
        m = sum(weights[v, k] * mats[joints[v, k]] for k in range(joints.shape[1]))
        out_p[v] = (m @ np.append(pos[v], 1.0))[:3]
        n = np.linalg.inv(m[:3, :3]).T @ nrm[v]
        out_n[v] = n / np.linalg.norm(n)
    return out_p, out_n


def test_skin_vertices_matches_per_vertex_oracle_on_rigged_simple():
    raw = Raw(MODELS["RiggedSimple"])
    mesh_node, skin = skinned_node(raw)
    prim = raw.gltf.meshes[raw.gltf.nodes[mesh_node].mesh].primitives[0]
    pos = raw.accessor(prim.attributes.POSITION)
    nrm = raw.accessor(prim.attributes.NORMAL)
    joints = raw.accessor(prim.attributes.JOINTS_0).astype(int)
    weights = raw.accessor(prim.attributes.WEIGHTS_0)
    mats = oracle_joints(raw, oracle_world(raw, 0, 0.8), skin, mesh_node)
    got_p, got_n = skin_vertices(pos, nrm, joints, weights, mats)
    exp_p, exp_n = oracle_skin(pos, nrm, joints, weights, mats)
    np.testing.assert_allclose(got_p, exp_p, atol=1e-9)
    np.testing.assert_allclose(got_n, exp_n, atol=1e-9)


def test_skin_vertices_non_rigid_and_mirrored_blends_and_batches():
    rng = np.random.default_rng(5)
    n, j = 200, 5
    mats = np.tile(np.eye(4), (2, j, 1, 1))
    for b in range(2):
        for i in range(j):
            r = Rotation.random(random_state=rng).as_matrix()
            s = np.diag(rng.uniform(0.3, 2.0, 3) * (-1 if i == 2 else 1))  # joint 2 mirrors
            mats[b, i, :3, :3] = r @ s
            mats[b, i, :3, 3] = rng.normal(size=3)
    pos = rng.normal(size=(n, 3))
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    joints = rng.integers(0, j, size=(n, 4))
    joints[:20] = 2  # fully mirrored vertices
    weights = rng.uniform(0, 1, size=(n, 4))
    weights /= weights.sum(axis=1, keepdims=True)
    got_p, got_n = skin_vertices(pos, nrm, joints, weights, mats)
    assert got_p.shape == (2, n, 3) and got_n.shape == (2, n, 3)
    for b in range(2):
        exp_p, exp_n = oracle_skin(pos, nrm, joints, weights, mats[b])
        np.testing.assert_allclose(got_p[b], exp_p, atol=1e-9)
        np.testing.assert_allclose(got_n[b], exp_n, atol=1e-9)
    p_only, none = skin_vertices(pos, None, joints, weights, mats[0])
    assert none is None
    np.testing.assert_allclose(p_only, got_p[0], atol=1e-12)


def test_joint_matrices_reject_joints_outside_the_scene_and_mismatched_bind_matrices():
    world = np.tile(np.eye(4), (2, 5, 1, 1))

    class Skin:
        joints = np.array([0, 5])
        inverse_bind_matrices = np.tile(np.eye(4), (2, 1, 1))

    with pytest.raises(AnimationError, match="5 nodes"):
        joint_matrices(world, Skin)
    Skin.joints = np.array([0, 1, 2])
    with pytest.raises(AnimationError, match="3 inverse bind"):
        joint_matrices(world, Skin)

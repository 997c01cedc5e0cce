"""Generated tangents against the TANGENTs NormalTangentMirrorTest ships (exported with
MikkTSpace), and their defining properties on a seeded random mesh."""

from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.render.tangents import generate_tangents

MIRROR = (Path(__file__).resolve().parents[3] / "shared" / "gltf-samples-pbr-draco" / "NormalTangentMirrorTest"
          / "glTF-Binary" / "NormalTangentMirrorTest.glb")


@pytest.mark.skipif(not MIRROR.exists(), reason="../shared/gltf-samples-pbr-draco is missing")
def test_generated_tangents_match_the_files_mikktspace_tangents():
    asset = animkit.load(MIRROR)
    prims = [p for m in asset.meshes for p in m.primitives]
    assert prims and all(p.tangents is not None for p in prims)
    for p in prims:
        got = generate_tangents(p.positions, p.normals, p.texcoords[0], p.indices)
        want = p.tangents[:, :3] / np.linalg.norm(p.tangents[:, :3], axis=1, keepdims=True)
        angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", got[:, :3], want), -1, 1)))
        assert np.percentile(angle, 99) < 1.0 and angle.max() < 5.0
        # The mirrored half of the sheet has the opposite handedness: w must follow the file.
        assert set(np.unique(p.tangents[:, 3])) == {-1.0, 1.0}
        assert np.array_equal(got[:, 3], p.tangents[:, 3])


def test_tangents_are_unit_orthogonal_and_follow_the_uv_gradient():
    rng = np.random.default_rng(3)
    # A gently curved grid whose u runs along +x and v down along -y (glTF's v is flipped).
    g = np.stack(np.meshgrid(np.linspace(0, 1, 12), np.linspace(0, 1, 9)), -1).reshape(-1, 2)
    pos = np.c_[g[:, 0], g[:, 1], 0.1 * np.sin(3 * g[:, 0]) + 0.01 * rng.normal(size=len(g))]
    nrm = np.c_[-0.3 * np.cos(3 * g[:, 0]), np.zeros(len(g)), np.ones(len(g))]
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = np.c_[g[:, 0], 1 - g[:, 1]]
    idx = np.arange(12 * 9).reshape(9, 12)
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], -1).reshape(-1, 4)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    t = generate_tangents(pos, nrm, uv, tris)
    assert np.allclose(np.linalg.norm(t[:, :3], axis=1), 1)
    assert np.abs(np.einsum("ij,ij->i", t[:, :3], nrm)).max() < 1e-12
    assert (t[:, 0] > 0.9).all()                      # along +u = +x
    bitangent = np.cross(nrm, t[:, :3]) * t[:, 3:]
    assert (bitangent[:, 1] > 0.9).all()              # glTF: towards -v = +y here
    # Mirroring u mirrors the handedness.
    flipped = generate_tangents(pos, nrm, np.c_[1 - uv[:, 0], uv[:, 1]], tris)
    assert np.array_equal(flipped[:, 3], -t[:, 3])

"""Morph targets: base + Σ wᵢ·Δᵢ, checked per target in a loop on sample files and random data."""

from __future__ import annotations

import numpy as np
import pytest

import animkit
from animkit.anim.morph import morph
from gltf_raw import DATA, Raw, spec_sample


@pytest.mark.parametrize("model", ["AnimatedMorphCube", "SimpleMorph"])
def test_morph_of_animated_sample_weights(model):
    path = DATA / model / "glTF" / f"{model}.gltf"
    raw = Raw(path)
    node = next(i for i, n in enumerate(raw.gltf.nodes) if n.mesh is not None)
    prim = raw.gltf.meshes[raw.gltf.nodes[node].mesh].primitives[0]
    base = raw.accessor(prim.attributes.POSITION)
    deltas = np.stack([raw.accessor(t["POSITION"]) for t in prim.targets])
    (track,) = raw.tracks(0)
    asset = animkit.load(path)
    clip = asset.clips[0]
    times = np.linspace(clip.start, clip.end, 9)
    weights = clip.sample_many(times).weights[node]
    got = morph(base, deltas, weights)
    assert got.shape == (times.size,) + base.shape
    for i, t in enumerate(times):
        w = spec_sample(track, float(t))
        expect = base.copy()
        for k in range(len(w)):
            expect += w[k] * deltas[k]
        np.testing.assert_allclose(got[i], expect, atol=1e-6)
    # The loader's primitive carries the same targets.
    loaded = asset.meshes[raw.gltf.nodes[node].mesh].primitives[0]
    np.testing.assert_allclose(morph(loaded.positions, np.stack([t["POSITION"] for t in loaded.targets]), weights[3]),
                               got[3], atol=1e-6)


def test_morph_random_and_degenerate():
    rng = np.random.default_rng(2)
    base = rng.normal(size=(50, 3))
    deltas = rng.normal(size=(4, 50, 3))
    w = rng.uniform(-1, 2, size=4)
    expect = base + w[0] * deltas[0] + w[1] * deltas[1] + w[2] * deltas[2] + w[3] * deltas[3]
    np.testing.assert_allclose(morph(base, deltas, w), expect, atol=1e-12)
    np.testing.assert_array_equal(morph(base, deltas, np.zeros(4)), base)
    np.testing.assert_array_equal(morph(base, np.zeros((0, 50, 3)), np.zeros(0)), base)

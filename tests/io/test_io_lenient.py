"""Validator-style cases (tests/io/lenient, written by make_cases.py there): what viewers
accept loads with an AnimkitWarning carrying a code and a JSON pointer, and fails with that code
under ``strict=True``; what would have to be guessed stays an error either way.  Repeated key
times are sampled as three.js r187 plays them (tests/node/three_sample.mjs is the oracle)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.errors import AnimkitWarning, GltfError, LoadWarning

from gltf_files import DATA, needs_three, three_sample

CASES = Path(__file__).resolve().parent / "lenient"

LENIENT = [
    ("repeated_key_times.gltf", "ANIMATION_INPUT_REPEATED_TIMES", "/animations/0/samplers/0/input"),
    ("glb_trailing_bytes.glb", "GLB_TRAILING_BYTES", ""),
    ("primitive_without_position.gltf", "MESH_PRIMITIVE_NO_POSITION", "/meshes/0/primitives/1/attributes/POSITION"),
    ("data_uri_not_base64.gltf", "DATA_URI_NOT_BASE64", "/buffers/0/uri"),
    ("buffer_without_data_unread.gltf", "BUFFER_MISSING_GLB_DATA", "/buffers/1"),
    ("image_missing.gltf", "IMAGE_MISSING", "/images/0/uri"),
    ("basisu_without_fallback.gltf", "TEXTURE_BASISU_NO_FALLBACK", "/textures/0/extensions/KHR_texture_basisu"),
    ("camera_yfov_over_pi.gltf", "CAMERA_YFOV_GEQUAL_PI", "/cameras/0/perspective/yfov"),
]

STRICT = [
    ("decreasing_key_times.gltf", "ACCESSOR_ANIMATION_INPUT_NON_INCREASING", "/animations/0/samplers/0/input"),
    ("glb_too_short.glb", "GLB_LENGTH_MISMATCH", ""),
    ("data_uri_not_base64_short.gltf", "BUFFER_BYTE_LENGTH_MISMATCH", "/buffers/0/byteLength"),
    ("buffer_without_data_read.gltf", "BUFFER_MISSING_GLB_DATA", "/buffers/1"),
    ("basisu_required.gltf", "UNSUPPORTED_EXTENSION", "/extensionsRequired/0"),
]


@pytest.mark.parametrize("name, code, pointer", LENIENT)
def test_lenient_case_loads_with_its_warning(name, code, pointer):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        asset = animkit.load(CASES / name)
    mine = [w.message for w in caught if isinstance(w.message, AnimkitWarning)]
    assert (code, pointer) in [(w.code, w.pointer) for w in mine]
    assert (code, pointer) in [(w.code, w.pointer) for w in asset.warnings]
    assert all(isinstance(w, LoadWarning) and isinstance(w, str) for w in asset.warnings)
    with pytest.raises(GltfError) as err:
        animkit.load(CASES / name, strict=True)
    assert (err.value.code, err.value.pointer) == (code, pointer)


@pytest.mark.parametrize("name, code, pointer", STRICT)
def test_strict_case_fails_with_its_code(name, code, pointer):
    with pytest.raises(GltfError) as err, warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        animkit.load(CASES / name)
    assert (err.value.code, err.value.pointer) == (code, pointer), str(err.value)
    with pytest.raises(GltfError):  # (strict may stop at an earlier repair of the same file)
        animkit.load(CASES / name, strict=True)


def test_lenient_results():
    """What the repairs give: the trailing bytes ignored, the POSITION-less primitive left out,
    the percent-decoded buffer equal to the base64 one, the missing image white."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        plain = animkit.load(DATA / "Triangle" / "glTF-Embedded" / "Triangle.gltf")
        for name in ("glb_trailing_bytes.glb", "primitive_without_position.gltf", "data_uri_not_base64.gltf",
                     "buffer_without_data_unread.gltf"):
            asset = animkit.load(CASES / name)
            assert len(asset.meshes[0].primitives) == 1
            np.testing.assert_array_equal(asset.meshes[0].primitives[0].positions,
                                          plain.meshes[0].primitives[0].positions)
        image = animkit.load(CASES / "image_missing.gltf").textures[0].image
    np.testing.assert_array_equal(image, np.full((1, 1, 4), 255, np.uint8))


def _trs(pose, n_nodes):
    """(n_nodes, 10) translation, rotation, scale of a pose (the oracle's layout)."""
    return np.concatenate([pose.translation, pose.rotation, pose.scale], axis=-1).reshape(-1, n_nodes, 10)


@needs_three
def test_repeated_key_times_sample_like_three():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        asset = animkit.load(CASES / "repeated_key_times.gltf")
    clip = asset.clips[0]
    # on the repeated keys, just before and after them, in between, at both ends
    times = [0.0, 1e-6, 0.25, 0.5, 1 - 1e-6, 1.0, 1 + 1e-6, 1.5, 2 - 1e-6, 2.0, 2 + 1e-6, 2.5, 3 - 1e-6, 3.0]
    oracle = three_sample(CASES / "repeated_key_times.gltf", 0, times)["nodes"]
    expected = np.array([oracle[str(n)] for n in range(asset.scene.n_nodes)]).transpose(1, 0, 2)  # (t, node, 10)
    ours = np.array([_trs(clip.sample(t), asset.scene.n_nodes)[0] for t in times])
    # three keeps keys and results in float32
    np.testing.assert_allclose(ours, expected, atol=2e-6, rtol=1e-6)
    jump = np.array([_trs(clip.sample(t), 4)[0, 0, 0] for t in (1 - 1e-9, 1.0)])
    np.testing.assert_allclose(jump, [1.0, 5.0], atol=1e-6)  # the instantaneous jump at t = 1


def test_cli_strict_refuses_what_needs_repair(capsys):
    from animkit.cli import main

    path = str(CASES / "repeated_key_times.gltf")
    assert main(["info", path]) == 0
    assert main(["info", "--strict", path]) == 1
    assert "ANIMATION_INPUT_REPEATED_TIMES at /animations/0/samplers/0/input" in capsys.readouterr().err
    from animkit.asset import strict_loading

    with strict_loading(), pytest.raises(GltfError):
        animkit.load(path)
    with strict_loading():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AnimkitWarning)
            assert animkit.load(path, strict=False).warnings  # an explicit strict= wins

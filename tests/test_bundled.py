"""The bundled-clip registry, the clips folder's documentation and licenses, and loading."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.bundled import ClipInfo, clip_path, clips_dir, list_clips
from animkit.errors import AnimkitError

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ["robot_arm", "gimbal", "tumbling_die", "checker_flyover", "interpolation_trio", "solar_system"]
SAMPLES = ["CesiumMan", "Fox"]


def test_list_clips_names_in_order():
    assert [c.name for c in list_clips()] == GENERATED + SAMPLES
    assert all(isinstance(c, ClipInfo) for c in list_clips())


def test_clips_dir_is_the_repository_clips_folder():
    assert clips_dir() == ROOT / "clips"


@pytest.mark.parametrize("info", list_clips(), ids=lambda c: c.name)
def test_every_clip_exists_and_is_described(info):
    assert info.path.is_absolute() and info.path.is_file()
    assert clip_path(info.name) == info.path
    assert info.description and info.idea and info.license


def test_unknown_name_raises_and_lists_the_known_ones():
    with pytest.raises(AnimkitError) as excinfo:
        clip_path("teapot")
    message = str(excinfo.value)
    assert "teapot" in message
    assert all(name in message for name in GENERATED + SAMPLES)


def test_names_are_case_sensitive():
    with pytest.raises(AnimkitError):
        clip_path("ROBOT_ARM")


def test_readme_documents_every_clip_and_its_license():
    readme = (ROOT / "clips" / "README.md").read_text(encoding="utf-8")
    for info in list_clips():
        assert f"`{info.path.name}`" in readme, info.name
        assert info.license in readme, info.name
    for sample in SAMPLES:
        assert f"licenses/{sample}-LICENSE.md" in readme


@pytest.mark.parametrize("sample", SAMPLES)
def test_khronos_samples_are_unmodified_copies_with_their_license(sample):
    lic = ROOT / "clips" / "licenses" / f"{sample}-LICENSE.md"
    assert f"the model: {'Cesium Man' if sample == 'CesiumMan' else sample}" in lic.read_text(encoding="utf-8")
    original = Path(__file__).resolve().parents[2] / "shared" / "gltf-samples" / sample / "glTF-Binary" / f"{sample}.glb"
    if original.is_file():  # the sample collection is only present on the development machine
        digest = hashlib.sha256(original.read_bytes()).hexdigest()
        assert hashlib.sha256(clip_path(sample).read_bytes()).hexdigest() == digest


@pytest.mark.parametrize("info", list_clips(), ids=lambda c: c.name)
def test_every_bundled_clip_loads_and_its_pose_changes_over_time(info):
    asset = animkit.load(info.path)
    assert asset.warnings == []  # nothing needed repairing
    assert asset.clips
    for clip in asset.clips:
        assert clip.duration > 0
        times = clip.start + clip.duration * np.array([0.0, 0.37])
        first, later = (clip.sample(float(t)) for t in times)
        moved = [
            not np.allclose(getattr(first, key), getattr(later, key), atol=1e-6)
            for key in ("translation", "rotation", "scale")
        ]
        assert any(moved), clip.name
        np.testing.assert_allclose(np.linalg.norm(later.rotation, axis=-1), 1.0, atol=1e-6)


def test_loaded_gimbal_matches_its_twin_at_keys_and_parts_between():
    asset = animkit.load(clip_path("gimbal"))
    names = list(asset.scene.names)
    payload, twin = names.index("gimbal_payload"), names.index("twin_slerp")

    def apart(t):
        world = asset.scene.world_matrices(asset.clips[0].sample(t))
        rel = world[payload, :3, :3].T @ world[twin, :3, :3]  # both carry unit scale
        return np.degrees(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))

    assert all(apart(float(t)) < 1e-3 for t in range(7))
    assert apart(4.5) > 10.0


def test_resolve_takes_paths_and_bundled_names(tmp_path):
    from animkit.bundled import resolve

    assert resolve("robot_arm") == clip_path("robot_arm")
    assert resolve(str(clip_path("gimbal"))) == clip_path("gimbal")
    with pytest.raises(AnimkitError, match="neither a file nor a bundled clip.*robot_arm"):
        resolve(str(tmp_path / "missing.glb"))

"""io.writer: every sample written and re-loaded is identical; edits land; the Khronos validator agrees."""

from __future__ import annotations

import json
import shutil
import subprocess
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.anim.clip import Clip
from animkit.errors import AnimkitWarning, ExportError, GltfError
from animkit.io.accessors import Accessors
from animkit.io.container import IMAGE_MIME_TYPES, Budget, read_container, read_uri
from animkit.io.writer import write

from gltf_files import DATA, SHARED

ROOT = Path(__file__).resolve().parents[2]
NODE_DIR = ROOT / "tests" / "node"
FOLDER = SHARED if SHARED.is_dir() else DATA
FILES = sorted(p for p in FOLDER.rglob("*") if p.suffix in (".gltf", ".glb") and "golden" not in p.parts)
FILES += sorted((DATA / "pointer").glob("*.gl*"))  # KHR_animation_pointer channels (PropertyTracks)


def quiet_load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path)


def raw_contents(path) -> tuple[list, list]:
    """Every accessor of a file decoded straight from its bytes, and every image's encoded bytes.

    Equal encoded bytes are equal pixels (decoding every texture twice would dominate the
    test's time); ``None`` for an image file that is missing.
    """
    budget = Budget(2**31)
    container = read_container(path, budget)
    acc = Accessors(container, budget)
    images = []
    for i, image in enumerate(container.document.get("images", [])):
        if "bufferView" in image:
            images.append(bytes(acc.view_bytes(image["bufferView"])))
            continue
        try:
            images.append(read_uri(image["uri"], container.base_dir, "", IMAGE_MIME_TYPES, budget)[0])
        except GltfError:
            images.append(None)
    return [acc.read(i) for i in range(acc.count)], images


def _animation_accessors(path) -> set:
    doc = read_container(path, Budget(2**31)).document
    return {s[k] for a in doc.get("animations", []) for s in a["samplers"] for k in ("input", "output")}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """(original, written) path pairs: every sample that loads, written alternately as .glb and .gltf.

    Odd ones are written with ``clips=asset.clips`` (the animation path of the writer, tracks
    unchanged), even ones with the file's animations as they are.
    """
    out = tmp_path_factory.mktemp("written")
    pairs = []
    for k, path in enumerate(FILES):
        try:
            asset = quiet_load(path)
        except animkit.AnimkitError:
            continue
        target = out / f"{k:03d}_{path.stem}{'.glb' if k % 2 else '.gltf'}"
        write(asset, target, clips=asset.clips if k % 2 else None)
        pairs.append((path, target, asset))
    assert len(pairs) >= (150 if FOLDER is SHARED else 20)
    return pairs


def test_round_trip_identical_accessors_poses_images(written):
    for path, target, asset in written:
        again = quiet_load(target)
        (before, images), (after, images2) = raw_contents(path), raw_contents(target)
        if target.suffix == ".glb":  # written through clips=: the animation accessors are new copies
            animation = _animation_accessors(path)
            others = [i for i in range(len(before)) if i not in animation]
            before, after = [before[i] for i in others], after[:len(others)]
            for track, track2 in zip((t for _, ts in asset.animations for t in ts),
                                     (t for _, ts in again.animations for t in ts)):
                assert np.array_equal(track.times, track2.times) and np.array_equal(track.values, track2.values)
        assert len(before) == len(after), path
        for i, (a, b) in enumerate(zip(before, after)):
            assert a.dtype == b.dtype and np.array_equal(a, b), f"{path}: accessor {i}"
        assert images2 == images, path
        assert len(again.clips) == len(asset.clips)
        for clip, clip2 in zip(asset.clips, again.clips):
            assert clip2.name == clip.name
            times = np.linspace(clip.start, clip.end, 50)
            p, q = clip.sample_many(times), clip2.sample_many(times)
            for name in ("translation", "rotation", "scale"):
                assert np.array_equal(getattr(p, name), getattr(q, name)), f"{path}: {clip.name} {name}"
            assert p.weights.keys() == q.weights.keys()
            assert all(np.array_equal(p.weights[k], q.weights[k]) for k in p.weights)
            assert p.properties.keys() == q.properties.keys()
            assert all(np.array_equal(p.properties[k], q.properties[k]) for k in p.properties)
        assert len(again.images) == len(asset.images)
        if path.stem in ("BoxTextured", "CesiumMan"):  # and decoded, for two of them
            for i in range(len(asset.images)):
                assert np.array_equal(again.images[i], asset.images[i]), f"{path}: image {i}"


def _node_ready() -> bool:
    return shutil.which("node") is not None and (NODE_DIR / "node_modules" / "gltf-validator").is_dir()


@pytest.mark.skipif(not _node_ready(), reason="node or tests/node/node_modules missing")
def test_written_files_pass_the_khronos_validator(written):
    paths = [str(p) for pair in written for p in pair[:2]]
    run = subprocess.run(["node", str(NODE_DIR / "validate.mjs"), *paths], capture_output=True, text=True,
                         timeout=600, check=True)
    report = json.loads(run.stdout)
    clean = 0
    for path, target, _ in written:
        original, copy = report[str(path)], report[str(target)]
        # The samples' own errors (a missing texture file, a skin without a common root) are
        # the input's; the writer must add none.
        new = set(copy["codes"]) - set(original["codes"])
        assert not new, f"{path}: the written file adds validator errors {sorted(new)}"
        if original["errors"] == 0:
            assert copy["errors"] == 0, f"{path}: {copy['codes']}"
            clean += 1
    assert clean >= 0.8 * len(written)


def _sample(name: str) -> Path:
    return next(p for p in FILES if p.stem == name)


def test_edited_track_gets_new_accessors_in_the_original_format(tmp_path):
    asset = quiet_load(_sample("CesiumMan"))
    clip = asset.clips[0]
    k = next(i for i, t in enumerate(clip.tracks) if t.path == "rotation")
    old = clip.tracks[k]
    keep = np.arange(0, old.times.size, 2)
    edited = replace(old, times=old.times[keep], values=old.values[keep])
    tracks = clip.tracks[:k] + [edited] + clip.tracks[k + 1:]
    out = write(asset, tmp_path / "edited.glb", clips=[Clip("walk", tracks, clip.rest)])
    again = quiet_load(out)
    assert again.clips[0].name == "walk"
    got = again.clips[0].tracks[k]
    assert (got.node, got.path, got.interpolation) == (old.node, old.path, old.interpolation)
    np.testing.assert_array_equal(got.times, old.times[keep].astype(np.float32))
    np.testing.assert_allclose(got.values, old.values[keep], atol=1e-7)
    for a, b in zip(clip.tracks, again.clips[0].tracks):
        if a is not old:
            assert np.array_equal(a.times, b.times) and np.array_equal(a.values, b.values)
    # The old, now unused animation data is dropped: fewer keys, a smaller file.
    assert out.stat().st_size < write(asset, tmp_path / "unchanged.glb").stat().st_size


def test_normalized_rotation_output_stays_normalized(tmp_path):
    path = next((p for p in FILES if _has_normalized_rotation(p)), None)
    if path is None:
        pytest.skip("no sample with normalized rotation keys")
    asset = quiet_load(path)
    clip = asset.clips[0]
    k = next(i for i, t in enumerate(clip.tracks) if t.path == "rotation")
    track = clip.tracks[k]
    edited = replace(track, times=track.times + 0.5)
    write(asset, tmp_path / "n.gltf", clips=[Clip(clip.name, clip.tracks[:k] + [edited] + clip.tracks[k + 1:],
                                                    clip.rest)])
    doc = json.loads((tmp_path / "n.gltf").read_text())
    channel = next(c for c in doc["animations"][0]["channels"] if c["target"]["path"] == "rotation"
                   and c["target"]["node"] == track.node)
    accessor = doc["accessors"][doc["animations"][0]["samplers"][channel["sampler"]]["output"]]
    original = json.loads(path.read_text()) if path.suffix == ".gltf" else None
    assert accessor["normalized"] is True and accessor["componentType"] in (5120, 5122)
    assert original is None or accessor["componentType"] in {a["componentType"] for a in original["accessors"]}
    again = quiet_load(tmp_path / "n.gltf")
    np.testing.assert_allclose(again.clips[0].tracks[k].values, track.values, atol=1e-4)


def _has_normalized_rotation(path: Path) -> bool:
    if path.suffix != ".gltf":
        return False
    doc = json.loads(path.read_text())
    accessors = doc.get("accessors", [])
    return any(c["target"].get("path") == "rotation" and accessors[a["samplers"][c["sampler"]]["output"]].get("normalized")
               for a in doc.get("animations", []) for c in a["channels"])


def test_sparse_accessor_and_extras_kept(tmp_path):
    path = _sample("SimpleSparseAccessor")
    asset = quiet_load(path)
    out = write(asset, tmp_path / "s.gltf")
    before, after = json.loads(path.read_text()), json.loads(out.read_text())
    assert [("sparse" in a) for a in before["accessors"]] == [("sparse" in a) for a in after["accessors"]]
    assert any("sparse" in a for a in after["accessors"])
    assert after["nodes"] == before["nodes"] and after["meshes"] == before["meshes"]


def test_errors(tmp_path):
    asset = quiet_load(_sample("BoxAnimated"))
    track = asset.clips[0].tracks[0]
    dup = replace(track, times=np.array([1.0, 1.0 + 1e-9, 2.0]), values=track.values[:1].repeat(3, axis=0))
    with pytest.raises(ExportError, match="strictly increasing"):
        write(asset, tmp_path / "bad.glb", clips=[Clip("x", [dup], asset.clips[0].rest)])
    assert not list(tmp_path.iterdir())  # nothing half-written
    asset.source = None
    with pytest.raises(ExportError):
        write(asset, tmp_path / "none.glb")


COMPRESSED = sorted(p for pattern in ("*/glTF-Meshopt/*.glb", "*/glTF-Draco/*.gltf", "*/glTF-WebP/*.glb")
                    for p in DATA.glob(pattern))


def _same_contents_and_poses(path: Path, target: Path, asset, rewritten: bool) -> None:
    (before, images), (after, images2) = raw_contents(path), raw_contents(target)
    if rewritten:  # written through clips=: the animation accessors are new copies at the end
        animation = _animation_accessors(path)
        before = [a for i, a in enumerate(before) if i not in animation]
        after = after[:len(before)]
    assert len(after) == len(before) and images2 == images, target
    for i, (a, b) in enumerate(zip(before, after)):
        assert a.dtype == b.dtype and np.array_equal(a, b), f"{target}: accessor {i}"
    again = quiet_load(target)
    for clip, clip2 in zip(asset.clips, again.clips, strict=True):
        times = np.linspace(clip.start, clip.end, 50)
        p, q = clip.sample_many(times), clip2.sample_many(times)
        for name in ("translation", "rotation", "scale"):
            assert np.array_equal(getattr(p, name), getattr(q, name)), f"{target}: {clip.name} {name}"
        assert all(np.array_equal(p.weights[k], q.weights[k]) for k in p.weights)


def test_compressed_variants_round_trip(tmp_path):
    """meshopt views stay compressed over a data-less fallback buffer; Draco and WebP are kept."""
    assert len(COMPRESSED) == 4
    outputs = []
    for k, path in enumerate(COMPRESSED):
        asset = quiet_load(path)
        for suffix, clips in ((".glb", None), (".gltf", asset.clips)):
            target = write(asset, tmp_path / f"{k}_{path.stem}{suffix}", clips=clips)
            _same_contents_and_poses(path, target, asset, clips is not None)
            outputs.append((path, target))
            if "Meshopt" in path.parts[-2]:
                doc = read_container(target, Budget(2**31)).document
                compressed = [v for v in doc["bufferViews"] if "EXT_meshopt_compression" in v.get("extensions", {})]
                assert compressed and all(v["buffer"] == 1 for v in compressed)
                assert doc["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"] is True
                assert "uri" not in doc["buffers"][1] and "EXT_meshopt_compression" in doc["extensionsRequired"]
    if _node_ready():  # the Khronos validator: no error the input did not have
        paths = [str(p) for pair in outputs for p in pair]
        run = subprocess.run(["node", str(NODE_DIR / "validate.mjs"), *paths], capture_output=True, text=True,
                             timeout=300, check=True)
        report = json.loads(run.stdout)
        for path, target in outputs:
            assert not set(report[str(target)]["codes"]) - set(report[str(path)]["codes"]), target


def test_meshopt_file_with_an_edited_clip(tmp_path):
    """An edited track of a meshopt file gets plain accessors; the compressed mesh data stays."""
    path = DATA / "BoxAnimated" / "glTF-Meshopt" / "BoxAnimated.glb"
    asset = quiet_load(path)
    clip = asset.clips[0]
    shifted = Clip(clip.name, [replace(t, times=t.times + 0.5) for t in clip.tracks], clip.rest)
    again = quiet_load(write(asset, tmp_path / "edited.glb", clips=[shifted]))
    for track, track2 in zip(shifted.tracks, again.clips[0].tracks, strict=True):
        assert np.allclose(track2.times, track.times, atol=1e-6)
        assert np.allclose(track2.values, track.values, atol=1e-4)  # rotations may be quantized
    meshes, meshes2 = raw_contents(path)[0], raw_contents(tmp_path / "edited.glb")[0]
    doc, doc2 = (read_container(p, Budget(2**31)).document for p in (path, tmp_path / "edited.glb"))
    for mesh, mesh2 in zip(doc["meshes"], doc2["meshes"], strict=True):  # indices renumbered, data equal
        for prim, prim2 in zip(mesh["primitives"], mesh2["primitives"], strict=True):
            assert prim["attributes"].keys() == prim2["attributes"].keys()
            for name in prim["attributes"]:
                assert np.array_equal(meshes[prim["attributes"][name]], meshes2[prim2["attributes"][name]])
            assert np.array_equal(meshes[prim["indices"]], meshes2[prim2["indices"]])


def test_view_over_a_buffer_without_data_is_an_export_error(tmp_path):
    """A plain view over the data-less fallback buffer (nothing reads it, so it loads) cannot be
    merged: an ExportError naming the view, and no file."""
    data = (DATA / "BoxAnimated" / "glTF-Meshopt" / "BoxAnimated.glb").read_bytes()
    length = int.from_bytes(data[12:16], "little")
    doc = json.loads(data[20:20 + length])
    doc["bufferViews"].append({"buffer": 1, "byteLength": 4})
    body = json.dumps(doc).encode()
    body += b" " * (-len(body) % 4)
    rest = data[20 + length:]
    chunks = len(body).to_bytes(4, "little") + b"JSON" + body + rest
    path = tmp_path / "odd.glb"
    path.write_bytes(b"glTF" + (2).to_bytes(4, "little") + (12 + len(chunks)).to_bytes(4, "little") + chunks)
    asset = quiet_load(path)
    with pytest.raises(ExportError, match=f"/bufferViews/{len(doc['bufferViews']) - 1}"):
        write(asset, tmp_path / "out.glb")
    assert not (tmp_path / "out.glb").exists()

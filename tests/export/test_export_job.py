"""FrameJob: validation, pickling, per-process asset cache, source hash, render_frame call."""

import hashlib
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import animkit
from animkit.errors import ExportError
from animkit.export import FrameJob, export, frame_times
from animkit.export import job as job_module

ROOT = Path(__file__).resolve().parents[2]
ARM = ROOT / "clips" / "robot_arm.glb"


@pytest.fixture
def calls(monkeypatch):
    """Counts loads and records render_frame calls; render_frame draws from the arguments."""
    record = {"load": 0, "render": []}
    from animkit.asset import load as real_load

    def counting_load(path, **kw):
        record["load"] += 1
        return real_load(path, **kw)

    def fake_render_frame(asset, t, size=(320, 180), camera=None, method="slerp", **kw):
        record["render"].append((asset, t, size, camera, method, kw))
        w, h = size
        return Image.fromarray(np.full((h, w, 4), int(t * 100) % 256, np.uint8), "RGBA")

    monkeypatch.setitem(vars(animkit), "load", counting_load)
    monkeypatch.setitem(vars(animkit), "render_frame", fake_render_frame)
    monkeypatch.setattr(job_module, "_ASSET_CACHE", {})
    return record


@pytest.mark.parametrize("kwargs,match", [({"size": (0, 10)}, "size"), ({"size": (10,)}, "size"), ({"size": (3.5, 2)}, "size"), ({"method": "lerp"}, "method")])
def test_bad_settings(kwargs, match):
    with pytest.raises(ExportError, match=match):
        FrameJob(str(ARM), **kwargs)


def test_pickles_small_and_equal():
    job = FrameJob(ARM, animation="wave", size=[64, 48], background=(0, 0, 0, 1))
    data = pickle.dumps(job)
    assert len(data) < 1000 and pickle.loads(data) == job
    assert job.source == str(ARM) and job.size == (64, 48)


def test_render_loads_once_and_passes_the_settings(calls):
    job = FrameJob(str(ARM), animation=0, size=(16, 12), method="nlerp", background=(1, 0, 0, 1))
    images = [job.render(t) for t in (0.0, 0.5, 1.0)]
    assert calls["load"] == 1
    assert [im.size for im in images] == [(16, 12)] * 3
    asset, t, size, camera, method, kw = calls["render"][1]
    assert t == 0.5 and size == (16, 12) and camera is None and method == "nlerp"
    assert kw == {"animation": 0, "background": (1.0, 0.0, 0.0, 1.0), "lighting": None, "aa": 4}
    assert len(asset.clips) == 1


def test_edited_file_is_reloaded(calls, tmp_path):
    copy = tmp_path / "arm.glb"
    copy.write_bytes(ARM.read_bytes())
    job = FrameJob(str(copy), size=(8, 8))
    job.render(0.0)
    job.render(0.1)
    os.utime(copy, ns=(0, 10**9))
    job.render(0.2)
    assert calls["load"] == 2


def test_time_range_of_the_chosen_animation(calls):
    assert FrameJob(str(ARM)).time_range() == FrameJob(str(ARM), animation="wave").time_range()
    start, end = FrameJob(str(ARM), animation=0).time_range()
    assert start == 0.0 and end > start
    with pytest.raises(ExportError, match="no animation named"):
        FrameJob(str(ARM), animation="dance").time_range()
    with pytest.raises(ExportError, match="does not exist"):
        FrameJob(str(ARM), animation=3).time_range()


def test_glb_hash_is_the_file_sha256():
    assert FrameJob(str(ARM)).source_hash() == hashlib.sha256(ARM.read_bytes()).hexdigest()


def test_gltf_hash_covers_external_buffers_and_images(tmp_path):
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": "data%20file.bin", "byteLength": 4}], "images": [{"uri": "tex.png"}, {"uri": "data:image/png;base64,AAAA"}]}
    gltf = tmp_path / "scene.gltf"
    gltf.write_text(json.dumps(doc))
    (tmp_path / "data file.bin").write_bytes(b"\0\0\0\0")
    (tmp_path / "tex.png").write_bytes(b"png")
    job = FrameJob(str(gltf))
    first = job.source_hash()
    (tmp_path / "unrelated.txt").write_text("x")
    assert job.source_hash() == first
    (tmp_path / "data file.bin").write_bytes(b"\0\0\0\1")
    second = job.source_hash()
    assert second != first
    (tmp_path / "tex.png").write_bytes(b"PNG")
    assert job.source_hash() not in (first, second)


def test_missing_file():
    with pytest.raises(ExportError, match="cannot read"):
        FrameJob("/nonexistent/x.glb").source_hash()


def test_export_with_a_frame_job_records_its_settings(calls, tmp_path):
    job = FrameJob(str(ARM), animation="wave", size=(16, 12))
    start, end = job.time_range()
    times = frame_times(start, min(end, 0.2), 30)
    export(job, tmp_path / "out", times=times, fps=30, workers=1, progress=False)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["source"]["sha256"] == hashlib.sha256(ARM.read_bytes()).hexdigest()
    assert manifest["source"]["settings"] == {"animation": "wave", "size": [16, 12], "method": "slerp", "camera": None, "background": None,
                                                 "lighting": None, "aa": 4}
    assert len(manifest["frames"]) == len(times) == 7

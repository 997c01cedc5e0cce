"""PNG frame sequences: manifest, resume after SIGKILL, damaged and stale frames, errors."""

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from animkit.errors import ExportError
from animkit.export import export, frame_times

from export_fakes import MovingRect, rendered_times

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TIMES = frame_times(0.0, 11 / 30, 30)  # 12 frames


def _frames(folder):
    return sorted(p.name for p in Path(folder).glob("frame_*.png"))


def _contents(folder):
    return {p.name: p.read_bytes() for p in Path(folder).iterdir()}


def test_sequence_files_and_manifest(tmp_path):
    src = MovingRect()
    result = export(src, tmp_path / "out", times=TIMES, fps=30, workers=1, progress=False)
    names = [f"frame_{i:05d}.png" for i in range(12)]
    assert _frames(tmp_path / "out") == names
    assert sorted(os.listdir(tmp_path / "out")) == names + ["manifest.json"]
    assert [p.name for p in result.paths] == names
    assert (result.rendered, result.skipped, result.removed_stale) == (12, 0, ())
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["source"] == {"sha256": src.source_hash(), "settings": {"size": [32, 24]}}
    assert manifest["fps"] == 30 and manifest["frame_count"] == 12 and manifest["complete"]
    for i, record in enumerate(manifest["frames"]):
        data = (tmp_path / "out" / names[i]).read_bytes()
        assert record["file"] == names[i] and record["t"] == TIMES[i]
        assert record["sha256"] == hashlib.sha256(data).hexdigest()
    # The PNGs hold exactly the source's pixels.
    for i in (0, 5, 11):
        with Image.open(result.paths[i]) as im:
            np.testing.assert_array_equal(np.asarray(im), np.asarray(src.render(TIMES[i])))


def test_two_workers_write_the_same_bytes_as_one(tmp_path):
    export(MovingRect(), tmp_path / "one", times=TIMES, fps=30, workers=1, progress=False)
    export(MovingRect(), tmp_path / "two", times=TIMES, fps=30, workers=2, progress=False)
    assert _contents(tmp_path / "one") == _contents(tmp_path / "two")


def test_resume_after_sigkill_redoes_only_missing_frames(tmp_path):
    reference = tmp_path / "reference"
    export(MovingRect(), reference, times=TIMES, fps=30, workers=1, progress=False)

    out, log = tmp_path / "killed", tmp_path / "log"
    log.mkdir()
    script = (
        "from export_fakes import MovingRect\n"
        "from animkit.export import export, frame_times\n"
        f"export(MovingRect(delay=0.15), {str(out)!r}, times=frame_times(0.0, 11 / 30, 30),"
        " fps=30, workers=1, progress=False)\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(HERE)]))
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        deadline = time.monotonic() + 60
        while len(_frames(out) if out.exists() else []) < 4:
            assert proc.poll() is None, "the export finished or failed before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    survivors = set(_frames(out))
    assert 4 <= len(survivors) < 12
    assert not (out / "manifest.json").exists() or not json.loads((out / "manifest.json").read_text())["complete"]

    result = export(MovingRect(log_dir=str(log)), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    assert _contents(out) == _contents(reference)
    # Every frame on disk at the kill was complete; at most the one whose record had not yet
    # reached the journal is redone.
    assert result.rendered + result.skipped == 12
    assert len(survivors) - 1 <= result.skipped <= len(survivors)
    redone = rendered_times(log)
    assert len(redone) == result.rendered
    kept = {f"frame_{i:05d}.png" for i in range(12) if TIMES[i] not in redone}
    assert kept <= survivors


def test_damaged_frame_is_detected_and_redone(tmp_path):
    out, log = tmp_path / "out", tmp_path / "log"
    log.mkdir()
    export(MovingRect(), out, times=TIMES, fps=30, workers=1, progress=False)
    good = _contents(out)
    damaged = out / "frame_00007.png"
    data = bytearray(damaged.read_bytes())
    data[60] ^= 0xFF
    damaged.write_bytes(bytes(data))
    (out / "frame_00003.png").unlink()
    result = export(MovingRect(log_dir=str(log)), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    assert (result.rendered, result.skipped) == (2, 10)
    assert rendered_times(log) == sorted([TIMES[3], TIMES[7]])
    assert _contents(out) == good


def test_resume_of_a_finished_export_renders_nothing(tmp_path):
    out = tmp_path / "out"
    export(MovingRect(), out, times=TIMES, fps=30, workers=1, progress=False)
    before = _contents(out)
    result = export(MovingRect(), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    assert (result.rendered, result.skipped) == (0, 12)
    assert _contents(out) == before


def test_resume_with_other_settings_is_refused_and_starting_over_renders_everything(tmp_path):
    out = tmp_path / "out"
    export(MovingRect(), out, times=TIMES, fps=30, workers=1, progress=False)
    before = _contents(out)
    with pytest.raises(ExportError, match=r"other settings \(the source file changed; size \[32, 24\] -> \[20, 16\]\)"):
        export(MovingRect(size=(20, 16)), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    with pytest.raises(ExportError, match=r"fps 30.0 -> 15.0"):
        export(MovingRect(), out, times=frame_times(0.0, 11 / 15, 15), fps=15, workers=1, resume=True, progress=False)
    assert _contents(out) == before  # nothing thrown away
    result = export(MovingRect(size=(20, 16)), out, times=TIMES, fps=30, workers=1, resume=False, progress=False)
    assert (result.rendered, result.skipped) == (12, 0)
    with Image.open(out / "frame_00000.png") as im:
        assert im.size == (20, 16)


def test_stale_frames_of_a_longer_run_are_removed_and_reported(tmp_path):
    out = tmp_path / "out"
    export(MovingRect(), out, times=frame_times(0.0, 0.5, 30), fps=30, workers=1, progress=False)
    (out / "notes.txt").write_text("not a frame")
    result = export(MovingRect(), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    assert sorted(p.name for p in result.removed_stale) == [f"frame_{i:05d}.png" for i in range(12, 16)]
    assert (result.rendered, result.skipped) == (0, 12)
    assert _frames(out) == [f"frame_{i:05d}.png" for i in range(12)]
    assert (out / "notes.txt").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["frames"]) == manifest["frame_count"] == 12


def test_keyboard_interrupt_keeps_finished_frames_and_no_temp_files(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        export(MovingRect(interrupt_at=float(TIMES[5])), out, times=TIMES, fps=30, workers=1, progress=False)
    assert sorted(os.listdir(out)) == [f"frame_{i:05d}.png" for i in range(5)] + ["manifest.journal", "manifest.json"]
    result = export(MovingRect(), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    assert (result.rendered, result.skipped) == (7, 5)


def test_out_is_a_regular_file(tmp_path):
    blocker = tmp_path / "frames"
    blocker.write_text("x")
    with pytest.raises(ExportError, match="not a folder"):
        export(MovingRect(), blocker, times=TIMES, fps=30, workers=1, progress=False)
    with pytest.raises(ExportError, match="not a folder"):
        export(MovingRect(), blocker / "sub", times=TIMES, fps=30, workers=1, progress=False)
    assert os.listdir(tmp_path) == ["frames"] and blocker.read_text() == "x"


def test_disk_full_mid_way_gives_export_error_and_no_partial_files(tmp_path, monkeypatch):
    out = tmp_path / "out"
    real_write, calls = os.write, []

    def filling(fd, data):
        calls.append(fd)
        if len(calls) > 6:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", filling)
    with pytest.raises(ExportError, match="no space left"):
        export(MovingRect(), out, times=TIMES, fps=30, workers=1, progress=False)
    monkeypatch.undo()
    names = os.listdir(out)
    assert not [n for n in names if n.startswith(".")]
    for name in _frames(out):  # whatever landed under a final name is a complete PNG
        with Image.open(out / name) as im:
            im.load()
    result = export(MovingRect(), out, times=TIMES, fps=30, workers=1, resume=True, progress=False)
    landed = len([n for n in names if n.startswith("frame_")])
    # The failing write may be the journal record of a frame that had landed: that one is redone.
    assert result.rendered + result.skipped == 12 and landed - 1 <= result.skipped <= landed


@pytest.mark.parametrize("kwargs,match", [({"fps": 0}, "fps"), ({"workers": 0}, "workers"), ({"times": []}, "times"), ({"format": "bmp"}, "format")])
def test_bad_arguments(tmp_path, kwargs, match):
    args = {"times": TIMES, "fps": 30, "workers": 1, "progress": False, **kwargs}
    with pytest.raises(ExportError, match=match):
        export(MovingRect(), tmp_path / "out", **args)
    assert not (tmp_path / "out").exists()

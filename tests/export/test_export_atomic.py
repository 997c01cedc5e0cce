"""Atomic writes: complete file or nothing, temp files cleaned up, clear errors."""

import errno
import os

import pytest

from animkit.errors import ExportError
from animkit.export.atomic import atomic_path, atomic_write_bytes, ensure_folder, is_temp_name, remove_temp_files


def test_write_replaces_and_leaves_nothing_else(tmp_path):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")
    atomic_write_bytes(target, b"new bytes")
    assert target.read_bytes() == b"new bytes"
    assert os.listdir(tmp_path) == ["a.bin"]


@pytest.mark.parametrize("durable", [True, False])
def test_durable_decides_the_fsyncs_not_the_atomic_rename(tmp_path, monkeypatch, durable):
    # durable=True: the file's and its folder's fsync; durable=False: none, and the write is
    # still a temp file renamed over the old one (never the old file opened for writing).
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")
    synced, opened = [], []
    real_fsync, real_open = os.fsync, os.open
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd))[1])
    monkeypatch.setattr(os, "open", lambda p, *a, **k: (opened.append(os.fspath(p)), real_open(p, *a, **k))[1])
    atomic_write_bytes(target, b"new bytes", durable=durable)
    monkeypatch.undo()
    assert len(synced) == (2 if durable else 0)
    assert str(target) not in opened and is_temp_name(os.path.basename(opened[0]))
    assert target.read_bytes() == b"new bytes"
    assert os.listdir(tmp_path) == ["a.bin"]


def test_failed_write_keeps_the_old_file_and_removes_the_temp(tmp_path, monkeypatch):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(ExportError, match="no space left"):
        atomic_write_bytes(target, b"new")
    monkeypatch.undo()
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["a.bin"]


def test_keyboard_interrupt_inside_atomic_path_removes_the_temp(tmp_path):
    target = tmp_path / "video.mp4"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target, suffix=".mp4") as tmp:
            tmp.write_bytes(b"half a video")
            assert is_temp_name(tmp.name)
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_dev_full_gives_export_error():
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this platform")
    with pytest.raises(ExportError, match="no space left"):
        atomic_write_bytes("/dev/full", b"x" * 1000)


def test_path_under_a_regular_file(tmp_path):
    blocker = tmp_path / "file.txt"
    blocker.write_text("I am a file")
    with pytest.raises(ExportError, match="is a file, not a folder"):
        ensure_folder(blocker / "frames")
    with pytest.raises(ExportError, match="is a file, not a folder"):
        ensure_folder(blocker)
    with pytest.raises(ExportError):
        atomic_write_bytes(blocker / "x.gif", b"data")
    assert sorted(os.listdir(tmp_path)) == ["file.txt"]


def test_writing_over_a_folder(tmp_path):
    with pytest.raises(ExportError, match="folder"):
        atomic_write_bytes(tmp_path, b"data")


def test_remove_temp_files_only_removes_our_temps(tmp_path):
    (tmp_path / ".frame_00001.png.0123456789abcdef.animkit-tmp").write_bytes(b"x")
    (tmp_path / ".v.mp4.0123456789abcdef.animkit-tmp.mp4").write_bytes(b"x")
    (tmp_path / "frame_00001.png").write_bytes(b"keep")
    (tmp_path / ".hidden").write_bytes(b"keep")
    removed = remove_temp_files(tmp_path)
    assert len(removed) == 2
    assert sorted(os.listdir(tmp_path)) == [".hidden", "frame_00001.png"]

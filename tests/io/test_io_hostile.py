"""Hostile inputs from a reliability pass: non-regular files are refused without blocking, an
image's decoded size is charged to the budget before decoding (a decompression bomb is refused
from its header, in little memory), and huge finite numbers leak no NumPy warnings."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
import warnings
import zlib
from pathlib import Path

import pytest

import animkit
from animkit.errors import GltfError

from gltf_files import embedded, write_gltf

ROOT = Path(__file__).resolve().parents[2]


def refused_quickly(path, code, pointer):
    """Load ``path`` under a 5 s alarm (a blocking open() would hang CI); it must fail with
    ``code`` at ``pointer`` within 1 s."""
    def timeout(*_):
        raise TimeoutError("load blocked")

    old = signal.signal(signal.SIGALRM, timeout)
    signal.alarm(5)
    try:
        start = time.perf_counter()
        with pytest.raises(GltfError) as err:
            animkit.load(path)
        elapsed = time.perf_counter() - start
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert (err.value.code, err.value.pointer) == (code, pointer), str(err.value)
    assert elapsed < 1.0
    return err.value


def box_with_buffer(folder: Path, uri: str) -> Path:
    doc = embedded("Box")
    doc["buffers"][0]["uri"] = uri
    return write_gltf(folder, doc)


def box_with_image(folder: Path, uri: str) -> Path:
    doc = embedded("Box")
    doc["images"] = [{"uri": uri}]
    doc["textures"] = [{"source": 0}]
    return write_gltf(folder, doc)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_fifo_uris_are_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "pipe")
    os.symlink("pipe", tmp_path / "link")
    refused_quickly(box_with_buffer(tmp_path, "pipe"), "FILE_NOT_REGULAR", "/buffers/0/uri")
    refused_quickly(box_with_buffer(tmp_path, "link"), "FILE_NOT_REGULAR", "/buffers/0/uri")
    refused_quickly(box_with_image(tmp_path, "pipe"), "FILE_NOT_REGULAR", "/images/0/uri")
    refused_quickly(tmp_path / "pipe", "FILE_NOT_REGULAR", "")  # the main file


def test_devices_and_folders_are_refused(tmp_path):
    (tmp_path / "folder").mkdir()
    refused_quickly(box_with_buffer(tmp_path, "folder"), "FILE_NOT_REGULAR", "/buffers/0/uri")
    if os.path.exists("/dev/zero"):
        refused_quickly(Path("/dev/zero"), "FILE_NOT_REGULAR", "")
        os.symlink("/dev/zero", tmp_path / "zero")  # resolves outside the asset's folder
        refused_quickly(box_with_buffer(tmp_path, "zero"), "INVALID_URI", "/buffers/0/uri")
        (tmp_path / "dev").mkdir()
        os.symlink("/dev/zero", tmp_path / "dev" / "zero")
        refused_quickly(box_with_image(tmp_path, "dev/zero"), "INVALID_URI", "/images/0/uri")


def png_bomb(path: Path, size: int = 13000) -> None:
    """A real RGB PNG of size x size black pixels (493 KB for 13000: zlib's ~1000:1 on zeros)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    packer = zlib.compressobj(9)
    rows = (b"\0" * (1 + 3 * size)) * 100
    idat = b"".join(packer.compress(rows) for _ in range(size // 100)) + packer.compress(
        b"\0" * (1 + 3 * size) * (size % 100)) + packer.flush()
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", idat) + chunk(b"IEND", b""))


MEASURE = """
import json, resource, sys
import animkit
from animkit.asset import load  # imports (and any JIT compile they trigger) happen before the peak is reset


def peak_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


try:
    with open("/proc/self/clear_refs", "w") as fh:  # Linux: reset the peak RSS, so it measures load() only
        fh.write("5")
except OSError:
    pass
try:
    load(sys.argv[1])
    out = {"code": None}
except animkit.AnimkitError as exc:
    out = {"code": getattr(exc, "code", None), "message": str(exc)}
out["maxrss_mb"] = peak_mb()
print(json.dumps(out))
"""


@pytest.mark.skipif(sys.platform != "linux", reason="peak RSS read from /proc (Linux)")
def test_png_bomb_refused_before_decoding(tmp_path):
    png_bomb(tmp_path / "bomb.png")
    assert (tmp_path / "bomb.png").stat().st_size < 600_000
    path = box_with_image(tmp_path, "bomb.png")
    run = subprocess.run([sys.executable, "-c", MEASURE, str(path)], capture_output=True, text=True, timeout=60,
                         cwd=ROOT, check=True)
    out = json.loads(run.stdout)
    # animkit's own budget check, from the PNG header: not Pillow's DecompressionBombError
    assert out["code"] == "SIZE_LIMIT_EXCEEDED", out
    assert "13000x13000" in out["message"] and "/images/0" in out["message"]
    assert out["maxrss_mb"] < 200, out


def test_huge_numbers_leak_no_numpy_warnings(tmp_path):
    doc = embedded("Box")
    doc["nodes"][0]["matrix"] = [1e308, 1e308, 0, 0, 1e308, 1e308, 0, 0, 0, 0, 1, 0, 1e308, 0, 0, 1]
    doc["nodes"][1].update(translation=[1e308, -1e308, 1e308], scale=[1e308, 1e308, 1e308])
    doc["materials"][0]["alphaCutoff"] = 1e308
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning (overflow) would fail the load
        asset = animkit.load(write_gltf(tmp_path, doc))
        asset.summary()
    assert asset.scene.has_matrix[0]

"""What a new user trips over (issue 14), through the real `animkit` console script in a subprocess:
clip names everywhere, resume with other settings, -o rules, interrupts, locked folders, limits,
times outside the clip, one error policy, warnings that mean lost data, the compile notice."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from PIL import Image

import animkit
from animkit.bundled import clip_path
from animkit.errors import AnimkitError
from animkit.export.lock import folder_lock
from animkit.export.warmup import NOTICE, kernels_cold

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
CLIP = "interpolation_trio"  # 4 s, cheap to draw
SMALL = ["--size", "16x9", "--quiet", "--workers", "1"]

ANIMKIT = shutil.which("animkit")
pytestmark = pytest.mark.skipif(ANIMKIT is None, reason="the animkit console script is not installed")


def animkit_cli(*args, cwd=None, timeout=120, env=None, input=None):
    return subprocess.run([ANIMKIT, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env, input=input)


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def frames(folder):
    return {p.name: p.read_bytes() for p in sorted(Path(folder).glob("frame_*.png"))}


# --- item 3 and 14: clip names everywhere, Asset.clip ------------------------------------------


def test_info_accepts_a_bundled_clip_name():
    by_name = animkit_cli("info", "robot_arm", "--json")
    by_path = animkit_cli("info", clip_path("robot_arm"), "--json")
    assert by_name.returncode == by_path.returncode == 0, by_name.stderr
    assert json.loads(by_name.stdout)["nodes"] == json.loads(by_path.stdout)["nodes"]
    assert json.loads(by_name.stdout)["animations"]


def test_asset_clip_by_name_index_and_digits():
    path = DATA / "Fox" / "glTF" / "Fox.gltf"
    if not path.exists():
        path = next((DATA / "Fox").rglob("*.gl*"))
    asset = animkit.load(path)
    doc_names = [clip.name for clip in asset.clips]
    assert len(doc_names) == 3
    assert asset.clip() is asset.clips[0]
    for i, name in enumerate(doc_names):
        assert asset.clip(name) is asset.clip(i) is asset.clip(str(i)) is asset.clips[i]
    with pytest.raises(AnimkitError, match=r"animation 3 does not exist: the file has 3"):
        asset.clip(3)
    with pytest.raises(AnimkitError, match=r"no animation named 'Dance'; the file has: 'Survey', 'Walk', 'Run'"):
        asset.clip("Dance")
    assert animkit.load(DATA / "Box" / "glTF" / "Box.gltf").clip() is None


# --- item 4: --resume with other settings ---------------------------------------------------------


def test_resume_with_other_settings_is_refused_and_force_starts_over(tmp_path):
    out = tmp_path / "seq"
    base = ["render", CLIP, "-o", out, "--fps", 2, *SMALL]
    assert animkit_cli(*base).returncode == 0
    before = frames(out)
    refused = animkit_cli(*base, "--resume", "--method", "nlerp", "--size", "20x10", "--aa", 1, "--lighting", "key")
    assert refused.returncode == 1
    line = one_line(refused.stderr)
    for change in ("method 'slerp' -> 'nlerp'", "size [16, 9] -> [20, 10]", "aa 4 -> 1", "lighting None -> 'key'"):
        assert change in line
    assert "--force" in line
    assert frames(out) == before  # nothing thrown away
    forced = animkit_cli(*[a for a in base if a != "--quiet"], "--resume", "--force", "--method", "nlerp")
    assert forced.returncode == 0, forced.stderr
    assert f"{len(before)} frame(s) rendered, 0 kept" in forced.stdout
    assert frames(out).keys() == before.keys()
    assert json.loads((out / "manifest.json").read_text())["source"]["settings"]["method"] == "nlerp"


# --- item 5: -o rules -------------------------------------------------------------------------------


def test_output_format_follows_the_extension(tmp_path):
    one = ["render", CLIP, "--start", 1, "--end", 1, *SMALL]
    assert animkit_cli(*one, "-o", "frame.png", cwd=tmp_path).returncode == 0
    with Image.open(tmp_path / "frame.png") as im:  # one frame: a plain PNG image
        assert im.format == "PNG" and im.size == (16, 9) and not getattr(im, "is_animated", False)
    assert animkit_cli("render", CLIP, "--fps", 1, *SMALL, "--format", "gif", "-o", "out", cwd=tmp_path).returncode == 0
    with Image.open(tmp_path / "out.gif") as im:
        assert im.format == "GIF" and im.n_frames > 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frame.png", "out.gif"]


@pytest.mark.parametrize("args,needle", [
    (["-o", "x.jpg"], "'.jpg' is not an output format"),
    (["-o", "x.gif", "--format", "png"], "names a GIF file but the format is png"),
    (["-o", "x.webp", "--format", "mp4"], "names a WEBP file but the format is mp4"),
])
def test_output_names_that_are_unknown_or_contradict_format_are_errors(tmp_path, args, needle):
    done = animkit_cli("render", CLIP, *SMALL, *args, cwd=tmp_path)
    assert done.returncode == 1
    line = one_line(done.stderr)
    assert needle in line and "NAME.gif" in line and "folder of PNG frames" in line
    assert list(tmp_path.iterdir()) == []


# --- item 6: Ctrl-C and SIGTERM ------------------------------------------------------------------


@pytest.mark.skipif(os.name != "posix", reason="process groups and signals")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_is_one_line_exit_130_and_resume_continues(tmp_path, sig):
    out = tmp_path / "seq"
    args = ["render", CLIP, "-o", out, "--size", "64x36", "--fps", 15]
    proc = subprocess.Popen([ANIMKIT, *map(str, args), "--quiet", "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list(out.glob("frame_*.png"))) < 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)  # Ctrl-C in a terminal reaches the workers too
        else:
            proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    match = re.fullmatch(r"animkit render: interrupted: (\d+) of 61 frames kept; run again with --resume",
                         one_line(stderr))
    assert match, stderr
    kept = int(match[1])
    assert kept == len(frames(out)) and 3 <= kept < 61  # every frame on disk, and only those
    if sig == signal.SIGINT:
        return  # one resume is enough (below), in one process
    resumed = animkit_cli(*args, "--workers", 1, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{61 - kept} frame(s) rendered, {kept} kept" in resumed.stdout
    assert len(frames(out)) == 61


# --- item 7: a folder another export is writing ------------------------------------------------


def test_a_locked_output_folder_fails_at_once(tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    with folder_lock(out):
        done = animkit_cli("render", CLIP, "-o", out, "--fps", 1, *SMALL)
    assert done.returncode == 1
    assert "another export is writing into it" in one_line(done.stderr)
    assert list(out.iterdir()) == []


# --- item 9: limits stated up front -----------------------------------------------------------------


@pytest.mark.parametrize("args,code,needle", [
    (["--fps", "1e9"], 1, "4,000,000,001 frames; an export has at most 1,000,000"),
    (["--end", "1e12"], 1, "frames; an export has at most 1,000,000"),
    (["--size", "99999x99999"], 2, "a frame has at most 67,108,864 (8192x8192)"),
    (["--size", "8192x8192", "-o", "big.gif"], 1, "121-frame 8192x8192 GIF needs about"),
])
def test_limits_are_checked_before_any_work(tmp_path, args, code, needle):
    done = animkit_cli("render", CLIP, "--quiet", *args, cwd=tmp_path)
    assert done.returncode == code
    assert needle in done.stderr and "Traceback" not in done.stderr and "MemoryError" not in done.stderr
    assert list(tmp_path.iterdir()) == []


# --- item 10: times outside the clip ---------------------------------------------------------------


def test_times_outside_the_clip_are_warned_about(tmp_path):
    clip = animkit.load(clip_path(CLIP)).clips[0]
    done = animkit_cli("render", CLIP, "--start", 10, "--end", 12, "--fps", 1, *SMALL, "-o", "late", cwd=tmp_path)
    assert done.returncode == 0
    assert f"10-12 s is outside the clip's range {clip.start:g}-{clip.end:g} s" in one_line(done.stderr)
    raster = animkit_cli("compare-raster", "checker_flyover", "--time", 99, "--size", "16x9", "-o", "cr", cwd=tmp_path)
    assert raster.returncode == 0, raster.stderr
    assert "t = 99 s is outside the clip's range 0-8 s" in raster.stderr
    inside = animkit_cli("render", CLIP, "--start", 1, "--end", 2, "--fps", 1, *SMALL, "-o", "ok", cwd=tmp_path)
    assert inside.returncode == 0 and inside.stderr == ""


# --- item 11: one policy for bad arguments ---------------------------------------------------------


@pytest.mark.parametrize("args,needle", [
    (["render", CLIP, "--animation", "7", "-o", "x"], "animation 7 does not exist"),
    (["render", CLIP, "--fps", "nan", "-o", "x"], "fps must be a positive finite number"),
    (["render", CLIP, "--start", "inf", "-o", "x"], "must be a finite number"),
    (["info", "no_such_clip"], "neither a file nor a bundled clip"),
])
def test_animkit_errors_are_one_line_and_exit_1(tmp_path, args, needle):
    done = animkit_cli(*args, cwd=tmp_path)
    assert done.returncode == 1
    assert needle in one_line(done.stderr)


def test_info_json_into_head_is_quiet():
    done = subprocess.run(f"'{ANIMKIT}' info Fox --json | head -n 2", shell=True, capture_output=True,
                          text=True, timeout=120)
    assert done.stdout.startswith("{") and len(done.stdout.splitlines()) == 2
    assert done.stderr == ""


def test_depth_precision_names_the_files_it_wrote(tmp_path):
    done = animkit_cli("depth-precision", "--near", 0.1, "--far", 100, "--bits", "16,24", "-o", "dp", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    wrote = done.stdout.strip().splitlines()[-1]
    assert "<bits>" not in wrote
    names = [Path(p.strip()) for p in wrote.removeprefix("wrote ").split(",")]
    assert sorted(n.name for n in names) == sorted(p.name for p in (tmp_path / "dp").iterdir())
    assert {"depth_precision_16.png", "depth_precision_24.png"} <= {n.name for n in names}


def test_compare_reports_hold_no_absolute_paths(tmp_path):
    done = animkit_cli("compare", CLIP, "--frames", 0, "--samples-per-segment", 4, "-o", "cmp", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "cmp" / "metrics.json").read_text())["file"] == CLIP
    for name in ("metrics.json", "report.md", "report.html"):
        text = (tmp_path / "cmp" / name).read_text()
        assert str(ROOT) not in text and str(tmp_path) not in text and str(Path.home()) + "/" not in text


@pytest.fixture
def not_a_scheduler():
    """A local TCP server that answers every connection with bytes that are no Dask message."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()

    def answer():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            with conn:
                conn.sendall(b"\xff" * 64)

    threading.Thread(target=answer, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()


@pytest.mark.parametrize("where", ["nobody listening", "not a scheduler"])
def test_dask_at_an_unreachable_address_fails_fast_naming_it(tmp_path, where, request):
    pytest.importorskip("distributed")
    address = "tcp://127.0.0.1:9" if where == "nobody listening" else request.getfixturevalue("not_a_scheduler")
    # distributed's own connect timeout is 30 s; the subprocess timeout fails the test long before.
    done = animkit_cli("render", CLIP, "--fps", 1, "--size", "16x9", "--quiet", "--dask", address,
                       "-o", "d", cwd=tmp_path, timeout=15)
    assert done.returncode == 1
    assert f"cannot connect to the Dask scheduler at '{address}'" in one_line(done.stderr)


# --- item 12: warnings that mean lost data -----------------------------------------------------------


def test_missing_texture_is_summed_up_and_recorded_in_the_manifest(tmp_path):
    box = tmp_path / "box"
    shutil.copytree(DATA / "BoxTextured" / "glTF", box)
    image = json.loads((box / "BoxTextured.gltf").read_text())["images"][0]["uri"]
    (box / image).unlink()
    done = animkit_cli("render", box / "BoxTextured.gltf", "-o", tmp_path / "seq", "--fps", 1, *SMALL)
    assert done.returncode == 0, done.stderr
    line = one_line(done.stderr)
    assert line.startswith("animkit render: warning: 1 problem(s) in the input") and image in line
    manifest = json.loads((tmp_path / "seq" / "manifest.json").read_text())
    assert len(manifest["warnings"]) == 1 and image in manifest["warnings"][0]


# --- item 2: the compile notice ------------------------------------------------------------------------


def test_cold_kernel_cache_prints_the_compile_notice(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "empty-cache"))
    proc = subprocess.Popen([ANIMKIT, "render", CLIP, "--size", "16x9", "--fps", "1", "--workers", "1",
                             "-o", str(tmp_path / "x")], env=env, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()  # printed before the first frame; no need to wait for numba
    finally:
        proc.kill()
        proc.communicate()
    assert first.strip() == NOTICE


def test_kernel_cache_detection_follows_numba(tmp_path, monkeypatch):
    pytest.importorskip("numba")
    package = tmp_path / "pkg"
    package.mkdir()
    module = package / "kern.py"
    module.write_text("from numba import njit\n\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    (package / "inlined.py").write_text("from numba import njit\n\n\n@njit(cache=True, inline='always')\n"
                                        "def helper(x):\n    return x\n")
    (package / "rare.py").write_text("from numba import njit\n\n\n@njit(cache=True)\ndef rare(x):\n    return x\n")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert kernels_cold(package)  # a fresh install: nothing compiled
    run = [sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); import kern; kern.twice(3)", str(package)]
    subprocess.run(run, check=True, timeout=120)  # numba compiles twice() and writes its cache index
    assert not kernels_cold(package)  # rare() has not been needed yet: that is no reason for a notice
    os.utime(module, (time.time() + 10, time.time() + 10))  # an edited source makes numba recompile
    assert kernels_cold(package)

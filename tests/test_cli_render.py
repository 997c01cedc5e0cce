"""`animkit render`, `clips` and `demo` end to end on a bundled clip at small sizes."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from PIL import Image, ImageSequence

import animkit
from animkit.bundled import clip_path, list_clips
from animkit.cli import main

CLIP = "interpolation_trio"  # 4 s, cheap to draw
SIZE = "32x18"


def frames_expected(fps, clip=CLIP):
    c = animkit.load(clip_path(clip)).clips[0]
    return math.floor((c.end - c.start) * fps + 1e-9) + 1


def render(*args):
    return main(["render", CLIP, "--size", SIZE, "--quiet", *map(str, args)])


def png_bytes(folder):
    return {p.name: p.read_bytes() for p in sorted(Path(folder).glob("frame_*.png"))}


@pytest.mark.parametrize("fmt", ["gif", "apng", "webp"])
def test_animated_formats_have_every_frame_and_its_duration(tmp_path, fmt):
    out = tmp_path / f"out.{fmt}"
    assert render("-o", out, "--fps", 5, "--format", fmt, "--workers", 1) == 0
    with Image.open(out) as im:
        assert im.size == (32, 18)
        # Durations are known once a frame is decoded (WebP), hence the convert().
        durations = [(f.convert("RGBA"), f.info["duration"])[1] for f in ImageSequence.Iterator(im)]
    n = frames_expected(5)
    # Pillow merges a frame identical to its predecessor (adding durations): the total holds.
    assert len(durations) <= n
    assert sum(durations) == pytest.approx(n * 200, abs=10 * len(durations))


def test_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "out.mp4"
    assert render("-o", out, "--fps", 5, "--workers", 1) == 0
    assert out.stat().st_size > 0 and out.read_bytes()[4:8] == b"ftyp"


def test_png_sequence_count_names_and_workers_identical(tmp_path):
    assert render("-o", tmp_path / "one", "--fps", 4, "--workers", 1) == 0
    assert render("-o", tmp_path / "two", "--fps", 4, "--workers", 2) == 0
    one, two = png_bytes(tmp_path / "one"), png_bytes(tmp_path / "two")
    assert list(one) == [f"frame_{i:05d}.png" for i in range(frames_expected(4))]
    assert one == two
    assert (tmp_path / "one" / "manifest.json").is_file()


def test_start_end_and_methods(tmp_path):
    assert render("-o", tmp_path / "a", "--fps", 10, "--start", 1, "--end", 2, "--method", "squad",
                  "--workers", 1) == 0
    assert len(png_bytes(tmp_path / "a")) == 11


def test_resume_after_sigkill_rerenders_only_missing_frames(tmp_path):
    out = tmp_path / "seq"
    args = ["render", CLIP, "--size", "64x36", "--fps", 30, "--workers", 1, "-o", out, "--quiet"]
    reference = tmp_path / "ref"
    assert main([*map(str, args[:-3]), "-o", str(reference), "--quiet"]) == 0
    total = len(png_bytes(reference))
    proc = subprocess.Popen([sys.executable, "-m", "animkit.cli", *map(str, args)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while len(list(out.glob("frame_*.png"))) < 5 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(out.glob("frame_*.png")))
    assert 0 < done < total, "the kill should land mid-way"
    assert not [p for p in out.iterdir() if p.name.startswith("frame_") and not p.name.endswith(".png")]
    result = subprocess.run([sys.executable, "-m", "animkit.cli", *map(str, args[:-1]), "--resume"],
                            capture_output=True, text=True, check=True)
    kept = int(result.stdout.split(" kept")[0].rsplit(" ", 1)[-1])
    assert kept >= done - 1 and kept < total
    assert png_bytes(out) == png_bytes(reference)

    # A damaged frame is found by its hash and redone, nothing else.
    victim = out / "frame_00003.png"
    victim.write_bytes(victim.read_bytes()[:-7] + b"garbage")
    result = subprocess.run([sys.executable, "-m", "animkit.cli", *map(str, args[:-1]), "--resume"],
                            capture_output=True, text=True, check=True)
    assert "1 frame(s) rendered" in result.stdout
    assert png_bytes(out) == png_bytes(reference)


def test_clean_errors_without_traceback(tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    cases = [
        (["render", "no_such_clip"], "neither a file nor a bundled clip"),
        (["render", CLIP, "--animation", "dance", "-o", str(tmp_path / "x")], "dance"),
        (["render", CLIP, "-o", str(blocker / "sub"), "--quiet"], "file.txt"),
        (["render", CLIP, "-o", "/dev/full", "--format", "gif", "--size", "16x9", "--fps", "2",
          "--quiet", "--workers", "1"], "full"),
    ]
    for argv, needle in cases:
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert needle in err.lower() and "Traceback" not in err
    assert list(tmp_path.iterdir()) == [blocker]
    with pytest.raises(SystemExit) as exc:
        main(["render", CLIP, "--size", "12"])
    assert exc.value.code == 2


def test_dask_local_cluster_equals_local_render(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        assert render("-o", tmp_path / "dask", "--fps", 2, "--dask", cluster.scheduler_address) == 0
    assert render("-o", tmp_path / "local", "--fps", 2, "--workers", 1) == 0
    assert png_bytes(tmp_path / "dask") == png_bytes(tmp_path / "local")


def test_clips_lists_every_bundled_clip(capsys):
    assert main(["clips"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == [c.name for c in list_clips()]


def test_demo_writes_an_animated_image_per_clip_and_a_contact_sheet(tmp_path):
    assert main(["demo", "-o", str(tmp_path), "--size", "32x18", "--fps", "2", "--quiet",
                 "--workers", "1"]) == 0
    for info in list_clips():
        with Image.open(tmp_path / f"{info.name}.gif") as im:
            assert im.size == (32, 18) and im.n_frames >= 1
    with Image.open(tmp_path / "contact_sheet.png") as sheet:
        assert sheet.width == 6 * 32 and sheet.height == len(list_clips()) * (18 + 18)

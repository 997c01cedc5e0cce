"""GIF, APNG, WebP and MP4: valid files whose frames and durations read back with Pillow."""

import os

import numpy as np
import pytest
from PIL import Image, ImageSequence

from animkit.errors import ExportError
from animkit.export import export, frame_times

from export_fakes import MovingRect

TIMES = frame_times(0.0, 11 / 30, 30)  # 12 frames
SRC = MovingRect()


def _read(path):
    with Image.open(path) as im:
        frames = [(np.asarray(f.convert("RGBA")).copy(), f.info.get("duration")) for f in ImageSequence.Iterator(im)]
        return im.format, im.info.get("loop"), frames


def _expected_ms(fps, n, tick):
    # Independent oracle: frame i starts at i/fps; boundaries rounded to the tick.
    starts = [int(round(i * 1000 / fps / tick)) * tick for i in range(n + 1)]
    return [b - a for a, b in zip(starts, starts[1:])]


@pytest.mark.parametrize("fmt,suffix,pil_format,tick", [("gif", ".gif", "GIF", 10), ("apng", ".png", "PNG", 1), ("webp", ".webp", "WEBP", 1)])
def test_animated_frames_and_durations_read_back(tmp_path, fmt, suffix, pil_format, tick):
    out = tmp_path / f"anim{suffix}"
    result = export(SRC, out, times=TIMES, format=fmt, fps=30, workers=1, progress=False)
    assert result.paths == (out,) and (result.rendered, result.skipped) == (12, 0)
    assert os.listdir(tmp_path) == [out.name]
    kind, loop, frames = _read(out)
    assert kind == pil_format and loop == 0
    assert len(frames) == 12
    durations = [d for _, d in frames]
    assert durations == pytest.approx(_expected_ms(30, 12, tick))
    assert sum(durations) == pytest.approx(400, abs=tick / 2)


@pytest.mark.parametrize("fmt,suffix", [("apng", ".apng"), ("webp", ".webp")])
def test_lossless_formats_keep_every_pixel(tmp_path, fmt, suffix):
    out = tmp_path / f"anim{suffix}"
    export(SRC, out, times=TIMES, format=fmt, fps=30, workers=1, progress=False)
    _, _, frames = _read(out)
    for (pixels, _), t in zip(frames, TIMES):
        expected = np.asarray(SRC.render(t))
        # Fully transparent pixels may carry any colour; compare alpha everywhere, colour where seen.
        np.testing.assert_array_equal(pixels[..., 3], expected[..., 3])
        seen = expected[..., 3] > 0
        np.testing.assert_array_equal(pixels[seen], expected[seen])


def test_gif_colours_and_transparency(tmp_path):
    out = tmp_path / "anim.gif"
    export(SRC, out, times=TIMES, fps=30, workers=1, progress=False)
    _, _, frames = _read(out)
    for (pixels, _), t in zip(frames, TIMES):
        expected = np.asarray(SRC.render(t)).astype(int)
        opaque = expected[..., 3] == 255
        np.testing.assert_array_equal(pixels[..., 3] == 255, opaque)
        # The fake uses a handful of colours: a 255-colour adaptive palette holds them closely.
        assert np.abs(pixels[opaque][:, :3].astype(int) - expected[opaque][:, :3]).max() <= 8


def test_gif_at_24_fps_has_exact_total(tmp_path):
    times = frame_times(0.0, 1.0, 24)  # 25 frames of 41.67 ms
    out = tmp_path / "a.gif"
    export(SRC, out, times=times, fps=24, workers=1, progress=False)
    _, _, frames = _read(out)
    durations = [d for _, d in frames]
    assert len(durations) == 25 and set(durations) <= {40, 50}
    assert sum(durations) == 1040  # 25 / 24 s = 1041.7 ms, to the nearest centisecond


def test_single_frame_gif(tmp_path):
    out = tmp_path / "one.gif"
    export(SRC, out, times=[0.0], fps=30, workers=1, progress=False)
    _, _, frames = _read(out)
    assert len(frames) == 1


def test_two_workers_write_the_same_file_as_one(tmp_path):
    for fmt in ("gif", "webp"):
        a, b = tmp_path / f"a.{fmt}", tmp_path / f"b.{fmt}"
        export(SRC, a, times=TIMES, fps=30, workers=1, progress=False)
        export(SRC, b, times=TIMES, fps=30, workers=2, progress=False)
        assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("fmt", ["gif", "apng", "webp"])
def test_dev_full_gives_export_error(fmt):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this platform")
    before = set(os.listdir("/dev"))
    with pytest.raises(ExportError, match="no space left"):
        export(SRC, "/dev/full", times=TIMES, format=fmt, fps=30, workers=1, progress=False)
    assert set(os.listdir("/dev")) == before


def test_path_under_a_regular_file(tmp_path):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    with pytest.raises(ExportError, match="not a folder"):
        export(SRC, blocker / "a.gif", times=TIMES, fps=30, workers=1, progress=False)
    assert os.listdir(tmp_path) == ["file.txt"]


def test_out_is_a_folder(tmp_path):
    with pytest.raises(ExportError, match="folder"):
        export(SRC, tmp_path, times=TIMES, format="gif", fps=30, workers=1, progress=False)


def test_failed_encode_leaves_the_old_file(tmp_path):
    out = tmp_path / "a.gif"
    out.write_bytes(b"previous")
    with pytest.raises(ExportError, match="too fast"):
        export(SRC, out, times=frame_times(0.0, 11 / 500, 500), fps=500, workers=1, progress=False)
    assert out.read_bytes() == b"previous" and os.listdir(tmp_path) == ["a.gif"]


def test_mp4(tmp_path):
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "clip.mp4"
    result = export(MovingRect(size=(33, 24)), out, times=TIMES, fps=30, workers=1, progress=False)
    assert result.paths == (out,) and os.listdir(tmp_path) == ["clip.mp4"]
    n, seconds = ffmpeg.count_frames_and_secs(str(out))
    assert n == 12 and seconds == pytest.approx(0.4, abs=0.04)
    reader = ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert meta["fps"] == pytest.approx(30) and tuple(meta["size"]) == (34, 24)
    reader.close()


def test_mp4_without_imageio_ffmpeg(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # makes the import fail
    with pytest.raises(ExportError, match=r"pip install 'animkit\[video\]'"):
        export(SRC, tmp_path / "a.mp4", times=TIMES, fps=30, workers=1, progress=False)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("name,pil_format", [("a.gif", "GIF"), ("a.png", "PNG"), ("a.APNG", "PNG"), ("a.webp", "WEBP")])
def test_format_is_inferred_from_the_file_name(tmp_path, name, pil_format):
    export(SRC, tmp_path / name, times=TIMES[:3], fps=30, workers=1, progress=False)
    kind, _, frames = _read(tmp_path / name)
    assert kind == pil_format and len(frames) == 3


def test_a_name_without_a_known_suffix_is_a_frame_folder(tmp_path):
    export(SRC, tmp_path / "frames.v2", times=TIMES[:3], fps=30, workers=1, progress=False)
    assert sorted(os.listdir(tmp_path / "frames.v2")) == ["frame_00000.png", "frame_00001.png", "frame_00002.png", "manifest.json"]


@pytest.mark.parametrize("message,match", [("av_interleaved_write_frame(): No space left on device", "no space left"), ("Unknown encoder", "ffmpeg failed")])
def test_mp4_ffmpeg_failure_leaves_no_file(tmp_path, monkeypatch, message, match):
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    if os.name != "posix":
        pytest.skip("the stand-in ffmpeg is a shell script")
    # A stand-in ffmpeg that writes half a file to its output (the last argument) and fails.
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text(f'#!/bin/sh\nfor last; do :; done\necho partial > "$last"\necho "{message}" >&2\nexit 1\n')
    fake.chmod(0o755)
    monkeypatch.setattr(ffmpeg, "get_ffmpeg_exe", lambda: str(fake))
    out = tmp_path / "video" / "clip.mp4"
    with pytest.raises(ExportError, match=match):
        export(SRC, out, times=TIMES, fps=30, workers=1, progress=False)
    assert os.listdir(out.parent) == []

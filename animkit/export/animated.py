"""Animated images (GIF, APNG, WebP) and MP4 video: all frames in one file.

The frames are rendered (in parallel if asked), put back in index order, encoded in memory
with Pillow and written with one atomic replace, so the final name never holds a partial file.
Pillow's GIF and WebP writers hold every frame until the file is written, so the memory that
needs (:func:`check_memory`) is checked before anything is rendered and an export that would
not fit in half the RAM is refused with the size it needs.  APNG and MP4 are streamed: frames
are written in index order as they are rendered (APNG chunk by chunk, MP4 through ffmpeg from
the ``imageio-ffmpeg`` package, the ``video`` extra) into a temporary file beside the target
that is renamed when the last frame is in.

Frame durations follow :func:`~animkit.export.timeline.frame_durations_ms`: whole ticks of the
container (centiseconds for GIF, milliseconds for APNG and WebP) whose total matches
``n / fps`` seconds.  All three containers loop forever (``loop=0``).  For GIF and WebP Pillow
merges a frame identical to the one before it into that frame, adding the durations, so an
animation that holds still may read back with fewer frames but the same total time.

GIF has one 256-colour palette: animkit builds a single adaptive palette from the frames
(shared, so colours do not flicker between frames), maps pixels to it without dithering (so
unchanged areas stay byte-identical and compress as deltas), and reserves index 255 for pixels
with alpha below 128 when there are any.  Each frame is cleared before the next (disposal 2).
"""

from __future__ import annotations

import errno
import io
import os
import struct
import subprocess
import tempfile
from contextlib import closing
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image

from ..errors import ExportError
from . import png
from .atomic import atomic_path, atomic_stream, atomic_write_bytes, ensure_folder, export_error
from .parallel import render_frames
from .progress import Progress
from .result import ExportInterrupted, ExportResult
from .timeline import frame_durations_ms

__all__ = ["ANIMATED_FORMATS", "check_memory", "memory_limit", "export_animated"]

#: Single-file formats this module writes.
ANIMATED_FORMATS = ("gif", "apng", "webp", "mp4")

_GIF_TRANSPARENT = 255
_GIF_ALPHA_CUTOFF = 128
# Palette estimation looks at up to this many frames and pixels; more adds time, not colours.
_PALETTE_FRAMES = 64
_PALETTE_PIXELS = 1 << 20


# Bytes held per pixel of every frame until a file is encoded: the RGBA frames (4) plus
# Pillow's copy of every frame, RGBA images for WebP (4), palette images for GIF (1, with 1
# more for its opacity masks).  APNG and MP4 are streamed.
_HELD_BYTES_PER_PIXEL = {"gif": 6, "webp": 8}


def memory_limit() -> int:
    """Bytes an animated image may hold while it is encoded: half the physical memory.

    8 GiB where the platform does not say (no ``os.sysconf``).
    """
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (AttributeError, ValueError, OSError):
        return 8 << 30


def check_memory(n: int, size, format: str, limit: int | None = None) -> None:
    """Refuse a GIF / APNG / WebP of ``n`` frames of ``size`` that would not fit in memory.

    Parameters
    ----------
    n : int
        Frames.
    size : (int, int)
        ``(width, height)`` of each frame.
    format : {"gif", "apng", "webp", "mp4"}
        APNG and MP4 are streamed and always fit.
    limit : int, optional
        Bytes; :func:`memory_limit` by default.

    Raises
    ------
    ExportError
        With the memory needed and the limit.
    """
    if format not in _HELD_BYTES_PER_PIXEL:
        return
    width, height = (int(v) for v in size)
    need = n * width * height * _HELD_BYTES_PER_PIXEL[format]
    limit = memory_limit() if limit is None else limit
    if need > limit:
        raise ExportError(
            f"a {n}-frame {width}x{height} {format.upper()} needs about {need / 1e9:.3g} GB of memory "
            f"(its frames are held until the file is encoded) but the limit here is {limit / 1e9:.3g} GB, "
            "half the RAM: lower the size or the frame count, or export PNG frames, APNG or MP4 (streamed)")


def _in_order(source, times, *, workers, dask, progress):
    """Yield ``(index, rgba)`` in index order, holding only frames that arrived early."""
    n = len(times)
    early: dict[int, np.ndarray] = {}
    shape = None
    following = 0
    with Progress(n, enabled=progress) as bar, \
            closing(render_frames(source, times, range(n), kind="rgba", workers=workers, dask=dask)) as frames:
        for index, rgba in frames:
            if shape is None:
                shape = rgba.shape
            elif rgba.shape != shape:
                raise ExportError(f"all frames of an animation must have one size, got {shape[1]}x{shape[0]} "
                                  f"and {rgba.shape[1]}x{rgba.shape[0]}")
            early[index] = rgba
            bar.update()
            while following in early:
                yield following, early.pop(following)
                following += 1


def _collect(source, times, fmt, *, workers, dask, progress) -> list[np.ndarray]:
    frames = []
    for index, rgba in _in_order(source, times, workers=workers, dask=dask, progress=progress):
        if index == 0:  # a source without a size attribute: checked on its first frame
            check_memory(len(times), rgba.shape[1::-1], fmt)
        frames.append(rgba)
    return frames


def _gif_palette(rgb: list[np.ndarray], opaque: list[np.ndarray], colors: int) -> list[int]:
    step = max(1, len(rgb) // _PALETTE_FRAMES)
    pixels = np.concatenate([f[o] for f, o in zip(rgb[::step], opaque[::step])])
    if len(pixels) == 0:
        pixels = np.zeros((1, 3), np.uint8)
    pixels = pixels[:: max(1, len(pixels) // _PALETTE_PIXELS)]
    sample = Image.fromarray(np.ascontiguousarray(pixels[None]), "RGB")
    palette = sample.quantize(colors=colors, method=Image.Quantize.MEDIANCUT).getpalette()
    return palette[: 3 * colors]


def _gif_frames(frames: list[np.ndarray]) -> tuple[list[Image.Image], int | None]:
    rgb = [f[..., :3] for f in frames]
    opaque = [f[..., 3] >= _GIF_ALPHA_CUTOFF for f in frames]
    transparent = not all(bool(o.all()) for o in opaque)
    palette = _gif_palette(rgb, opaque, 255 if transparent else 256)
    used = len(palette) // 3
    # Pad with copies of colour 0 so that a pixel mapped to a padding slot keeps a real colour;
    # the lookup table then folds those slots back onto 0, freeing index 255.
    padded = palette + palette[:3] * (256 - used)
    target = Image.new("P", (1, 1))
    target.putpalette(padded)
    fold = np.arange(256, dtype=np.uint8)
    fold[used:] = 0
    images = []
    for frame_rgb, frame_opaque in zip(rgb, opaque):
        mapped = Image.fromarray(frame_rgb, "RGB").quantize(palette=target, dither=Image.Dither.NONE)
        index = fold[np.asarray(mapped)]
        if transparent:
            index[~frame_opaque] = _GIF_TRANSPARENT
        image = Image.fromarray(index, "P")
        image.putpalette(padded)
        images.append(image)
    return images, _GIF_TRANSPARENT if transparent else None


def _save_all(images, fmt: str, durations, **options) -> bytes:
    """Pillow's multi-frame save of ``images`` to bytes, looping forever."""
    buf = io.BytesIO()
    images[0].save(buf, format=fmt, save_all=True, append_images=images[1:],
                   duration=durations.tolist(), loop=0, **options)
    return buf.getvalue()


def _rgba_images(frames: list[np.ndarray]) -> list:
    return [Image.fromarray(f, "RGBA") for f in frames]


def _encode_gif(frames: list[np.ndarray], fps: float) -> bytes:
    images, transparency = _gif_frames(frames)
    extra = {} if transparency is None else {"transparency": transparency}
    return _save_all(images, "GIF", frame_durations_ms(len(images), fps, tick_ms=10),
                     optimize=True, disposal=2, **extra)


def _encode_webp(frames: list[np.ndarray], fps: float) -> bytes:
    return _save_all(_rgba_images(frames), "WEBP", frame_durations_ms(len(frames), fps), lossless=True)


_ENCODERS = {"gif": _encode_gif, "webp": _encode_webp}


def _video_rgb(frame: np.ndarray) -> np.ndarray:
    """One RGBA frame as the rgb24 bytes of a video frame, ``(h + h % 2, w + w % 2, 3)``."""
    # Video has no alpha: composite over black, as a player would show a transparent pixel.
    alpha = frame[..., 3:4].astype(np.uint16)
    rgb = ((frame[..., :3].astype(np.uint16) * alpha + 127) // 255).astype(np.uint8)
    # yuv420p needs even sizes: repeat the last row/column rather than resample the image.
    pad_h, pad_w = rgb.shape[0] % 2, rgb.shape[1] % 2
    if pad_h or pad_w:
        rgb = np.pad(rgb, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
    return np.ascontiguousarray(rgb)


def _changed_box(frame: np.ndarray, previous: np.ndarray | None) -> tuple[int, int, int, int]:
    """``(x, y, width, height)`` of the pixels that differ from ``previous`` (1x1 if none)."""
    if previous is None:
        return 0, 0, frame.shape[1], frame.shape[0]
    rows, cols = np.nonzero((frame != previous).any(axis=-1))
    if rows.size == 0:  # an identical frame still needs a region: one pixel, unchanged
        return 0, 0, 1, 1
    x, y = int(cols.min()), int(rows.min())
    return x, y, int(cols.max()) + 1 - x, int(rows.max()) + 1 - y


def _write_apng(frames, n: int, path: Path, fps: float) -> None:
    """Stream ``(index, rgba)`` frames in index order into an animated PNG at ``path``.

    Each frame after the first is only the box of pixels that changed, drawn with
    APNG_DISPOSE_OP_NONE and APNG_BLEND_OP_SOURCE (the box replaces what was there, alpha
    too), so the file stays small and only the previous frame is held in memory.  Each box's
    filtered, deflated rows (:func:`.png.image_data`) are the frame's IDAT (first frame) or fdAT
    chunk.  One frame is a plain PNG image.
    """
    durations = frame_durations_ms(n, fps)
    previous = None
    sequence = 0
    with atomic_stream(path) as out:
        for index, rgba in frames:
            x, y, width, height = _changed_box(rgba, previous)
            data = png.image_data(rgba[y : y + height, x : x + width])
            if previous is None:
                out.write(png.SIGNATURE + png.chunk(b"IHDR", png.header(width, height, 6)))
                if n > 1:
                    out.write(png.chunk(b"acTL", struct.pack(">II", n, 0)))  # n frames, loop forever
            if n > 1:
                # Delays are fractions of a second: milliseconds while they fit 16 bits.
                delay = (int(durations[index]), 1000) if durations[index] < 1 << 16 else \
                    (int(round(durations[index] / 1000)), 1)
                out.write(png.chunk(b"fcTL", struct.pack(">IIIIIHHBB", sequence, width, height, x, y, *delay, 0, 0)))
                sequence += 1
            if previous is None:
                out.write(png.chunk(b"IDAT", data))
            else:
                out.write(png.chunk(b"fdAT", struct.pack(">I", sequence) + data))
                sequence += 1
            previous = rgba
        out.write(png.chunk(b"IEND", b""))


def _imageio_ffmpeg():
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ExportError("MP4 output needs imageio-ffmpeg: pip install 'animkit[video]'") from None
    return imageio_ffmpeg


def _write_mp4(imageio_ffmpeg, frames, path: Path, fps: float) -> None:
    """Stream ``(index, rgba)`` frames in index order through ffmpeg into ``path``."""
    # ffmpeg is run directly rather than through imageio_ffmpeg.write_frames, which ignores
    # ffmpeg's exit status: a full disk would otherwise leave a truncated video behind.
    with atomic_path(path, suffix=".mp4") as tmp, tempfile.TemporaryFile() as log:
        ffmpeg = None
        try:
            for _, rgba in frames:
                rgb = _video_rgb(rgba)
                if ffmpeg is None:
                    height, width = rgb.shape[:2]
                    command = [
                        imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-nostdin", "-loglevel", "error",
                        "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", repr(fps),
                        "-i", "-",
                        "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-f", "mp4", str(tmp),
                    ]
                    # stderr to a file: a pipe nobody reads while frames are written could fill up.
                    ffmpeg = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=log)
                ffmpeg.stdin.write(rgb.tobytes())
            ffmpeg.stdin.close()
        except BrokenPipeError:
            pass  # ffmpeg stopped reading: its exit status and log say why
        except BaseException:
            if ffmpeg is not None:
                ffmpeg.kill()
                ffmpeg.wait()
            raise
        finally:
            if ffmpeg is not None and not ffmpeg.stdin.closed:
                try:
                    ffmpeg.stdin.close()
                except BrokenPipeError:
                    pass  # already reported by the exit status checked below
        returncode = ffmpeg.wait()
        if returncode != 0:
            log.seek(0)
            report = log.read().decode("utf-8", "replace").strip()
            if "No space left on device" in report:
                raise export_error(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), path)
            last = report.splitlines()[-1] if report else f"exit status {returncode}"
            raise ExportError(f"cannot write {path}: ffmpeg failed ({last})")


def export_animated(
    source,
    out: os.PathLike | str,
    times: Sequence[float],
    *,
    format: str,
    fps: float,
    workers: int | None = None,
    dask=None,
    progress: bool = True,
) -> ExportResult:
    """Render ``times`` with ``source`` into one GIF, APNG, WebP or MP4 file ``out``.

    Parameters
    ----------
    source : frame source
        Picklable; ``render(t) -> PIL.Image``, every frame the same size.
    out : path-like
        Output file; its folder is created if needed.  An existing device (``/dev/stdout``)
        is written directly for GIF, APNG and WebP.
    times : sequence of float, shape (n,)
        Frame times in seconds.
    format : {"gif", "apng", "webp", "mp4"}
    fps : float
        Playback rate; sets the frame durations.
    workers, dask
        See :func:`~animkit.export.parallel.render_frames`.
    progress : bool
        Report rendering progress on standard error.

    Returns
    -------
    ExportResult
        ``paths == (out,)``, every frame rendered.

    Raises
    ------
    ExportError
        Unknown format, frames of different sizes, an unwritable ``out``, a full disk, or
        imageio-ffmpeg missing for MP4.
    """
    if format not in ANIMATED_FORMATS:
        raise ExportError(f"format must be one of {ANIMATED_FORMATS}, got {format!r}")
    path = Path(out)
    if path.is_dir():
        raise ExportError(f"cannot write {path}: it is a folder, not a file")
    ensure_folder(path.parent)
    # A missing encoder, a too-high fps or too little memory fails before anything is rendered.
    ffmpeg = _imageio_ffmpeg() if format == "mp4" else None
    frame_durations_ms(len(times), fps, tick_ms=10 if format == "gif" else 1)
    if getattr(source, "size", None) is not None:
        check_memory(len(times), source.size, format)
    options = dict(workers=workers, dask=dask, progress=progress)
    try:
        if format == "mp4":
            _write_mp4(ffmpeg, _in_order(source, times, **options), path, fps)
        elif format == "apng":
            _write_apng(_in_order(source, times, **options), len(times), path, fps)
        else:
            atomic_write_bytes(path, _ENCODERS[format](_collect(source, times, format, **options), fps))
    except KeyboardInterrupt:
        raise ExportInterrupted(0, len(times), resumable=False) from None
    return ExportResult(paths=(path,), rendered=len(times), skipped=0, removed_stale=())

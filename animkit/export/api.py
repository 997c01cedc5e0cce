"""The export entry point: one call for frame sequences, animated images and video."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import ExportError
from .animated import ANIMATED_FORMATS, export_animated
from .job import FrameJob
from .parallel import check_workers
from .result import ExportResult
from .sequence import export_sequence
from .timeline import check_fps, check_frame_count, implied_fps
from .warmup import NOTICE, kernels_cold

__all__ = ["FORMATS", "DEFAULT_FPS", "export", "infer_format", "output_format"]

#: Playback rate of a single-frame export (one frame has no spacing to take it from).
DEFAULT_FPS = 30.0

#: ``"png"`` is a folder of PNG frames; the others are one file.
FORMATS = ("png",) + ANIMATED_FORMATS

_SUFFIXES = {".gif": "gif", ".apng": "apng", ".png": "apng", ".webp": "webp", ".mp4": "mp4"}

#: What each output name means, for error messages.
OUTPUT_CHOICES = ("NAME.png (one PNG frame, or an animated PNG), NAME.apng, NAME.gif, NAME.webp, "
                  "NAME.mp4, or a name without extension for a folder of PNG frames")


def infer_format(out: os.PathLike | str) -> str:
    """Format from the name of ``out``: ``.gif .apng .png .webp .mp4`` files, else a PNG folder.

    A name ending in ``.png`` is one PNG file (animated when it has several frames); a name
    without extension, or an existing folder, is a folder of frames.

    Raises
    ------
    ExportError
        For any other extension (``x.jpg``): the message lists the choices.
    """
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix in _SUFFIXES:
        return _SUFFIXES[suffix]
    # Only an alphabetic suffix is an extension: "renders/v1.2" is a folder name.
    if suffix[1:].isalpha() and not path.is_dir():
        raise ExportError(f"{path}: {suffix!r} is not an output format animkit writes; choose {OUTPUT_CHOICES}")
    return "png"


def output_format(out: os.PathLike | str, format: str | None = None) -> str:
    """The format of an export to ``out``: ``format`` if given and consistent with the name.

    Parameters
    ----------
    out : path-like
        The output name.
    format : {"png", "gif", "apng", "webp", "mp4"}, optional
        ``None`` infers it from ``out`` (:func:`infer_format`).

    Raises
    ------
    ExportError
        An unknown format or extension, or a ``format`` the name contradicts (``x.gif`` with
        ``format="png"``).
    """
    implied = infer_format(out)
    if format is None:
        return implied
    fmt = str(format).lower()
    if fmt not in FORMATS:
        raise ExportError(f"format must be one of {FORMATS}, got {format!r}")
    if Path(out).suffix.lower() in _SUFFIXES and fmt != implied:
        raise ExportError(f"{out} names a{'n' if implied[0] in 'aeiou' else ''} {implied.upper()} file but the "
                          f"format is {fmt}; choose {OUTPUT_CHOICES}")
    return fmt


def _check_times(times) -> np.ndarray:
    try:
        values = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError):
        raise ExportError("times must be a sequence of seconds") from None
    if values.ndim != 1 or values.size == 0:
        raise ExportError(f"times must be a non-empty 1-D sequence of seconds, got shape {values.shape}")
    check_frame_count(values.size, "times")
    if not np.isfinite(values).all():
        raise ExportError("times must all be finite")
    return values


def export(
    source,
    out: os.PathLike | str,
    *,
    times: Sequence[float],
    format: str | None = None,
    fps: float | None = None,
    workers: int | None = None,
    resume: bool = False,
    dask=None,
    progress: bool = True,
) -> ExportResult:
    """Render a frame source at ``times`` and write it as frames, an animated image or a video.

    Works from a plain script without an ``if __name__ == "__main__":`` guard: pool workers do
    not run the script again unless the frame source itself is defined in it.

    Parameters
    ----------
    source : frame source
        Picklable object with ``render(t) -> PIL.Image`` (and ``source_hash() -> str`` for
        PNG sequences), e.g. :class:`~animkit.export.FrameJob`.
    out : path-like
        A folder for ``format="png"``, else a file (see :func:`output_format`).  Created (with
        parents) if missing.
    times : sequence of float, shape (n,)
        Frame times in seconds, usually :func:`~animkit.export.frame_times`.
    format : {"png", "gif", "apng", "webp", "mp4"}, optional
        ``None`` infers it from ``out`` (:func:`infer_format`).
    fps : float, optional
        Playback rate: frame durations of animated images and video, recorded in manifests.
        ``None`` takes the rate of the evenly spaced ``times`` (30 for a single frame); a rate
        that contradicts evenly spaced ``times`` is refused, since the animation would play
        faster or slower than it was sampled.
    workers : int, optional
        Local render processes; ``None`` is :func:`os.cpu_count`.  The output is byte-identical
        for any count.
    resume : bool
        PNG sequences only: keep the intact frames of an earlier run, which must have had the
        same source, settings and fps (else ExportError naming what differs).
    dask : str or distributed.Client, optional
        Render on this Dask cluster instead (``distributed`` extra).
    progress : bool
        A progress bar on a terminal, a line every tenth of the frames otherwise (stderr);
        before it, :data:`~animkit.export.warmup.NOTICE` when a FrameJob's first frame will
        wait for numba to compile the rasterizer.

    Returns
    -------
    ExportResult
        ``paths, rendered, skipped, removed_stale``.

    Raises
    ------
    ExportError
        Bad arguments, an unwritable or locked ``out``, a full disk, too many frames or too
        little memory for them, a missing optional package.  No partial file is ever left
        under a final name.
    ExportInterrupted
        A ``KeyboardInterrupt`` (Ctrl-C) during the export: workers stopped, finished frames
        of a PNG sequence kept for ``resume``.
    """
    fmt = output_format(out, format)
    times = _check_times(times)
    fps = _playback_fps(times, fps)
    check_workers(workers)
    if progress and isinstance(source, FrameJob) and kernels_cold():
        print(NOTICE, file=sys.stderr, flush=True)
    if fmt == "png":
        return export_sequence(
            source, out, times, fps=fps, workers=workers, resume=resume, dask=dask, progress=progress
        )
    return export_animated(
        source, out, times, format=fmt, fps=fps, workers=workers, dask=dask, progress=progress
    )


def _playback_fps(times: np.ndarray, fps) -> float:
    sampled = implied_fps(times)
    if fps is None:
        return DEFAULT_FPS if sampled is None else sampled
    fps = check_fps(fps)
    if sampled is not None and abs(sampled - fps) > 1e-6 * fps:
        raise ExportError(f"the times are sampled at {sampled:g} fps but fps={fps:g}: the animation would "
                          f"play {'faster' if fps > sampled else 'slower'} than sampled; pass fps={sampled:g} "
                          "or leave fps out")
    return fps

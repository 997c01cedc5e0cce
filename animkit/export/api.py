"""The export entry point: one call for frame sequences, animated images and video."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import ExportError
from .animated import ANIMATED_FORMATS, export_animated
from .parallel import check_workers
from .result import ExportResult
from .sequence import export_sequence
from .timeline import check_fps

__all__ = ["FORMATS", "export", "infer_format"]

#: ``"png"`` is a folder of PNG frames; the others are one file.
FORMATS = ("png",) + ANIMATED_FORMATS

_SUFFIXES = {".gif": "gif", ".apng": "apng", ".png": "apng", ".webp": "webp", ".mp4": "mp4"}


def infer_format(out: os.PathLike | str) -> str:
    """Format from the name of ``out``: ``.gif .apng .png .webp .mp4`` files, else a PNG folder.

    A name ending in ``.png`` is one animated PNG file; any other name is a folder of frames.
    """
    return _SUFFIXES.get(Path(out).suffix.lower(), "png")


def _check_times(times) -> np.ndarray:
    try:
        values = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError):
        raise ExportError("times must be a sequence of seconds") from None
    if values.ndim != 1 or values.size == 0:
        raise ExportError(f"times must be a non-empty 1-D sequence of seconds, got shape {values.shape}")
    if not np.isfinite(values).all():
        raise ExportError("times must all be finite")
    return values


def export(
    source,
    out: os.PathLike | str,
    *,
    times: Sequence[float],
    format: str | None = None,
    fps: float = 30,
    workers: int | None = None,
    resume: bool = False,
    dask=None,
    progress: bool = True,
) -> ExportResult:
    """Render a frame source at ``times`` and write it as frames, an animated image or a video.

    Parameters
    ----------
    source : frame source
        Picklable object with ``render(t) -> PIL.Image`` (and ``source_hash() -> str`` for
        PNG sequences), e.g. :class:`~animkit.export.FrameJob`.
    out : path-like
        A folder for ``format="png"``, else a file.  Created (with parents) if missing.
    times : sequence of float, shape (n,)
        Frame times in seconds, usually :func:`~animkit.export.frame_times`.
    format : {"png", "gif", "apng", "webp", "mp4"}, optional
        ``None`` infers it from ``out`` (:func:`infer_format`).
    fps : float
        Playback rate: frame durations of animated images and video, recorded in manifests.
    workers : int, optional
        Local render processes; ``None`` is :func:`os.cpu_count`.  The output is byte-identical
        for any count.
    resume : bool
        PNG sequences only: keep the intact frames of an earlier run.  Single files are always
        rendered whole.
    dask : str or distributed.Client, optional
        Render on this Dask cluster instead (``distributed`` extra).
    progress : bool
        A progress bar on a terminal, a line every tenth of the frames otherwise (stderr).

    Returns
    -------
    ExportResult
        ``paths, rendered, skipped, removed_stale``.

    Raises
    ------
    ExportError
        Bad arguments, an unwritable ``out``, a full disk, a missing optional package.  No
        partial file is ever left under a final name.
    """
    fmt = infer_format(out) if format is None else str(format).lower()
    if fmt not in FORMATS:
        raise ExportError(f"format must be one of {FORMATS}, got {format!r}")
    fps = check_fps(fps)
    times = _check_times(times)
    check_workers(workers)
    if fmt == "png":
        return export_sequence(
            source, out, times, fps=fps, workers=workers, resume=resume, dask=dask, progress=progress
        )
    return export_animated(
        source, out, times, format=fmt, fps=fps, workers=workers, dask=dask, progress=progress
    )

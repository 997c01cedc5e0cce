"""Frame times and frame durations of an export.

An export from start ``S`` to end ``E`` at ``fps`` frames per second has
``floor((E - S) * fps) + 1`` frames at ``t_i = S + i / fps``: both ends are included when the
duration is a whole number of frames (2.0 s at 30 fps gives 61 frames, the last one at
exactly 2.0 s).  The product ``(E - S) * fps`` is floored with a tolerance of
:data:`FRAME_TOLERANCE` frames so that float noise (``0.7 * 30 == 20.999999999999996``) does
not drop the last frame.

Each frame is shown for ``1 / fps`` seconds.  Containers store whole ticks (milliseconds for
APNG and WebP, centiseconds for GIF); :func:`frame_durations_ms` rounds the frame *boundaries*
rather than each duration, so the rounding error never accumulates and the total always matches
``n / fps`` to within half a tick.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ExportError, finite_number

__all__ = ["FRAME_TOLERANCE", "MAX_FRAMES", "check_fps", "check_frame_count", "frame_count", "frame_times",
           "frame_durations_ms", "implied_fps"]

#: Tolerance, in frames, when flooring ``duration * fps``.
FRAME_TOLERANCE = 1e-6
#: Most frames one export may have (about 9 hours at 30 fps); checked before anything is allocated.
MAX_FRAMES = 1_000_000
# Relative spread of the steps between frame times still counted as evenly spaced.
_EVEN_SPACING = 1e-6


def check_fps(fps) -> float:
    """Return ``fps`` as a float, or raise ExportError unless it is a positive finite number."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise ExportError(f"fps must be a positive number, got {fps!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ExportError(f"fps must be a positive finite number, got {fps!r}")
    return value


def _check_time(name: str, value) -> float:
    return finite_number(value, name, ExportError, " of seconds")


def frame_count(duration: float, fps: float) -> int:
    """Number of frames of an export lasting ``duration`` seconds: ``floor(duration·fps) + 1``.

    Parameters
    ----------
    duration : float
        ``end - start`` in seconds, >= 0.
    fps : float
        Frames per second, > 0.

    Returns
    -------
    int
        At least 1 (a zero-length export is a single frame).
    """
    duration = _check_time("duration", duration)
    fps = check_fps(fps)
    if duration < 0:
        raise ExportError(f"the end time must not be before the start time (duration {duration} s)")
    frames = math.floor(duration * fps + FRAME_TOLERANCE) + 1
    check_frame_count(frames, f"{duration:g} s at {fps:g} fps")
    return int(frames)


def check_frame_count(n, what: str = "the export") -> None:
    """Raise ExportError when ``n`` frames exceed :data:`MAX_FRAMES` (``what`` names the cause)."""
    if n > MAX_FRAMES:
        raise ExportError(f"{what} is {n:,} frames; an export has at most {MAX_FRAMES:,} "
                          "(lower the fps or shorten the time range)")


def implied_fps(times: np.ndarray) -> float | None:
    """The frame rate of evenly spaced increasing ``times``, or None (one frame, or uneven steps).

    Parameters
    ----------
    times : ndarray, shape (n,)
        Frame times in seconds.

    Returns
    -------
    float or None
        ``(n - 1) / (t[-1] - t[0])`` rounded to 9 significant digits (``frame_times(0, 6, 24)``
        gives exactly 24.0), when every step is within a relative 1e-6 of the mean step.
    """
    if len(times) < 2:
        return None
    steps = np.diff(times)
    mean = (times[-1] - times[0]) / (len(times) - 1)
    if not mean > 0 or np.max(np.abs(steps - mean)) > _EVEN_SPACING * mean:
        return None
    return float(f"{1.0 / mean:.9g}")


def frame_times(start: float, end: float, fps: float) -> np.ndarray:
    """Times of the frames from ``start`` to ``end`` at ``fps``, both ends included.

    Parameters
    ----------
    start, end : float
        Seconds, ``end >= start``.
    fps : float
        Frames per second, > 0.

    Returns
    -------
    ndarray, shape (n,)
        float64 ``start + i / fps`` for ``i < n = frame_count(end - start, fps)``.  When the
        last frame lands on ``end`` within the tolerance it is set to ``end`` exactly.
    """
    start = _check_time("start", start)
    end = _check_time("end", end)
    fps = check_fps(fps)
    n = frame_count(end - start, fps)
    times = start + np.arange(n, dtype=np.float64) / fps
    if abs((end - start) * fps - (n - 1)) <= FRAME_TOLERANCE:
        times[-1] = end
    return times


def frame_durations_ms(n: int, fps: float, *, tick_ms: int = 1) -> np.ndarray:
    """Per-frame display durations in milliseconds, whole ``tick_ms`` ticks, summing right.

    Frame ``i`` lasts ``b[i+1] - b[i]`` where ``b[i] = tick_ms · round(i · 1000 / (fps ·
    tick_ms))`` are the rounded frame boundaries (error diffusion): every duration is within one
    tick of ``1000 / fps`` and the total is within half a tick of ``n · 1000 / fps``.

    Parameters
    ----------
    n : int
        Number of frames.
    fps : float
        Frames per second.
    tick_ms : int
        Resolution of the container: 1 for APNG and WebP, 10 for GIF (centiseconds).

    Returns
    -------
    ndarray, shape (n,)
        int64 milliseconds.

    Raises
    ------
    ExportError
        If a frame would last zero ticks (``fps`` above what the container can express).
    """
    fps = check_fps(fps)
    ticks_per_frame = 1000.0 / (fps * tick_ms)
    boundaries = np.floor(np.arange(n + 1, dtype=np.float64) * ticks_per_frame + 0.5)
    durations = np.diff(boundaries).astype(np.int64) * tick_ms
    if n and durations.min() <= 0:
        raise ExportError(
            f"{fps:g} fps is too fast for a container that counts time in {tick_ms} ms ticks"
        )
    return durations

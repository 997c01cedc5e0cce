"""Export: PNG frame sequences, animated GIF / APNG / WebP, MP4 video; parallel and resumable.

>>> from animkit.export import FrameJob, export, frame_times
>>> job = FrameJob("clips/robot_arm.gltf", size=(320, 180))          # doctest: +SKIP
>>> export(job, "renders/arm", times=frame_times(0.0, 2.0, 30))      # doctest: +SKIP
>>> export(job, "renders/arm.gif", times=frame_times(0.0, 2.0, 30))  # doctest: +SKIP

Any picklable object with ``render(t) -> PIL.Image`` (and ``source_hash() -> str`` for frame
sequences) can stand in for :class:`FrameJob`.
"""

from __future__ import annotations

from .api import FORMATS, export, infer_format
from .job import FrameJob
from .result import ExportInterrupted, ExportResult
from .timeline import frame_count, frame_durations_ms, frame_times

__all__ = [
    "FORMATS",
    "ExportInterrupted",
    "ExportResult",
    "FrameJob",
    "export",
    "frame_count",
    "frame_durations_ms",
    "frame_times",
    "infer_format",
]

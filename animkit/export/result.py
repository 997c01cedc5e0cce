"""What an export did."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["ExportResult"]


@dataclass(frozen=True)
class ExportResult:
    """Outcome of :func:`animkit.export.export`.

    Attributes
    ----------
    paths : tuple of Path
        The files of the export: every frame of a sequence in index order, or the one animated
        image / video file.
    rendered : int
        Frames rendered by this run.
    skipped : int
        Frames kept from an earlier run (``resume=True``) because their bytes were intact.
    removed_stale : tuple of Path
        Frames of an earlier, longer run that were deleted.
    """

    paths: tuple[Path, ...]
    rendered: int
    skipped: int
    removed_stale: tuple[Path, ...]

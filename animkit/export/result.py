"""What an export did."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["ExportResult", "ExportInterrupted"]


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


class ExportInterrupted(KeyboardInterrupt):
    """A KeyboardInterrupt (Ctrl-C, or SIGTERM in the ``animkit`` command) that stopped an export.

    A subclass of KeyboardInterrupt, so code that handles Ctrl-C keeps working; ``str()`` is
    the one line the command prints, saying what was kept.

    Attributes
    ----------
    kept : int
        Finished frames on disk (a PNG sequence), 0 for a single file (written whole at the end).
    total : int
        Frames of the whole export.
    resumable : bool
        Whether ``resume=True`` (``--resume``) continues from the kept frames.
    """

    def __init__(self, kept: int, total: int, resumable: bool):
        self.kept, self.total, self.resumable = int(kept), int(total), bool(resumable)
        if resumable:
            text = f"interrupted: {self.kept} of {self.total} frames kept; run again with --resume"
        else:
            text = "interrupted: nothing written (the file is written whole at the end)"
        super().__init__(text)

"""One export at a time per output folder.

Two exports writing frames into the same folder would interleave their frames and both report
success.  :func:`folder_lock` takes an exclusive, non-blocking ``flock`` on the folder itself
(a descriptor of the directory, so no lock file is left among the frames) for the whole
export; a second export fails at once.  The kernel drops the lock when its process ends,
however it ends (even SIGKILL), so a crashed export never leaves a stale lock.  Where
``fcntl`` is missing (Windows) there is no lock.
"""

from __future__ import annotations

import errno
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..errors import ExportError
from .atomic import export_error

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ["folder_lock"]


@contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold the export lock of ``folder`` (an existing folder) while the block runs.

    Raises
    ------
    ExportError
        Another export holds it, or the folder cannot be opened.
    """
    if fcntl is None:
        yield
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError as err:
        raise export_error(err, folder) from err
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            if err.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise export_error(err, folder) from err
            raise ExportError(f"cannot write {Path(folder)}: another export is writing into it; "
                              "wait for it to finish or choose another folder") from None
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock

"""Atomic file writes: a final name only ever holds a complete file.

Every file animkit exports is written to a temporary name in the same folder, flushed to disk
(``fsync``) and then renamed over the final name with :func:`os.replace`, which is atomic on
POSIX and Windows.  A crash, a full disk or a ``KeyboardInterrupt`` therefore leaves either the
old file or the new one, never a truncated one; the temporary file is removed on any error.

``durable=False`` keeps the temporary name and the rename but skips both fsyncs (the file's
and its folder's), for many small files whose loss in a power cut is detected and repaired
anyway: the frames of a PNG sequence, which a resume verifies by their hashes.  A process that
dies still leaves every renamed file whole (the data is in the OS's cache); only a crash of the
machine itself can lose the last seconds of them.

Targets that exist and are not regular files (``/dev/stdout``, ``/dev/full``, a FIFO) cannot be
replaced — renaming over a device node would destroy it — so bytes are streamed into them
directly.  OS errors become :class:`~animkit.errors.ExportError` with one clear sentence.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..errors import ExportError

__all__ = [
    "atomic_write_bytes",
    "atomic_path",
    "atomic_stream",
    "export_error",
    "is_temp_name",
    "remove_temp_files",
    "ensure_folder",
]

_TEMP_SUFFIX = ".animkit-tmp"
_TEMP_RE = re.compile(r"^\..+\.[0-9a-f]{16}" + re.escape(_TEMP_SUFFIX) + r"(\.\w+)?$")


def export_error(err: OSError, path: os.PathLike | str) -> ExportError:
    """Translate an :class:`OSError` raised while writing ``path`` into an ExportError.

    Parameters
    ----------
    err : OSError
        The error raised by the operating system.
    path : path-like
        The file or folder that was being written.

    Returns
    -------
    ExportError
        With one sentence naming ``path`` and the cause (full disk, permission, not a folder).
    """
    path = Path(path)
    code = err.errno
    if code in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        msg = f"cannot write {path}: no space left on the device (disk full or quota exceeded)"
    elif code == errno.ENOTDIR:
        blocker = _first_non_folder(path)
        where = f"{blocker} is a file, not a folder" if blocker else "a parent is not a folder"
        msg = f"cannot write {path}: {where}"
    elif code in (errno.EACCES, errno.EPERM):
        msg = f"cannot write {path}: permission denied"
    elif code == errno.EROFS:
        msg = f"cannot write {path}: the file system is read-only"
    elif code == errno.EISDIR:
        msg = f"cannot write {path}: it is a folder, not a file"
    else:
        msg = f"cannot write {path}: {err.strerror or err}"
    exc = ExportError(msg)
    exc.__cause__ = err
    return exc


def _first_non_folder(path: Path) -> Path | None:
    for parent in reversed(path.parents):
        if parent.exists() and not parent.is_dir():
            return parent
    return None


def ensure_folder(folder: os.PathLike | str) -> Path:
    """Create ``folder`` (and its parents) if needed and check that it is a writable folder.

    Parameters
    ----------
    folder : path-like

    Returns
    -------
    Path

    Raises
    ------
    ExportError
        If ``folder`` is a regular file, lies under a regular file, or cannot be created or
        written.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ExportError(f"cannot write to {folder}: it is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise export_error(err, folder) from err
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ExportError(f"cannot write to {folder}: permission denied")
    return folder


def _is_special(path: Path) -> bool:
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return False
    except OSError as err:
        raise export_error(err, path) from err
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _temp_name(path: Path, suffix: str = "") -> Path:
    # A leading dot hides it from globbing; the random token keeps concurrent writers apart.
    return path.with_name(f".{path.name}.{secrets.token_hex(8)}{_TEMP_SUFFIX}{suffix}")


def is_temp_name(name: str) -> bool:
    """Whether ``name`` is a temporary file name made by this module (a leftover of a crash)."""
    return bool(_TEMP_RE.match(name))


def remove_temp_files(folder: os.PathLike | str) -> list[Path]:
    """Remove the temporary files a killed export left in ``folder``; return what was removed."""
    removed = []
    for entry in os.scandir(folder):
        if entry.is_file(follow_symlinks=False) and is_temp_name(entry.name):
            try:
                os.unlink(entry.path)
            except FileNotFoundError:  # another process cleaned it first
                continue
            removed.append(Path(entry.path))
    return removed


def _fsync_folder(folder: Path) -> None:
    # Makes the rename itself durable.  Not every platform can open a folder (Windows).
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on folders; the data itself is already synced
    finally:
        os.close(fd)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = os.write(fd, view)
        view = view[written:]


def atomic_write_bytes(path: os.PathLike | str, data: bytes, *, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder, fsync, replace).

    Parameters
    ----------
    path : path-like
        Final file name.  Its folder must exist.  An existing non-regular file (a device such
        as ``/dev/stdout``) is written directly instead, since it cannot be replaced.
    data : bytes
    durable : bool
        False: no fsyncs (still atomic; see the module notes).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ExportError
        On any OS error (full disk, permission, a parent that is a file); no temporary file is
        left behind.
    """
    path = Path(path)
    if path.is_dir():
        raise ExportError(f"cannot write {path}: it is a folder, not a file")
    if _is_special(path):
        try:
            with open(path, "wb", buffering=0) as stream:
                _write_all(stream.fileno(), data)
        except OSError as err:
            raise export_error(err, path) from err
        return path
    with atomic_path(path, durable=durable) as tmp:
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
        except OSError as err:
            raise export_error(err, path) from err
        try:
            _write_all(fd, data)
        except OSError as err:
            raise export_error(err, path) from err
        finally:
            os.close(fd)
    return path


@contextmanager
def atomic_path(path: os.PathLike | str, *, suffix: str = "", durable: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is fsynced and renamed to ``path``.

    For writers that need a file name rather than bytes (an ffmpeg subprocess).  If the block
    raises anything, ``KeyboardInterrupt`` included, the temporary file is removed and the
    exception propagates; ``path`` is left untouched.

    Parameters
    ----------
    path : path-like
        Final file name; must not be an existing device or folder.
    suffix : str
        Appended to the temporary name, for writers that pick a format from the extension.
    durable : bool
        False: renamed without the fsyncs (see the module notes).

    Yields
    ------
    Path
        The temporary path to write.
    """
    path = Path(path)
    if path.is_dir():
        raise ExportError(f"cannot write {path}: it is a folder, not a file")
    if _is_special(path):
        raise ExportError(f"cannot write {path}: it is not a regular file")
    tmp = _temp_name(path, suffix)
    try:
        yield tmp
        try:
            if durable:
                fd = os.open(tmp, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
            os.replace(tmp, path)
        except OSError as err:
            raise export_error(err, path) from err
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass  # never created, or already gone
        raise
    if durable:
        _fsync_folder(path.parent)


@contextmanager
def atomic_stream(path: os.PathLike | str) -> Iterator:
    """Yield a binary file to write ``path`` piece by piece; it appears whole or not at all.

    For writers that stream (an animated PNG written frame by frame).  Like
    :func:`atomic_write_bytes`: a temporary file beside ``path``, fsynced and renamed over it
    when the block ends; an existing device (``/dev/stdout``) is written directly.

    Raises
    ------
    ExportError
        On any OS error while writing (full disk, permission); the temporary file is removed.
    """
    path = Path(path)
    if path.is_dir():
        raise ExportError(f"cannot write {path}: it is a folder, not a file")
    try:
        if _is_special(path):
            with open(path, "wb") as stream:
                yield stream
            return
        with atomic_path(path) as tmp, open(tmp, "xb") as stream:
            yield stream
    except OSError as err:
        raise export_error(err, path) from err

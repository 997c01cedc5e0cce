"""PNG frame sequences with a manifest, resumable after a crash.

Layout of the output folder::

    frame_00000.png ... frame_NNNNN.png
    manifest.json          source sha256, settings, per-frame time and sha256
    manifest.journal       only while a run is in progress: one JSON line per finished frame

Every frame file and ``manifest.json`` are written atomically (see :mod:`.atomic`).  While
frames complete, their hashes are appended to the journal, which costs O(1) per frame instead
of rewriting the whole manifest each time; when the run ends the manifest is rewritten with
every frame and the journal removed.  A run killed with SIGKILL therefore loses at most the
frames that were in flight.  Frames and journal lines are not fsynced one by one (three fsyncs
a frame cost 2-4 ms of a 30-40 ms frame here, more on a slow disk): what a crash of the machine
itself loses of them, a resume finds by the hashes and renders again.  The manifest is fsynced.

``resume=True`` keeps a frame when the manifest (or journal) lists it with the same time and
a file whose sha256 still matches; every other frame is rendered again.  The earlier run must
have had the same source hash, settings and fps: resuming with other settings would silently
throw every frame away, so it is refused with the settings that differ (``resume=False``
starts over).  A damaged journal (a torn last line, bad bytes) loses only its damaged lines:
every kept frame is verified by its hash anyway.  Frame files beyond the new frame count (an
earlier, longer run) are removed and reported, with or without ``resume``.

One export at a time writes into a folder (:mod:`.lock`).  The manifest also records the
warnings of the source (``source.warnings()``, e.g. a missing texture replaced by white).
A KeyboardInterrupt stops the workers and raises
:class:`~animkit.export.result.ExportInterrupted` saying how many frames were kept.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
from contextlib import closing
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import ExportError
from .atomic import atomic_write_bytes, ensure_folder, export_error, remove_temp_files
from .lock import folder_lock
from .parallel import render_frames
from .progress import Progress
from .result import ExportInterrupted, ExportResult

__all__ = ["MANIFEST_NAME", "JOURNAL_NAME", "frame_name", "source_identity", "export_sequence"]

MANIFEST_NAME = "manifest.json"
JOURNAL_NAME = "manifest.journal"
_FORMAT_TAG = "animkit-frame-sequence"
_FORMAT_VERSION = 1
_FRAME_RE = re.compile(r"^frame_(\d{5,})\.png$")


def frame_name(index: int) -> str:
    """File name of frame ``index``: ``frame_00000.png`` (five digits, more past 99999)."""
    return f"frame_{index:05d}.png"


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return repr(value)


def source_identity(source) -> dict:
    """The part of the manifest that says what was rendered.

    Parameters
    ----------
    source : frame source
        ``source_hash()`` (sha256 hex of the input files) is required; ``settings()``, a dict,
        is used when present, else the fields of a dataclass, else nothing.

    Returns
    -------
    dict
        ``{"sha256": str, "settings": dict}``, JSON-serialisable.
    """
    if not callable(getattr(source, "source_hash", None)):
        raise ExportError("a frame source for a PNG sequence needs a source_hash() method")
    if callable(getattr(source, "settings", None)):
        settings = source.settings()
    elif dataclasses.is_dataclass(source):
        settings = {f.name: getattr(source, f.name) for f in dataclasses.fields(source)}
    else:
        settings = {}
    # Round-trip through JSON so that a comparison with a loaded manifest compares like with like.
    return json.loads(json.dumps(_jsonable({"sha256": str(source.source_hash()), "settings": settings})))


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _file_sha256(path: Path) -> str | None:
    try:
        return _sha256(path.read_bytes())
    except OSError:
        return None


def _read_state(folder: Path) -> tuple[dict | None, list[dict]]:
    """The manifest and the frame records of a previous run (manifest plus journal)."""
    try:
        manifest = json.loads((folder / MANIFEST_NAME).read_bytes())
    except (OSError, ValueError):  # missing, or not UTF-8 JSON (UnicodeDecodeError is a ValueError)
        return None, []
    if not isinstance(manifest, dict) or manifest.get("format") != _FORMAT_TAG:
        return None, []
    frames = manifest.get("frames")
    records = [r for r in frames if isinstance(r, dict)] if isinstance(frames, list) else []
    try:
        lines = (folder / JOURNAL_NAME).read_bytes().splitlines()
    except OSError:
        lines = []
    for line in lines:
        try:
            record = json.loads(line)
        except ValueError:
            continue  # the line being written when the process was killed, or damaged bytes
        if isinstance(record, dict):
            records.append(record)
    return manifest, records


def _differences(manifest: dict, identity: dict, fps: float) -> list[str]:
    """What the earlier run did differently, e.g. ``["method 'slerp' -> 'nlerp'"]``."""
    old = manifest.get("source") if isinstance(manifest.get("source"), dict) else {}
    found = []
    if old.get("sha256") != identity["sha256"]:
        found.append("the source file changed")
    before = old.get("settings") if isinstance(old.get("settings"), dict) else {}
    now = identity["settings"]
    for key in sorted(set(before) | set(now), key=lambda k: (k not in now, k)):
        if before.get(key) != now.get(key):
            found.append(f"{key} {before.get(key)!r} -> {now.get(key)!r}")
    if manifest.get("fps") != fps:
        found.append(f"fps {manifest.get('fps')!r} -> {fps!r}")
    return found


def _reusable(folder: Path, records, times) -> dict[int, dict]:
    keep: dict[int, dict] = {}
    for record in records:
        try:
            index = int(record["index"])
            t = float(record["t"])
            digest = str(record["sha256"])
        except (KeyError, TypeError, ValueError):
            continue
        if not 0 <= index < len(times) or t != float(times[index]):
            continue
        if record.get("file") != frame_name(index):
            continue
        if _file_sha256(folder / frame_name(index)) == digest:
            keep[index] = {"index": index, "file": frame_name(index), "t": t, "sha256": digest}
    return keep


def _source_warnings(source) -> list[str]:
    report = getattr(source, "warnings", None)
    return [str(w) for w in report()] if callable(report) else []


def _manifest_bytes(identity, fps, times, frames: dict[int, dict], complete: bool, warned: list) -> bytes:
    doc = {
        "format": _FORMAT_TAG,
        "version": _FORMAT_VERSION,
        "source": identity,
        "fps": fps,
        "frame_count": len(times),
        "complete": complete,
        "warnings": warned,
        "frames": [frames[i] for i in sorted(frames)],
    }
    return (json.dumps(doc, indent=1) + "\n").encode("utf-8")


def _remove_stale(folder: Path, n: int) -> list[Path]:
    removed = []
    for entry in sorted(os.scandir(folder), key=lambda e: e.name):
        match = _FRAME_RE.match(entry.name)
        if match and int(match.group(1)) >= n and entry.is_file(follow_symlinks=False):
            try:
                os.unlink(entry.path)
            except OSError as err:
                raise export_error(err, entry.path) from err
            removed.append(Path(entry.path))
    return removed


class _Journal:
    """Append-only record of finished frames (not fsynced: every kept frame is verified by its hash)."""

    def __init__(self, path: Path):
        self._path = path
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o666)
        except OSError as err:
            raise export_error(err, path) from err

    def append(self, record: dict) -> None:
        line = (json.dumps(record) + "\n").encode("utf-8")
        try:
            os.write(self._fd, line)
        except OSError as err:
            raise export_error(err, self._path) from err

    def close(self) -> None:
        os.close(self._fd)


def export_sequence(
    source,
    out: os.PathLike | str,
    times: Sequence[float],
    *,
    fps: float,
    workers: int | None = None,
    resume: bool = False,
    dask=None,
    progress: bool = True,
) -> ExportResult:
    """Render ``times`` with ``source`` into the folder ``out`` as ``frame_00000.png`` ...

    Parameters
    ----------
    source : frame source
        Picklable; ``render(t) -> PIL.Image`` and ``source_hash() -> str``.
    out : path-like
        Output folder, created if needed.
    times : sequence of float, shape (n,)
        Frame times in seconds (see :func:`~animkit.export.timeline.frame_times`).
    fps : float
        Recorded in the manifest.
    workers, dask
        See :func:`~animkit.export.parallel.render_frames`.
    resume : bool
        Keep intact frames of an earlier run of the same source and settings.
    progress : bool
        Report progress on standard error.

    Returns
    -------
    ExportResult

    Raises
    ------
    ExportError
        ``out`` is a file or under one, cannot be written, or the disk is full.
    """
    folder = ensure_folder(out)
    with folder_lock(folder):
        return _export_locked(source, folder, times, fps, workers, resume, dask, progress)


def _export_locked(source, folder: Path, times, fps, workers, resume, dask, progress) -> ExportResult:
    identity = source_identity(source)
    n = len(times)
    remove_temp_files(folder)
    manifest, records = _read_state(folder) if resume else (None, [])
    if manifest is not None:
        changed = _differences(manifest, identity, fps)
        if changed:
            raise ExportError(f"cannot resume into {folder}: the earlier run there had other settings "
                              f"({'; '.join(changed)}); run without resume (--force) to start over")
    frames = _reusable(folder, records, times)
    warned = _source_warnings(source)
    stale = _remove_stale(folder, n)
    journal_path = folder / JOURNAL_NAME
    # The old journal goes before the new manifest is written, so that a journal never sits
    # beside a manifest it was not written for.
    try:
        journal_path.unlink(missing_ok=True)
    except OSError as err:
        raise export_error(err, journal_path) from err
    atomic_write_bytes(folder / MANIFEST_NAME, _manifest_bytes(identity, fps, times, frames, False, warned))
    todo = [i for i in range(n) if i not in frames]
    skipped = n - len(todo)
    journal = _Journal(journal_path)
    in_flight = None
    try:
        with Progress(n, initial=skipped, enabled=progress) as bar, \
                closing(render_frames(source, times, todo, kind="png", workers=workers, dask=dask)) as rendered:
            for index, png in rendered:
                name = frame_name(index)
                in_flight = {"index": index, "file": name, "t": float(times[index]), "sha256": _sha256(png)}
                atomic_write_bytes(folder / name, png, durable=False)
                journal.append(in_flight)
                frames[index], in_flight = in_flight, None
                bar.update()
    except KeyboardInterrupt:
        # A frame whose file was written when the interrupt came is journaled and counted,
        # so the message says exactly what a resume keeps (a repeated journal line is harmless).
        if in_flight is not None and _file_sha256(folder / in_flight["file"]) == in_flight["sha256"]:
            journal.append(in_flight)
            frames[in_flight["index"]] = in_flight
        raise ExportInterrupted(len(frames), n, resumable=True) from None
    finally:
        journal.close()
    atomic_write_bytes(folder / MANIFEST_NAME, _manifest_bytes(identity, fps, times, frames, True, warned))
    journal_path.unlink(missing_ok=True)
    return ExportResult(
        paths=tuple(folder / frame_name(i) for i in range(n)),
        rendered=len(todo),
        skipped=skipped,
        removed_stale=tuple(stale),
    )

"""FrameJob: a picklable frame source that renders a glTF file with :func:`animkit.render_frame`.

A FrameJob holds only the path and the render settings, so it pickles to a few hundred bytes
and can be sent to pool processes and Dask workers.  Each process loads the asset once: the
loaded asset is cached per process, keyed by the file's absolute path, modification time and
size, so an edited file is reloaded and a long export does not reload it per frame.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, fields
from pathlib import Path
from urllib.parse import unquote

from ..argtypes import AA_SAMPLES, LIGHTING_MODES, MAX_PIXELS
from ..conventions import ROTATION_METHODS
from ..errors import AnimkitError, ExportError

__all__ = ["FrameJob"]

# One asset per process: an export renders one file, and holding more would only cost memory.
_ASSET_CACHE: dict[tuple, object] = {}


def _load_cached(path: str):
    try:
        info = os.stat(path)
    except OSError as err:
        raise ExportError(f"cannot read the glTF file {path}: {err.strerror}") from err
    key = (os.path.abspath(path), info.st_mtime_ns, info.st_size)
    asset = _ASSET_CACHE.get(key)
    if asset is None:
        from .. import load

        asset = load(path)
        _ASSET_CACHE.clear()
        _ASSET_CACHE[key] = asset
    return asset


def _external_uris(path: Path) -> list[str]:
    # Buffers and images outside the file change the frames too, so they are part of the hash.
    if path.suffix.lower() != ".gltf":
        return []
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []  # animkit.load reports a broken file when the frames are rendered
    uris = []
    for key in ("buffers", "images"):
        items = doc.get(key, []) if isinstance(doc, dict) else []
        for item in items if isinstance(items, list) else []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and not uri.startswith("data:"):
                uris.append(unquote(uri))
    return uris


@dataclass(frozen=True)
class FrameJob:
    """Render settings of one glTF file, usable as the frame source of an export.

    Parameters
    ----------
    source : str
        Path of the ``.gltf`` or ``.glb`` file.
    animation : int or str, optional
        Animation index or name, passed to ``render_frame(animation=...)``; ``None`` leaves the
        choice to ``render_frame``.
    size : (int, int)
        Frame ``(width, height)`` in pixels.
    method : str
        Rotation interpolation, one of :data:`animkit.conventions.ROTATION_METHODS`.
    camera : optional
        Passed to ``render_frame(camera=...)`` unchanged (``None``: its default camera).
    background : tuple of float, optional
        RGBA in [0, 1], passed to ``render_frame(background=...)`` when given.
    lighting : str, optional
        ``render_frame(lighting=...)`` (None: the file's lights when it has them, else studio).
    aa : int
        ``render_frame(aa=...)``: samples per pixel, 1, 4 (default) or 16.
    """

    source: str
    animation: int | str | None = None
    size: tuple[int, int] = (320, 180)
    method: str = "slerp"
    camera: object = None
    background: tuple[float, ...] | None = None
    lighting: str | None = None
    aa: int = 4

    def __post_init__(self):
        object.__setattr__(self, "source", os.fspath(self.source))
        size = tuple(self.size) if isinstance(self.size, (tuple, list)) else ()
        if len(size) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size):
            raise ExportError(f"size must be two positive whole numbers (width, height), got {self.size!r}")
        if size[0] * size[1] > MAX_PIXELS:
            raise ExportError(f"size {size[0]}x{size[1]} is {size[0] * size[1]:,} pixels; a frame has at most "
                              f"{MAX_PIXELS:,} (8192x8192)")
        object.__setattr__(self, "size", size)
        if self.method not in ROTATION_METHODS:
            raise ExportError(f"method must be one of {ROTATION_METHODS}, got {self.method!r}")
        if self.background is not None:
            object.__setattr__(self, "background", tuple(float(v) for v in self.background))
        if self.lighting not in (None, *LIGHTING_MODES):
            raise ExportError(f"lighting must be one of {LIGHTING_MODES} or None, got {self.lighting!r}")
        if isinstance(self.aa, bool) or self.aa not in AA_SAMPLES:
            raise ExportError(f"aa must be one of {AA_SAMPLES} samples per pixel, got {self.aa!r}")

    def render(self, t: float):
        """Render the frame at ``t`` seconds; returns a ``PIL.Image`` of ``size``."""
        from .. import render_frame

        options = {"size": self.size, "camera": self.camera, "method": self.method, "lighting": self.lighting,
                   "aa": self.aa}
        if self.animation is not None:
            options["animation"] = self.animation
        if self.background is not None:
            options["background"] = self.background
        return render_frame(_load_cached(self.source), float(t), **options)

    def time_range(self) -> tuple[float, float]:
        """``(start, end)`` seconds of the chosen animation, for :func:`~animkit.export.frame_times`.

        ``animation=None`` means the first animation; a file without animations gives
        ``(0.0, 0.0)``, one frame of the rest pose.
        """
        asset = _load_cached(self.source)
        try:
            clip = asset.clip(self.animation)
        except AnimkitError as err:
            raise ExportError(f"{self.source}: {err}") from None
        if clip is None:
            return 0.0, 0.0
        return float(clip.start), float(clip.end)

    def source_hash(self) -> str:
        """sha256 (hex) of the glTF file and of the external buffers and images it names."""
        path = Path(self.source)
        digest = hashlib.sha256()
        try:
            digest.update(path.read_bytes())
            for uri in _external_uris(path):
                resource = path.parent / uri
                digest.update(uri.encode("utf-8") + b"\0")
                if resource.is_file():
                    digest.update(resource.read_bytes())
        except OSError as err:
            raise ExportError(f"cannot read the glTF file {path}: {err.strerror}") from err
        return digest.hexdigest()

    def warnings(self) -> list[str]:
        """What the loader repaired in the file (``asset.warnings``), recorded in manifests."""
        return list(_load_cached(self.source).warnings)

    def settings(self) -> dict:
        """The render settings, for the manifest (the path itself is not part of them)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "source"}

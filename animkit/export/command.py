"""``animkit render``: export an animation as frames, an animated image or a video.

``-o`` rules: the format follows the extension (``.png`` one PNG frame or an animated PNG,
``.apng``, ``.gif``, ``.webp``, ``.mp4``; no extension: a folder of PNG frames).  An unknown
extension, or one that contradicts ``--format``, is an error naming the choices, and
``--format gif -o out`` writes ``out.gif``.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from .. import argtypes
from ..bundled import resolve
from ..conventions import ROTATION_METHODS
from ..errors import ExportError
from .api import FORMATS, export, infer_format, output_format
from .job import FrameJob
from .timeline import frame_times

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``animkit render``."""
    parser.add_argument("file", help=".gltf/.glb file, or the name of a bundled clip")
    parser.add_argument("-o", "--output",
                        help="output file (.png .apng .gif .webp .mp4) or, without extension, a folder of PNG "
                             "frames; default renders/NAME[.FORMAT]")
    parser.add_argument("--animation", default=None,
                        help="animation name or index, or 'all' (default: the first)")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    parser.add_argument("--size", type=argtypes.size, default=(640, 360), help="WIDTHxHEIGHT (default 640x360)")
    parser.add_argument("--start", type=float, default=None, help="first frame time in seconds (default: clip start)")
    parser.add_argument("--end", type=float, default=None, help="last frame time in seconds (default: clip end)")
    parser.add_argument("--method", choices=ROTATION_METHODS, default="slerp",
                        help="rotation interpolation of LINEAR rotation channels")
    parser.add_argument("--camera", type=argtypes.camera, default=None,
                        help="glTF camera index or 'auto' (default: the file's camera, else auto)")
    parser.add_argument("--background", type=argtypes.color, default=None, help="background colour")
    argtypes.add_look_arguments(parser)
    parser.add_argument("--format", choices=FORMATS, default=None,
                        help="png (a folder of frames), gif, apng, webp or mp4 (default: from -o, else png)")
    parser.add_argument("--workers", type=int, default=None, help="render processes (default: all cores)")
    parser.add_argument("--resume", action="store_true",
                        help="keep intact frames of an earlier run with the same settings (png)")
    parser.add_argument("--force", action="store_true",
                        help="start over, whatever an earlier run into the folder left there")
    parser.add_argument("--dask", metavar="ADDRESS", default=None,
                        help="render on a Dask cluster, e.g. tcp://host:8786 (extra 'distributed')")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def _output_for(args, stem: str) -> tuple[Path, str]:
    """The output path and format of ``-o``/``--format`` (see the module docstring)."""
    if args.output is None:
        fmt = args.format or "png"
        return Path("renders") / (stem if fmt == "png" else f"{stem}.{fmt}"), fmt
    out = Path(args.output)
    # An existing file without extension (a device such as /dev/stdout) is written as named.
    if args.format not in (None, "png") and infer_format(out) == "png" and (out.is_dir() or not out.exists()):
        out = out.with_name(f"{out.name}.{args.format}")
    return out, output_format(out, args.format)


def _suffixed(path: Path, fmt: str, label: str) -> Path:
    """``out`` for one of several animations: ``out/label`` (folders) or ``out_label.ext``."""
    if fmt == "png":
        return path / label
    return path.with_name(f"{path.stem}_{label}{path.suffix}")


def run(args) -> int:
    """Execute ``animkit render``; returns the exit status."""
    source = str(resolve(args.file))
    stem = Path(source).stem
    out, fmt = _output_for(args, stem)

    def job(animation):
        return FrameJob(source, animation=animation, size=args.size, method=args.method,
                        camera=args.camera, background=args.background, lighting=args.lighting, aa=args.aa)

    if args.animation == "all":
        from ..asset import load

        names = [clip.name for clip in load(source).clips] or [None]
        jobs = []
        for i, name in enumerate(names):
            label = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{i:02d}_{name}" if name else f"{i:02d}")
            jobs.append((job(i), _suffixed(out, fmt, label)))
    else:
        jobs = [(job(args.animation), out)]
    for frame_job, target in jobs:
        clip_start, clip_end = frame_job.time_range()
        start = clip_start if args.start is None else args.start
        end = clip_end if args.end is None else args.end
        if math.isfinite(start) and math.isfinite(end) and end < start:  # frame_times rejects the others
            raise ExportError(f"--end {end} is before --start {start}")
        times = frame_times(start, end, args.fps)  # checks the frame count before allocating
        warning = argtypes.outside_clip(start, end, clip_start, clip_end)
        if warning:
            print(f"animkit render: warning: {target}: {warning}", file=sys.stderr)
        result = export(frame_job, target, times=times, format=fmt, fps=args.fps, workers=args.workers,
                        resume=args.resume and not args.force, dask=args.dask, progress=not args.quiet)
        if not args.quiet:
            print(f"{target}: {result.rendered} frame(s) rendered, {result.skipped} kept"
                  + (f", {len(result.removed_stale)} stale removed" if result.removed_stale else ""))
    return 0

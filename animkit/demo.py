"""``animkit demo``: every bundled clip rendered to an animated image, plus a contact sheet.

This is the README's main job: it shows in one command what animkit does (hierarchies,
rotation interpolation, texturing, skinning) with nothing downloaded.
"""

from __future__ import annotations

import argparse
import io
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from . import argtypes
from .bundled import list_clips
from .export import FrameJob, export, frame_times
from .export.atomic import atomic_write_bytes

__all__ = ["add_arguments", "run", "contact_sheet"]

#: Columns of the contact sheet: frames per clip, evenly spaced over the clip.
SHEET_COLUMNS = 6
_LABEL_H = 18


def contact_sheet(rows, size):
    """A grid image: one row per clip, its name above evenly spaced frames.

    Parameters
    ----------
    rows : list of (str, list of PIL.Image.Image)
        Label and frames of each row (each frame ``size``).
    size : (int, int)
        Frame (width, height).

    Returns
    -------
    PIL.Image.Image
        RGB.
    """
    w, h = size
    cols = max(len(frames) for _, frames in rows)
    sheet = Image.new("RGB", (cols * w, len(rows) * (h + _LABEL_H)), (24, 25, 30))
    draw = ImageDraw.Draw(sheet)
    for r, (label, frames) in enumerate(rows):
        y = r * (h + _LABEL_H)
        draw.text((4, y + 3), label, fill=(230, 230, 235))
        for c, frame in enumerate(frames):
            sheet.paste(frame.convert("RGB"), (c * w, y + _LABEL_H))
    return sheet


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``animkit demo``."""
    parser.add_argument("-o", "--output", default="renders", help="output folder (default renders/)")
    parser.add_argument("--size", type=argtypes.size, default=(320, 180), help="frame size WIDTHxHEIGHT (default 320x180)")
    parser.add_argument("--fps", type=float, default=15.0, help="frames per second (default 15)")
    parser.add_argument("--format", choices=("gif", "apng", "webp"), default="gif",
                        help="animated image format (default gif)")
    argtypes.add_look_arguments(parser)
    parser.add_argument("--workers", type=int, default=None, help="render processes (default: all cores)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args) -> int:
    """Execute ``animkit demo``; returns the exit status."""
    size = args.size
    out = Path(args.output)
    rows = []
    started = time.perf_counter()
    for info in list_clips():
        job = FrameJob(str(info.path), size=size, lighting=args.lighting, aa=args.aa)
        start, end = job.time_range()
        target = out / f"{info.name}.{args.format}"
        result = export(job, target, times=frame_times(start, end, args.fps), format=args.format,
                        fps=args.fps, workers=args.workers, progress=not args.quiet)
        rows.append((f"{info.name}: {info.idea}",
                     [job.render(t) for t in np.linspace(start, end, SHEET_COLUMNS)]))
        if not args.quiet:
            print(f"{target}: {result.rendered} frames")
    buf = io.BytesIO()
    contact_sheet(rows, size).save(buf, format="PNG", optimize=True)
    sheet_path = out / "contact_sheet.png"
    atomic_write_bytes(sheet_path, buf.getvalue())
    if not args.quiet:
        print(f"{sheet_path}: {len(rows)} clips in {time.perf_counter() - started:.1f} s")
    return 0

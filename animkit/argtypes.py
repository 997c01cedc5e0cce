"""Argument types shared by the ``animkit`` subcommands (argparse ``type=`` callables).

A bad value raises ``argparse.ArgumentTypeError``, which argparse reports as a usage error
(exit status 2) naming the option.  :func:`outside_clip` words the warning for times that a
command was given outside the clip's range.
"""

from __future__ import annotations

import argparse
import re

from PIL import ImageColor

__all__ = ["MAX_PIXELS", "LIGHTING_MODES", "AA_SAMPLES", "size", "color", "camera", "outside_clip", "add_look_arguments"]

#: Most pixels of one frame (8192x8192).
MAX_PIXELS = 1 << 26
#: ``--lighting`` and ``--aa`` choices (render_frame's; spelled out here so that building the
#: parser does not import the renderer; tests/render/test_frame.py checks they agree).
LIGHTING_MODES = ("studio", "key", "file", "unlit")
AA_SAMPLES = (1, 4, 16)


def add_look_arguments(parser: argparse.ArgumentParser) -> None:
    """``--lighting`` and ``--aa`` of ``render``, ``play`` and ``demo``."""
    parser.add_argument("--lighting", choices=LIGHTING_MODES, default=None,
                        help="studio (image-based, tone mapped), key (three.js-comparable key light), file "
                             "(the file's KHR_lights_punctual lights) or unlit (default: file when the "
                             "scene has lights, else studio)")
    parser.add_argument("--aa", type=int, choices=AA_SAMPLES, default=4,
                        help="anti-aliasing samples per pixel (default 4; 1 = exact OpenGL pixel centres)")


def size(text: str) -> tuple[int, int]:
    """``"640x360"`` -> ``(640, 360)``: positive, at most :data:`MAX_PIXELS` pixels."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not m or int(m[1]) <= 0 or int(m[2]) <= 0:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 640x360, got {text!r}")
    width, height = int(m[1]), int(m[2])
    if width * height > MAX_PIXELS:
        raise argparse.ArgumentTypeError(f"{width}x{height} is {width * height:,} pixels; a frame has at most "
                                         f"{MAX_PIXELS:,} (8192x8192)")
    return width, height


def color(text: str) -> tuple[float, float, float, float]:
    """A colour name, ``#rrggbb[aa]`` or ``r,g,b[,a]`` floats in [0, 1] -> sRGB RGBA floats."""
    parts = text.split(",")
    try:
        if len(parts) in (3, 4):
            values = [float(p) for p in parts] + [1.0] * (4 - len(parts))
            if all(0.0 <= v <= 1.0 for v in values):
                return tuple(values)
            raise ValueError
        return tuple(c / 255.0 for c in ImageColor.getcolor(text, "RGBA"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a colour name, #rrggbb or r,g,b[,a] in [0, 1], got {text!r}") from None


def camera(text: str):
    """``"auto"`` or a glTF camera index."""
    if text == "auto":
        return "auto"
    if text.isdigit():
        return int(text)
    raise argparse.ArgumentTypeError(f"expected a camera index or 'auto', got {text!r}")


def outside_clip(start: float, end: float, clip_start: float, clip_end: float) -> str | None:
    """A warning when ``[start, end]`` reaches outside the clip's range, else None."""
    if start >= clip_start - 1e-9 and end <= clip_end + 1e-9:
        return None
    span = f"t = {start:g} s" if start == end else f"{start:g}-{end:g} s"
    return (f"{span} is outside the clip's range {clip_start:g}-{clip_end:g} s; frames there hold "
            "its first or last pose")

"""Argument types shared by the ``animkit`` subcommands (argparse ``type=`` callables).

A bad value raises ``argparse.ArgumentTypeError``, which argparse reports as a usage error
(exit status 2) naming the option.
"""

from __future__ import annotations

import argparse
import re

from PIL import ImageColor

__all__ = ["size", "color", "camera"]


def size(text: str) -> tuple[int, int]:
    """``"640x360"`` -> ``(640, 360)``: positive, at most 2**26 pixels."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not m or int(m[1]) <= 0 or int(m[2]) <= 0 or int(m[1]) * int(m[2]) > 1 << 26:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 640x360, got {text!r}")
    return int(m[1]), int(m[2])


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

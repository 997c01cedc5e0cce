"""Deterministic frame sources for the export tests (importable by worker processes).

The frames are drawn with numpy, independently of animkit's renderer: a rectangle that moves
one pixel per 1/30 s over a background that is half transparent, so every frame differs and
GIF transparency is exercised.
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass

import numpy as np
from PIL import Image


@dataclass(frozen=True)
class MovingRect:
    size: tuple = (32, 24)
    delay: float = 0.0  # seconds of sleep per frame, to be killed mid-way
    log_dir: str | None = None  # one file per rendered frame, countable across processes
    interrupt_at: float | None = None  # raise KeyboardInterrupt when asked for this time

    def render(self, t):
        if self.interrupt_at is not None and t == self.interrupt_at:
            raise KeyboardInterrupt
        if self.delay:
            time.sleep(self.delay)
        if self.log_dir is not None:
            with open(os.path.join(self.log_dir, f"{t!r}-{os.getpid()}-{time.monotonic_ns()}"), "w"):
                pass
        w, h = self.size
        img = np.zeros((h, w, 4), np.uint8)
        img[:, : w // 2] = (20, 40, 200, 255)  # opaque left half, transparent right half
        step = int(round(t * 30))
        x = step % (w - 6)
        y = (step // 3) % (h - 5)
        img[y : y + 5, x : x + 6] = (255, (step * 37) % 256, 0, 255)
        return Image.fromarray(img, "RGBA")

    def source_hash(self):
        return hashlib.sha256(repr(("MovingRect", tuple(self.size))).encode()).hexdigest()

    def settings(self):
        return {"size": list(self.size)}


def rendered_times(log_dir):
    """Times rendered so far, one entry per render call."""
    return sorted(float(name.split("-")[0]) for name in os.listdir(log_dir))

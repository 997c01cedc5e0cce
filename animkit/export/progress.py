"""Progress reporting of an export.

On a terminal: a tqdm bar with frames done, frames per second and the ETA.  Elsewhere (a log
file, CI): one quiet line every ``every`` frames, ``frames 30/61 (12.5 frames/s, ETA 2.5 s)``,
so logs stay short and readable.

The rate and the ETA are measured from the moment the first frame of the run finished: the
wait for the first one (worker start-up, numba compiling the rasterizer on a first run) says
nothing about the frames after it and made a 22 s job announce an ETA of 166 s.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

__all__ = ["Progress"]

#: Shortest time (s) a rate is measured over.  Workers hand back frames in chunks, so frames
#: that finish microseconds apart would otherwise announce tens of thousands of frames/s.
_MIN_WINDOW = 0.2


class Progress:
    """Counts finished frames and reports them.

    Parameters
    ----------
    total : int
        Number of frames of the whole export.
    initial : int
        Frames already done before this run (kept by ``resume``); they count towards the total
        but not towards the rate.
    enabled : bool
        ``False`` reports nothing.
    stream : text stream, optional
        Where to write; standard error by default.  A bar is drawn only if ``stream.isatty()``.
    every : int, optional
        Line interval of the quiet mode; about a tenth of the frames by default.
    desc : str
        Label of the bar and the lines.
    """

    def __init__(
        self,
        total: int,
        *,
        initial: int = 0,
        enabled: bool = True,
        stream: TextIO | None = None,
        every: int | None = None,
        desc: str = "frames",
    ):
        self.total = int(total)
        self.done = int(initial)
        self._initial = int(initial)
        self._stream = sys.stderr if stream is None else stream
        self._desc = desc
        self._every = max(1, math.ceil(self.total / 10)) if every is None else max(1, int(every))
        self._start = None  # when the first frame of this run finished; the rate counts from there
        self._counted = self.done
        self._bar = None
        self._enabled = bool(enabled)
        if self._enabled and _isatty(self._stream):
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                initial=self._initial,
                unit=" frames",
                desc=desc,
                file=self._stream,
                dynamic_ncols=True,
            )

    def update(self, n: int = 1) -> None:
        """Record ``n`` more finished frames."""
        before = self.done
        self.done += n
        first = self._start is None
        if first:
            self._start = time.monotonic()
            self._counted = self.done
        if not self._enabled:
            return
        if self._bar is not None:
            if first:
                # Restart tqdm's clock and rate estimate, then show the frames that are done.
                self._bar.reset()
                self._bar.initial = self._bar.n = self._bar.last_print_n = self.done
                self._bar.refresh()
            else:
                self._bar.update(n)
        elif self.done // self._every > before // self._every or self.done == self.total:
            self._line()

    def _line(self) -> None:
        elapsed = time.monotonic() - self._start
        fresh = self.done - self._counted
        left = self.total - self.done
        if fresh > 0 and elapsed >= _MIN_WINDOW:
            rate = fresh / elapsed
            eta = f", ETA {left / rate:.1f} s" if left > 0 else ""
            speed = f" ({rate:.1f} frames/s{eta})"
        else:
            speed = " (first frames done; measuring the rate)" if left > 0 else ""
        self._stream.write(f"{self._desc} {self.done}/{self.total}{speed}\n")
        self._stream.flush()

    def close(self) -> None:
        """Finish the bar (the quiet mode has already written its last line)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False

"""Playback clock, key state machine and frame pacing: pure, no terminal and no window.

:class:`PlaybackState` maps key presses and elapsed wall time to a clip time, a rotation method
and a loop mode; :class:`FramePacer` puts frames on a ``1 / fps`` grid and measures the rate
achieved; :func:`play_loop` drives both with injected ``show``, ``wait`` and ``clock``.
"""

from __future__ import annotations

import math
import time
from collections import deque

from ..anim.player import LOOP_MODES, wrap_time
from ..conventions import ROTATION_METHODS

__all__ = ["PlaybackState", "FramePacer", "play_loop", "status_line"]


class PlaybackState:
    """Playback clock and key state machine, independent of any display.

    The state keeps ``local``, the playback position in seconds since the clip's start, reduced
    to one period of the loop mode (``[0, d]`` for "once", ``[0, d)`` for "repeat", ``[0, 2d)``
    for "pingpong"), so stepping always moves the picture however long the clip has played.

    Parameters
    ----------
    duration : float
        Clip duration ``d`` in seconds (0 for an asset without animations).
    start : float
        The clip's first key time; :attr:`clip_time` is ``start + wrap_time(local, d, loop)``.
    fps : float
        Frames per second; a step is ``1 / fps`` seconds of playback.
    method : str
        One of :data:`animkit.conventions.ROTATION_METHODS`.
    loop : str
        One of ``"once"``, ``"repeat"``, ``"pingpong"`` (see :func:`animkit.anim.player.wrap_time`).

    Attributes
    ----------
    local : float
        Seconds of playback since the clip's start, within one loop period.
    paused, quit : bool
    """

    def __init__(self, duration: float, *, start: float = 0.0, fps: float = 30.0,
                 method: str = "slerp", loop: str = "repeat"):
        if method not in ROTATION_METHODS:
            raise ValueError(f"method must be one of {ROTATION_METHODS}, got {method!r}")
        if loop not in LOOP_MODES:
            raise ValueError(f"loop must be one of {LOOP_MODES}, got {loop!r}")
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps!r}")
        self.duration = max(float(duration), 0.0)
        self.start = float(start)
        self.fps = float(fps)
        self.method = method
        self.loop = loop
        self.local = 0.0
        self.paused = False
        self.quit = False

    @property
    def clip_time(self) -> float:
        """Clip time in seconds, in ``[start, start + duration]``."""
        return self.start + float(wrap_time(self.local, self.duration, self.loop))

    @property
    def at_end(self) -> bool:
        """True when a "once" playback has reached the clip's end (it holds the last frame)."""
        return self.loop == "once" and self.local >= self.duration

    def _reduce(self, local: float) -> float:
        d = self.duration
        if d <= 0.0:
            return 0.0
        if self.loop == "once":
            return min(max(local, 0.0), d)
        return local % (d if self.loop == "repeat" else 2.0 * d)

    def advance(self, dt: float) -> None:
        """Let ``dt`` wall seconds pass: playback moves by ``dt`` unless paused."""
        if not self.paused:
            self.local = self._reduce(self.local + float(dt))

    def step(self, frames: int) -> None:
        """Move playback by ``frames / fps`` seconds (negative: backwards), paused or not."""
        self.local = self._reduce(self.local + frames / self.fps)

    def key(self, name: str) -> bool:
        """Apply one key press.

        Parameters
        ----------
        name : str
            ``"space"`` (pause/resume), ``"left"`` / ``"right"`` (step one frame, only while
            paused), ``"m"`` (next rotation method), ``"l"`` (next loop mode), ``"q"`` or
            ``"escape"`` (quit); letters in either case (Tk keysyms lower-cased fit).

        Returns
        -------
        bool
            Whether the key means anything.
        """
        name = name.lower()
        if name == "space":
            self.paused = not self.paused
        elif name in ("left", "right"):
            if self.paused:
                self.step(1 if name == "right" else -1)
        elif name == "m":
            self.method = ROTATION_METHODS[(ROTATION_METHODS.index(self.method) + 1) % len(ROTATION_METHODS)]
        elif name == "l":
            # Re-base on the current position so the picture does not jump when the mode changes.
            position = float(wrap_time(self.local, self.duration, self.loop))
            self.loop = LOOP_MODES[(LOOP_MODES.index(self.loop) + 1) % len(LOOP_MODES)]
            self.local = self._reduce(position)
        elif name in ("q", "escape"):
            self.quit = True
        else:
            return False
        return True


class FramePacer:
    """Frame deadlines on a fixed grid of ``1 / fps`` and the achieved frame rate.

    Parameters
    ----------
    fps : float
        Target frames per second.
    now : float
        Clock reading (seconds) of the first frame's deadline.

    Attributes
    ----------
    deadline : float
        When the next frame is due.
    skipped : int
        Frame slots dropped because rendering ran past them.
    """

    def __init__(self, fps: float, now: float):
        self.period = 1.0 / float(fps)
        self.deadline = float(now)
        self.skipped = 0
        self._shown: deque = deque(maxlen=max(2, int(math.ceil(fps)) + 1))

    def frame_done(self, now: float) -> float:
        """Record a frame shown at ``now``; returns the seconds to wait before the next one.

        The next deadline is one period after the last; when ``now`` is already past it, the
        missed slots are skipped (clip time follows the wall clock, so nothing is lost but
        frames) and the next deadline is the first grid point after ``now``.
        """
        self._shown.append(float(now))
        self.deadline += self.period
        if self.deadline <= now:
            missed = int((now - self.deadline) // self.period) + 1
            self.skipped += missed
            self.deadline += missed * self.period
        return self.deadline - now

    @property
    def fps(self) -> float:
        """Frames per second over the last second or so of shown frames (0 before two frames)."""
        if len(self._shown) < 2 or self._shown[-1] <= self._shown[0]:
            return 0.0
        return (len(self._shown) - 1) / (self._shown[-1] - self._shown[0])


def play_loop(state: PlaybackState, show, wait, clock=time.monotonic, frames=None,
              stop_at_end=False) -> int:
    """Run playback: show a frame, wait for the next deadline, advance by wall time, repeat.

    The first frame shows ``state`` as given; playback time starts when it is up, and each
    later frame is advanced by the wall time since the previous one (rendering included), so a
    slow renderer skips frames rather than slowing the clip.

    Parameters
    ----------
    state : PlaybackState
    show : callable(state, fps) -> None
        Renders and displays the frame at ``state.clip_time``; ``fps`` is the achieved rate.
    wait : callable(seconds) -> None
        Waits up to ``seconds`` (<= 0: just poll), feeding key presses to ``state``; it may
        return early after a key so the next frame reacts at once.
    clock : callable() -> float
        Monotonic seconds.
    frames : int, optional
        Show exactly this many frames, then stop (unless quit first).
    stop_at_end : bool
        Stop after showing the last frame of a "once" playback (used where no key can quit).

    Returns
    -------
    int
        Frames shown.
    """
    shown, pacer, last = 0, None, 0.0
    while not state.quit and (frames is None or shown < frames):
        show(state, 0.0 if pacer is None else pacer.fps)
        shown += 1
        if (stop_at_end and state.at_end) or (frames is not None and shown >= frames):
            break
        if pacer is None:
            # Playback time starts once the first frame is up: loading and the renderer's
            # first-call compilation are not allowed to eat the start of the clip.
            last = clock()
            pacer = FramePacer(state.fps, last)
        wait(pacer.frame_done(clock()))
        now = clock()
        state.advance(now - last)
        last = now
    return shown


def status_line(state: PlaybackState, fps: float) -> str:
    """One line: clip time, rotation method, loop mode, achieved fps and whether paused."""
    text = (f"t {state.clip_time:6.2f}/{state.start + state.duration:.2f} s  {state.method:<12} "
            f"{state.loop:<8} {fps:5.1f} fps")
    return text + ("  paused" if state.paused else "")

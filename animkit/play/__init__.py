"""``animkit play``: real-time playback in a Tk window or in the terminal.

    animkit play FILE [--animation NAME|INDEX] [--method slerp|nlerp|matrix-slerp|euler|squad]
                      [--fps 30] [--size WxH] [--loop once|repeat|pingpong]
                      [--mode auto|tk|terminal] [--frames N]

FILE is a glTF file or, when no such path exists, a bundled clip name (``robot_arm``).
``--mode auto`` opens a Tk window when a display is available (``DISPLAY`` set, tkinter
importable and a Tk root can be created) and falls back to the terminal otherwise.  The terminal
draws two pixels per character cell with the upper half block ``▀`` (foreground = upper pixel,
background = lower pixel) in ANSI 24-bit colour.

Keys, in both modes: Space pause/resume, ←/→ step one frame (1/fps) while paused, M cycle the
rotation method, L cycle the loop mode, Q or Escape quit.  Clip time follows wall-clock time
(1 clip second per wall second, through the loop mode); frames are skipped when rendering is
slower than ``--fps`` and the loop sleeps when it is faster.

Modules: :mod:`.state` (clock, keys and pacing, pure), :mod:`.terminal` (half-block frames,
cbreak keys), :mod:`.window` (Tk) and :mod:`.command` (arguments and :func:`run`).  The
``animkit`` command wires it with ``add_arguments(subparser)`` and ``run(args)``;
``python -m animkit.play`` runs :func:`main`.
"""

from __future__ import annotations

from .command import MODES, add_arguments, main, run
from .state import FramePacer, PlaybackState, play_loop, status_line
from .terminal import encode_halfblocks, parse_keys, play_terminal, terminal_frame_size
from .window import DEFAULT_SIZE, open_tk, play_tk

__all__ = [
    "PlaybackState",
    "FramePacer",
    "play_loop",
    "status_line",
    "encode_halfblocks",
    "parse_keys",
    "terminal_frame_size",
    "play_terminal",
    "open_tk",
    "play_tk",
    "DEFAULT_SIZE",
    "MODES",
    "add_arguments",
    "run",
    "main",
]

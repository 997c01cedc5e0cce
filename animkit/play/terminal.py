"""Terminal playback: truecolor half-block frames on stdout, keys from stdin in cbreak mode.

Each character cell is the upper half block ``▀``: its foreground colour is the upper pixel,
its background colour the lower one, so a ``W x H`` image takes ``W`` columns and ``H / 2``
rows.  Every frame starts with cursor home (``\\x1b[H``); the cursor is hidden while playing.
When stdin is a TTY it is put in cbreak mode and read without blocking (``select``); its
settings are restored on the way out, whatever happens.  Without a TTY no keys are read.
"""

from __future__ import annotations

import os
import select
import shutil
import sys
import time

import numpy as np

from .state import PlaybackState, play_loop, status_line

__all__ = ["encode_halfblocks", "parse_keys", "TerminalSession", "terminal_frame_size", "play_terminal"]

_HOME, _CLEAR = "\x1b[H", "\x1b[2J"
_HIDE_CURSOR, _SHOW_CURSOR, _RESET = "\x1b[?25l", "\x1b[?25h", "\x1b[0m"
_UPPER_HALF = "\u2580"
_DECIMAL = np.array([str(i) for i in range(256)])
# Arrow keys arrive as CSI (ESC [) or, in application cursor mode, SS3 (ESC O) sequences.
_SEQUENCES = {b"\x1b[C": "right", b"\x1b[D": "left", b"\x1bOC": "right", b"\x1bOD": "left"}


def encode_halfblocks(image) -> str:
    """Encode an image as rows of truecolor upper-half-block characters.

    Each character cell ``▀`` shows two pixels: foreground ``\\x1b[38;2;r;g;bm`` is the upper
    pixel, background ``\\x1b[48;2;r;g;bm`` the lower one.  Every row ends with ``\\x1b[0m``
    and a newline.  An odd last pixel row gets the terminal's default background
    (``\\x1b[49m``) below it.

    Parameters
    ----------
    image : PIL.Image.Image or array_like, shape (H, W, 3|4), uint8
        sRGB pixels, top row first; alpha is ignored.

    Returns
    -------
    str
        ``ceil(H / 2)`` lines.
    """
    if hasattr(image, "convert"):
        image = image.convert("RGB")
    rgb = np.asarray(image, dtype=np.uint8)[..., :3]
    upper, lower = rgb[0::2], rgb[1::2]

    def sgr(prefix, pixels):
        d = _DECIMAL[pixels]
        out = np.char.add(prefix, d[..., 0])
        for channel in (1, 2):
            out = np.char.add(np.char.add(out, ";"), d[..., channel])
        return np.char.add(out, "m")

    fg = sgr("\x1b[38;2;", upper)
    bg = sgr("\x1b[48;2;", lower)
    if len(lower) < len(upper):
        bg = np.concatenate([bg, np.full((1, rgb.shape[1]), "\x1b[49m", dtype=bg.dtype)])
    cells = np.char.add(np.char.add(fg, bg), _UPPER_HALF)
    ends = np.full((cells.shape[0], 1), _RESET + "\n")
    return "".join(np.concatenate([cells, ends], axis=1).ravel().tolist())


def parse_keys(data: bytes) -> list:
    """Key names (for :meth:`PlaybackState.key`) from bytes read off a terminal in cbreak mode.

    Parameters
    ----------
    data : bytes
        ``b" "`` -> ``"space"``, ``ESC [ C`` / ``ESC [ D`` (or ``ESC O C/D``) -> ``"right"`` /
        ``"left"``, a lone ``ESC`` -> ``"escape"``, other escape sequences are dropped, any other
        byte -> its character in lower case.

    Returns
    -------
    list of str
    """
    keys, i = [], 0
    while i < len(data):
        if data[i] == 0x1B:
            if data[i:i + 3] in _SEQUENCES:
                keys.append(_SEQUENCES[data[i:i + 3]])
                i += 3
                continue
            if data[i + 1:i + 2] in (b"[", b"O"):
                # Some other control sequence (F-keys, Home ...): skip to its final byte.
                j = i + 2
                while j < len(data) and not 0x40 <= data[j] <= 0x7E:
                    j += 1
                i = j + 1
                continue
            keys.append("escape")
            i += 1
            continue
        char = chr(data[i])
        keys.append("space" if char == " " else char.lower())
        i += 1
    return keys


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class TerminalSession:
    """Hidden cursor and cbreak key input for the span of a ``with`` block, restored on exit.

    Parameters
    ----------
    stdin, stdout : file objects
        Keys are read from ``stdin`` only when it is a TTY and termios exists.
    clear : bool
        Clear the screen on entry (only for interactive playback on a TTY: a pipe gets plain
        frames one after another).
    """

    def __init__(self, stdin, stdout, clear: bool = False):
        self.stdin, self.stdout, self.clear = stdin, stdout, clear
        self.fd, self.saved = None, None

    def __enter__(self):
        if _isatty(self.stdin):
            try:
                import termios
                import tty
            except ImportError:  # no termios (Windows): play without keys
                termios = None
            if termios is not None:
                self.fd = self.stdin.fileno()
                self.saved = termios.tcgetattr(self.fd)
                tty.setcbreak(self.fd)
        self.stdout.write(_HIDE_CURSOR + (_CLEAR if self.clear else ""))
        return self

    @property
    def reads_keys(self) -> bool:
        """Whether key presses reach the player (stdin is a TTY in cbreak mode)."""
        return self.fd is not None

    def wait(self, state: PlaybackState, seconds: float) -> None:
        """Wait up to ``seconds`` for keys and apply them to ``state``; return on the first batch."""
        if self.fd is None:
            time.sleep(max(seconds, 0.0))
            return
        ready, _, _ = select.select([self.fd], [], [], max(seconds, 0.0))
        if ready:
            for name in parse_keys(os.read(self.fd, 1024)):
                state.key(name)

    def __exit__(self, *exc):
        try:
            self.stdout.write(_RESET + _SHOW_CURSOR)
            self.stdout.flush()
        finally:
            if self.saved is not None:
                import termios

                termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)
        return False


def terminal_frame_size(columns: int, lines: int) -> tuple:
    """Image size ``(width, height)`` in pixels that fills a terminal of ``columns x lines``.

    One line is kept for the status line; each other line holds two pixel rows.
    """
    return max(int(columns), 1), max(2 * (int(lines) - 1), 2)


def play_terminal(render, state: PlaybackState, size=None, frames=None) -> int:
    """Play in the terminal until quit (or ``frames`` frames); returns the frames shown.

    Parameters
    ----------
    render : callable(state, (width, height)) -> PIL.Image.Image
        The frame at ``state.clip_time`` with ``state.method``.
    state : PlaybackState
    size : (int, int), optional
        Pixels; default :func:`terminal_frame_size` of ``shutil.get_terminal_size()``, read
        every frame so the picture follows a resized terminal.
    frames : int, optional
        Stop after this many frames.  Without it and without keys (stdin not a TTY), a "once"
        playback stops after its last frame.
    """
    stdout = sys.stdout
    clear = _isatty(stdout) and frames is None
    shown_size = [size or terminal_frame_size(*shutil.get_terminal_size())]
    with TerminalSession(sys.stdin, stdout, clear=clear) as term:
        def show(state, fps):
            frame_size = size or terminal_frame_size(*shutil.get_terminal_size())
            text = encode_halfblocks(render(state, frame_size))
            # A smaller frame after a resize would leave the old one's edges on screen.
            wipe = _CLEAR if clear and frame_size != shown_size[0] else ""
            shown_size[0] = frame_size
            stdout.write(wipe + _HOME + text + status_line(state, fps) + "\x1b[K\n")
            stdout.flush()

        return play_loop(state, show, lambda seconds: term.wait(state, seconds), frames=frames,
                         stop_at_end=not term.reads_keys)

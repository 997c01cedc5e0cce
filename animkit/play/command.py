"""The ``play`` command: arguments, FILE or bundled clip, mode choice, the frame cache."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import argtypes
from ..anim.player import LOOP_MODES
from ..bundled import open_asset
from ..conventions import ROTATION_METHODS
from ..errors import AnimkitError
from ..export.warmup import NOTICE, kernels_cold
from .state import PlaybackState
from .terminal import play_terminal
from .window import open_tk, play_tk

__all__ = ["MODES", "add_arguments", "run", "main"]

#: Playback modes of ``--mode``.
MODES = ("auto", "tk", "terminal")


def _positive(kind):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
        return value
    return parse


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``play`` options to ``parser`` (an argparse subparser) and set ``func=run``."""
    parser.add_argument("file", help=".gltf/.glb file or a bundled clip name (e.g. robot_arm)")
    parser.add_argument("--animation", metavar="NAME|INDEX", help="which animation (default: the first)")
    parser.add_argument("--method", choices=ROTATION_METHODS, default="slerp",
                        help="rotation interpolation of LINEAR rotation channels (default slerp)")
    parser.add_argument("--fps", type=_positive(float), default=30.0, help="target frame rate (default 30)")
    parser.add_argument("--size", type=argtypes.size, metavar="WxH",
                        help="image size in pixels (default: 640x360 in a window, the terminal's size)")
    argtypes.add_look_arguments(parser)
    parser.add_argument("--loop", choices=LOOP_MODES, default="repeat", help="loop mode (default repeat)")
    parser.add_argument("--mode", choices=MODES, default="auto",
                        help="tk window, terminal, or auto: a window when a display is available")
    parser.add_argument("--frames", type=_positive(int), metavar="N", help="render exactly N frames, then exit")
    parser.set_defaults(func=run)
    return parser


class FrameCache:
    """``render(state, size)``: :func:`animkit.render_frame` with the last image kept.

    A paused frame (same clip time, method and size) is not rendered again.

    Parameters
    ----------
    asset : Asset
    animation : int or str or None
        Passed on to ``render_frame(animation=...)``.
    lighting, aa
        Passed on to ``render_frame(lighting=..., aa=...)``.
    """

    def __init__(self, asset, animation, lighting=None, aa=4):
        from ..render.frame import render_frame

        self._render = render_frame
        self.asset, self.animation = asset, animation
        self.lighting, self.aa = lighting, aa
        self._key, self._image = None, None

    def __call__(self, state: PlaybackState, size):
        """RGB ``PIL.Image`` of ``size`` (width, height) at ``state.clip_time``, ``state.method``."""
        key = (state.clip_time, state.method, tuple(size))
        if key != self._key:
            self._image = self._render(self.asset, state.clip_time, size=size, method=state.method,
                                       animation=self.animation, lighting=self.lighting,
                                       aa=self.aa).convert("RGB")
            self._key = key
        return self._image


def run(args) -> int:
    """Execute ``animkit play`` with parsed ``args`` (see :func:`add_arguments`); returns 0.

    Raises
    ------
    AnimkitError
        Unknown file or clip, an unreadable glTF, a bad ``--animation``, or ``--mode tk``
        without a display.
    """
    path, asset = open_asset(args.file)
    animation = args.animation
    clip = asset.clip(animation)
    if kernels_cold():  # the first frame waits for numba: say so rather than sit silent
        print(NOTICE, file=sys.stderr, flush=True)
    state = PlaybackState(0.0 if clip is None else clip.duration, start=0.0 if clip is None else clip.start,
                          fps=args.fps, method=args.method, loop=args.loop)
    root = None if args.mode == "terminal" else open_tk()
    if args.mode == "tk" and root is None:
        raise AnimkitError("--mode tk needs a display: DISPLAY is unset, tkinter is missing or Tk "
                           "could not open a window; use --mode terminal")
    render = FrameCache(asset, animation, getattr(args, "lighting", None), getattr(args, "aa", 4))
    try:
        if root is not None:
            play_tk(root, render, state, args.size, args.frames, title=Path(path).name)
        else:
            play_terminal(render, state, args.size, args.frames)
    except KeyboardInterrupt:
        return 0  # Ctrl-C is a way to quit; the terminal was restored on the way out
    except BrokenPipeError:
        # The reader of a pipe (``| head``) went away: stop quietly.
        from ..cli import silence_stdout

        silence_stdout()
    return 0


def main(argv=None) -> int:
    """``python -m animkit.play ...``: parse ``argv``, run, print errors as one line (exit 1)."""
    parser = add_arguments(argparse.ArgumentParser(
        prog="animkit play", description="Play a glTF animation in a Tk window or the terminal."))
    args = parser.parse_args(argv)
    try:
        return run(args)
    except (AnimkitError, OSError, ValueError) as exc:
        print(f"animkit play: error: {exc}", file=sys.stderr)
        return 1

"""The ``animkit`` command.

``animkit info | render | play | clips | demo | compare | compare-raster | depth-precision | lint``.
Each subcommand lives in the module of its concept and is registered in :func:`build_parser`
(``add_arguments(parser)`` + ``run(args)``); errors are printed as one line on stderr (exit code 1 for
a bad input file or argument, 2 for bad usage), never as a traceback.  Repairs the loader made
(AnimkitWarnings: a missing texture replaced by white, dropped channels) are summed up in one
line at the end.  Ctrl-C and SIGTERM stop a command with one line and exit code 130.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import warnings
from contextlib import contextmanager

from . import __version__
from .errors import AnimkitError, AnimkitWarning

__all__ = ["main", "build_parser"]


def _cmd_info(args) -> int:
    from .bundled import open_asset
    from .io.summary import format_summary

    _, asset = open_asset(args.file)
    info = asset.summary()
    print(json.dumps(info, indent=2) if args.json else format_summary(info))
    return 0


def _cmd_clips(args) -> int:
    from .bundled import list_clips

    clips = list_clips()
    width = max(len(info.name) for info in clips)
    for info in clips:
        print(f"{info.name:<{width}}  {info.idea}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser; later subcommands add themselves to its subparsers."""
    parser = argparse.ArgumentParser(prog="animkit", description="glTF 2.0 animation and keyframe engine")
    parser.add_argument("--version", action="version", version=f"animkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = sub.add_parser("info", help="describe a glTF file: scenes, meshes, materials, animations ...")
    info.add_argument("file", help=".gltf/.glb file, or the name of a bundled clip")
    info.add_argument("--json", action="store_true", help="print JSON instead of text")
    # Load warnings are part of the report (its "warnings" list), not a summary line on stderr.
    info.set_defaults(func=_cmd_info, warnings_in_output=True)

    from .export import command as render_command

    render = sub.add_parser("render", help="export an animation as PNG frames, GIF, APNG, WebP or MP4")
    render_command.add_arguments(render)
    render.set_defaults(func=render_command.run)

    from .play import command as play_command

    play_command.add_arguments(sub.add_parser("play", help="play an animation live in a window or the terminal"))

    clips = sub.add_parser("clips", help="list the bundled clips")
    clips.set_defaults(func=_cmd_clips)

    demo = sub.add_parser("demo", help="render every bundled clip to an animated image and a contact sheet")
    from . import demo as demo_command

    demo_command.add_arguments(demo)
    demo.set_defaults(func=demo_command.run)

    from .compare import depth, lint, raster, report

    for name, module, text in (
        ("compare", report, "compare rotation interpolation methods: report.html, plots, metrics.json"),
        ("compare-raster", raster, "perspective/affine/span16 and z/w/reversed renders with uv error"),
        ("depth-precision", depth, "resolvable depth vs distance for each depth buffer"),
        ("lint", lint, "quaternion key hygiene; --fix -o OUT writes a sign-aligned copy"),
    ):
        command = sub.add_parser(name, help=text)
        module.add_arguments(command)
        command.set_defaults(func=module.run)
    from . import optimize as optimize_command

    optimize = sub.add_parser("optimize", help="error-bounded keyframe reduction (world space) of the animations")
    optimize_command.add_arguments(optimize)
    optimize.set_defaults(func=optimize_command.run)
    for name, command in sub.choices.items():
        if name != "clips":  # every command that loads a file
            command.add_argument("--strict", action="store_true",
                                 help="refuse files that need repairs (repeated key times, non-unit rotations, "
                                      "a missing texture ...) instead of loading them with a warning")
    return parser


def silence_stdout() -> None:
    """Point stdout at /dev/null after its reader went away (``| head``).

    The interpreter's final flush would otherwise fail again and print ``Broken pipe``.
    """
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        return  # stdout has no file descriptor (captured): nothing will flush to the pipe


@contextmanager
def _sigterm_interrupts():
    """SIGTERM ends a command like Ctrl-C does: workers stopped, finished frames kept."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: leave the signal alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def _collected_warnings(messages: list):
    """AnimkitWarnings go to ``messages`` (once each) instead of stderr; others pass through."""
    with warnings.catch_warnings():
        warnings.simplefilter("always", AnimkitWarning)
        show = warnings.showwarning

        def collect(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, AnimkitWarning):
                if str(message) not in messages:
                    messages.append(str(message))
            else:
                show(message, category, filename, lineno, file, line)

        warnings.showwarning = collect
        yield


def _warning_summary(messages: list) -> str:
    more = f" (and {len(messages) - 1} more; `animkit info FILE` lists them)" if len(messages) > 1 else ""
    return (f"warning: {len(messages)} problem(s) in the input were repaired, so the output may not "
            f"match the file: {messages[0]}{more}")


def main(argv=None) -> int:
    """Run the command line; returns the exit status.

    0 ok, 1 an error in the input or the arguments (one line on stderr, no traceback), 2 bad
    usage, 130 interrupted (Ctrl-C or SIGTERM; one line saying what was kept).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_usage(sys.stderr)
        return 2
    name = f"animkit {args.command}"
    messages: list = []
    from .asset import strict_loading

    with _sigterm_interrupts(), _collected_warnings(messages), strict_loading(getattr(args, "strict", False)):
        try:
            status = args.func(args)
        except KeyboardInterrupt as exc:
            print(f"{name}: {exc or 'interrupted'}", file=sys.stderr)
            status = 130
        except BrokenPipeError:
            silence_stdout()
            status = 0
        except (AnimkitError, OSError, ValueError) as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            status = 1
    if messages and not getattr(args, "warnings_in_output", False):
        print(f"{name}: {_warning_summary(messages)}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())

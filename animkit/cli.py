"""The ``animkit`` command.

``animkit info | render | play | clips | demo | compare | compare-raster | depth-precision | lint``.
Each subcommand lives in the module of its concept and is registered in :func:`build_parser`
(``add_arguments(parser)`` + ``run(args)``); errors are printed as one line on stderr (exit code 1 for
a bad input file, 2 for bad usage), never as a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

from . import __version__
from .errors import AnimkitError, AnimkitWarning

__all__ = ["main", "build_parser"]


def _cmd_info(args) -> int:
    from .asset import load
    from .io.summary import format_summary

    with warnings.catch_warnings():
        # Load warnings are part of the report (asset.warnings), not stderr noise.
        warnings.simplefilter("ignore", AnimkitWarning)
        asset = load(args.file)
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
    info.add_argument("file", help=".gltf or .glb file")
    info.add_argument("--json", action="store_true", help="print JSON instead of text")
    info.set_defaults(func=_cmd_info)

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
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 error in the input, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_usage(sys.stderr)
        return 2
    try:
        return args.func(args)
    except AnimkitError as exc:
        print(f"animkit {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except (OSError, ValueError) as exc:
        print(f"animkit {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

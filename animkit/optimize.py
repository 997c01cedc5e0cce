"""``animkit optimize``: error-bounded keyframe reduction of a glTF file's animations.

>>> animkit optimize clips/CesiumMan.glb -o CesiumMan_small.glb                  # doctest: +SKIP
>>> animkit optimize Fox.glb -o fox.glb --tolerance 0.1mm --fit cubic --report r.json  # doctest: +SKIP

Every clip is reduced with :func:`animkit.anim.reduce.reduce` (world-space error on virtual
points 1.7% of the skeleton's height from every node and on skinned vertices), then measured
against the original on a dense grid (:func:`animkit.anim.reduce.measure`), and the file is
written with :func:`animkit.io.writer.write` (everything but the animations as it was).

``--tolerance`` is either relative to each clip's skeleton height (a bare number: ``1e-4``, the
default, is 0.18 mm on a 1.8 m character) or a length with a unit (``0.1mm``, ``2cm``, ``1e-4m``;
glTF lengths are meters).
"""

from __future__ import annotations

import json
import os
import re
import time

from .anim.reduce import FITS, measure, reduce, skeleton_height
from .export.atomic import atomic_write_bytes
from .export.progress import Progress

__all__ = ["add_arguments", "run", "parse_tolerance", "optimize"]

_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6}
_TOLERANCE = re.compile(r"\s*([0-9.]+(?:[eE][-+]?[0-9]+)?)\s*(m|cm|mm|um|µm)?\s*")
#: Virtual points sit this fraction of the skeleton's height from their node.
POINT_DISTANCE = 0.017


def parse_tolerance(text: str) -> tuple[float, bool]:
    """``(value, relative)`` of a ``--tolerance`` argument: ``"1e-4"`` -> (1e-4, True), ``"0.1mm"`` -> (1e-4, False)."""
    match = _TOLERANCE.fullmatch(str(text))
    if match is None:
        raise ValueError(f"--tolerance must be a number (relative to the skeleton's height) or a length "
                         f"such as 0.1mm, got {text!r}")
    value = float(match.group(1))
    if not value > 0:
        raise ValueError(f"--tolerance must be > 0, got {text!r}")
    return (value, True) if match.group(2) is None else (value * _UNITS[match.group(2)], False)


def optimize(asset, tolerance: float = 1e-4, *, relative: bool = True, fit: str = "linear", progress=None) -> tuple:
    """Reduce every clip of ``asset``; return ``(reduced clips, report rows)``.

    Parameters
    ----------
    asset : Asset
    tolerance : float
        Relative to each clip's :func:`~animkit.anim.reduce.skeleton_height`, or world units
        when ``relative`` is False.
    fit : str
        ``"linear"`` or ``"cubic"``.
    progress : callable, optional
        Called with no argument after each clip.

    Returns
    -------
    clips : list of Clip
    rows : list of dict
        Per clip: ``name``, ``keys_before``, ``keys_after``, ``tolerance`` (world units),
        ``height``, the :func:`~animkit.anim.reduce.measure` errors and ``seconds``.
    """
    clips, rows = [], []
    for clip in asset.clips:
        start = time.perf_counter()
        height = skeleton_height(asset.scene, clip, meshes=asset.meshes, skins=asset.skins)
        tol = tolerance * height if relative else tolerance
        distance = POINT_DISTANCE * height
        if tol > 0:
            small = reduce(clip, asset.scene, tol, distance=distance, fit=fit, meshes=asset.meshes, skins=asset.skins)
        else:  # nothing moves: nothing to measure against
            small = clip
        seconds = time.perf_counter() - start
        errors = measure(clip, small, asset.scene, distance=distance, meshes=asset.meshes, skins=asset.skins)
        rows.append(dict(name=clip.name, keys_before=_keys(clip), keys_after=_keys(small), tolerance=tol,
                         height=height, seconds=seconds, **errors))
        clips.append(small)
        if progress is not None:
            progress()
    return clips, rows


def _file_bytes(path) -> int:
    """Bytes of a glTF file with the buffers and images it names beside it (not data: URIs)."""
    from urllib.parse import unquote

    from .io.container import parse_json

    total = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(4)
    if head == b"glTF":
        return total
    with open(path, "rb") as fh:
        doc = parse_json(fh.read())
    folder = os.path.dirname(os.path.abspath(path))
    for item in doc.get("buffers", []) + doc.get("images", []):
        uri = item.get("uri") if isinstance(item, dict) else None
        if isinstance(uri, str) and not uri.startswith("data:"):
            other = os.path.join(folder, unquote(uri))
            total += os.path.getsize(other) if os.path.isfile(other) else 0
    return total


def _keys(clip) -> int:
    return int(sum(t.times.size for t in clip.tracks))


def add_arguments(parser) -> None:
    """Add ``animkit optimize``'s arguments to an argparse (sub)parser."""
    parser.add_argument("file", help=".gltf/.glb file or a bundled clip name")
    parser.add_argument("-o", "--output", required=True, help="output file (.glb, or .gltf with a .bin beside it)")
    parser.add_argument("--tolerance", default="1e-4",
                        help="largest world-space error: relative to the skeleton's height (1e-4, the default) "
                             "or a length (0.1mm, 2cm, 1e-4m)")
    parser.add_argument("--fit", choices=FITS, default="linear",
                        help="keys written: linear (slerp) or cubic (CUBICSPLINE, least-squares tangents)")
    parser.add_argument("--report", default=None, help="also write the per-clip figures to this JSON file")


def run(args) -> int:
    """Run ``animkit optimize``: reduce, write, print the figures (0 on success)."""
    from .bundled import resolve
    from .asset import load
    from .io.writer import write

    started = time.perf_counter()
    path = resolve(args.file)
    if os.path.abspath(args.output) == os.path.abspath(path):
        raise ValueError("-o must name a new file: the input is never modified")
    tolerance, relative = parse_tolerance(args.tolerance)
    asset = load(path)
    bar = Progress(len(asset.clips), desc="clips", enabled=len(asset.clips) > 1)
    clips, rows = optimize(asset, tolerance, relative=relative, fit=args.fit, progress=bar.update)
    bar.close()
    write(asset, args.output, clips=clips)
    before, after = _file_bytes(path), _file_bytes(args.output)
    for row in rows:
        tol = row["tolerance"] or 1.0
        print(f"{row['name']}: keys {row['keys_before']} -> {row['keys_after']}"
              f" ({row['keys_after'] / max(row['keys_before'], 1):.1%}); error on virtual points max "
              f"{row['points_max']:.3g} p99 {row['points_p99']:.3g}, on skinned vertices max "
              f"{row['vertices_max']:.3g} p99 {row['vertices_p99']:.3g} (tolerance {row['tolerance']:.3g}, "
              f"max/tol {max(row['points_max'], row['vertices_max']) / tol:.2f}); {row['seconds'] * 1000:.0f} ms")
    total = time.perf_counter() - started
    kb, ka = sum(r["keys_before"] for r in rows), sum(r["keys_after"] for r in rows)
    print(f"wrote {args.output}: keys {kb} -> {ka}, bytes {before} -> {after}, {total:.2f} s")
    if args.report:
        report = {"file": str(path), "output": str(args.output), "fit": args.fit, "tolerance": args.tolerance,
                  "bytes_before": before, "bytes_after": after, "keys_before": kb, "keys_after": ka,
                  "seconds": total, "clips": rows}
        atomic_write_bytes(args.report, (json.dumps(report, indent=1) + "\n").encode("utf-8"))
    return 0

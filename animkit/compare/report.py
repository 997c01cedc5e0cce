"""``animkit compare``: the rotation-method report (report.html, report.md, PNG plots, metrics.json).

>>> animkit compare tumbling_die --methods slerp,nlerp,euler -o renders/compare_die   # doctest: +SKIP

The output folder gets:

``metrics.json``
    ``{"file", "clip", "rotation_methods": RotationMethodsTable.to_dict(series=False),
    "propagation": Propagation.to_dict()}`` — exactly the API's data.
``series.json``
    ``RotationMethodsTable.to_dict()`` with the per-sample curves (compact JSON).
``velocity_<i>.png``, ``deviation_<i>.png``
    Per rotation channel ``i``: angular speed (rad/s) and angle from slerp (degrees) over time
    for every method, key times dashed (up to 40 keys).
``cost.png``, ``displacement.png``
    ns/sample per method; largest node-origin displacement from slerp over time.
``filmstrip.png``
    The same frames rendered with each method, one row per method.
``report.md``, ``report.html``
    Tables and the plots; the HTML embeds every image as a ``data:`` URI (one self-contained
    file).
"""

from __future__ import annotations

import base64
import html
import json
import math
import os

import numpy as np

from .. import argtypes
from ..bundled import display_name, open_asset
from ..conventions import ROTATION_METHODS
from ..export.atomic import atomic_write_bytes
from . import plots
from .methods import rotation_methods
from .propagation import propagation

__all__ = ["add_arguments", "run", "write_report", "write_atomic"]

_MAX_KEY_LINES = 40


def write_atomic(path, data) -> None:
    """Write ``data`` (bytes or str, UTF-8) to ``path`` atomically (temp file + rename)."""
    atomic_write_bytes(path, data.encode("utf-8") if isinstance(data, str) else bytes(data))


def _g(v, digits=4) -> str:
    """Compact number for tables: NaN as an em dash."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{v:.{digits}g}"


def _method_table(ch) -> tuple[list[str], list[list[str]]]:
    head = ["method", "max dev. from slerp (°)", "mean dev. (°)", "max ω jump at keys (rad/s)",
            "ω spread in segment", "arc / geodesic", "norm error", "cost (ns/sample)"]
    rows = [[m.method, _g(m.max_deviation_deg), _g(m.mean_deviation_deg), _g(m.max_velocity_jump),
             _g(m.max_velocity_spread), _g(m.arc_ratio, 6), _g(m.max_norm_error), _g(m.ns_per_sample, 3)]
            for m in ch.methods.values()]
    return head, rows


def _propagation_table(prop) -> tuple[list[str], list[list[str]]]:
    head = ["node"] + [f"{m} (max origin Δ)" for m in prop.methods]
    rows = []
    for i, node in enumerate(prop.nodes):
        name = prop.node_names[i]
        rows.append([f"{name} ({node})" if name else str(node)]
                    + [_g(float(prop.max_origin_displacement[m][i])) for m in prop.methods])
    return head, rows


def _vertex_table(prop) -> tuple[list[str], list[list[str]]]:
    head = ["mesh node"] + [f"{m} (max vertex Δ)" for m in prop.methods]
    nodes = sorted({n for d in prop.vertices.values() for n in d})
    rows = []
    for node in nodes:
        kind = "skinned" if node in prop.skinned_nodes else "rigid"
        rows.append([f"{node} ({kind})"] + [_g(prop.vertices[m].get(node, float("nan"))) for m in prop.methods])
    return head, rows


def _md_table(head, rows) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _html_table(head, rows) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def _data_uri(path) -> str:
    with open(path, "rb") as f:
        return "data:image/png;base64," + base64.b64encode(f.read()).decode("ascii")


_CSS = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;margin:0.6em 0 1.4em}"
        "th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}"
        "th:first-child,td:first-child{text-align:left}img{max-width:100%;display:block;margin:0.4em 0}")


def _filmstrip(asset, clip, methods, out_dir, frames, size) -> str | None:
    if frames <= 0:
        return None
    from ..render.frame import render_frame

    times = clip.start + (np.arange(frames) + 0.5) / frames * clip.duration
    index = asset.clips.index(clip)
    rows = [(m, [render_frame(asset, float(t), size=size, method=m, animation=index) for t in times])
            for m in methods]
    return plots.filmstrip(os.path.join(out_dir, "filmstrip.png"), rows, [f"t = {t:.2f} s" for t in times],
                           title=f"{clip.name}: the same frames with each rotation method")


def write_report(asset, clip, out_dir, *, methods=ROTATION_METHODS, nodes=None, samples_per_segment=32,
                 frames=5, size=(192, 144), source="") -> dict:
    """Compute the comparison of ``clip`` and write the report files into ``out_dir``.

    Parameters
    ----------
    asset : Asset
    clip : Clip
        One of ``asset.clips``.
    out_dir : str or PathLike
        Created if missing.
    methods : sequence of str
        Rotation methods to compare (slerp is the reference of deviations and displacements).
    nodes : iterable of int, optional
        Restrict the channel metrics to these glTF nodes.
    samples_per_segment : int
        Sub-intervals per key segment for the channel metrics.
    frames : int
        Filmstrip columns (0: no filmstrip, nothing rendered).
    size : (int, int)
        Filmstrip frame size in pixels.
    source : str
        The input file, recorded in metrics.json.

    Returns
    -------
    dict
        What metrics.json holds.
    """
    out_dir = os.fspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    methods = tuple(methods)
    table = rotation_methods(clip, methods, samples_per_segment, nodes=nodes, names=asset.scene.names)
    prop = propagation(asset, clip, methods)
    metrics = {"file": os.fspath(source), "clip": clip.name, "rotation_methods": table.to_dict(series=False),
               "propagation": prop.to_dict()}
    write_atomic(os.path.join(out_dir, "metrics.json"), json.dumps(metrics, indent=1, allow_nan=False))
    # The per-sample curves behind the plots, compact: they are most of the data.
    write_atomic(os.path.join(out_dir, "series.json"),
                 json.dumps(table.to_dict(series=True), separators=(",", ":"), allow_nan=False))

    images = []  # (channel, velocity plot, deviation plot)
    for i, ch in enumerate(table.channels):
        # Key lines help until they crowd the plot (Fox has 80 keys per channel).
        keylines = ch.key_times if ch.key_times.size <= _MAX_KEY_LINES else ()
        vel = plots.line_plot(
            os.path.join(out_dir, f"velocity_{i}.png"),
            [(m.method, ch.velocity_times, m.velocity) for m in ch.methods.values()],
            title=f"Angular velocity, {ch.label}", xlabel="time (s)", ylabel="angular velocity (rad/s)",
            vlines=keylines)
        dev = plots.line_plot(
            os.path.join(out_dir, f"deviation_{i}.png"),
            [(m.method, ch.sample_times, m.deviation_deg) for m in ch.methods.values()],
            title=f"Deviation from slerp, {ch.label}", xlabel="time (s)", ylabel="angle from slerp (degrees)",
            vlines=keylines)
        images.append((ch, vel, dev))
    cost = None
    if table.channels:
        per_method = [np.nanmean([ch.methods[m].ns_per_sample for ch in table.channels]) for m in methods]
        cost = plots.bar_plot(os.path.join(out_dir, "cost.png"), methods, per_method,
                              title="Sampling cost (mean over channels, measured now)", ylabel="ns per sample")
    disp = plots.line_plot(
        os.path.join(out_dir, "displacement.png"),
        [(m, prop.times, prop.origin_displacement_over_time[m]) for m in methods],
        title="Largest node-origin displacement from slerp", xlabel="time (s)",
        ylabel="displacement (scene units)")
    strip = _filmstrip(asset, clip, methods, out_dir, frames, size)

    title = f"Rotation methods on {clip.name}"
    md = [f"# {title}", "", f"File: `{source}`; clip `{clip.name}` ({clip.start:g}–{clip.end:g} s); "
          f"methods: {', '.join(methods)}; {samples_per_segment} samples per key segment.", "",
          "Deviations are angles of the rotation from slerp's at the same time; ω is the angular "
          "velocity; arc / geodesic is the path length on the rotation sphere over the sum of "
          "shortest-arc key-to-key angles; norm error is max | |q| − 1 | before renormalization.", ""]
    parts = [f"<h1>{html.escape(title)}</h1>",
             f"<p>File <code>{html.escape(os.fspath(source))}</code>; clip <code>{html.escape(clip.name)}</code> "
             f"({clip.start:g}–{clip.end:g} s); methods: {html.escape(', '.join(methods))}; "
             f"{samples_per_segment} samples per key segment.</p>",
             "<p>Deviations are angles of the rotation from slerp's at the same time; ω is the angular "
             "velocity; arc / geodesic is the path length on the rotation sphere over the sum of "
             "shortest-arc key-to-key angles; norm error is max | |q| − 1 | before renormalization.</p>"]
    if not table.channels:
        md += ["This clip has no LINEAR rotation channels: every method gives the same poses.", ""]
        parts.append("<p>This clip has no LINEAR rotation channels: every method gives the same poses.</p>")
    for ch, vel, dev in images:
        head, rows = _method_table(ch)
        heading = f"Channel {ch.label}: {len(ch.key_times)} keys, geodesic {ch.geodesic_length:.4g} rad"
        md += [f"## {heading}", "", _md_table(head, rows), "",
               f"![angular velocity]({os.path.basename(vel)})", "", f"![deviation]({os.path.basename(dev)})", ""]
        parts += [f"<h2>{html.escape(heading)}</h2>", _html_table(head, rows),
                  f'<img alt="angular velocity" src="{_data_uri(vel)}">',
                  f'<img alt="deviation from slerp" src="{_data_uri(dev)}">']
    if cost:
        md += ["## Cost", "", f"![cost]({os.path.basename(cost)})", ""]
        parts += ["<h2>Cost</h2>", f'<img alt="cost per sample" src="{_data_uri(cost)}">']
    heading = f"World-space effect (scene size {prop.scene_size:.4g} units)"
    head, rows = _propagation_table(prop)
    vhead, vrows = _vertex_table(prop)
    md += [f"## {heading}", "", "Largest distance from slerp's result over the clip, in scene units.", "",
           _md_table(head, rows), ""]
    parts += [f"<h2>{html.escape(heading)}</h2>",
              "<p>Largest distance from slerp's result over the clip, in scene units.</p>", _html_table(head, rows)]
    if vrows:
        md += [_md_table(vhead, vrows), ""]
        parts.append(_html_table(vhead, vrows))
    md += [f"![displacement]({os.path.basename(disp)})", ""]
    parts.append(f'<img alt="displacement over time" src="{_data_uri(disp)}">')
    if strip:
        md += ["## Filmstrip", "", f"![filmstrip]({os.path.basename(strip)})", ""]
        parts += ["<h2>Filmstrip</h2>", f'<img alt="filmstrip" src="{_data_uri(strip)}">']
    write_atomic(os.path.join(out_dir, "report.md"), "\n".join(md))
    page = ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    write_atomic(os.path.join(out_dir, "report.html"), page)
    return metrics


def _parse_nodes(text, names) -> list[int] | None:
    if not text:
        return None
    out = []
    for item in (s.strip() for s in text.split(",") if s.strip()):
        if item.lstrip("-").isdigit():
            out.append(int(item))
        elif item in names:
            out.append(names.index(item))
        else:
            raise ValueError(f"--nodes: no node named {item!r}")
    return out


def add_arguments(parser) -> None:
    """Add ``animkit compare``'s arguments to an argparse (sub)parser."""
    parser.add_argument("file", help=".gltf/.glb file or a bundled clip name (e.g. tumbling_die)")
    parser.add_argument("--methods", default=",".join(ROTATION_METHODS),
                        help="comma-separated rotation methods (default: all five)")
    parser.add_argument("--animation", default=None, help="clip name or index (default: the first)")
    parser.add_argument("--nodes", default=None, help="comma-separated node indices or names to analyse")
    parser.add_argument("-o", "--output", default=None, help="output folder (default renders/compare_NAME)")
    parser.add_argument("--samples-per-segment", type=int, default=32, help="samples per key segment")
    parser.add_argument("--frames", type=int, default=5, help="filmstrip frames per method (0: none)")
    parser.add_argument("--size", type=argtypes.size, default=(192, 144), help="filmstrip frame size WxH")


def run(args) -> int:
    """Run ``animkit compare`` from parsed arguments; returns the exit status."""
    path, asset = open_asset(args.file)
    clip = asset.clip(args.animation)
    if clip is None:
        raise ValueError(f"{display_name(args.file)} has no animations to compare")
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    name = path.stem
    out_dir = args.output or os.path.join("renders", f"compare_{name}")
    metrics = write_report(asset, clip, out_dir, methods=methods,
                           nodes=_parse_nodes(args.nodes, asset.scene.names),
                           samples_per_segment=args.samples_per_segment, frames=args.frames,
                           size=args.size, source=display_name(args.file))
    n = len(metrics["rotation_methods"]["channels"])
    print(f"compared {len(methods)} methods on {n} rotation channel(s) of {clip.name!r}: "
          f"{os.path.join(out_dir, 'report.html')}")
    return 0

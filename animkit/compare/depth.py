"""``animkit depth-precision``: resolvable eye-space distance versus depth for each depth buffer.

>>> animkit depth-precision --near 0.1 --far 1000 --bits 16,24,32 -o renders/depth   # doctest: +SKIP

For each bit depth ``b`` the curves are (all from
:func:`animkit.spatial.projection.depth_resolution`, which holds the formulas):

- ``z gl`` / ``z dx``: a z-buffer behind an OpenGL ([-1, 1]) or DirectX ([0, 1]) projection.
  Integer buffers resolve ``(f - n) d² / (f n (2^b - 1))`` in both; with float32 (b = 32) the
  two differ by where float spacing falls.
- ``w``: a W-buffer storing the linear ``(d - n) / (f - n)``: uniform for integer buffers.
- ``z gl, infinite far``: the far plane at infinity, ``d² / (n (2^b - 1))`` for integers.
- for ``b = 32`` also ``reversed`` and ``reversed, infinite far``: float reversed-Z, where the
  float exponent range follows the ``1/d`` distribution and precision stays nearly constant
  relative to distance.

Writes ``depth_precision_<bits>.png`` (a log-log plot per bit depth), ``depth_precision.md``
and ``.csv`` (the table at geometrically spaced depths) and ``depth_precision.json``.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ..spatial.projection import depth_resolution
from . import plots
from .report import write_atomic

__all__ = ["DepthPrecision", "depth_precision", "add_arguments", "run", "START"]

#: The curves run from START * near to far / START: on the near plane a float z-buffer stores
#: 0 (on the far plane reversed-Z does), and the spacing of float 0 is a denormal that says
#: nothing about real precision.
START = 1.01


@dataclass
class DepthPrecision:
    """Resolvable distance curves.

    Attributes
    ----------
    near, far : float
        Eye-space distances (> 0, far > near, finite).
    depths : ndarray, shape (D,)
        Eye distances the curves are evaluated at: geometric from :data:`START` ``* near`` to
        ``far /`` :data:`START`.
    curves : dict[str, ndarray]
        Label -> resolvable distance at ``depths`` (same units as near/far).
    specs : dict[str, dict]
        Label -> the ``depth_resolution`` arguments (``bits``, ``depth``, ``depth_buffer``,
        ``far``) of that curve.
    """

    near: float
    far: float
    depths: np.ndarray
    curves: dict = field(default_factory=dict)
    specs: dict = field(default_factory=dict)

    def table(self, n_rows: int = 9) -> tuple[list[str], np.ndarray, np.ndarray]:
        """``(labels, depths (R,), values (R, C))`` at ``n_rows`` geometric depths START·near..far/START."""
        depths = np.geomspace(START * self.near, self.far / START, n_rows)
        labels = list(self.curves)
        values = np.stack([np.broadcast_to(depth_resolution(depths, self.near, self.specs[k]["far"], self.specs[k]["bits"],
                                            self.specs[k]["depth"], self.specs[k]["depth_buffer"]),
                                           depths.shape)
                           for k in labels], axis=-1)
        return labels, depths, values

    def to_dict(self) -> dict:
        """JSON-ready dict (infinite far written as null)."""
        return {"near": self.near, "far": self.far, "depths": self.depths.tolist(),
                "curves": {k: v.tolist() for k, v in self.curves.items()},
                "specs": {k: dict(v) for k, v in self.specs.items()}}


def depth_precision(near: float, far: float, bits=(16, 24, 32), n: int = 256) -> DepthPrecision:
    """Resolvable eye-space distance versus eye depth for the depth buffers of the module docstring.

    Parameters
    ----------
    near, far : float
        Near and (finite) far distance, ``0 < near < far``.
    bits : sequence of int
        Buffer bit depths (1..31 integer, 32 float32).
    n : int
        Number of geometric sample depths.

    Returns
    -------
    DepthPrecision
    """
    near, far = float(near), float(far)
    if not (0 < near < far < np.inf):
        raise ValueError(f"need 0 < near < far < inf, got near={near}, far={far}")
    depths = np.geomspace(START * near, far / START, int(n))
    result = DepthPrecision(near, far, depths)
    for b in bits:
        b = int(b)
        kind = "float32" if b == 32 else f"{b}-bit"
        specs = [(f"{kind} z gl", "gl", "z", far), (f"{kind} z dx", "dx", "z", far),
                 (f"{kind} w", "gl", "w", far), (f"{kind} z gl, infinite far", "gl", "z", None)]
        if b == 32:
            specs += [(f"{kind} reversed", "reversed", "z", far),
                      (f"{kind} reversed, infinite far", "reversed", "z", None)]
        for label, depth, buffer, f in specs:
            result.specs[label] = {"bits": b, "depth": depth, "depth_buffer": buffer, "far": f}
            # An integer W-buffer's step is uniform: depth_resolution returns one number for it.
            result.curves[label] = np.broadcast_to(depth_resolution(depths, near, f, b, depth, buffer),
                                                   depths.shape).astype(np.float64)
    return result


def add_arguments(parser) -> None:
    """Add ``animkit depth-precision``'s arguments to an argparse (sub)parser."""
    parser.add_argument("--near", type=float, required=True, help="near plane distance (> 0)")
    parser.add_argument("--far", type=float, required=True, help="far plane distance (> near)")
    parser.add_argument("--bits", default="16,24,32",
                        help="comma-separated buffer bit depths; 32 is float32 (adds reversed-Z)")
    parser.add_argument("-o", "--output", default=os.path.join("renders", "depth_precision"),
                        help="output folder")


def run(args) -> int:
    """Run ``animkit depth-precision``; prints the table and writes plot, tables and JSON."""
    try:
        bits = [int(b) for b in args.bits.split(",") if b.strip()]
    except ValueError:
        raise ValueError(f"--bits must be comma-separated integers, got {args.bits!r}") from None
    result = depth_precision(args.near, args.far, bits)
    out = args.output
    os.makedirs(out, exist_ok=True)
    # One plot per bit depth keeps each legend short enough to tell the curves apart.
    written = [os.path.join(out, f"depth_precision_{b}.png") for b in bits]
    for b, plot in zip(bits, written):
        plots.line_plot(plot,
                        [(k, result.depths, v) for k, v in result.curves.items() if result.specs[k]["bits"] == b],
                        title=f"{'float32' if b == 32 else f'{b}-bit'} depth buffers, near {args.near:g}, far {args.far:g}",
                        xlabel="eye depth (scene units)", ylabel="smallest resolvable distance (scene units)",
                        logx=True, logy=True, size=(860, 480))
    labels, depths, values = result.table()
    md = ["| eye depth | " + " | ".join(labels) + " |", "|" + "---|" * (len(labels) + 1)]
    md += [f"| {d:.4g} | " + " | ".join(f"{v:.3g}" for v in row) + " |" for d, row in zip(depths, values)]
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")
    writer.writerow(["eye_depth"] + labels)
    writer.writerows([repr(float(d))] + [repr(float(v)) for v in row] for d, row in zip(depths, values))
    for name, text in (("depth_precision.md", "\n".join(md) + "\n"), ("depth_precision.csv", table.getvalue()),
                       ("depth_precision.json", json.dumps(result.to_dict(), indent=1))):
        written.append(os.path.join(out, name))
        write_atomic(written[-1], text)
    print("\n".join(md))
    print("wrote " + ", ".join(written))
    return 0

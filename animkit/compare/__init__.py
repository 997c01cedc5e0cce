"""Comparisons with numbers and pictures: rotation methods, rasterizer variants, depth precision.

>>> from animkit.compare import rotation_methods            # doctest: +SKIP
>>> table = rotation_methods(asset.clips[0])                # doctest: +SKIP
>>> table.to_dict()["channels"][0]["methods"]["nlerp"]["max_deviation_deg"]  # doctest: +SKIP

Modules: :mod:`.methods` (per-channel metrics, the :func:`rotation_methods` API),
:mod:`.propagation` (world-space effect through the hierarchy), :mod:`.plots` (PNG plots),
:mod:`.report` (``animkit compare``: report.html, report.md, metrics.json), :mod:`.raster`
(``animkit compare-raster``), :mod:`.depth` (``animkit depth-precision``) and :mod:`.lint`
(``animkit lint``: quaternion key hygiene).  Each command module has ``add_arguments(parser)``
and ``run(args) -> int``.
"""

from __future__ import annotations

from .methods import ChannelMetrics, MethodMetrics, RotationMethodsTable, rotation_methods
from .propagation import Propagation, propagation

__all__ = ["rotation_methods", "RotationMethodsTable", "ChannelMetrics", "MethodMetrics",
           "propagation", "Propagation"]

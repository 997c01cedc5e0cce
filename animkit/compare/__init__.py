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

import os

from ..bundled import clip_path
from .methods import ChannelMetrics, MethodMetrics, RotationMethodsTable, rotation_methods
from .propagation import Propagation, propagation

__all__ = ["rotation_methods", "RotationMethodsTable", "ChannelMetrics", "MethodMetrics",
           "propagation", "Propagation", "resolve_file"]


def resolve_file(spec) -> str:
    """A glTF path from a command's FILE argument: an existing path, else a bundled clip name.

    Parameters
    ----------
    spec : str or PathLike
        File path, or a name from :func:`animkit.bundled.list_clips` (e.g. ``"tumbling_die"``).

    Returns
    -------
    str
        The path to load.

    Raises
    ------
    AnimkitError
        Neither an existing file nor a bundled clip (the message lists the clips).
    """
    if os.path.exists(spec):
        return os.fspath(spec)
    return os.fspath(clip_path(os.fspath(spec)))

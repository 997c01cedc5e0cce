"""animkit: an animation and keyframe engine for glTF 2.0.

>>> import animkit
>>> asset = animkit.load("clips/robot_arm.gltf")          # doctest: +SKIP
>>> pose = asset.clips[0].sample(0.5, method="slerp")     # doctest: +SKIP
>>> image = animkit.render_frame(asset, 0.5, size=(320, 180))  # doctest: +SKIP

Conventions (quaternions x, y, z, w; column vectors; +Y up) are in :mod:`animkit.conventions`.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version as _version

from .errors import AnimkitError, AnimkitWarning, ExportError, GltfError, RenderError

try:
    __version__ = _version("animkit")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0"

__all__ = [
    "load",
    "render_frame",
    "AnimkitError",
    "AnimkitWarning",
    "GltfError",
    "RenderError",
    "ExportError",
    "__version__",
]


def __getattr__(name):
    # Imported lazily so that `import animkit` stays cheap (the renderer pulls in numba).
    if name == "load":
        from .asset import load

        return load
    if name == "render_frame":
        from .render.frame import render_frame

        return render_frame
    raise AttributeError(f"module 'animkit' has no attribute {name!r}")

"""animkit's software rasterizer (numba), OpenGL rules, no colour management.

>>> from animkit.render import rasterize                      # doctest: +SKIP
>>> frame = rasterize(positions, indices, mvp, 320, 240)      # doctest: +SKIP
>>> frame.color.shape, frame.depth.shape                      # doctest: +SKIP
((240, 320, 4), (240, 320))

Pipeline modules in data-flow order: vertex, clipping, viewport, triangle, raster (with
texture and shading), framebuffer; ``rasterize`` is the one-shot wrapper around
:class:`Framebuffer`.
"""

from __future__ import annotations

from .framebuffer import Frame, Framebuffer
from .rasterize import rasterize

__all__ = ["rasterize", "Frame", "Framebuffer"]

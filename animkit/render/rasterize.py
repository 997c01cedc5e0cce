"""The one-shot rasterizer API: ``rasterize(positions, indices, mvp, width, height, ...)``."""

from __future__ import annotations

from .framebuffer import Frame, Framebuffer

__all__ = ["rasterize"]


def rasterize(positions, indices, mvp, width, height, *, colors=None, uv=None, texture=None,
              normals=None, filter="nearest", cull=None, interpolation="perspective",
              depth_buffer="z", background=(0.0, 0.0, 0.0, 0.0), return_uv=False,
              return_ids=False, count=False, srgb_output=False, threads=None, **material) -> Frame:
    """Rasterize one batch of triangles into a fresh framebuffer.

    No colour management: values pass through as given, like an OpenGL RGBA8 framebuffer
    without sRGB, so the result can be compared with GL pixel for pixel.  OpenGL rules: pixel
    centres at half-integers, top-left fill rule with 8 sub-pixel bits, depth test LESS.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Object-space vertex positions.
    indices : array_like, shape (M, 3), int
        Triangles, counter-clockwise front faces (glTF).
    mvp : array_like, shape (4, 4)
        ``clip = mvp @ [x, y, z, 1]`` (column vectors, OpenGL clip space).
    width, height : int
        Image size in pixels.
    colors : array_like, shape (N, 3|4), optional
        Vertex colours, float in [0, 1] or uint8.
    uv : array_like, shape (N, 2), optional
        Texture coordinates, glTF convention ((0, 0) = top-left of the image).
    texture : array_like or PIL.Image.Image, shape (h, w, 1..4), optional
        uint8 (or float in [0, 1]) texture; row 0 is the top.
    normals : array_like, shape (N, 3), optional
        Vertex normals; none means unlit (colour = base_color x vertex colour x texture).
    filter : {"nearest", "linear", "trilinear"}
    cull : {None, "back", "front"}
    interpolation : {"perspective", "affine", "span16"}
    depth_buffer : {"z", "w", "reversed"}
        Tested buffer; ``frame.depth`` is window z in all cases, ``frame.depth_raw`` the tested
        buffer (see :mod:`animkit.render.framebuffer`).
    background : array_like, shape (4,)
        Clear colour.
    return_uv, return_ids, count : bool
        Debug outputs ``frame.uv``, ``frame.ids``, ``frame.count``.
    srgb_output : bool
        Encode the output with the sRGB curve.
    threads : int, optional
        numba threads; the image does not depend on it.
    **material
        Further options of :meth:`Framebuffer.draw` (``wrap``, ``shading``, ``normal_matrix``,
        ``light_dir``, ``ambient``, ``diffuse``, ``specular``, ``shininess``, ``base_color``,
        ``alpha_mode``, ``alpha_cutoff``, ``front_face``, ``model_det_negative``,
        ``srgb_texture``).

    Returns
    -------
    Frame
        ``color`` (H, W, 4) uint8 and ``depth`` (H, W) float32, top row first.
    """
    fb = Framebuffer(width, height, background=background, depth_buffer=depth_buffer,
                     return_uv=return_uv, return_ids=return_ids, count=count,
                     srgb_output=srgb_output, threads=threads)
    fb.draw(positions, indices, mvp, colors=colors, uv=uv, texture=texture, normals=normals,
            filter=filter, cull=cull, interpolation=interpolation, **material)
    return fb.frame(copy=False)

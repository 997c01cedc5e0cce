"""``animkit compare-raster``: one frame through the rasterizer's interpolation and depth variants.

>>> animkit compare-raster checker_flyover --time 2 -o renders/compare_raster   # doctest: +SKIP

The frame is rendered five times: the reference (perspective-correct attributes, z-buffer),
``affine`` and ``span16`` interpolation (z-buffer), and perspective-correct with a W-buffer and
with reversed-Z.  For each variant the folder gets the image, a heatmap of its texture
coordinate error against the reference in texels (``|Δuv| · (texture width, height)`` of the
primitive's base-colour texture), and ``compare_raster.json`` / ``compare_raster.md`` with max
and mean uv error (texels), the number of pixels whose colour differs, coverage mismatches and
the largest window-depth difference.

Frames are drawn like :func:`animkit.render.render_frame` (same camera, deformation, texture
inputs and shading) into a :class:`~animkit.render.Framebuffer` with ``return_uv=True``, with
one difference: BLEND materials are drawn opaque, so that every visible fragment's uv comes
from one known primitive.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field

import numpy as np
from PIL import Image

from .. import argtypes
from ..bundled import display_name, open_asset
from . import plots
from .report import write_atomic

__all__ = ["VARIANTS", "RasterComparison", "uv_error_texels", "render_variant", "compare_raster",
           "add_arguments", "run"]

#: (name, interpolation, depth_buffer); the first is the reference.
VARIANTS = (
    ("perspective", "perspective", "z"),
    ("affine", "affine", "z"),
    ("span16", "span16", "z"),
    ("w-buffer", "perspective", "w"),
    ("reversed-z", "perspective", "reversed"),
)


def uv_error_texels(uv, uv_ref, texel_size):
    """Per-pixel texture-coordinate distance in texels.

    Parameters
    ----------
    uv, uv_ref : array_like, shape (H, W, 2)
        Interpolated uv (glTF convention), NaN where nothing was drawn.
    texel_size : array_like, shape (H, W, 2) or (2,)
        Texture (width, height) in texels that ``uv_ref`` addresses at each pixel.

    Returns
    -------
    ndarray, shape (H, W)
        ``|(uv - uv_ref) · (width, height)|``; NaN where either uv is NaN.
    """
    d = (np.asarray(uv, dtype=np.float64) - np.asarray(uv_ref, dtype=np.float64)) * np.asarray(texel_size, dtype=np.float64)
    return np.linalg.norm(d, axis=-1)


def render_variant(asset, clip, t, size, camera=None, *, interpolation="perspective", depth_buffer="z"):
    """Render one frame with uv output and the texture size behind every pixel.

    Parameters
    ----------
    asset : Asset
    clip : Clip or None
        The clip to sample (None: rest pose).
    t : float
        Seconds.
    size : (int, int)
        (width, height) in pixels.
    camera : None, int or "auto"
        As for :func:`animkit.render.render_frame`.
    interpolation : {"perspective", "affine", "span16"}
    depth_buffer : {"z", "w", "reversed"}

    Returns
    -------
    frame : Frame
        ``color`` (H, W, 4) sRGB uint8, ``depth`` (H, W) window z, ``uv`` (H, W, 2).
    texel_size : ndarray, shape (H, W, 2)
        (width, height) of the base-colour texture of the primitive seen at each pixel, NaN
        where it has none.
    """
    # Imported here: the renderer pulls in numba, which the other compare commands do not need.
    from ..render.frame import camera_matrices, draw_calls, linear_background
    from ..render.framebuffer import Framebuffer

    width, height = (int(v) for v in size)
    pose = asset.scene.rest_pose() if clip is None else clip.sample(float(t))
    view, proj = camera_matrices(asset, pose, width / height, camera, clip)
    fb = Framebuffer(width, height, background=linear_background(), depth_buffer=depth_buffer,
                     srgb_output=True, return_uv=True)
    texel = np.full((height, width, 2), np.nan)
    for call in draw_calls(asset, pose, view, proj, interpolation=interpolation):
        # Blending would mix the uv of two primitives in one pixel: draw everything opaque.
        if call["alpha_mode"] == "BLEND":
            call["alpha_mode"] = "OPAQUE"
        before = fb.uv.copy()
        fb.draw(**call)
        # The pixels this primitive won are those whose uv changed.
        written = ~np.all((fb.uv == before) | (np.isnan(fb.uv) & np.isnan(before)), axis=-1)
        texture, uv = call["texture"], call["uv"]
        tex_hw = np.asarray(texture).shape[:2] if texture is not None and uv is not None else None
        texel[written] = np.nan if tex_hw is None else (tex_hw[1], tex_hw[0])
    return fb.frame(), texel


@dataclass
class RasterComparison:
    """Frames of every variant and their differences from the reference.

    Attributes
    ----------
    time : float
        Seconds.
    frames : dict[str, Frame]
        Variant name -> frame (see :data:`VARIANTS`).
    texel_size : ndarray, shape (H, W, 2)
        Texture size behind each pixel of the reference frame (NaN: untextured or empty).
    uv_error : dict[str, ndarray]
        Variant -> (H, W) uv error in texels against the reference (NaN where either frame has
        no textured fragment).
    metrics : dict[str, dict]
        Variant -> ``max_uv_error_texels``, ``mean_uv_error_texels``, ``pixels_compared``,
        ``pixels_differing`` (any colour channel), ``coverage_mismatch`` (drawn in one frame
        only) and ``max_depth_difference`` (window z, pixels drawn in both).
    """

    time: float
    frames: dict = field(default_factory=dict)
    texel_size: np.ndarray | None = None
    uv_error: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)


def _metrics(frame, ref, err) -> dict:
    ok = np.isfinite(err)
    drawn, ref_drawn = ~np.isnan(frame.uv[..., 0]), ~np.isnan(ref.uv[..., 0])
    covered = (frame.depth < 1.0) & (ref.depth < 1.0)
    return {
        "max_uv_error_texels": float(err[ok].max()) if ok.any() else float("nan"),
        "mean_uv_error_texels": float(err[ok].mean()) if ok.any() else float("nan"),
        "pixels_compared": int(ok.sum()),
        "pixels_differing": int(np.any(frame.color != ref.color, axis=-1).sum()),
        "coverage_mismatch": int((drawn != ref_drawn).sum()),
        "max_depth_difference": float(np.abs(frame.depth.astype(np.float64) - ref.depth)[covered].max())
        if covered.any() else 0.0,
    }


def compare_raster(asset, t=None, size=(480, 270), camera=None, animation=None) -> RasterComparison:
    """Render the frame at ``t`` with every variant of :data:`VARIANTS` and compare with the first.

    Parameters
    ----------
    asset : Asset
    t : float, optional
        Seconds (default: the clip's start).
    size : (int, int)
        (width, height).
    camera : None, int or "auto"
    animation : int or str, optional
        Clip index or name (default: the first).

    Returns
    -------
    RasterComparison
    """
    clip = asset.clip(animation)
    t = float(clip.start if clip is not None and t is None else (t or 0.0))
    out = RasterComparison(t)
    ref_name = VARIANTS[0][0]
    for name, interpolation, depth_buffer in VARIANTS:
        frame, texel = render_variant(asset, clip, t, size, camera, interpolation=interpolation,
                                      depth_buffer=depth_buffer)
        out.frames[name] = frame
        if name == ref_name:
            out.texel_size = texel
    ref = out.frames[ref_name]
    for name, _, _ in VARIANTS[1:]:
        frame = out.frames[name]
        err = uv_error_texels(frame.uv, ref.uv, out.texel_size)
        out.uv_error[name] = err
        out.metrics[name] = _metrics(frame, ref, err)
    return out


def add_arguments(parser) -> None:
    """Add ``animkit compare-raster``'s arguments to an argparse (sub)parser."""
    parser.add_argument("file", help=".gltf/.glb file or a bundled clip name (e.g. checker_flyover)")
    parser.add_argument("--time", type=float, default=None, help="seconds (default: the clip's start)")
    parser.add_argument("--animation", default=None, help="clip name or index (default: the first)")
    parser.add_argument("--size", type=argtypes.size, default=(480, 270), help="frame size WxH")
    parser.add_argument("-o", "--output", default=None, help="output folder (default renders/compare_raster_NAME)")


def run(args) -> int:
    """Run ``animkit compare-raster``; writes images, heatmaps, compare_raster.json and .md."""
    path, asset = open_asset(args.file)
    clip = asset.clip(args.animation)
    if clip is not None and args.time is not None:
        warning = argtypes.outside_clip(args.time, args.time, clip.start, clip.end)
        if warning:
            print(f"animkit compare-raster: warning: {warning}", file=sys.stderr)
    result = compare_raster(asset, args.time, args.size, animation=args.animation)
    name = os.path.splitext(os.path.basename(path))[0]
    out = args.output or os.path.join("renders", f"compare_raster_{name}")
    os.makedirs(out, exist_ok=True)
    for variant, frame in result.frames.items():
        Image.fromarray(frame.color, "RGBA").save(os.path.join(out, f"{variant}.png"))
    # Each heatmap on its own scale: span16's error is orders of magnitude below affine's.
    for variant, err in result.uv_error.items():
        plots.heatmap(os.path.join(out, f"uv_error_{variant}.png"), err,
                      title=f"{variant} vs perspective-correct, t = {result.time:g} s",
                      unit="uv error (texels)")
    data = {"file": display_name(args.file), "time": result.time, "reference": VARIANTS[0][0],
            "variants": [{"name": n, "interpolation": i, "depth_buffer": d} for n, i, d in VARIANTS],
            "metrics": result.metrics}
    write_atomic(os.path.join(out, "compare_raster.json"), json.dumps(data, indent=1))
    head = ["variant", "max uv error (texels)", "mean uv error (texels)", "pixels compared",
            "pixels differing", "coverage mismatch", "max depth difference"]
    md = [f"# Rasterizer variants on {name}, t = {result.time:g} s", "",
          "Reference: perspective-correct interpolation with a z-buffer; each heatmap has its own colour scale.", "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for variant, m in result.metrics.items():
        md.append(f"| {variant} | {m['max_uv_error_texels']:.4g} | {m['mean_uv_error_texels']:.4g} | "
                  f"{m['pixels_compared']} | {m['pixels_differing']} | {m['coverage_mismatch']} | "
                  f"{m['max_depth_difference']:.3g} |")
    md += [""] + [f"![{v}]({v}.png) ![uv error {v}](uv_error_{v}.png)" for v in result.uv_error]
    write_atomic(os.path.join(out, "compare_raster.md"), "\n".join(md) + "\n")
    print("\n".join(md[4:4 + len(result.metrics) + 2]))
    print(f"wrote {out}")
    return 0

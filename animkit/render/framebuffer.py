"""Framebuffer: colour, depth and debug buffers, the draw pipeline, and the resolved Frame.

``Framebuffer.draw`` runs one batch of triangles through the pipeline, in data-flow order:

vertex stage (:mod:`.vertex`) -> clipping (:mod:`.clipping`) -> divide + viewport + snapping
(:mod:`.viewport`) -> culling + binning (:mod:`.triangle`) -> coverage, depth test,
interpolation, shading and writes (:mod:`.raster`).

Many batches with different materials can be drawn into one framebuffer.  Opaque and MASK
batches are drawn at once; BLEND batches are queued and drawn by :meth:`Framebuffer.frame`
after everything else, batches back to front (by mean ``z_clip + w_clip``, linear in eye
depth) and, within a batch,
triangles back to front — with the depth test on and depth writes off.

Colour is stored as RGBA8 like an OpenGL unorm8 framebuffer: each write is clamped and
rounded to nearest; blending reads the stored bytes back.  ``srgb_output=True`` behaves like a
GL sRGB framebuffer: writes are sRGB-encoded, blending decodes the destination to linear first.
All buffers are kept top row first.

Depth buffers (``depth_buffer=``):

``"z"``
    float32 window z in [0, 1], cleared to 1.0, interpolated linearly in screen space from
    the unsnapped window positions.
``"w"``
    W-buffer: float32 eye depth ``w_clip`` (= -z_eye for a perspective projection),
    interpolated perspective-correctly (``1 / lerp(1/w)``), cleared to +inf.
``"reversed"``
    float32 reversed depth ``r = 1 - z_window = (w - z) / (2 w)``, computed per vertex in
    float64 from the OpenGL clip coordinates (no cancellation near the far plane), cleared to
    0 and tested GREATER (stored negated, so one LESS comparison serves all modes).

Whatever is tested, ``Frame.depth`` is window z in [0, 1] (1.0 where empty) and
``Frame.depth_raw`` is the tested buffer in its own units (z, w with inf where empty, or r with
0 where empty).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numba
import numpy as np

from .._jit import kernel
from ..errors import RenderError
from .clipping import clip_triangles
from .raster import ALPHA, DEPTH, INTERP, SHADING, F, I, raster_tiles
from .runs import in_parallel, over_ranges, run_count
from .shading import face_normals, half_vector, light_terms, transform_normals, unit
from .texture import FILTERS, WRAPS, linear_to_srgb, prepare_texture, srgb_to_linear
from .triangle import CULL_BACK, CULL_FRONT, CULL_NONE, TILE, bin_triangles
from .vertex import clip_coords
from .viewport import window_coords

__all__ = ["Frame", "Framebuffer"]

_CULL = {None: CULL_NONE, "none": CULL_NONE, "back": CULL_BACK, "front": CULL_FRONT}



def _buffers(specs):
    """Uninitialized arrays of the given (shape, dtype)s, carved out of one allocation.

    One block instead of one per buffer, because of glibc's malloc: two freed buffers of a
    1280x720 frame together reach its adaptive trim threshold (twice the largest freed
    mapping), so the heap was handed back to the kernel after every frame and the next one
    page-faulted its 7 MB in again (1768 faults, about 3 ms, a sixth of the lit quad).  One
    block of the total size stays below it and is reused.  The arrays are views of the block,
    which lives as long as any of them does.
    """
    align = 64
    sizes = [-(-int(np.prod(shape)) * np.dtype(dtype).itemsize // align) * align for shape, dtype in specs]
    block = np.empty(sum(sizes), np.uint8)
    out, at = [], 0
    for (shape, dtype), n in zip(specs, sizes):
        count = int(np.prod(shape))
        out.append(block[at:at + count * np.dtype(dtype).itemsize].view(dtype).reshape(shape))
        at += n
    return out

@dataclass
class Frame:
    """A resolved image, top row first.

    Attributes
    ----------
    color : numpy.ndarray, shape (H, W, 4), uint8
    depth : numpy.ndarray, shape (H, W), float32
        Window-space depth in [0, 1]; 1.0 where nothing was drawn.
    depth_raw : numpy.ndarray, shape (H, W), float32
        The depth buffer that was tested (see :mod:`animkit.render.framebuffer`).
    uv : numpy.ndarray, shape (H, W, 2), float32, or None
        Interpolated texture coordinates of the visible fragment, NaN where empty
        (``return_uv=True`` only).
    ids : numpy.ndarray, shape (H, W), uint32, or None
        Index + 1 of the visible input triangle of the last batch that wrote the pixel, 0 where
        empty (``return_ids=True`` only).
    count : numpy.ndarray, shape (H, W), int32, or None
        Number of covered fragments per pixel before the depth test, all batches
        (``count=True`` only) — the watertightness probe.
    """

    color: np.ndarray
    depth: np.ndarray
    depth_raw: np.ndarray
    uv: np.ndarray | None = None
    ids: np.ndarray | None = None
    count: np.ndarray | None = None


def _depth_key(clip):
    # z_clip + w_clip grows linearly with eye depth for perspective and orthographic OpenGL
    # projections alike (it is the distance to the near plane, scaled), unlike w or z / w.
    return clip[:, 2] + clip[:, 3]


def _tile_order(n_tiles):
    # A stride permutation: consecutive work items are tiles far apart on screen.
    stride = 7 if n_tiles % 7 else 5 if n_tiles % 5 else 1
    return (np.arange(n_tiles, dtype=np.int64) * stride) % max(n_tiles, 1)


@contextmanager
def _threads(n):
    if n is None:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def _pick(table, value, what):
    try:
        return table[value]
    except (KeyError, TypeError):
        raise RenderError(f"unknown {what} {value!r}; expected one of {sorted(map(str, table))}") from None


@kernel(nogil=True)
def _copy_columns(lo, hi, src, dst, at, width):
    """``dst[lo:hi, at:at + width]``: ``src``'s columns, widened to float64, then 1s (an RGB
    colour's alpha).  A strided NumPy assignment into the packed varyings ran at 4 ns an
    element on one thread; this runs on all of them (:func:`.runs.over_ranges`)."""
    for i in range(lo, hi):
        for j in range(src.shape[1]):
            dst[i, at + j] = src[i, j]
        for j in range(src.shape[1], width):
            dst[i, at + j] = 1.0


@kernel(nogil=True)
def _widen_run(lo, hi, src, dst, bounds):
    """``dst[lo:hi] = src[lo:hi]`` as int64 (lo < hi), and their smallest and largest entry
    into bounds."""
    mn = mx = np.int64(src[lo, 0])
    for i in range(lo, hi):
        for j in range(3):
            v = np.int64(src[i, j])
            dst[i, j] = v
            mn, mx = min(mn, v), max(mx, v)
    bounds[0], bounds[1] = mn, mx


def _int64_indices(tris):
    """An (M, 3) integer array as a new int64 one, with its smallest and largest entry (0 and
    -1 when empty), in one pass on all threads: astype, min and max were three serial passes
    (9 ms of a 1M-triangle frame)."""
    m = tris.shape[0]
    out = np.empty((m, 3), np.int64)
    if m == 0:
        return out, 0, -1
    src = np.ascontiguousarray(tris)
    runs = run_count(m)  # one, or at most m // 65536: no run is empty
    step = -(-m // runs)
    bounds = np.empty((runs, 2), np.int64)
    in_parallel(lambda r: _widen_run(r * step, min(m, (r + 1) * step), src, out, bounds[r]), runs)
    return out, int(bounds[:, 0].min()), int(bounds[:, 1].max())


def _vertex_array(a, n, cols, name):
    """``a`` checked: shape (n, c) with c in cols, finite.  uint8 becomes float64 / 255 and other
    non-float types float64; float32 stays (the float64 varyings it is copied into widen it
    exactly, without a float64 copy of its own first)."""
    arr = np.asarray(a)
    if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] not in cols:
        raise RenderError(f"{name} must have shape (N={n}, {'|'.join(map(str, cols))}), got {arr.shape}")
    if arr.dtype == np.uint8:
        arr = arr / 255.0
    elif arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise RenderError(f"{name} must be finite")
    return arr


class Framebuffer:
    """A render target that batches of triangles are drawn into.

    Parameters
    ----------
    width, height : int
        Size in pixels.
    background : array_like, shape (4,)
        Clear colour, linear RGBA in [0, 1].
    depth_buffer : {"z", "w", "reversed"}
        What the depth test compares (module docstring).
    return_uv, return_ids, count : bool
        Keep the debug buffers of :class:`Frame`.
    srgb_output : bool
        Encode colour with the sRGB curve when resolving.
    threads : int or None
        numba threads for the tile kernel (None: numba's current setting).  The image does not
        depend on it.
    """

    def __init__(self, width, height, *, background=(0.0, 0.0, 0.0, 0.0), depth_buffer="z",
                 return_uv=False, return_ids=False, count=False, srgb_output=False, threads=None):
        width, height = int(width), int(height)
        if width <= 0 or height <= 0 or width * height > 1 << 28:
            raise RenderError(f"bad framebuffer size {width}x{height}")
        self.width, self.height = width, height
        self.depth_mode = _pick(DEPTH, depth_buffer, "depth_buffer")
        bg = np.asarray(background, dtype=np.float32).reshape(-1)
        if bg.shape != (4,):
            raise RenderError(f"background must have 4 components, got {bg.shape}")
        self.srgb_output = bool(srgb_output)
        bg_enc = np.concatenate([linear_to_srgb(bg[:3]), bg[3:]]) if self.srgb_output else bg
        hw = (height, width)
        self.color, self.depth, self.zbuf, self.uv, self.ids, self.count = _buffers([
            ((height, width, 4), np.uint8), (hw, np.float32), (hw if self.depth_mode else (1, 1), np.float32),
            ((height, width, 2) if return_uv else (1, 1, 2), np.float32),
            (hw if return_ids else (1, 1), np.uint32), (hw if count else (1, 1), np.int32)])
        # Filling 32-bit words is much faster than broadcasting a 4-byte pattern.
        pattern = np.floor(np.clip(bg_enc, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        self.color.view(np.uint32).fill(pattern.view(np.uint32)[0])
        levels = np.arange(256) / 255.0
        self.out_lut = (srgb_to_linear(levels) if self.srgb_output else levels).astype(np.float32)
        self.depth.fill({0: 1.0, 1: np.inf, 2: 0.0}[self.depth_mode])
        self.zbuf.fill(1.0)
        self.uv.fill(np.nan)
        self.ids.fill(0)
        self.count.fill(0)
        self.want_uv, self.want_ids, self.want_count = bool(return_uv), bool(return_ids), bool(count)
        self.threads = threads
        self._blend_queue = []

    def draw(self, positions, indices, mvp, *, colors=None, uv=None, texture=None, normals=None,
             filter="nearest", cull=None, interpolation="perspective", wrap=("repeat", "repeat"),
             shading=None, normal_matrix=None, light_dir=(0.0, 0.0, 1.0), ambient=0.2,
             diffuse=0.8, specular=None, shininess=32.0, base_color=(1.0, 1.0, 1.0, 1.0),
             alpha_mode=None, alpha_cutoff=0.5, front_face="ccw", model_det_negative=False,
             srgb_texture=False):
        """Draw one batch of triangles (BLEND batches are queued until :meth:`frame`).

        Parameters
        ----------
        positions : array_like, shape (N, 3)
            Object-space positions.
        indices : array_like, shape (M, 3), int
            Triangles; counter-clockwise (in window space) is front, as in glTF.
        mvp : array_like, shape (4, 4)
            ``clip = mvp @ [x, y, z, 1]`` (column vectors, OpenGL clip space).
        colors : array_like, shape (N, 3|4), optional
            Vertex colours, float in [0, 1] or uint8.
        uv : array_like, shape (N, 2), optional
            Texture coordinates, glTF convention ((0, 0) = top-left of the image).
        texture : array_like or PIL.Image.Image, shape (h, w, 1..4), optional
            Base-colour texture, uint8 (or float in [0, 1]); row 0 is the image top.
        normals : array_like, shape (N, 3), optional
            Vertex normals; with them the default shading is "lambert", without "unlit".
        filter : {"nearest", "linear", "trilinear"}
            Texture filter; "trilinear" builds mipmaps and blends the two nearest levels.
        cull : {None, "none", "back", "front"}
            Face culling.
        interpolation : {"perspective", "affine", "span16"}
            Attribute interpolation: hyperbolic, linear in screen space, or perspective-correct
            at the row ends and every 16th column with linear in between (Quake).
        wrap : str or (str, str)
            ``"repeat"``, ``"clamp"`` or ``"mirror"`` (or glTF names/codes) for u and v.
        shading : {"unlit", "flat", "gouraud", "lambert", "phong"}, optional
            Unlit; Lambert with the face normal; Lambert per vertex, interpolated; Lambert per
            pixel; Lambert + Blinn-Phong per pixel.  See :mod:`animkit.render.shading`.
        normal_matrix : array_like, shape (3, 3), optional
            Maps normals into the space of ``light_dir`` (identity by default).
        light_dir : array_like, shape (3,)
            Direction towards the light.
        ambient, diffuse : float
            Lighting coefficients.
        specular : float, optional
            Blinn-Phong strength (default 0.5 for "phong", 0 otherwise); shininess its exponent.
        base_color : array_like, shape (4,)
            glTF baseColorFactor, multiplied with vertex colour and texture.
        alpha_mode : {None, "OPAQUE", "MASK", "BLEND"}
            None writes alpha as computed without blending (plain GL); OPAQUE writes alpha 1;
            MASK discards fragments with alpha < alpha_cutoff and writes alpha 1; BLEND blends
            "over" with depth writes off, after the other batches, back to front.
        front_face : {"ccw", "cw"}
            Window-space winding of front faces.
        model_det_negative : bool
            The model matrix mirrors (negative determinant): front faces flip winding.
        srgb_texture : bool
            Decode the texture's colour channels from sRGB to linear.
        """
        if alpha_mode is not None and str(alpha_mode).upper() == "BLEND":
            clip = clip_coords(positions, mvp)
            depth_key = _depth_key(clip).mean() if len(clip) else 0.0
            self._blend_queue.append((depth_key, len(self._blend_queue), (positions, indices, mvp), dict(
                colors=colors, uv=uv, texture=texture, normals=normals, filter=filter, cull=cull,
                interpolation=interpolation, wrap=wrap, shading=shading, normal_matrix=normal_matrix,
                light_dir=light_dir, ambient=ambient, diffuse=diffuse, specular=specular,
                shininess=shininess, base_color=base_color, alpha_mode="BLEND",
                alpha_cutoff=alpha_cutoff, front_face=front_face,
                model_det_negative=model_det_negative, srgb_texture=srgb_texture)))
            return
        with _threads(self.threads):
            self._draw(positions, indices, mvp, colors=colors, uv=uv, texture=texture,
                       normals=normals, filter=filter, cull=cull, interpolation=interpolation,
                       wrap=wrap, shading=shading, normal_matrix=normal_matrix,
                       light_dir=light_dir, ambient=ambient, diffuse=diffuse, specular=specular,
                       shininess=shininess, base_color=base_color, alpha_mode=alpha_mode,
                       alpha_cutoff=alpha_cutoff, front_face=front_face,
                       model_det_negative=model_det_negative, srgb_texture=srgb_texture)

    def _draw(self, positions, indices, mvp, *, colors, uv, texture, normals, filter, cull,
              interpolation, wrap, shading, normal_matrix, light_dir, ambient, diffuse, specular,
              shininess, base_color, alpha_mode, alpha_cutoff, front_face, model_det_negative,
              srgb_texture):
        W, H = self.width, self.height
        clip = clip_coords(positions, mvp)
        n = clip.shape[0]
        tris = np.asarray(indices)
        if tris.size == 0:
            tris = tris.reshape(0, 3)
        if tris.ndim != 2 or tris.shape[1] != 3 or not np.issubdtype(tris.dtype, np.integer):
            raise RenderError(f"indices must be an (M, 3) integer array, got {tris.shape} {tris.dtype}")
        tris, lowest, highest = _int64_indices(tris)
        if tris.size and (lowest < 0 or highest >= n):
            raise RenderError(f"indices must lie in [0, {n}), found [{lowest}, {highest}]")
        if shading is None:
            shading = "unlit" if normals is None else "lambert"
        s_code = _pick(SHADING, shading, "shading")
        amode = _pick(ALPHA, None if alpha_mode is None else str(alpha_mode).upper(), "alpha_mode")
        if isinstance(wrap, (str, int)):
            wrap = (wrap, wrap)
        wrap_s, wrap_t = (_pick(WRAPS, w_, "wrap") for w_ in wrap)
        if specular is None:
            specular = 0.5 if shading == "phong" else 0.0
        front = _pick({"ccw": True, "cw": False}, front_face, "front_face")
        cull_code = _pick(_CULL, cull, "cull")
        base = np.asarray(base_color, dtype=np.float64).reshape(-1)
        if base.shape == (3,):
            base = np.append(base, 1.0)
        if base.shape != (4,):
            raise RenderError(f"base_color must have 3 or 4 components, got {base.shape}")
        L = unit(light_dir)

        # Varyings, packed in one (N, K) array; offsets -1 mark absent ones.  cols holds the
        # column blocks and their widths (an RGB colour's 4th column is alpha 1).
        cols, off = [], {"color": -1, "uv": -1, "normal": -1, "light": -1}
        k = 0
        if colors is not None:
            cols.append((_vertex_array(colors, n, (3, 4), "colors"), 4))
            off["color"], k = k, k + 4
        has_tex = texture is not None and uv is not None
        if uv is not None:
            cols.append((_vertex_array(uv, n, (2,), "uv"), 2))
            off["uv"], k = k, k + 2
        tri_light = np.zeros((1, 2))
        if s_code != SHADING["unlit"]:
            if s_code == SHADING["flat"]:
                fn = transform_normals(face_normals(positions, tris), normal_matrix)
                tri_light = light_terms(fn, L, ambient, diffuse, specular, shininess)
            else:
                if normals is None:
                    raise RenderError(f"shading={shading!r} needs normals")
                nrm = transform_normals(_vertex_array(normals, n, (3,), "normals"), normal_matrix)
                if s_code == SHADING["gouraud"]:
                    cols.append((light_terms(nrm, L, ambient, diffuse, specular, shininess), 2))
                    off["light"], k = k, k + 2
                else:
                    cols.append((nrm, 3))
                    off["normal"], k = k, k + 3
        attrs = np.empty((n, k))  # filled block by block: no concatenated float64 copies first
        at = 0
        for block, width in cols:
            block = np.ascontiguousarray(block)
            over_ranges(lambda lo, hi: _copy_columns(lo, hi, block, attrs, at, width), n, run_count(n))
            at += width

        order = None
        if amode == ALPHA["BLEND"] and len(tris):
            # Back to front; stable so that ties keep submission order.
            order = np.argsort(-_depth_key(clip)[tris].mean(axis=1), kind="stable")
            tris = tris[order]
        clip2, attrs2, tris2, parent = clip_triangles(clip, attrs, tris, W, H)
        if order is not None:
            parent = order[parent]
        wv = window_coords(clip2, W, H)
        front_ccw = front != bool(model_det_negative)
        tile_start, tile_tris, swap, bbox = bin_triangles(tris2, wv.fx, wv.fy, W, H, cull_code, front_ccw)
        if self.depth_mode == DEPTH["reversed"]:
            with np.errstate(all="ignore"):
                dval = np.where(clip2[:, 3] > 0, -(clip2[:, 3] - clip2[:, 2]) / (2.0 * clip2[:, 3]), 0.0)
        else:
            dval = wv.z

        f_code = _pick(FILTERS, filter, "filter")
        if has_tex:
            tex, levels, lut = prepare_texture(texture, srgb=srgb_texture, mipmaps=f_code == FILTERS["trilinear"])
        else:
            tex, levels = np.zeros(1, np.uint32), np.array([[0, 1, 1]], np.int64)
            lut = np.zeros((2, 256))
        iopt = np.zeros(I.SIZE, np.int64)
        iopt[I.SHADING], iopt[I.INTERP] = s_code, _pick(INTERP, interpolation, "interpolation")
        iopt[I.DEPTH], iopt[I.ALPHA] = self.depth_mode, amode
        iopt[I.FILTER], iopt[I.WRAP_S], iopt[I.WRAP_T] = f_code, wrap_s, wrap_t
        iopt[I.OFF_COLOR], iopt[I.OFF_UV] = off["color"], off["uv"]
        iopt[I.OFF_NORMAL], iopt[I.OFF_LIGHT] = off["normal"], off["light"]
        iopt[I.HAS_TEX], iopt[I.WANT_UV] = has_tex, self.want_uv
        iopt[I.WANT_IDS], iopt[I.WANT_COUNT] = self.want_ids, self.want_count
        iopt[I.TILES_X], iopt[I.TILE] = (W + TILE - 1) // TILE, TILE
        iopt[I.SRGB_OUT] = self.srgb_output
        fopt = np.zeros(F.SIZE, np.float64)
        fopt[F.BASE:F.BASE + 4] = base
        fopt[F.LIGHT:F.LIGHT + 3] = L
        fopt[F.AMBIENT], fopt[F.DIFFUSE] = ambient, diffuse
        fopt[F.SPECULAR], fopt[F.SHININESS] = specular, shininess
        fopt[F.HALF:F.HALF + 3] = half_vector(L)
        fopt[F.CUTOFF] = alpha_cutoff
        raster_tiles(tile_start, tile_tris, tris2, parent, swap, bbox, wv.fx, wv.fy, wv.x,
                     wv.y, wv.z, wv.inv_w, np.ascontiguousarray(dval, np.float64), attrs2,
                     np.ascontiguousarray(tri_light, np.float64), tex, levels, lut, iopt, fopt,
                     self.color, self.out_lut, self.depth, self.zbuf, self.uv, self.ids,
                     self.count, _tile_order(len(tile_start) - 1))

    def frame(self, copy=True):
        """Draw the queued BLEND batches and resolve the buffers into a :class:`Frame`.

        Parameters
        ----------
        copy : bool
            Give the Frame copies (the default), so that later draws do not change it; False
            hands over the buffers themselves (for a framebuffer that is not drawn into again).

        Returns
        -------
        Frame
            Top row first.
        """
        queue = sorted(self._blend_queue, key=lambda e: (-e[0], e[1]))
        self._blend_queue = []
        with _threads(self.threads):
            for _, _, args, kw in queue:
                self._draw(*args, **kw)
        own = np.copy if copy else np.asarray
        raw = own(self.depth)
        if self.depth_mode == DEPTH["reversed"]:
            raw = -raw + np.float32(0.0)
        depth = raw if self.depth_mode == DEPTH["z"] else own(self.zbuf)
        return Frame(
            color=own(self.color),
            depth=depth,
            depth_raw=raw,
            uv=own(self.uv) if self.want_uv else None,
            ids=own(self.ids) if self.want_ids else None,
            count=own(self.count) if self.want_count else None,
        )

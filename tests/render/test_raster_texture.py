"""Textures (filters, wrap modes, sRGB) against a NumPy oracle; alpha modes; threads."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from PIL import Image

from animkit.render import Framebuffer, rasterize
from raster_scenes import icosphere, look_at, perspective

W, H = 41, 29
UV_LO, UV_HI = np.array([-1.3123, -0.7071]), np.array([2.1357, 1.9213])  # no texel edge on a centre
QUAD = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
IDX = np.array([[0, 1, 2], [0, 2, 3]])
# glTF uv: v grows downwards, so the top of the screen (y = 1) gets UV_LO[1].
QUAD_UV = np.array([[UV_LO[0], UV_HI[1]], [UV_HI[0], UV_HI[1]], [UV_HI[0], UV_LO[1]], [UV_LO[0], UV_LO[1]]])
TEX = np.random.default_rng(3).integers(0, 256, (5, 7, 4), dtype=np.uint8)


def _pixel_uv():
    # Identity mvp (w = 1): uv is exactly linear in the pixel centre position.
    x = (np.arange(W) + 0.5) / W
    y = (np.arange(H) + 0.5) / H  # image rows from the top
    U, V = np.meshgrid(UV_LO[0] + x * (UV_HI[0] - UV_LO[0]), UV_LO[1] + y * (UV_HI[1] - UV_LO[1]))
    return U, V


def _wrap_oracle(i, n, mode):
    # OpenGL 4.6 section 8.14.2, applied to texel indices.
    if mode == "repeat":
        return np.mod(i, n)
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    mirror = lambda a: np.where(a >= 0, a, -(1 + a))  # noqa: E731
    return (n - 1) - mirror(np.mod(i, 2 * n) - n)


def _sample_oracle(tex, U, V, filt, wrap):
    t = tex.astype(np.float64) / 255.0
    h, w = t.shape[:2]
    if filt == "nearest":
        i = _wrap_oracle(np.floor(U * w).astype(int), w, wrap)
        j = _wrap_oracle(np.floor(V * h).astype(int), h, wrap)
        return t[j, i]
    s, r = U * w - 0.5, V * h - 0.5
    i0, j0 = np.floor(s).astype(int), np.floor(r).astype(int)
    a, b = (s - i0)[..., None], (r - j0)[..., None]
    i1, j1 = _wrap_oracle(i0 + 1, w, wrap), _wrap_oracle(j0 + 1, h, wrap)
    i0, j0 = _wrap_oracle(i0, w, wrap), _wrap_oracle(j0, h, wrap)
    return ((1 - a) * (1 - b) * t[j0, i0] + a * (1 - b) * t[j0, i1]
            + (1 - a) * b * t[j1, i0] + a * b * t[j1, i1])


@pytest.mark.parametrize("filt", ["nearest", "linear"])
@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
def test_filter_and_wrap_match_numpy_oracle(filt, wrap):
    f = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=TEX, filter=filt, wrap=wrap)
    U, V = _pixel_uv()
    expected = np.rint(_sample_oracle(TEX, U, V, filt, wrap) * 255)
    diff = np.abs(f.color.astype(int) - expected)
    assert diff.max() <= (0 if filt == "nearest" else 1)


def test_per_axis_wrap_and_gltf_codes():
    f = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=TEX, wrap=(33071, 33648))
    U, V = _pixel_uv()
    t = TEX.astype(float) / 255
    i = _wrap_oracle(np.floor(U * 7).astype(int), 7, "clamp")
    j = _wrap_oracle(np.floor(V * 5).astype(int), 5, "mirror")
    np.testing.assert_array_equal(f.color, np.rint(t[j, i] * 255))


def test_texture_forms_pil_grey_rgb():
    rgb = TEX[:, :, :3]
    a = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=rgb).color
    b = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=Image.fromarray(rgb)).color
    np.testing.assert_array_equal(a, b)
    assert np.all(a[..., 3] == 255)
    g = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=TEX[:, :, 0]).color
    np.testing.assert_array_equal(g[..., 0], g[..., 2])


def test_colour_is_vertex_colour_times_base_times_texture():
    col = np.array([[1, 0.5, 0.25, 1], [1, 0.5, 0.25, 1], [1, 0.5, 0.25, 1], [1, 0.5, 0.25, 1]])
    base = (0.5, 1.0, 1.0, 0.8)
    f = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=TEX, colors=col, base_color=base)
    U, V = _pixel_uv()
    expected = _sample_oracle(TEX, U, V, "nearest", "repeat") * col[0] * base
    assert np.abs(f.color.astype(int) - np.rint(expected * 255)).max() <= 1
    u8 = rasterize(QUAD, IDX, np.eye(4), W, H, colors=(col * 255).astype(np.uint8)).color
    assert np.all(u8[..., 1] == 127)  # uint8 colours are byte / 255, stored back unchanged


def _srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def test_srgb_texture_decode_and_output_encode():
    lin = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=TEX, srgb_texture=True).color
    U, V = _pixel_uv()
    raw = _sample_oracle(TEX, U, V, "nearest", "repeat")
    expected = raw.copy()
    expected[..., :3] = _srgb_to_linear(raw[..., :3])
    assert np.abs(lin.astype(int) - np.rint(expected * 255)).max() <= 1
    # Decode then encode again is the identity on 8-bit values.
    both = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV, texture=TEX, srgb_texture=True,
                     srgb_output=True).color
    assert np.abs(both.astype(int) - np.rint(raw * 255)).max() <= 1


def test_alpha_mask_discards_below_cutoff():
    # Alpha = (x_ndc + 1) / 2 across the screen (w = 1: exact linear interpolation).
    col = np.array([[1, 1, 1, 0], [1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 1, 0]], float)
    f = rasterize(QUAD, IDX, np.eye(4), W, H, colors=col, alpha_mode="MASK", alpha_cutoff=0.25,
                  background=(0, 0, 1, 0.5))
    alpha = (np.arange(W) + 0.5) / W
    kept = np.broadcast_to(alpha >= 0.25, (H, W))
    np.testing.assert_array_equal(f.depth < 1, kept)
    assert np.all(f.color[kept] == 255)
    assert np.all(f.color[~kept] == [0, 0, 255, 128])
    opaque = rasterize(QUAD, IDX, np.eye(4), W, H, colors=col, alpha_mode="OPAQUE")
    assert np.all(opaque.color[..., 3] == 255)


def _quantize(x):
    return np.floor(np.clip(x, 0, 1) * 255 + 0.5)


def test_blend_batches_and_triangles_are_drawn_back_to_front_after_opaque():
    # Three translucent quads submitted front to back, in two batches; one opaque batch last.
    quads = [QUAD * 0.9 + [0, 0, z] for z in (-0.5, 0.0, 0.5)]  # z_ndc: first is nearest
    rgba = [(1, 0, 0, 0.5), (0, 1, 0, 0.5), (0, 0, 1, 0.5)]
    fb = Framebuffer(W, H, background=(0, 0, 0, 1))
    pos = np.concatenate(quads[:2])
    col = np.repeat(np.array(rgba[:2]), 4, axis=0)
    fb.draw(pos, np.concatenate([IDX, IDX + 4]), np.eye(4), colors=col, alpha_mode="BLEND")
    fb.draw(quads[2], IDX, np.eye(4), colors=np.tile(rgba[2], (4, 1)), alpha_mode="BLEND")
    # The opaque strip is nearer than the blue and green quads but behind the red one.
    strip = np.array([[-1, -0.2, -0.25], [1, -0.2, -0.25], [1, 0.2, -0.25], [-1, 0.2, -0.25]])
    fb.draw(strip, IDX, np.eye(4), colors=np.tile([1, 1, 1], (4, 1)))
    f = fb.frame()
    # Oracle: "over" in RGBA8, back to front: blue, green, red (mid-screen pixel, no strip).
    dst = np.array([0, 0, 0, 255.0])
    for c in (rgba[2], rgba[1], rgba[0]):
        a = c[3]
        dst = np.r_[_quantize(np.array(c[:3]) * a + dst[:3] / 255 * (1 - a)), _quantize(a + dst[3] / 255 * (1 - a))]
    np.testing.assert_array_equal(f.color[2, W // 2], dst)
    # Where the strip is: only red blends over the opaque white.
    exp = np.r_[_quantize(np.array([1, 0, 0]) * 0.5 + 1.0 * 0.5), 255]
    np.testing.assert_array_equal(f.color[H // 2, W // 2], exp)
    np.testing.assert_allclose(f.depth[H // 2, W // 2], 0.5 * -0.25 + 0.5)  # no depth writes from BLEND


def test_threads_one_and_two_give_identical_frames():
    v, fcs = icosphere(3)
    mvp = perspective(np.radians(45), 1.5, 0.1, 10) @ look_at((0.5, 0.3, 2.2), (0, 0, 0))
    kw = dict(normals=v, colors=np.abs(v), uv=v[:, :2] * 2, texture=TEX, filter="linear",
              return_ids=True, return_uv=True)
    w, h = 150, 100
    a = rasterize(v, fcs, mvp, w, h, threads=1, **kw)
    b = rasterize(v, fcs, mvp, w, h, threads=2, **kw)
    assert numba.get_num_threads() >= 1
    for name in ("color", "depth", "ids", "uv"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.ids > 0).sum() > 3000


def _mips_oracle(tex):
    # 2x2 box filter with rounding to 8 bits at every level (power-of-two sizes here).
    levels = [tex.astype(np.float64)]
    while levels[-1].shape[0] > 1:
        t = levels[-1]
        h, w = t.shape[:2]
        levels.append(np.rint(t.reshape(h // 2, 2, w // 2, 2, 4).mean(axis=(1, 3))))
    return [lv.astype(np.uint8) for lv in levels]


@pytest.mark.parametrize("size", [16, 24, 40])
def test_trilinear_blends_the_two_mip_levels_around_lod(size):
    # A 64x64 texture on a size x size screen quad, uv 0..1: rho = 64 / size texels per pixel.
    tex = np.random.default_rng(11).integers(0, 256, (64, 64, 4), dtype=np.uint8)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], float)
    f = rasterize(QUAD, IDX, np.eye(4), size, size, uv=uv, texture=tex, filter="trilinear")
    lod = np.log2(64 / size)
    l0 = int(np.floor(lod))
    frac = lod - l0
    mips = _mips_oracle(tex)
    x = (np.arange(size) + 0.5) / size
    U, V = np.meshgrid(x, x)
    c0 = _sample_oracle(mips[l0], U, V, "linear", "repeat")
    c1 = _sample_oracle(mips[l0 + 1], U, V, "linear", "repeat") if frac > 0 else c0
    expected = np.rint((c0 + frac * (c1 - c0)) * 255)
    assert np.abs(f.color.astype(int) - expected).max() <= 1


@pytest.mark.parametrize("size", [(211, 211), (37, 64), (5, 3)])
def test_mip_levels_of_any_size_sample_the_image_at_their_own_texel_centres(size):
    # A linear ramp in u and v (not sRGB): every level of a linear-filtered blit chain (how
    # Chromium's WebGL makes mipmaps, three.js's reference) is the same ramp at that level's
    # texel centres, to rounding.  A chain that drops an odd last column shifts it.
    from animkit.render.texture import prepare_texture

    h, w = size
    ramp = lambda u, v: 40.0 + 150.0 * u + 60.0 * v  # noqa: E731 (levels 0..255)
    tex = np.zeros((h, w, 4), np.uint8)
    tex[..., 0] = np.rint(ramp(*np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)))
    tex[..., 3] = 255
    texels, levels, _ = prepare_texture(tex, mipmaps=True)
    assert levels.shape[0] == int(np.log2(max(h, w))) + 1
    for off, lw, lh in levels[1:]:
        level = texels[off:off + lw * lh].reshape(lh, lw) & 0xFF
        # a rounded level is rounded again: |error| <= the 0.5 of each level's rounding so far
        u, v = np.meshgrid(np.clip((np.arange(lw) + 0.5) / lw, 0.5 / w, 1 - 0.5 / w),
                           np.clip((np.arange(lh) + 0.5) / lh, 0.5 / h, 1 - 0.5 / h))
        assert np.abs(level - ramp(u, v)).max() <= 0.5 * np.log2(max(w, h)) + 0.5


def test_trilinear_magnified_is_bilinear():
    a = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV * 0.2, texture=TEX, filter="trilinear").color
    b = rasterize(QUAD, IDX, np.eye(4), W, H, uv=QUAD_UV * 0.2, texture=TEX, filter="linear").color
    np.testing.assert_array_equal(a, b)

"""The deferred shading pass: one parallel sweep over the pixels of a visibility buffer.

Input is what the visibility pass leaves per sample, the global id of the visible triangle
(-1 for none), and the frame arrays of :mod:`animkit.render.scene_renderer`: every drawn
triangle's vertex indices, draw and edge planes (:func:`edge_planes`), every vertex's attributes (view-space
position, normal, tangent, bitangent, colour and one transformed UV per texture slot), the
material table of :mod:`animkit.render.binding`, the texture atlas and the lights.

Per pixel, each distinct triangle among its samples is shaded once at the pixel centre and
weighted by its sample count (multisampling), the samples are resolved in linear light, and
the result is sRGB-encoded and stored like a GL unorm8 store.  The stages of one shade, each a
small helper named after it:

    barycentrics (from the triangle's homogeneous edge planes, at the pixel and at its 2x2
    quad neighbours, so derivatives are the GPU's quad differences) -> surface (interpolated
    attributes, normal, geometric roughness) -> material (texture slots with analytic LOD)
    -> lighting (:mod:`animkit.render.brdf`) -> tone mapping -> store.

A BLEND layer (``blend=True``) is shaded the same way and blended onto the stored sRGB bytes
with ``src * a + dst * (1 - a)``, as three.js blends (on encoded values).

The material's layers beyond metallic-roughness (sheen, clear coat, ior and specular,
anisotropy, iridescence; transmission, volume and dispersion in the passes after the opaque
one) are helpers called in blocks that numba prunes while compiling for frames without them
(``layers`` or ``behind`` None), as it prunes the punctual lights' loop for studio frames
(``lights`` None) and the environment's code for the others (``env_spec`` None).

Compile time: no helper is inlined by numba (``inline="always"``), each is compiled once (LLVM
still inlines the small ones).  numba's IR inlining re-types the caller at every call site:
inlining them all cost 5x the cold compile time and was slower at run time too (register
pressure).  The shade itself is the body of the loop over a row's fragments
(:func:`_shade_fragments`), so a row makes one call with the frame arrays instead of one per
fragment; as a function of its own inlined there, it cost a fifth more cold compilation (numba
copies the inlined IR and runs the untyped passes on it again).  The one helper inlined is the
texture slots' loop (:func:`_sample_slots`), at its one site in the shade: an out-of-line call
passing the atlas and attribute arrays cost more than a nearest texel fetch.  The sampler they call (:func:`~.texture.footprint_gl`, where to
read, and :func:`~.texture.fetch_gl`, reading) is compiled once on its own (inlining it too
cost 1.2 s of cold compilation for 2-3% of WaterBottle's frame).  The helpers
that read arrays are compiled without numba's reference counting (``_nrt=False``: they never
allocate): otherwise every call increfs and decrefs each array argument atomically, which cost
more than an unlit shade.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import await_ahead, compile_ahead, helper, kernel
from .brdf import (DFG, DIELECTRIC_F0, MIN_ROUGHNESS, ambient_diffuse_weight, d_charlie, dfg_lookup, direct_terms,
                   fresnel_weight, iridescence_fresnel, reflected, schlick_to_f0, sheen_albedo, v_neubelt,
                   vd_anisotropic)
from .runs import over_chunks, run_count
from .texture import fetch_gl, footprint_gl
from .transmission import behind_sample, refracted_exit

__all__ = ["A", "LIGHT", "MODE", "HAS_NORMALS", "HAS_TANGENTS", "MIRRORED", "ORTHO", "GENERATED_TANGENTS",
           "edge_planes", "shade_ahead", "shade_pixels"]


# Columns of the per-vertex attribute array (class A below names them for Python callers): one
# UV pair per texture slot (binding.SLOTS, 18 slots) at the end.
# NumPy integers, not Python ints: numba types a helper's Python-int constant argument as a
# literal and compiles the helper once per distinct constant (_lerp was compiled 6 times).
_POS, _NORMAL, _TANGENT, _BITANGENT, _COLOR, _UV, _A_SIZE = (np.int64(c) for c in (0, 3, 6, 9, 12, 16, 52))
# Texture slots (binding.SLOTS) read with their alpha: base colour and sheen roughness.  How
# many slots a material samples: the 5 every lit material reads, then the sheen slots (5, 6),
# then the clear-coat slots (7, 8), the transmission slot (9), the specular slots (10, 11), the
# thickness slot (12), the clear coat's normal map (13), the anisotropy slot (14), the
# iridescence slots (15, 16) and the bump slot (17).
_BASE_SLOT, _SHEEN_ROUGHNESS_SLOT, _TRANSMISSION_SLOT, _SPECULAR_SLOT, _THICKNESS_SLOT = 0, 6, 9, 10, 12
_NORMAL_SLOT, _COAT_NORMAL_SLOT, _ANISOTROPY_SLOT = np.int64(2), np.int64(13), np.int64(14)
_IRIDESCENCE_SLOT, _BUMP_SLOT = 15, 17
_CORE_SLOTS, _SHEEN_SLOTS = 5, 7
# Columns of the light table.
_L_TYPE, _L_POS, _L_DIR, _L_COLOR, _L_RANGE, _L_SCALE, _L_OFFSET, _L_SIZE = 0, 1, 4, 7, 10, 11, 12, 13


class A:
    """Columns of the per-vertex attribute array."""

    POS, NORMAL, TANGENT, BITANGENT, COLOR, UV = _POS, _NORMAL, _TANGENT, _BITANGENT, _COLOR, _UV
    SIZE = _A_SIZE


class LIGHT:
    """Columns of the light table (view space): type 0 directional / 1 point / 2 spot,
    position, unit vector towards the light (directional) or along the spot, linear colour x
    intensity, range (0: infinite), spot angle scale and offset (KHR_lights_punctual)."""

    TYPE, POS, DIR, COLOR, RANGE, SCALE, OFFSET = _L_TYPE, _L_POS, _L_DIR, _L_COLOR, _L_RANGE, _L_SCALE, _L_OFFSET
    SIZE = _L_SIZE


#: Lighting codes of the kernel.
MODE = {"unlit": 0, "key": 1, "file": 2, "studio": 3}

#: Draw flags: NORMAL present, a tangent frame (the file's TANGENT or generated ones), a
#: mirroring model-view, an orthographic projection, tangents generated (not the file's).
HAS_NORMALS, HAS_TANGENTS, MIRRORED, ORTHO, GENERATED_TANGENTS = 1, 2, 4, 8, 16
_HAS_NORMALS, _HAS_TANGENTS, _MIRRORED, _ORTHO, _GENERATED = HAS_NORMALS, HAS_TANGENTS, MIRRORED, ORTHO, GENERATED_TANGENTS
_INV_PI = 1.0 / math.pi
_BAND = 8  # rows per scratch allocation of the shading pass


def edge_planes(tris, clip):
    """Per triangle, the homogeneous (x, y, w) edge planes the barycentrics are evaluated from.

    Parameters
    ----------
    tris : ndarray, shape (T, 3), int64
    clip : ndarray, shape (V, 4), float64
        OpenGL clip coordinates.

    Returns
    -------
    ndarray, shape (T, 10), float64
        ``(a_i, b_i, c_i)`` for i = 0, 1, 2 (``l_i = a_i xn + b_i yn + c_i`` at NDC (xn, yn): clip
        = sum b_i C_i projects to (xn, yn) iff b is proportional to adj(C) (xn, yn, 1)), then
        ``det C`` (its sign tells the front face).  Once per frame, not per shaded pixel.
    """
    out = np.empty((len(tris), 10))
    _edge_planes(tris, clip, out)
    return out


@kernel
def _edge_planes(tris, clip, out):
    # One loop over the triangles (NumPy's gather of clip[tris] and 30 column passes cost
    # more than the visibility pass on small frames).
    for t in range(tris.shape[0]):
        for i in range(3):
            j, k = tris[t, (i + 1) % 3], tris[t, (i + 2) % 3]
            out[t, 3 * i] = clip[j, 1] * clip[k, 3] - clip[j, 3] * clip[k, 1]
            out[t, 3 * i + 1] = clip[j, 3] * clip[k, 0] - clip[j, 0] * clip[k, 3]
            out[t, 3 * i + 2] = clip[j, 0] * clip[k, 1] - clip[j, 1] * clip[k, 0]
        v = tris[t, 0]
        out[t, 9] = clip[v, 0] * out[t, 0] + clip[v, 1] * out[t, 1] + clip[v, 3] * out[t, 2]


@kernel(_nrt=False)
def _bary(planes, t, xn, yn):
    """Perspective-correct barycentrics of triangle t at NDC (xn, yn) and ``det C``
    (:func:`edge_planes`)."""
    l0 = planes[t, 0] * xn + planes[t, 1] * yn + planes[t, 2]
    l1 = planes[t, 3] * xn + planes[t, 4] * yn + planes[t, 5]
    l2 = planes[t, 6] * xn + planes[t, 7] * yn + planes[t, 8]
    s = l0 + l1 + l2
    if s == 0.0:
        return 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0
    r = 1.0 / s  # one divide, not three (this runs 3 times per shaded fragment)
    return l0 * r, l1 * r, l2 * r, planes[t, 9]


@kernel(_nrt=False)
def _lerp(attrs, v0, v1, v2, b0, b1, b2, k):
    return b0 * attrs[v0, k] + b1 * attrs[v1, k] + b2 * attrs[v2, k]


@helper(_nrt=False)
def _lerp3(attrs, v0, v1, v2, b0, b1, b2, k):
    return (_lerp(attrs, v0, v1, v2, b0, b1, b2, k), _lerp(attrs, v0, v1, v2, b0, b1, b2, k + 1),
            _lerp(attrs, v0, v1, v2, b0, b1, b2, k + 2))


@helper
def _normalize(x, y, z):
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    r = 1.0 / n
    return x * r, y * r, z * r


@helper(_nrt=False)
def _unit_lerp3(attrs, v0, v1, v2, b0, b1, b2, k):
    x, y, z = _lerp3(attrs, v0, v1, v2, b0, b1, b2, k)
    return _normalize(x, y, z)


@helper(_nrt=False)
def _same_normal(attrs, v0, v1, v2):
    """Whether the three vertices' normals are equal."""
    return (attrs[v0, _NORMAL] == attrs[v1, _NORMAL] and attrs[v0, _NORMAL] == attrs[v2, _NORMAL]
            and attrs[v0, _NORMAL + 1] == attrs[v1, _NORMAL + 1] and attrs[v0, _NORMAL + 1] == attrs[v2, _NORMAL + 1]
            and attrs[v0, _NORMAL + 2] == attrs[v1, _NORMAL + 2] and attrs[v0, _NORMAL + 2] == attrs[v2, _NORMAL + 2])


@helper
def _sat(x):
    return min(max(x, 0.0), 1.0)


@helper(_nrt=False)
def _slot_coords(attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, slot, with_derivatives, coord):
    """Interpolate slot's UV (and, when asked, its quad derivatives) into coord[slot]: u, v,
    du/dx, dv/dx, du/dy, dv/dy, then what is there (-1 nothing yet, 0 the UV, 1 both)."""
    k = _UV + 2 * slot
    if coord[slot, 6] < 0.0:
        coord[slot, 0] = _lerp(attrs, v0, v1, v2, b0, b1, b2, k)
        coord[slot, 1] = _lerp(attrs, v0, v1, v2, b0, b1, b2, k + 1)
        coord[slot, 6] = 0.0
    if with_derivatives and coord[slot, 6] == 0.0:
        coord[slot, 2] = _lerp(attrs, v0, v1, v2, dx0, dx1, dx2, k)
        coord[slot, 3] = _lerp(attrs, v0, v1, v2, dx0, dx1, dx2, k + 1)
        coord[slot, 4] = _lerp(attrs, v0, v1, v2, dy0, dy1, dy2, k)
        coord[slot, 5] = _lerp(attrs, v0, v1, v2, dy0, dy1, dy2, k + 1)
        coord[slot, 6] = 1.0


@helper(_nrt=False)
def _slot_lod(coord, c, w, h):
    """log2 of the larger quad derivative length, in texels of a w x h level 0 (-1 for none),
    of the coordinates in coord[c]; kept in coord[c, 7:10] for slots of the same size."""
    if coord[c, 7] == w and coord[c, 8] == h:
        return coord[c, 9]
    dudx, dvdx, dudy, dvdy = coord[c, 2], coord[c, 3], coord[c, 4], coord[c, 5]
    rho2 = max((dudx * w) ** 2 + (dvdx * h) ** 2, (dudy * w) ** 2 + (dvdy * h) ** 2)
    lod = 0.5 * math.log2(rho2) if rho2 > 0.0 else -1.0
    coord[c, 7], coord[c, 8], coord[c, 9] = w, h, lod
    return lod


@helper(_nrt=False)
def _needs_lod(tex_rec, r):
    """Whether record r's sampler picks a level or a filter by LOD (several levels, or
    different min and mag filters): with one level and one filter the derivatives and log2 are
    skipped."""
    return tex_rec[r, 7] != 0 or tex_rec[r, 5] != tex_rec[r, 6]


@helper(_nrt=False, inline="always")
def _sample_slots(mi, lit, n_sampled, mat_tex, tex_rec, texels, levels, luts, attrs, v0, v1, v2, b0, b1, b2, dx0,
                  dx1, dx2, dy0, dy1, dy2, coord, taps, weights, out):
    """Sample the first n_sampled texture slots of material mi into out[slot] (RGBA; white for
    an empty slot), each with the LOD of its UV derivatives.  Without lighting only the base
    colour is needed.
    With n slots, slots that share coordinates (``mat_tex[mi, n + slot]``) interpolate them, and
    their derivatives and LOD for one texture size, once (coord is (n, 10) scratch); slots that
    also share level sizes and sampler (``mat_tex[mi, 2 n + slot]``: the first of them) read
    their texels at the same places, found once
    (:func:`~.texture.footprint_gl` into the (n, 10) and (n, 5) scratch ``taps`` and
    ``weights``).  One loop, so the inlined sampler exists once."""
    n = out.shape[0]
    for slot in range(n_sampled):
        coord[slot, 6], coord[slot, 7] = -1.0, -1.0
    for slot in range(n_sampled):
        r = mat_tex[mi, slot]
        if r == -1 or (slot > 0 and not lit):
            out[slot, 0] = out[slot, 1] = out[slot, 2] = out[slot, 3] = 1.0
            continue
        if r < -1:
            # The same texture at the same coordinates as an earlier slot (occlusion packed
            # with metallic-roughness, say): reuse that sample.
            j = -r - 2
            out[slot, 0], out[slot, 1], out[slot, 2], out[slot, 3] = out[j, 0], out[j, 1], out[j, 2], out[j, 3]
            continue
        lv0 = tex_rec[r, 0]
        f = mat_tex[mi, 2 * n + slot]
        if f == slot:
            c = mat_tex[mi, n + slot]
            needs_lod = _needs_lod(tex_rec, r)
            _slot_coords(attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, c, needs_lod, coord)
            lod = _slot_lod(coord, c, levels[lv0, 1], levels[lv0, 2]) if needs_lod else -1.0
            footprint_gl(levels, lv0, tex_rec[r, 1], coord[c, 0], coord[c, 1], lod, tex_rec[r, 5] != 0,
                         tex_rec[r, 6] != 0, tex_rec[r, 7], tex_rec[r, 3], tex_rec[r, 4], taps[slot], weights[slot])
        out[slot, 0], out[slot, 1], out[slot, 2], out[slot, 3] = fetch_gl(
            texels, levels[lv0, 0], luts[tex_rec[r, 2]], taps[f], weights[f],
            slot == _BASE_SLOT or slot == _SHEEN_ROUGHNESS_SLOT or slot == _SPECULAR_SLOT)


@helper
def _tonemap_neutral(r, g, b):
    """Khronos PBR Neutral tone mapping (the reference GLSL of the Khronos PBR Neutral spec)."""
    start, desat = 0.8 - 0.04, 0.15
    x = min(r, g, b)
    offset = x - 6.25 * x * x if x < 0.08 else 0.04
    r, g, b = r - offset, g - offset, b - offset
    peak = max(r, g, b)
    if peak < start:
        return r, g, b
    d = 1.0 - start
    new_peak = 1.0 - d * d / (peak + d - start)
    scale = new_peak / peak
    r, g, b = r * scale, g * scale, b * scale
    gg = 1.0 - 1.0 / (desat * (peak - new_peak) + 1.0)
    return r + (new_peak - r) * gg, g + (new_peak - g) * gg, b + (new_peak - b) * gg


@helper
def _oct_texels(n, x, y, z):
    """The 2x2 texels and bilinear weights of an n x n octahedral map along world (x, y, z)
    (:func:`animkit.render.environment.direction_of`; clamped at the square's edges)."""
    s = abs(x) + abs(y) + abs(z)
    a, b = x / s, z / s
    if y < 0.0:
        a, b = (1.0 - abs(b)) * (1.0 if a >= 0.0 else -1.0), (1.0 - abs(a)) * (1.0 if b >= 0.0 else -1.0)
    fu = min(max((a * 0.5 + 0.5) * n - 0.5, 0.0), n - 1.0)
    fv = min(max((b * 0.5 + 0.5) * n - 0.5, 0.0), n - 1.0)
    i0, j0 = int(fu), int(fv)
    i1, j1 = min(i0 + 1, n - 1), min(j0 + 1, n - 1)
    wa, wb = fu - i0, fv - j0
    return i0, i1, j0, j1, (1 - wa) * (1 - wb), wa * (1 - wb), (1 - wa) * wb, wa * wb


@helper(_nrt=False)
def _env_texels(env, i0, i1, j0, j1, w00, w10, w01, w11):
    """Bilinear blend of the texels :func:`_oct_texels` picked, in one (n, n, 3) level."""
    out0 = w00 * env[j0, i0, 0] + w10 * env[j0, i1, 0] + w01 * env[j1, i0, 0] + w11 * env[j1, i1, 0]
    out1 = w00 * env[j0, i0, 1] + w10 * env[j0, i1, 1] + w01 * env[j1, i0, 1] + w11 * env[j1, i1, 1]
    out2 = w00 * env[j0, i0, 2] + w10 * env[j0, i1, 2] + w01 * env[j1, i0, 2] + w11 * env[j1, i1, 2]
    return out0, out1, out2


@kernel(_nrt=False)
def _env(env, x, y, z):
    """Bilinear lookup of one (n, n, 3) octahedral environment level along world (x, y, z)."""
    i0, i1, j0, j1, w00, w10, w01, w11 = _oct_texels(env.shape[0], x, y, z)
    return _env_texels(env, i0, i1, j0, j1, w00, w10, w01, w11)


@kernel(_nrt=False)
def _sh_irradiance(sh, x, y, z):
    """Irradiance along world (x, y, z) from 9 spherical-harmonic coefficients per channel
    (:func:`animkit.render.environment.irradiance_sh`)."""
    r = g = b = 0.0
    for k in range(9):
        if k == 0:
            y_k = 0.282095
        elif k == 1:
            y_k = 0.488603 * y
        elif k == 2:
            y_k = 0.488603 * z
        elif k == 3:
            y_k = 0.488603 * x
        elif k == 4:
            y_k = 1.092548 * x * y
        elif k == 5:
            y_k = 1.092548 * y * z
        elif k == 6:
            y_k = 0.315392 * (3.0 * z * z - 1.0)
        elif k == 7:
            y_k = 1.092548 * x * z
        else:
            y_k = 0.546274 * (x * x - y * y)
        r += sh[k, 0] * y_k
        g += sh[k, 1] * y_k
        b += sh[k, 2] * y_k
    return r, g, b


@helper(_nrt=False)
def _derivative_frame(attrs, v0, v1, v2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, k):
    """three r187's getTangentFrame: tangent and bitangent from the quad derivatives of the
    view-space position (q0, q1) and of the normal map's UV (st0, st1; attribute columns k and
    k + 1), around normal n."""
    q0x, q0y, q0z = _lerp3(attrs, v0, v1, v2, dx0, dx1, dx2, _POS)
    q1x, q1y, q1z = _lerp3(attrs, v0, v1, v2, dy0, dy1, dy2, _POS)
    s0, t0 = _lerp(attrs, v0, v1, v2, dx0, dx1, dx2, k), _lerp(attrs, v0, v1, v2, dx0, dx1, dx2, k + 1)
    s1, t1 = _lerp(attrs, v0, v1, v2, dy0, dy1, dy2, k), _lerp(attrs, v0, v1, v2, dy0, dy1, dy2, k + 1)
    # q1perp = cross(q1, n), q0perp = cross(n, q0)
    ax, ay, az = q1y * nz - q1z * ny, q1z * nx - q1x * nz, q1x * ny - q1y * nx
    bx, by, bz = ny * q0z - nz * q0y, nz * q0x - nx * q0z, nx * q0y - ny * q0x
    tx, ty, tz = ax * s0 + bx * s1, ay * s0 + by * s1, az * s0 + bz * s1
    ux, uy, uz = ax * t0 + bx * t1, ay * t0 + by * t1, az * t0 + bz * t1
    det = max(tx * tx + ty * ty + tz * tz, ux * ux + uy * uy + uz * uz)
    scale = 0.0 if det == 0.0 else 1.0 / math.sqrt(det)
    return tx * scale, ty * scale, tz * scale, ux * scale, uy * scale, uz * scale


@helper(_nrt=False)
def _normal_mapped(attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, fd, r, g, b, scale,
                   derivative_frame, uv):
    """The normal n perturbed by a tangent-space normal map's texel (r, g, b) with its scale:
    ``normalize(fd (T m.x + B m.y) + n m.z)``, ``m = (2 rgb - 1) (scale, scale, 1)``, the frame
    (T, B) the file's (or generated) tangents, or with ``derivative_frame`` three's
    getTangentFrame on the map's UV columns ``uv`` (GLTFLoader then negates the scale's y)."""
    mx, my, mz = (2.0 * r - 1.0) * scale, (2.0 * g - 1.0) * scale, 2.0 * b - 1.0
    if derivative_frame:
        ttx, tty, ttz, bbx, bby, bbz = _derivative_frame(attrs, v0, v1, v2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz,
                                                         uv)
        my = -my
    else:
        ttx, tty, ttz = _unit_lerp3(attrs, v0, v1, v2, b0, b1, b2, _TANGENT)
        bbx, bby, bbz = _unit_lerp3(attrs, v0, v1, v2, b0, b1, b2, _BITANGENT)
    return _normalize(fd * (ttx * mx + bbx * my) + nx * mz, fd * (tty * mx + bby * my) + ny * mz,
                      fd * (ttz * mx + bbz * my) + nz * mz)


@helper(_nrt=False)
def _bump_height(texels, levels, luts, tex_rec, r, u, v, lod, taps, weights):
    """R of atlas record r at (u, v) with the given LOD (taps and weights: scratch rows)."""
    lv0 = tex_rec[r, 0]
    footprint_gl(levels, lv0, tex_rec[r, 1], u, v, lod, tex_rec[r, 5] != 0, tex_rec[r, 6] != 0, tex_rec[r, 7],
                 tex_rec[r, 3], tex_rec[r, 4], taps, weights)
    return fetch_gl(texels, levels[lv0, 0], luts[tex_rec[r, 2]], taps, weights, False)[0]


@helper(_nrt=False)
def _bumped(layers, mat_tex, mi, tex, tex_rec, texels, levels, luts, coord, taps, weights, attrs, v0, v1, v2, b0, b1,
            b2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, fd):
    """EXT_materials_bump as three r187 bumps a normal (bumpmap_pars_fragment): the height
    (the bump texture's R x the factor) at the pixel and at its UV plus each quad derivative
    of the UV, at the pixel's LOD (dHdxy_fwd); the normal n tilted against the gradient in
    the frame of the view-space position's quad derivatives (perturbNormalArb, fd the face
    direction)."""
    n = mat_tex.shape[1] // 3
    c = mat_tex[mi, n + _BUMP_SLOT]
    r = mat_tex[mi, _BUMP_SLOT]
    if r < -1:
        r = mat_tex[mi, -r - 2]  # the record of the slot whose sample it shares
    _slot_coords(attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, c, True, coord)
    lv0 = tex_rec[r, 0]
    lod = _slot_lod(coord, c, levels[lv0, 1], levels[lv0, 2]) if _needs_lod(tex_rec, r) else -1.0
    scale = layers[mi, 41]
    u, v = coord[c, 0], coord[c, 1]
    h = scale * tex[_BUMP_SLOT, 0]
    hx = scale * _bump_height(texels, levels, luts, tex_rec, r, u + coord[c, 2], v + coord[c, 3], lod,
                              taps[_BUMP_SLOT], weights[_BUMP_SLOT]) - h
    hy = scale * _bump_height(texels, levels, luts, tex_rec, r, u + coord[c, 4], v + coord[c, 5], lod,
                              taps[_BUMP_SLOT], weights[_BUMP_SLOT]) - h
    qx, qy, qz = _lerp3(attrs, v0, v1, v2, dx0, dx1, dx2, _POS)
    sxx, sxy, sxz = _normalize(qx, qy, qz)
    qx, qy, qz = _lerp3(attrs, v0, v1, v2, dy0, dy1, dy2, _POS)
    syx, syy, syz = _normalize(qx, qy, qz)
    r1x, r1y, r1z = syy * nz - syz * ny, syz * nx - syx * nz, syx * ny - syy * nx  # cross(sigma_y, n)
    r2x, r2y, r2z = ny * sxz - nz * sxy, nz * sxx - nx * sxz, nx * sxy - ny * sxx  # cross(n, sigma_x)
    det = (sxx * r1x + sxy * r1y + sxz * r1z) * fd
    sign = 1.0 if det > 0.0 else (-1.0 if det < 0.0 else 0.0)
    a = abs(det)
    return _normalize(a * nx - sign * (hx * r1x + hy * r2x), a * ny - sign * (hx * r1y + hy * r2y),
                      a * nz - sign * (hx * r1z + hy * r2z))


@helper(_nrt=False)
def _layers(layers, mi, tex, sheen, coat, nv, geo, ccx, ccy, ccz, vx, vy, vz):
    """The sheen (KHR_materials_sheen) and clear coat (KHR_materials_clearcoat; f0 0.04, f90 1)
    of material mi: whether it has a sheen, its colour (3), largest channel, roughness and
    albedo along v, then the coat's strength, roughness and n.v on its normal cc (zeros for a
    layer the material has not).  Out of line: only frames with such materials call it."""
    scr = scg = scb = s_max = s_rough = albedo_v = clearcoat = cc_rough = cc_nv = 0.0
    if sheen:
        scr, scg, scb = layers[mi, 15] * tex[5, 0], layers[mi, 16] * tex[5, 1], layers[mi, 17] * tex[5, 2]
        s_max = max(scr, scg, scb)
        sheen = s_max > 0.0  # the colour texture can be black
        # three clamps the factor to [1e-4, 1] before the texture scales it; so does the
        # product here (a roughness of 0 has no Charlie lobe to evaluate).
        s_rough = max(min(max(layers[mi, 18], 1e-4), 1.0) * tex[6, 3], 1e-4)
        albedo_v = sheen_albedo(nv, s_rough)
    if coat:
        clearcoat = _sat(layers[mi, 19] * tex[7, 0])
        cc_rough = min(max(layers[mi, 20] * tex[8, 1], 0.045) + geo, 1.0)
        cc_nv = _sat(ccx * vx + ccy * vy + ccz * vz)
    return sheen, scr, scg, scb, s_max, s_rough, albedo_v, clearcoat, cc_rough, cc_nv


@helper(_nrt=False)
def _specular(layers, mat_tex, mi, tex):
    """The dielectric's reflectance at normal incidence per channel and at grazing incidence
    before the metal mix (three's ``specularColor`` and ``specularIntensityFactor``):
    ``min(F0(ior) S_c T_c, 1) S T_a`` and ``S T_a`` for the specular colour S_c, factor S and
    their textures T (KHR_materials_ior, KHR_materials_specular).  The slots are read only when
    the material has their textures (only then were they sampled)."""
    strength = layers[mi, 24]
    if mat_tex[mi, _SPECULAR_SLOT] != -1:
        strength *= tex[_SPECULAR_SLOT, 3]
    f0r, f0g, f0b = layers[mi, 23] * layers[mi, 25], layers[mi, 23] * layers[mi, 26], layers[mi, 23] * layers[mi, 27]
    if mat_tex[mi, _SPECULAR_SLOT + 1] != -1:
        c = _SPECULAR_SLOT + 1
        f0r, f0g, f0b = f0r * tex[c, 0], f0g * tex[c, 1], f0b * tex[c, 2]
    return min(f0r, 1.0) * strength, min(f0g, 1.0) * strength, min(f0b, 1.0) * strength, strength


@helper(_nrt=False)
def _transmitted(behind, mat_f, mi, tex, d, x, y, px, py, pz, nx, ny, nz, vx, vy, vz, rot, rough, cr, cg, cb, metal,
                 f0r, f0g, f0b, f90, fa, fb):
    """The diffuse layer's share ``1 - t`` and the light transmitted through material mi at
    view-space point p (window coordinates (x, y)), ``t (1 - F) c_diff A T`` per channel: T
    what lies behind and A its tint (:func:`_seen_through`), F the split-sum Fresnel (three's
    transmission_fragment).  With KHR_materials_dispersion each channel is refracted with
    an ior of its own, ``ior + (k - 1) (ior - 1) dispersion / 40`` for channel k, as three
    r187 spreads them (transmission_pars_fragment)."""
    tr = mat_f[mi, 21] * tex[_TRANSMISSION_SLOT, 0]
    ior = mat_f[mi, 22]
    thick = mat_f[mi, 28] * tex[_THICKNESS_SLOT, 1]
    spread = (ior - 1.0) * 0.025 * mat_f[mi, 34]
    if spread == 0.0:
        ar, ag, ab, br, bg, bb = _seen_through(behind, mat_f, mi, d, x, y, px, py, pz, nx, ny, nz, vx, vy, vz, rot,
                                               rough, ior, thick)
    else:
        seen = _seen_through(behind, mat_f, mi, d, x, y, px, py, pz, nx, ny, nz, vx, vy, vz, rot, rough,
                             ior - spread, thick)
        ar, br = seen[0], seen[3]
        seen = _seen_through(behind, mat_f, mi, d, x, y, px, py, pz, nx, ny, nz, vx, vy, vz, rot, rough, ior, thick)
        ag, bg = seen[1], seen[4]
        seen = _seen_through(behind, mat_f, mi, d, x, y, px, py, pz, nx, ny, nz, vx, vy, vz, rot, rough,
                             ior + spread, thick)
        ab, bb = seen[2], seen[5]
    return (1.0 - tr, tr * (1.0 - (f0r * fa + f90 * fb)) * cr * (1.0 - metal) * ar * br,
            tr * (1.0 - (f0g * fa + f90 * fb)) * cg * (1.0 - metal) * ag * bg,
            tr * (1.0 - (f0b * fa + f90 * fb)) * cb * (1.0 - metal) * ab * bb)


@helper(_nrt=False)
def _seen_through(behind, mat_f, mi, d, x, y, px, py, pz, nx, ny, nz, vx, vy, vz, rot, rough, ior, thick):
    """What lies behind (:mod:`.transmission`) material mi at view-space point p, refracted
    with ``ior``: read where the refracted ray leaves a volume of thickness ``thick``
    (KHR_materials_volume) and tinted by Beer's law along it, or behind the pixel itself (x, y)
    for a thin surface, blurred by the roughness as three scales it for the ior
    (applyIorToRoughness: none at ior 1, all of it from 1.5 on).  Returns the tint, then what
    is behind, linear RGB each."""
    ar = ag = ab = 1.0
    if thick > 0.0:
        x, y, dist = refracted_exit(behind[2], behind[3][d], rot, px, py, pz, nx, ny, nz, vx, vy, vz, ior, thick)
        if not math.isinf(mat_f[mi, 29]):
            k = dist / mat_f[mi, 29]
            ar, ag, ab = mat_f[mi, 30] ** k, mat_f[mi, 31] ** k, mat_f[mi, 32] ** k
    br, bg, bb = behind_sample(behind, x, y, rough * min(max(2.0 * ior - 2.0, 0.0), 1.0))
    return ar, ag, ab, br, bg, bb


@helper(_nrt=False)
def _iridescence(layers, mat_tex, mi, tex, nv, sdr, sdg, sdb, cr, cg, cb, metal, f0r, f0g, f0b, three):
    """KHR_materials_iridescence as three r187 sets it up (lights_fragment_begin): the film's
    share ``t`` (factor x texture R; 0 where the thickness is 0), its Fresnel
    ``mix(F_d, F_m, metallic)`` for the lights, with F_d and F_m the film over the dielectric's
    F0 and over the base colour (:func:`~.brdf.iridescence_fresnel` at n.v), and the F0s it
    gives the split-sum terms, ``mix(F0, schlick_to_f0(F_film), t)``: the dielectric's (for
    the ambient light's diffuse share) and the layer's (for the environment).  The thickness is
    the maximum, or between minimum and maximum by the thickness texture's G."""
    t = layers[mi, 37]
    if mat_tex[mi, _IRIDESCENCE_SLOT] != -1:
        t *= tex[_IRIDESCENCE_SLOT, 0]
    lo, hi = layers[mi, 39], layers[mi, 40]
    thickness = hi
    if mat_tex[mi, _IRIDESCENCE_SLOT + 1] != -1:
        thickness = (hi - lo) * tex[_IRIDESCENCE_SLOT + 1, 1] + lo
    t = 0.0 if thickness == 0.0 else min(max(t, 0.0), 1.0)
    if t <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, sdr, sdg, sdb, f0r, f0g, f0b
    ior = layers[mi, 38]
    dr, dg, db = iridescence_fresnel(ior, nv, thickness, sdr, sdg, sdb, three)
    mr, mg, mb = iridescence_fresnel(ior, nv, thickness, cr, cg, cb, three)
    # the F0s: the dielectric's, then the layer's (the dielectric's and the metal's mixed)
    edr, edg, edb = schlick_to_f0(dr, 1.0, nv), schlick_to_f0(dg, 1.0, nv), schlick_to_f0(db, 1.0, nv)
    emr, emg, emb = schlick_to_f0(mr, 1.0, nv), schlick_to_f0(mg, 1.0, nv), schlick_to_f0(mb, 1.0, nv)
    elr, elg, elb = edr + (emr - edr) * metal, edg + (emg - edg) * metal, edb + (emb - edb) * metal
    return (t, dr + (mr - dr) * metal, dg + (mg - dg) * metal, db + (mb - db) * metal,
            sdr + (edr - sdr) * t, sdg + (edg - sdg) * t, sdb + (edb - sdb) * t,
            f0r + (elr - f0r) * t, f0g + (elg - f0g) * t, f0b + (elb - f0b) * t)


@helper(_nrt=False)
def _anisotropy(layers, mat_tex, mi, tex, attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, fd,
                rough, derivative_frame, flags):
    """KHR_materials_anisotropy as three r187 sets it up (lights_physical_fragment): the
    strength ``a``, the roughness along the anisotropy ``alpha_T = mix(rough^2, 1, a^2)``, and
    its tangent and bitangent in view space, ``T' = T d.x + B d.y``, ``B' = B d.x - T d.y``.

    The direction d is the factor's, strength x (cos, sin) of the rotation, turned and scaled
    by the texture's ``normalize(2 rg - 1) b``.  (T, B) is three's tbn around the unperturbed
    normal n: the file's (or generated) tangents, or where key mode or a missing TANGENT asks
    for it the derivative frame (:func:`_derivative_frame`) of the normal map's UV (else the
    clear coat's normal map's, the anisotropy texture's or the base colour's, for three's
    vUv), each times the face direction fd.
    """
    ax, ay = layers[mi, 35], layers[mi, 36]
    if mat_tex[mi, _ANISOTROPY_SLOT] != -1:
        px, py = 2.0 * tex[_ANISOTROPY_SLOT, 0] - 1.0, 2.0 * tex[_ANISOTROPY_SLOT, 1] - 1.0
        k = px * px + py * py
        k = 0.0 if k == 0.0 else tex[_ANISOTROPY_SLOT, 2] / math.sqrt(k)
        px, py = px * k, py * k
        ax, ay = ax * px - ay * py, ay * px + ax * py
    a = math.sqrt(ax * ax + ay * ay)
    if a == 0.0:
        ax, ay = 1.0, 0.0
    else:
        ax, ay = ax / a, ay / a
        a = min(a, 1.0)
    r2 = rough * rough
    alpha_t = r2 + (1.0 - r2) * a * a
    if derivative_frame or flags & _HAS_TANGENTS == 0:
        uv = _UV + 2 * _BASE_SLOT
        for slot in (_NORMAL_SLOT, _COAT_NORMAL_SLOT, _ANISOTROPY_SLOT):
            if mat_tex[mi, slot] != -1:
                uv = _UV + 2 * slot
                break
        tx, ty, tz, bx, by, bz = _derivative_frame(attrs, v0, v1, v2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, uv)
    else:
        tx, ty, tz = _unit_lerp3(attrs, v0, v1, v2, b0, b1, b2, _TANGENT)
        bx, by, bz = _unit_lerp3(attrs, v0, v1, v2, b0, b1, b2, _BITANGENT)
    tx, ty, tz, bx, by, bz = tx * fd, ty * fd, tz * fd, bx * fd, by * fd, bz * fd
    return (a, alpha_t, tx * ax + bx * ay, ty * ax + by * ay, tz * ax + bz * ay, bx * ax - tx * ay, by * ax - ty * ay,
            bz * ax - tz * ay)


@helper
def _bent_normal(nx, ny, nz, vx, vy, vz, bx, by, bz, aniso, rough):
    """The normal the environment is read along for an anisotropic surface (three's
    getIBLAnisotropyRadiance, after Filament): the normal of the plane of the anisotropy's
    bitangent b and the view, ``normalize(cross(cross(b, v), b))``, mixed back towards n by
    ``(1 - a (1 - rough))^4``."""
    cx, cy, cz = by * vz - bz * vy, bz * vx - bx * vz, bx * vy - by * vx
    ex, ey, ez = _normalize(cy * bz - cz * by, cz * bx - cx * bz, cx * by - cy * bx)
    w = (1.0 - aniso * (1.0 - rough)) ** 4
    return _normalize(ex + (nx - ex) * w, ey + (ny - ey) * w, ez + (nz - ez) * w)


@helper
def _coat_direct(cc_nl, cc_nv, ccx, ccy, ccz, hx, hy, hz, vh, cc_rough, three):
    """The coat's reflection of a light of unit irradiance along its normal: F(0.04, 1, v.h) V D
    n.l (0 when the light is below the coat)."""
    if cc_nl <= 0.0:
        return 0.0
    vd, s = direct_terms(cc_nl, cc_nv, _sat(ccx * hx + ccy * hy + ccz * hz), vh, cc_rough, three)
    return cc_nl * (DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * s) * vd


@helper
def _sheen_direct(sheen, e, s_rough, s_max, albedo_v, nl, nv, nh):
    """(the sheen's reflection per unit sheen colour, the base layer's irradiance) for one
    light of irradiance e: ``e D_Charlie V_Neubelt`` and e scaled by
    ``1 - max(C_s) max(albedo(n.v), albedo(n.l))`` (0 and e without a sheen)."""
    if not sheen:
        return 0.0, e
    return e * d_charlie(s_rough, nh) * v_neubelt(nv, nl), e * (1.0 - s_max * max(albedo_v, sheen_albedo(nl, s_rough)))


@helper
def _coat_split_sum(cc_rough, cc_nv):
    """The coat's share of prefiltered radiance: ``0.04 A + B`` of the DFG table."""
    fa, fb = dfg_lookup(DFG, cc_rough, cc_nv)
    return DIELECTRIC_F0 * fa + fb


@helper(_nrt=False)
def _shade_fragments(n_frags, frag_tri, frag_px, py, W, H, tris, tri_draw, planes, attrs, draws, mat_f, layers, behind,
                     mat_tex, tex_rec, texels, levels, luts, lights, ambient, mode, env_spec, env_diffuse, env_rot,
                     coord, taps, weights, irr, tex, rgba):
    """Linear RGBA (into rgba[f]) of fragment f = triangle frag_tri[f] at pixel (frag_px[f], py)
    (GL window, row 0 at the bottom), for the n_frags fragments of one row; with n texture
    slots, tex (n, 4), coord (n, 10), taps (n, 10) and weights (n, 5) are scratch for the
    texture samples, their coordinates and where they read (:func:`_sample_slots`), irr (6,)
    the last world normal and its irradiance (studio; NaN at first, so the first normal
    misses).  One call per row, not per fragment: an out-of-line call with this many array
    arguments costs more than an unlit shade.  The loop's body is one shade, in stages."""
    for k in range(n_frags):
        t, px = frag_tri[k], frag_px[k]
        v0, v1, v2 = tris[t, 0], tris[t, 1], tris[t, 2]
        d = tri_draw[t]
        mi, flags = draws[d, 0], draws[d, 1]
        # -- barycentrics at the pixel and at its partners in the 2x2 quad (x and y) --
        # The quad difference is the one between the quad's two columns (rows): the pixel itself
        # is one of them, so 3 evaluations give the value and both derivatives.
        sx, sy = 2.0 / W, 2.0 / H
        xn, yn = (px + 0.5) * sx - 1.0, (py + 0.5) * sy - 1.0
        b0, b1, b2, det = _bary(planes, t, xn, yn)
        xp0, xp1, xp2, _ = _bary(planes, t, ((px ^ 1) + 0.5) * sx - 1.0, yn)
        yp0, yp1, yp2, _ = _bary(planes, t, xn, ((py ^ 1) + 0.5) * sy - 1.0)
        ox, oy = 1.0 - 2.0 * (px & 1), 1.0 - 2.0 * (py & 1)  # +1: the partner is right of (above) the pixel
        dx0, dx1, dx2 = ox * (xp0 - b0), ox * (xp1 - b1), ox * (xp2 - b2)
        dy0, dy1, dy2 = oy * (yp0 - b0), oy * (yp1 - b1), oy * (yp2 - b2)
        front = (det > 0.0) != ((flags & _MIRRORED) != 0)
        double = mat_f[mi, 14] != 0.0
        fd = 1.0 if (front or not double) else -1.0
        # -- material: texture slots, base colour --
        lit = not (mode == 0 or mat_f[mi, 13] != 0.0)
        # The sheen, clear-coat and specular slots are sampled (and read) only for materials with a
        # sheen colour, a clear coat or specular textures.  A frame without sheen, coat, ior or
        # specular passes layers=None: numba then prunes every `layers is not None` block while
        # compiling, so its shade carries (and compiles) none of the layers' code.
        sheen = coat = every_slot = False
        if layers is not None:
            sheen = layers[mi, 15] > 0.0 or layers[mi, 16] > 0.0 or layers[mi, 17] > 0.0
            coat = layers[mi, 19] > 0.0
            every_slot = (coat or mat_tex[mi, _SPECULAR_SLOT] != -1 or mat_tex[mi, _SPECULAR_SLOT + 1] != -1
                          or mat_tex[mi, _ANISOTROPY_SLOT] != -1 or mat_tex[mi, _IRIDESCENCE_SLOT] != -1
                          or mat_tex[mi, _IRIDESCENCE_SLOT + 1] != -1 or mat_tex[mi, _BUMP_SLOT] != -1)
        # Transmission is shaded in the passes after the opaque one (behind: what they see
        # through, :mod:`.transmission`); the opaque pass passes behind=None and prunes it.
        clear = False
        if behind is not None:
            clear = mat_f[mi, 21] > 0.0
        n_sampled = tex.shape[0] if (every_slot or clear) else (_SHEEN_SLOTS if sheen else _CORE_SLOTS)
        _sample_slots(mi, lit, n_sampled, mat_tex, tex_rec, texels, levels, luts, attrs, v0, v1, v2, b0, b1, b2, dx0, dx1,
                      dx2, dy0, dy1, dy2, coord, taps, weights, tex)
        cr = mat_f[mi, 0] * tex[0, 0] * _lerp(attrs, v0, v1, v2, b0, b1, b2, _COLOR)
        cg = mat_f[mi, 1] * tex[0, 1] * _lerp(attrs, v0, v1, v2, b0, b1, b2, _COLOR + 1)
        cb = mat_f[mi, 2] * tex[0, 2] * _lerp(attrs, v0, v1, v2, b0, b1, b2, _COLOR + 2)
        ca = mat_f[mi, 3] * tex[0, 3] * _lerp(attrs, v0, v1, v2, b0, b1, b2, _COLOR + 3)
        # The visibility pass has done the MASK test; only BLEND keeps its alpha.
        if mat_f[mi, 12] != 2.0:
            ca = 1.0
        if not lit:
            rgba[k, 0], rgba[k, 1], rgba[k, 2], rgba[k, 3] = cr, cg, cb, ca
            continue
        # -- surface: view vector, normal, geometric roughness --
        px_, py_, pz_ = _lerp3(attrs, v0, v1, v2, b0, b1, b2, _POS)
        if flags & _ORTHO:
            vx, vy, vz = 0.0, 0.0, 1.0
        else:
            vx, vy, vz = _normalize(-px_, -py_, -pz_)
        geo = 0.0
        if flags & _HAS_NORMALS and _same_normal(attrs, v0, v1, v2):
            # A flat triangle (its three normals equal) has that normal everywhere: no geometric
            # roughness to measure, and the same bits at every pixel, so the studio irradiance
            # of the last fragment serves (interpolating would wobble the last bits).
            nx, ny, nz = _normalize(attrs[v0, _NORMAL] * fd, attrs[v0, _NORMAL + 1] * fd, attrs[v0, _NORMAL + 2] * fd)
        elif flags & _HAS_NORMALS:
            nx, ny, nz = _unit_lerp3(attrs, v0, v1, v2, b0, b1, b2, _NORMAL)
            ax, ay, az = _unit_lerp3(attrs, v0, v1, v2, xp0, xp1, xp2, _NORMAL)
            ex, ey, ez = _unit_lerp3(attrs, v0, v1, v2, yp0, yp1, yp2, _NORMAL)
            geo = max(max(abs(nx - ax), abs(nx - ex)), max(abs(ny - ay), abs(ny - ey)), max(abs(nz - az), abs(nz - ez)))
            nx, ny, nz = nx * fd, ny * fd, nz * fd
        else:
            # Flat shading (no NORMAL): the face normal from the position derivatives, as three does.
            gx, gy, gz = _lerp3(attrs, v0, v1, v2, dx0, dx1, dx2, _POS)
            hx, hy, hz = _lerp3(attrs, v0, v1, v2, dy0, dy1, dy2, _POS)
            nx, ny, nz = _normalize(gy * hz - gz * hy, gz * hx - gx * hz, gx * hy - gy * hx)
        # The clear coat lies over the surface as it is before its normal map (three's
        # nonPerturbedNormal), perturbed by its own normal map if it has one.
        ccx, ccy, ccz = nx, ny, nz
        # -- material: metallic-roughness, normal maps, occlusion, emission --
        metal = mat_f[mi, 4] * tex[1, 2]
        rough = mat_f[mi, 5] * tex[1, 1]
        # Without the file's TANGENT, three (key mode) builds the frame from screen-space
        # derivatives (normal_pars_fragment getTangentFrame).
        derivative_frame = mode == 1 and (flags & _HAS_TANGENTS == 0 or flags & _GENERATED != 0)
        mapped = flags & _HAS_TANGENTS != 0 or derivative_frame
        if mat_tex[mi, _NORMAL_SLOT] != -1 and mapped:
            nx, ny, nz = _normal_mapped(attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, fd,
                                        tex[_NORMAL_SLOT, 0], tex[_NORMAL_SLOT, 1], tex[_NORMAL_SLOT, 2], mat_f[mi, 6],
                                        derivative_frame, _UV + 2 * _NORMAL_SLOT)
        if layers is not None:
            # EXT_materials_bump, where there is no normal map (three's normal_fragment_maps)
            if mat_tex[mi, _BUMP_SLOT] != -1 and mat_tex[mi, _NORMAL_SLOT] == -1:
                nx, ny, nz = _bumped(layers, mat_tex, mi, tex, tex_rec, texels, levels, luts, coord, taps, weights,
                                     attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, nx, ny, nz, fd)
            if coat and mat_tex[mi, _COAT_NORMAL_SLOT] != -1 and mapped:
                ccx, ccy, ccz = _normal_mapped(attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, ccx, ccy, ccz,
                                               fd, tex[_COAT_NORMAL_SLOT, 0], tex[_COAT_NORMAL_SLOT, 1],
                                               tex[_COAT_NORMAL_SLOT, 2], layers[mi, 33], derivative_frame,
                                               _UV + 2 * _COAT_NORMAL_SLOT)
        ao = 1.0 + mat_f[mi, 7] * (tex[3, 0] - 1.0)
        er, eg, eb = tex[4, 0] * mat_f[mi, 8], tex[4, 1] * mat_f[mi, 9], tex[4, 2] * mat_f[mi, 10]
        # -- lighting --
        rough = min(max(rough, 0.045) + geo, 1.0)
        # KHR_materials_anisotropy: its strength, the roughness along its direction and its
        # tangent and bitangent (:func:`_anisotropy`)
        aniso = alpha_t = atx = aty = atz = abx = aby = abz = 0.0
        anisotropic = False
        if layers is not None:
            anisotropic = layers[mi, 35] != 0.0 or layers[mi, 36] != 0.0
            if anisotropic:
                aniso, alpha_t, atx, aty, atz, abx, aby, abz = _anisotropy(
                    layers, mat_tex, mi, tex, attrs, v0, v1, v2, b0, b1, b2, dx0, dx1, dx2, dy0, dy1, dy2, ccx, ccy,
                    ccz, fd, rough, derivative_frame, flags)
        nv = _sat(nx * vx + ny * vy + nz * vz)
        fa, fb = dfg_lookup(DFG, rough, nv)
        # the dielectric's reflectance at normal and grazing incidence (KHR_materials_ior and
        # KHR_materials_specular, :func:`_specular`; glTF's 0.04 and 1 without them), and the
        # layer's mixed with the metal's
        sdr = sdg = sdb = DIELECTRIC_F0
        f90 = 1.0
        if layers is not None:
            sdr, sdg, sdb, f90 = _specular(layers, mat_tex, mi, tex)
            f90 = f90 + (1.0 - f90) * metal
        f0r, f0g, f0b = sdr + (cr - sdr) * metal, sdg + (cg - sdg) * metal, sdb + (cb - sdb) * metal
        three = mode == 1
        # KHR_materials_iridescence (:func:`_iridescence`): the film's share and Fresnel for the
        # lights, and the F0s it gives the dielectric (ambient) and the layer (environment)
        irid = irf_r = irf_g = irf_b = 0.0
        ard, agd, abd, irr_, irg_, irb_ = sdr, sdg, sdb, f0r, f0g, f0b
        if layers is not None:
            if layers[mi, 37] > 0.0:
                irid, irf_r, irf_g, irf_b, ard, agd, abd, irr_, irg_, irb_ = _iridescence(
                    layers, mat_tex, mi, tex, nv, sdr, sdg, sdb, cr, cg, cb, metal, f0r, f0g, f0b, three)
        dr, dg, db = cr * (1.0 - metal) * _INV_PI, cg * (1.0 - metal) * _INV_PI, cb * (1.0 - metal) * _INV_PI
        inv_ess = 1.0 / (fa + fb) - 1.0
        # -- material: transmission: the diffuse layer becomes mix(diffuse, (1 - F) c_diff T, t)
        # (three's transmission_fragment; F the split-sum Fresnel, T what lies behind) --
        kd = 1.0  # the diffuse layer's share
        tlr = tlg = tlb = 0.0
        if behind is not None:
            if clear:
                kd, tlr, tlg, tlb = _transmitted(behind, mat_f, mi, tex, d, (px + 0.5) / W, (py + 0.5) / H, px_, py_, pz_,
                                                 nx, ny, nz, vx, vy, vz, env_rot, rough, cr, cg, cb, metal, f0r, f0g, f0b,
                                                 f90, fa, fb)
        # -- material: sheen and clear coat (:func:`_layers`) --
        scr = scg = scb = s_max = s_rough = albedo_v = clearcoat = cc_rough = cc_nv = 0.0
        if layers is not None:
            sheen, scr, scg, scb, s_max, s_rough, albedo_v, clearcoat, cc_rough, cc_nv = _layers(
                layers, mi, tex, sheen, coat, nv, geo, ccx, ccy, ccz, vx, vy, vz)
        comp_v = 1.0 - s_max * albedo_v  # the base layer's share of ambient and environment light
        ccr = ccg = ccb = 0.0  # the coat's reflection
        lr = lg = lb = 0.0
        shr = shg = shb = 0.0  # the sheen layer's reflection
        # The punctual lights (key and file modes; studio frames pass lights=None and compile
        # without this loop, as frames outside studio compile without the environment's code)
        if lights is not None:
            for j in range(lights.shape[0]):
                kind = lights[j, _L_TYPE]
                if kind == 0.0:
                    lx, ly, lz = lights[j, _L_DIR], lights[j, _L_DIR + 1], lights[j, _L_DIR + 2]
                    att = 1.0
                else:
                    qx_, qy_, qz_ = lights[j, _L_POS] - px_, lights[j, _L_POS + 1] - py_, lights[j, _L_POS + 2] - pz_
                    dist2 = qx_ * qx_ + qy_ * qy_ + qz_ * qz_
                    lx, ly, lz = _normalize(qx_, qy_, qz_)
                    att = 1.0 / max(dist2, 1e-4)
                    rng = lights[j, _L_RANGE]
                    if rng > 0.0:
                        att *= _sat(1.0 - (dist2 / (rng * rng)) ** 2) ** 2
                    if kind == 2.0:
                        cd = -(lx * lights[j, _L_DIR] + ly * lights[j, _L_DIR + 1] + lz * lights[j, _L_DIR + 2])
                        s = _sat(cd * lights[j, _L_SCALE] + lights[j, _L_OFFSET])
                        att *= s * s
                nl = _sat(nx * lx + ny * ly + nz * lz)
                cc_nl = 0.0
                if layers is not None:
                    cc_nl = _sat(ccx * lx + ccy * ly + ccz * lz) * coat
                if (nl <= 0.0 and cc_nl <= 0.0) or att <= 0.0:
                    continue
                hx_, hy_, hz_ = _normalize(lx + vx, ly + vy, lz + vz)
                vh = _sat(vx * hx_ + vy * hy_ + vz * hz_)
                if layers is not None:
                    ec = _coat_direct(cc_nl, cc_nv, ccx, ccy, ccz, hx_, hy_, hz_, vh, cc_rough, three) * att
                    ccr += ec * lights[j, _L_COLOR]
                    ccg += ec * lights[j, _L_COLOR + 1]
                    ccb += ec * lights[j, _L_COLOR + 2]
                if nl <= 0.0:
                    continue
                nh = _sat(nx * hx_ + ny * hy_ + nz * hz_)
                vd, s = direct_terms(nl, nv, nh, vh, rough, three)
                if layers is not None:
                    if anisotropic:
                        alpha = max(rough, MIN_ROUGHNESS) ** 2
                        vd = vd_anisotropic(max(alpha_t, alpha), alpha, nl, nv, nh,
                                            atx * lx + aty * ly + atz * lz, atx * vx + aty * vy + atz * vz,
                                            atx * hx_ + aty * hy_ + atz * hz_, abx * lx + aby * ly + abz * lz,
                                            abx * vx + aby * vy + abz * vz, abx * hx_ + aby * hy_ + abz * hz_)
                e = nl * att
                if layers is not None:
                    es, e = _sheen_direct(sheen, e, s_rough, s_max, albedo_v, nl, nv, nh)
                    shr += es * lights[j, _L_COLOR] * scr
                    shg += es * lights[j, _L_COLOR + 1] * scg
                    shb += es * lights[j, _L_COLOR + 2] * scb
                lr += e * lights[j, _L_COLOR] * reflected(cr, metal, vd, s, inv_ess, kd, sdr, f0r, f90, irid, irf_r)
                lg += e * lights[j, _L_COLOR + 1] * reflected(cg, metal, vd, s, inv_ess, kd, sdg, f0g, f90, irid, irf_g)
                lb += e * lights[j, _L_COLOR + 2] * reflected(cb, metal, vd, s, inv_ess, kd, sdb, f0b, f90, irid, irf_b)
        base_ao = ao * comp_v  # exactly ao without sheen
        wr = ambient_diffuse_weight(ard, f90, fa, fb) * base_ao * kd
        wg = ambient_diffuse_weight(agd, f90, fa, fb) * base_ao * kd
        wb = ambient_diffuse_weight(abd, f90, fa, fb) * base_ao * kd
        ir, ig, ib = ambient[0], ambient[1], ambient[2]
        if env_spec is not None:
            # Image-based lighting: irradiance along the normal, prefiltered radiance along the
            # reflection (split sum with the DFG table), both in world space.
            wx = env_rot[0, 0] * nx + env_rot[0, 1] * ny + env_rot[0, 2] * nz
            wy = env_rot[1, 0] * nx + env_rot[1, 1] * ny + env_rot[1, 2] * nz
            wz = env_rot[2, 0] * nx + env_rot[2, 1] * ny + env_rot[2, 2] * nz
            if wx != irr[0] or wy != irr[1] or wz != irr[2]:
                # A flat surface repeats its normal bit for bit: keep the last irradiance.
                irr[0], irr[1], irr[2] = wx, wy, wz
                irr[3], irr[4], irr[5] = _sh_irradiance(env_diffuse, wx, wy, wz)
            er0, eg0, eb0 = irr[3], irr[4], irr[5]
            ir, ig, ib = ir + er0, ig + eg0, ib + eb0
            # Prefiltered radiance along the reflection: the surface's, then the clear coat's (its
            # own normal and roughness), one loop so the lookup exists once.
            for layer in range(2 if coat else 1):
                if layer == 0:
                    qx, qy, qz, q_rough = nx, ny, nz, rough
                    if layers is not None:
                        if anisotropic:
                            qx, qy, qz = _bent_normal(nx, ny, nz, vx, vy, vz, abx, aby, abz, aniso, rough)
                else:
                    qx, qy, qz, q_rough = ccx, ccy, ccz, cc_rough
                rdot = 2.0 * (qx * vx + qy * vy + qz * vz)
                rx, ry, rz = rdot * qx - vx, rdot * qy - vy, rdot * qz - vz
                wx = env_rot[0, 0] * rx + env_rot[0, 1] * ry + env_rot[0, 2] * rz
                wy = env_rot[1, 0] * rx + env_rot[1, 1] * ry + env_rot[1, 2] * rz
                wz = env_rot[2, 0] * rx + env_rot[2, 1] * ry + env_rot[2, 2] * rz
                lvl = q_rough * (env_spec.shape[0] - 1)
                l0 = min(int(lvl), env_spec.shape[0] - 2)
                f = lvl - l0
                # Every level has the same size: one set of texels and weights serves both.
                i0, i1, j0, j1, w00, w10, w01, w11 = _oct_texels(env_spec.shape[1], wx, wy, wz)
                sr0, sg0, sb0 = _env_texels(env_spec[l0], i0, i1, j0, j1, w00, w10, w01, w11)
                sr1, sg1, sb1 = _env_texels(env_spec[l0 + 1], i0, i1, j0, j1, w00, w10, w01, w11)
                sr, sg, sb = sr0 + f * (sr1 - sr0), sg0 + f * (sg1 - sg0), sb0 + f * (sb1 - sb0)
                if layer == 0:
                    # split sum with the DFG table
                    lr += sr * (irr_ * fa + f90 * fb) * base_ao
                    lg += sg * (irg_ * fa + f90 * fb) * base_ao
                    lb += sb * (irb_ * fa + f90 * fb) * base_ao
                elif layers is not None:
                    kc = _coat_split_sum(cc_rough, cc_nv) * ao
                    ccr, ccg, ccb = ccr + sr * kc, ccg + sg * kc, ccb + sb * kc
        if layers is not None:
            # ambient and environment light on the sheen (0 without a sheen colour)
            ks = albedo_v * _INV_PI * ao
            shr, shg, shb = shr + ir * scr * ks, shg + ig * scg * ks, shb + ib * scb * ks
        lr += ir * dr * wr + tlr + er + shr
        lg += ig * dg * wg + tlg + eg + shg
        lb += ib * db * wb + tlb + eb + shb
        if layers is not None:
            # The coat reflects F(0.04, 1, n.v) of the light and passes the rest (three's
            # meshphysical composition, after emission and sheen; 1 without a coat).
            keep = 1.0 - clearcoat * (DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * fresnel_weight(cc_nv, three))
            lr, lg, lb = lr * keep + ccr * clearcoat, lg * keep + ccg * clearcoat, lb * keep + ccb * clearcoat
        if env_spec is not None:
            lr, lg, lb = _tonemap_neutral(lr, lg, lb)
        rgba[k, 0], rgba[k, 1], rgba[k, 2], rgba[k, 3] = lr, lg, lb, ca


def _srgb_thresholds():
    """The 255 linear values where the stored sRGB byte steps up: ``decode((k + 0.5) / 255)``.

    ``count(thresholds <= c)`` is ``round(255 encode(c))`` for linear c in [0, 1] (the sRGB
    curve is monotonic), so counting stores exactly what a GL sRGB unorm8 store does without a
    pow per channel.
    """
    e = (np.arange(255) + 0.5) / 255.0
    return np.where(e <= 0.04045, e / 12.92, ((e + 0.055) / 1.055) ** 2.4)


#: The thresholds, and +inf after the last so that a count of 255 needs no bounds test.
_SRGB_STEPS = np.append(_srgb_thresholds(), np.inf)
#: Thresholds at or below each of 4096 equal buckets' lower end: the count starts there, and
#: since no two thresholds are closer than a bucket's width (the closest, near 0, are
#: 1 / (12.92 * 255) = 3.0e-4 > 1 / 4096 apart) at most one more lies below a value in the bucket.
_SRGB_BUCKETS = np.searchsorted(_SRGB_STEPS, np.arange(4096) / 4096.0, side="right").astype(np.int64)


@kernel
def _encode_byte(c, steps, buckets):
    """Clamp, sRGB-encode and round to a byte (see :func:`_srgb_thresholds`)."""
    if not c > 0.0:
        return np.uint8(0)
    if c >= 1.0:
        return np.uint8(255)
    n = buckets[int(c * 4096.0)]
    return np.uint8(n + (steps[n] <= c))


@helper
def _pack_rgba(rgba):
    """The 4 bytes as the word they make in memory: R the lowest byte (numba's targets are
    all little-endian)."""
    return (np.uint32(rgba[0]) | (np.uint32(rgba[1]) << np.uint32(8)) | (np.uint32(rgba[2]) << np.uint32(16))
            | (np.uint32(rgba[3]) << np.uint32(24)))


@helper
def _row_fragments(ids, row, frag_tri, frag_px, frag_n):
    """The distinct (pixel, triangle) fragments of one image row, in pixel order, with the
    number of the pixel's samples each covers; returns their count."""
    S, H, W = ids.shape
    n_frags = 0
    for px in range(W):
        # Inside a triangle every sample has its id (or none): one fragment, no pairwise search.
        t = ids[0, row, px]
        same = True
        for s in range(1, S):
            same &= ids[s, row, px] == t
        if same:
            if t >= 0:
                frag_tri[n_frags], frag_px[n_frags], frag_n[n_frags] = t, px, S
                n_frags += 1
            continue
        for s in range(S):
            t = ids[s, row, px]
            if t < 0:
                continue
            seen = False
            for s2 in range(s):
                if ids[s2, row, px] == t:
                    seen = True
            if seen:
                continue
            n = 0
            for s2 in range(s, S):
                if ids[s2, row, px] == t:
                    n += 1
            frag_tri[n_frags], frag_px[n_frags], frag_n[n_frags] = t, px, n
            n_frags += 1
    return n_frags


@kernel(nogil=True)
def _shade_rows(first, end, ids, tris, tri_draw, planes, attrs, draws, mat_f, layers, behind, mat_tex, tex_rec, texels,
                levels, luts, lights, ambient, mode, env_spec, env_diffuse, env_rot, background, blend, out, out32):
    """Image rows first .. end - 1 of :func:`shade_pixels`, with one set of scratch arrays
    (one thread per call).  Per row: its fragments gathered, shaded (one call), then resolved
    per pixel and stored."""
    S, H, W = ids.shape
    n_slots = mat_tex.shape[1] // 3
    tex = np.empty((n_slots, 4))
    coord = np.empty((n_slots, 10))
    taps = np.empty((n_slots, 10), np.int64)
    weights = np.empty((n_slots, 5))
    irr = np.full(6, np.nan)
    frag_tri = np.empty(S * W, np.int64)
    frag_px = np.empty(S * W, np.int64)
    frag_n = np.empty(S * W, np.int64)
    rgba = np.empty((S * W, 4))
    steps, buckets = _SRGB_STEPS, _SRGB_BUCKETS
    bg_bytes = (_encode_byte(background[0], steps, buckets), _encode_byte(background[1], steps, buckets),
                _encode_byte(background[2], steps, buckets), np.uint8(min(max(background[3], 0.0), 1.0) * 255.0 + 0.5))
    bg32 = _pack_rgba(bg_bytes)
    inv_s = 1.0 / S
    for row in range(first, end):
        n_frags = _row_fragments(ids, row, frag_tri, frag_px, frag_n)
        _shade_fragments(n_frags, frag_tri, frag_px, H - 1 - row, W, H, tris, tri_draw, planes, attrs, draws, mat_f,
                         layers, behind, mat_tex, tex_rec, texels, levels, luts, lights, ambient, mode, env_spec,
                         env_diffuse, env_rot, coord, taps, weights, irr, tex, rgba)
        # -- resolve and store, pixel by pixel --
        f = 0
        gap = 0  # the first pixel after the last one with fragments
        while True:
            px = frag_px[f] if f < n_frags else W
            if not blend:
                # The pixels without fragments up to the next one with some: the background, in a
                # tight run of stores (most of a frame is background).
                for q in range(gap, px):
                    out32[row, q] = bg32
            if px == W:
                break
            gap = px + 1
            r = g = b = a = 0.0
            wsum = 0.0
            while f < n_frags and frag_px[f] == px:
                n = frag_n[f]
                cr, cg, cb, ca = rgba[f, 0], rgba[f, 1], rgba[f, 2], rgba[f, 3]
                f += 1
                if blend:
                    # three blends encoded values: weight each sample's encoded colour by its alpha.
                    wgt = n * ca
                    r += wgt * _encode_byte(cr, steps, buckets)
                    g += wgt * _encode_byte(cg, steps, buckets)
                    b += wgt * _encode_byte(cb, steps, buckets)
                    a += wgt
                else:
                    r += n * min(max(cr, 0.0), 1.0)
                    g += n * min(max(cg, 0.0), 1.0)
                    b += n * min(max(cb, 0.0), 1.0)
                    a += n * ca
                    wsum += n
            if blend:
                if a == 0.0:
                    continue
                k = a / S
                o = out[row, px]
                out[row, px, 0] = np.uint8(min(max((r / a) * k + o[0] * (1.0 - k), 0.0), 255.0) + 0.5)
                out[row, px, 1] = np.uint8(min(max((g / a) * k + o[1] * (1.0 - k), 0.0), 255.0) + 0.5)
                out[row, px, 2] = np.uint8(min(max((b / a) * k + o[2] * (1.0 - k), 0.0), 255.0) + 0.5)
                out[row, px, 3] = np.uint8(min(max(k * 255.0 + o[3] * (1.0 - k), 0.0), 255.0) + 0.5)
                continue
            # Samples no fragment covers show the background, resolved in linear light.
            empty = S - wsum
            r = (r + empty * background[0]) * inv_s  # S is a power of two: the product is the quotient
            g = (g + empty * background[1]) * inv_s
            b = (b + empty * background[2]) * inv_s
            a = (a + empty * background[3]) * inv_s
            out[row, px, 0] = _encode_byte(r, steps, buckets)
            out[row, px, 1] = _encode_byte(g, steps, buckets)
            out[row, px, 2] = _encode_byte(b, steps, buckets)
            out[row, px, 3] = np.uint8(min(max(a, 0.0), 1.0) * 255.0 + 0.5)


def _layered(mat_f, mat_tex):
    """Whether a material of the table has a sheen colour, a clear coat, an ior or specular
    other than glTF's defaults, an anisotropy, an iridescent film, or a texture in a slot from
    the specular one on (specular, thickness, coat normal, anisotropy, iridescence, bump)."""
    n = mat_tex.shape[1] // 3
    return bool((mat_f[:, 15:18] > 0.0).any() or (mat_f[:, 19] > 0.0).any() or (mat_f[:, 23] != DIELECTRIC_F0).any()
                or (mat_f[:, 24:28] != 1.0).any() or (mat_f[:, 35:37] != 0.0).any() or (mat_f[:, 37] > 0.0).any()
                or (mat_tex[:, _SPECULAR_SLOT:n] != -1).any())


def shade_pixels(ids, tris, tri_draw, planes, attrs, draws, mat_f, mat_tex, tex_rec, texels, levels, luts, lights,
                 ambient, mode, env_spec, env_diffuse, env_rot, background, blend, out, behind=None):
    """Shade, resolve and store every pixel of a visibility buffer.

    Parameters
    ----------
    ids : ndarray, shape (S, H, W), int32
        Global triangle id per sample (-1: empty), top row first
        (:attr:`animkit.render.visibility.VisibilityBuffer.tri`).
    tris : ndarray, shape (T, 3), int64
    tri_draw : ndarray, shape (T,), int64
        Draw (row of ``draws``) of each triangle.
    planes : ndarray, shape (T, 10), float64
        :func:`edge_planes` of the triangles.
    attrs : ndarray, shape (V, A.SIZE), float64
    draws : ndarray, shape (D, 2), int64
        Material row and flags per draw.
    mat_f, mat_tex, tex_rec, texels, levels, luts
        The material table and texture atlas (:mod:`animkit.render.binding`).
    lights : ndarray, shape (L, LIGHT.SIZE), or None; ambient : ndarray, shape (3,)
        The punctual lights; None for the environment's light alone (studio), which runs
        the shade compiled without the lights' loop.
    mode : int
        :data:`MODE`.
    env_spec : ndarray, shape (R, n, n, 3), or None; env_diffuse : ndarray, shape (9, 3), or None
        Prefiltered radiance levels (roughness 0..1, octahedral) and the irradiance's
        spherical-harmonic coefficients (:mod:`animkit.render.environment`); None without
        an environment (every mode but studio), which runs the shade compiled without its code.
    env_rot : ndarray, shape (3, 3)
        View -> world rotation.
    background : ndarray, shape (4,)
        Linear RGBA of empty samples.
    blend : bool
        Blend onto ``out`` (a BLEND or transmissive layer) instead of resolving with the
        background.
    out : ndarray, shape (H, W, 4), uint8
    behind : tuple of ndarray, optional
        For a layer with transmissive materials (KHR_materials_transmission, _volume):
        :func:`~.transmission.behind_image` of the opaque pass, the projection (4, 4) and the
        world scale of every draw (D, 3); None: transmission is not shaded.
    """
    # Bands of _BAND rows (one set of scratch arrays each), pulled by the threads as they
    # finish (plain threads over a nogil kernel, :mod:`.runs`: a numba parallel region costs
    # seconds of compilation).  out32 is out with each pixel's 4 bytes as one word: the
    # background is stored with one store a pixel, not four.
    H = ids.shape[1]
    await_ahead(_shade_rows)  # a child compiling it (shade_ahead): load what it compiled
    args = _shade_arguments(ids, tris, tri_draw, planes, attrs, draws, mat_f, mat_tex, tex_rec, texels, levels, luts,
                            lights, ambient, mode, env_spec, env_diffuse, env_rot, background, blend, out, behind)
    over_chunks(lambda first, end: _shade_rows(first, end, *args), H, run_count(H, _BAND), _BAND)


def shade_ahead(make_args) -> None:
    """Start compiling the shade that :func:`shade_pixels` will run in a child process
    (:func:`animkit._jit.compile_ahead`), to compile while this process compiles the passes
    before it.  ``make_args()`` gives :func:`shade_pixels`' arguments, or placeholders of the
    same types (only the types count); it is not called once the shade is compiled here."""
    compile_ahead(_shade_rows, lambda: (0, 0) + _shade_arguments(*make_args()))


def _shade_arguments(ids, tris, tri_draw, planes, attrs, draws, mat_f, mat_tex, tex_rec, texels, levels, luts, lights,
                     ambient, mode, env_spec, env_diffuse, env_rot, background, blend, out, behind=None):
    """:func:`_shade_rows`' arguments after its row range, from :func:`shade_pixels`' (the same order)."""
    out32 = out.view(np.uint32).reshape(out.shape[:2])
    # The material table again when a material has a sheen, a clear coat, an ior or a specular
    # (:func:`_layered`), else None: a frame without them runs the shade compiled without the
    # layers' code (faster).
    layers = mat_f if _layered(mat_f, mat_tex) else None
    return (ids, tris, tri_draw, planes, attrs, draws, mat_f, layers, behind, mat_tex, tex_rec, texels, levels, luts,
            lights, ambient, mode, env_spec, env_diffuse, env_rot, background, blend, out, out32)

"""The metallic-roughness BRDF of glTF 2.0 (Appendix B) as three.js r187 evaluates it.

Scalar numba helpers of the shading kernel, each one named after its term:

``D = a2 / (pi ((n.h)^2 (a2 - 1) + 1)^2)``                          GGX (Trowbridge-Reitz), ``a = rho^2``
``V = 0.5 / ((n.l) sqrt(a2 + (1 - a2)(n.v)^2) + (n.v) sqrt(a2 + (1 - a2)(n.l)^2))``   Smith, height-correlated
``F = f0 + (f90 - f0) s``, ``s = (1 - v.h)^5`` (the spec) or ``2^((-5.55473 x - 6.98316) x)`` (three's
approximation, used by ``lighting="key"`` to match three pixel for pixel)

and three's composition of the terms (``ShaderChunk/lights_physical_pars_fragment.glsl.js``):
direct specular ``E F(F0m) V D k_ms`` with the multi-scattering compensation
``k_ms = 1 + F0m (1 / (A + B) - 1)``, direct diffuse ``E c_diff / pi (1 - F(f0d))`` (glTF's
fresnel_mix), ambient/IBL diffuse ``E c_diff / pi (1 - FssEss - Fms Ems)`` (Fdez-Aguera), where
``(A, B)`` is three's 16x16 DFG table (:data:`DFG`, ``src/renderers/shaders/DFGLUTData.js``,
MIT licence) sampled bilinearly at ``(roughness, n.v)``.  ``F0m = mix(f0d, C, metallic)``,
``c_diff = C (1 - metallic)``.  Irradiances carry no pi (three r155+).  The dielectric's
``f0d`` is 0.04 and ``f90`` 1, or with KHR_materials_ior and KHR_materials_specular (three's
``lights_physical_fragment``) ``f0d = min(((ior - 1) / (ior + 1))^2 S_c, 1) S``,
``f90 = mix(S, 1, metallic)`` for the specular colour S_c and factor S.

KHR_materials_sheen, as three r187 adds it: the Charlie distribution
``D_s = (2 + 1/a) (1 - (n.h)^2)^(1/(2a)) / (2 pi)``, ``a = r_s^2`` (sin^2 at least 2^-7), Neubelt's
visibility ``V_s = sat(1 / (4 (n.l + n.v - n.l n.v)))``, and the sheen albedo (three's fit
``IBLSheenBRDF``, :func:`sheen_albedo`): per light ``E C_s D_s V_s`` is added and the light's
irradiance for the base layer scaled by ``1 - max(C_s) max(albedo(n.v), albedo(n.l))``; ambient
and environment light add ``E C_s albedo(n.v) / pi`` and scale the base layer by
``1 - max(C_s) albedo(n.v)``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel

__all__ = ["DFG", "MIN_ROUGHNESS", "DIELECTRIC_F0", "dielectric_f0", "fresnel_weight", "d_ggx", "v_smith", "dfg_lookup",
           "direct_terms", "vd_anisotropic", "reflected", "ambient_diffuse_weight", "iridescence_fresnel",
           "schlick_to_f0", "d_charlie", "v_neubelt", "sheen_albedo"]

#: Smallest perceptual roughness (three's, after Filament): punctual highlights stay finite.
MIN_ROUGHNESS = 0.045
#: Specular reflectance at normal incidence of glTF dielectrics (ior 1.5).
DIELECTRIC_F0 = 0.04


def dielectric_f0(ior: float) -> float:
    """Reflectance at normal incidence of a dielectric of index ``ior`` (KHR_materials_ior):
    ``((ior - 1) / (ior + 1))^2``, and exactly :data:`DIELECTRIC_F0` at the default 1.5 (the
    float64 formula gives 0.04000000000000001)."""
    return DIELECTRIC_F0 if ior == 1.5 else ((ior - 1.0) / (ior + 1.0)) ** 2
_LN2 = math.log(2.0)
_INV_PI = 1.0 / math.pi  # a multiply: the divide by a constant is not folded (it is not exact)

# three r187 DFGLUTData.js: 16x16 texels of (A, B) half floats, row = n.v, column = roughness.
_DFG_HEX = (
    "30b53ad1314c3a4d33d2391c35ef382837f336a638d135393979341039f832523a5330f03a942fc93abf2e353ada2d05"
    "3ae82c1f3aed2ae03aea29d13ae128ff363838e4364a38ce3699385e374e372c383935a438dc3462396e32c439de3134"
    "3a2b30033a592e3a3a6d2ce13a6e2bba3a5f2a333a49290a3a2d28263a0a26e8389436d7389736c938a3367538bc35ac"
    "38ee349c393e33323997318639e230383a132e753a292cf53a2d2bac3a2129ff3a0428bc39dc279039ad261a397824fa"
    "39ac34a839ac34a339ae348039ae342339b1330e39c231a939e0306339fc2eb53a0c2d1d3a142bcf3a0729ff39e928a3"
    "39be273c398925b3394a2488390723453a7732233a76321f3a7332043a6a31b33a5831143a45303b3a342eb63a262d31"
    "3a1e2bef3a0b2a0d39ec28a139c0271b398725803944244938fa22bd38ac21553b072fca3b062fca3b002fb83af42f7c"
    "3adb2eea3ab42e003a852cec3a5e2bc53a362a003a0d289939dc270739a02562395a2424390b226838b720fd385f1fd1"
    "3b692cb93b682cbb3b622cbb3b562cae3b3b2c783b0d2c0a3acf2ae33a9229983a5428673a1726d039d3253c39892402"
    "3935222638dc20bd387d1f54381d1db33ba9296b3ba8296f3ba3297b3b9829873b7f29763b4e29273b0e28953ac227b7"
    "3a73263b3a2324e739d0239b397621d93917207e38b21ee7384b1d5337c71c1e3bd225cb3bd125d33bcd25f03bc2261f"
    "3bad26453b7d262d3b3e25c43aec250f3a93243a3a3222ce39d0215b3969202a38fe1e6e388f1cf1381f1b9b376219dd"
    "3be921ab3be921b73be521e53bdd22413bc922a73ba022ec3b6222cd3b0f22473aae21753a44208839d41f4939601dbe"
    "38e91c7738701ae837f119533708181b3bf61cea3bf61cfb3bf31d383bec1dbd3bda1e7c3bb71f253b7d1f793b2c1f4c"
    "3ac61ea63a551dbb39da1cbd395a1b9d38d81a00385518ac37ab173c36b715983bfc17363bfc17593bf917e73bf41896"
    "3be419973bc61aa83b911b843b431bd23ade1b8a3a651acd39e219d3395718cd38ca17b3383e1613376d14bf366f135e"
    "3bff101b3bff10393bfc10c83bf912263bea14283bcf15843b9f16c53b54179a3af017ce3a76177139ea16a4395615a7"
    "38bf14a738291379373511ea362d10a13c00061b3c00066a3bfe081c3bfa0a4c3bed0d163bd50fb33ba9114d3b63127c"
    "3b01132f3a85134439f412d23957120d38b511223817103c37030ed335f00d6d3c00007a3c0000893bfe011d3bfb027c"
    "3bf004fa3bda08813bb10acd3b6f0c973b100d7b3a930df139fe0def39590d8a38af0ce938080c3136d50af035b909a3"
    "3c0000003c0000013bff00153bfb00593bf200fd3bdd01df3bb7031c3b79047c3b1d05d43aa006d53a08075a395d075e"
    "38aa06f737f4064836ac05763586049f"
)
#: (16, 16, 2) float32: ``DFG[row, col] = (A, B)`` with row ~ n.v and col ~ roughness (texel centres).
DFG = np.frombuffer(bytes.fromhex("".join(_DFG_HEX)), dtype=">u2").astype(np.uint16).view(np.float16) \
    .astype(np.float32).reshape(16, 16, 2)


@kernel
def fresnel_weight(x, three):
    """Schlick's weight ``s`` of ``F = f0 (1 - s) + f90 s`` at ``x = v.h`` (or n.v)."""
    if three:
        return math.exp(((-5.55473 * x - 6.98316) * x) * _LN2)  # 2^(...): exp is cheaper than pow
    m = 1.0 - x
    m2 = m * m
    return m2 * m2 * m


@kernel
def d_ggx(alpha, nh):
    """GGX normal distribution, alpha = roughness^2."""
    a2 = alpha * alpha
    d = nh * nh * (a2 - 1.0) + 1.0
    return a2 / (math.pi * d * d)


@kernel
def v_smith(alpha, nl, nv):
    """Height-correlated Smith visibility ``G / (4 n.l n.v)``."""
    a2 = alpha * alpha
    gv = nl * math.sqrt(a2 + (1.0 - a2) * nv * nv)
    gl = nv * math.sqrt(a2 + (1.0 - a2) * nl * nl)
    return 0.5 / max(gv + gl, 1e-6)


@kernel
def vd_anisotropic(alpha_t, alpha_b, nl, nv, nh, tl, tv, th, bl, bv, bh):
    """``V D`` of the anisotropic GGX lobe (KHR_materials_anisotropy; Filament's, as three r187
    writes it): ``V = 0.5 / (n.l |(a_t t.v, a_b b.v, n.v)| + n.v |(a_t t.l, a_b b.l, n.l)|)``,
    ``D = a_t a_b w^2 / pi``, ``w = a_t a_b / |(a_b t.h, a_t b.h, a_t a_b n.h)|^2``, with t and b
    the anisotropy's tangent and bitangent.  Equal alphas give :func:`v_smith` x :func:`d_ggx`."""
    gv = nl * math.sqrt((alpha_t * tv) ** 2 + (alpha_b * bv) ** 2 + nv * nv)
    gl = nv * math.sqrt((alpha_t * tl) ** 2 + (alpha_b * bl) ** 2 + nl * nl)
    a2 = alpha_t * alpha_b
    x, y, z = alpha_b * th, alpha_t * bh, a2 * nh
    w2 = a2 / (x * x + y * y + z * z)
    return 0.5 / max(gv + gl, 1e-6) * (a2 * w2 * w2 / math.pi)


@kernel
def dfg_lookup(dfg, roughness, nv):
    """``(A, B)`` of the DFG table, bilinear with clamp to edge like a LINEAR GL texture."""
    s = min(max(roughness * 16.0 - 0.5, 0.0), 15.0)
    t = min(max(nv * 16.0 - 0.5, 0.0), 15.0)
    i0, j0 = int(s), int(t)
    i1, j1 = min(i0 + 1, 15), min(j0 + 1, 15)
    a, b = s - i0, t - j0
    w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
    fa = w00 * dfg[j0, i0, 0] + w10 * dfg[j0, i1, 0] + w01 * dfg[j1, i0, 0] + w11 * dfg[j1, i1, 0]
    fb = w00 * dfg[j0, i0, 1] + w10 * dfg[j0, i1, 1] + w01 * dfg[j1, i0, 1] + w11 * dfg[j1, i1, 1]
    return fa, fb


@kernel
def direct_terms(nl, nv, nh, vh, roughness, three):
    """The colour-independent factors of one light's reflection: (``V D``, ``s``).

    The specular BRDF is ``F(F0m, 1, s) V D``, the diffuse weight ``1 - F(0.04, 1, s)``.
    """
    alpha = max(roughness, MIN_ROUGHNESS)
    alpha = alpha * alpha
    return v_smith(alpha, nl, nv) * d_ggx(alpha, nh), fresnel_weight(vh, three)


@kernel
def reflected(c, metallic, vd, s, inv_ess, kd, f0d, f0m, f90, irid, irf):
    """BRDF of one colour channel for one light (multiply by the irradiance ``E n.l``).

    Parameters
    ----------
    c : float
        Base colour channel (linear).
    metallic : float
    vd, s : float
        From :func:`direct_terms`.
    inv_ess : float
        ``1 / (A + B) - 1`` of the DFG table (0 switches the multi-scattering compensation off).
    kd : float
        The diffuse layer's share: 1, or ``1 - transmission`` (KHR_materials_transmission).
    f0d : float
        The dielectric's reflectance at normal incidence: 0.04, or its KHR_materials_ior and
        KHR_materials_specular value (three's ``specularColor``).
    f0m : float
        The layer's: ``mix(f0d, c, metallic)`` (the shade computes it once for all terms).
    f90 : float
        Reflectance at grazing incidence, ``mix(specular, 1, metallic)`` (1 without
        KHR_materials_specular; three's ``specularF90``).
    irid, irf : float
        KHR_materials_iridescence: the thin film's share and its Fresnel
        (:func:`iridescence_fresnel`); the specular Fresnel is ``mix(F, irf, irid)`` (0 and 0
        without a film).

    Returns
    -------
    float
        ``mix(F(f0m, f90, s), irf, irid) V D k_ms + kd c (1 - metallic) / pi (1 - F(f0d, f90, s))``.
    """
    f = f0m * (1.0 - s) + f90 * s
    specular = (f + (irf - f) * irid) * vd * (1.0 + f0m * inv_ess)
    return specular + kd * c * (1.0 - metallic) * _INV_PI * (1.0 - (f0d * (1.0 - s) + f90 * s))


@kernel
def ambient_diffuse_weight(f0, f90, fa, fb):
    """``1 - FssEss - Fms Ems``: the share of uniform ambient light left to the diffuse layer,
    per colour channel of the dielectric ``f0`` (f90 as for :func:`reflected`)."""
    fss_ess = f0 * fa + f90 * fb
    ess = fa + fb
    ems = 1.0 - ess
    favg = f0 + (1.0 - f0) * (1.0 / 21.0)
    fms = fss_ess * favg / (1.0 - ems * favg)
    return 1.0 - fss_ess - fms * ems


@kernel
def _sensitivity(phase, p2, scale, pos, var, shift):
    """One Gaussian of the sensitivity curves' Fourier transform at ``phase``."""
    return scale * math.sqrt(2.0 * math.pi * var) * math.cos(pos * phase + shift) * math.exp(-p2 * var)


@kernel
def _spectral(opd, sx, sy, sz):
    """The XYZ sensitivity curves' Fourier transform at optical path difference ``opd`` (nm),
    as linear sRGB (three r187's evalSensitivity, after Belcour and Barla 2017: X, Y and Z
    shifted by the red, green and blue channels' phases sx, sy, sz, as three pairs them)."""
    phase = 2.0 * math.pi * opd * 1.0e-9
    p2 = phase * phase
    x = _sensitivity(phase, p2, 5.4856e-13, 1.6810e+06, 4.3278e+09, sx) + _sensitivity(
        phase, p2, 9.7470e-14, 2.2399e+06, 4.5282e+09, sx)
    y = _sensitivity(phase, p2, 4.4201e-13, 1.7953e+06, 9.3046e+09, sy)
    z = _sensitivity(phase, p2, 5.2481e-13, 2.2084e+06, 6.6121e+09, sz)
    x, y, z = x / 1.0685e-7, y / 1.0685e-7, z / 1.0685e-7
    return (3.2404542 * x - 1.5371385 * y - 0.4985314 * z, -0.9692660 * x + 1.8760108 * y + 0.0415560 * z,
            0.0556434 * x - 0.2040259 * y + 1.0572252 * z)


@kernel
def _base_interface(eta, cos2, r12, t121, base_f0, three):
    """The film's lower interface in one channel: its phase change (0 or pi), the clamped
    product ``R123`` of both interfaces' reflectances and the Airy sum's ``Rs``."""
    sq = math.sqrt(min(max(base_f0, 0.0), 0.9999))
    base_ior = (1.0 + sq) / (1.0 - sq)  # the base's index from its reflectance (from air)
    r1 = ((base_ior - eta) / (base_ior + eta)) ** 2
    r23 = r1 + (1.0 - r1) * fresnel_weight(cos2, three)
    r123 = min(max(r12 * r23, 1e-5), 0.9999)
    return (math.pi if base_ior < eta else 0.0), r123, t121 * t121 * r23 / (1.0 - r123)


@kernel
def iridescence_fresnel(film_ior, cos1, thickness, f0r, f0g, f0b, three):
    """Reflectance (linear RGB) of a thin film of index ``film_ior`` and ``thickness`` (nm)
    over a base of reflectance (f0r, f0g, f0b), seen at ``cos1 = n.v`` from air
    (KHR_materials_iridescence; three r187's evalIridescence, after Belcour and Barla 2017:
    the Airy sum's order 0 and orders 1 and 2 in Fourier space).  Schlick's weight is three's
    with ``three``, else the spec's."""
    u = min(max(thickness / 0.03, 0.0), 1.0)
    eta = 1.0 + (film_ior - 1.0) * u * u * (3.0 - 2.0 * u)  # the film fades into air as it thins
    cos2_sq = 1.0 - (1.0 / eta) ** 2 * (1.0 - cos1 * cos1)
    if cos2_sq < 0.0:  # total internal reflection
        return 1.0, 1.0, 1.0
    cos2 = math.sqrt(cos2_sq)
    r0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    r12 = r0 + (1.0 - r0) * fresnel_weight(cos1, three)  # the film's top interface
    t121 = 1.0 - r12
    phi21 = math.pi - (math.pi if eta < 1.0 else 0.0)
    opd = 2.0 * eta * thickness * cos2  # optical path difference
    pr, r123r, rsr = _base_interface(eta, cos2, r12, t121, f0r, three)
    pg, r123g, rsg = _base_interface(eta, cos2, r12, t121, f0g, three)
    pb, r123b, rsb = _base_interface(eta, cos2, r12, t121, f0b, three)
    ir, ig, ib = r12 + rsr, r12 + rsg, r12 + rsb
    cr, cg, cb = rsr - t121, rsg - t121, rsb - t121
    for m in range(1, 3):
        cr, cg, cb = cr * math.sqrt(r123r), cg * math.sqrt(r123g), cb * math.sqrt(r123b)
        sr, sg, sb = _spectral(m * opd, m * (phi21 + pr), m * (phi21 + pg), m * (phi21 + pb))
        ir, ig, ib = ir + 2.0 * cr * sr, ig + 2.0 * cg * sg, ib + 2.0 * cb * sb
    return max(ir, 0.0), max(ig, 0.0), max(ib, 0.0)


@kernel
def schlick_to_f0(f, f90, x):
    """The F0 whose Schlick Fresnel at ``x = n.v`` is ``f`` (three's Schlick_to_F0: the
    iridescent film's reflectance as an F0 for the split-sum terms)."""
    m = min(max(1.0 - x, 0.0), 1.0)
    m5 = min(m * m * m * m * m, 0.9999)
    return (f - f90 * m5) / (1.0 - m5)


@kernel
def d_charlie(roughness, nh):
    """Charlie sheen distribution (Estevez and Kulla 2017), ``a = roughness^2``."""
    inv_alpha = 1.0 / (roughness * roughness)
    sin2h = max(1.0 - nh * nh, 0.0078125)  # three's floor: sin^2 h stays representable in fp16
    return (2.0 + inv_alpha) * sin2h ** (0.5 * inv_alpha) * (0.5 * _INV_PI)


@kernel
def v_neubelt(nv, nl):
    """Neubelt and Pettineo's sheen visibility, clamped to [0, 1] as three does."""
    return min(max(1.0 / (4.0 * (nl + nv - nl * nv)), 0.0), 1.0)


@kernel
def sheen_albedo(x, roughness):
    """three's fit of the Charlie sheen BRDF integrated over the hemisphere, at ``x = n.v``
    (or n.l), clamped to [0, 1] (``IBLSheenBRDF``)."""
    r2 = roughness * roughness
    r_inv = 1.0 / (roughness + 0.1)
    a = -1.9362 + 1.0678 * roughness + 0.4573 * r2 - 0.8469 * r_inv
    b = -0.6014 + 0.5538 * roughness - 0.4670 * r2 - 0.1255 * r_inv
    return min(max(math.exp(a * x + b), 0.0), 1.0)

"""The BRDF helpers against the glTF 2.0 spec's Appendix B and three r187's formulas, written
out here independently in NumPy float64 at seeded random (n, l, v, roughness, metallic)."""

import numpy as np
import pytest

from animkit.render import brdf

RNG = np.random.default_rng(10)


def random_geometry(n):
    """Unit n, l, v with n.l > 0 and n.v > 0, and the clamped dots the kernel takes."""
    def unit(v):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    nrm = unit(RNG.normal(size=(n, 3)))
    def above(x):
        x = unit(x)
        return np.where((np.einsum("ij,ij->i", x, nrm) < 0)[:, None], -x, x)

    l, v = above(RNG.normal(size=(n, 3))), above(RNG.normal(size=(n, 3)))
    h = unit(l + v)
    dot = lambda a, b: np.clip(np.einsum("ij,ij->i", a, b), 0, 1)  # noqa: E731
    return dot(nrm, l), dot(nrm, v), dot(nrm, h), dot(v, h)


def spec_brdf(c, metallic, roughness, nl, nv, nh, vh):
    """glTF 2.0 Appendix B: mix(dielectric_brdf, metal_brdf, metallic), Schlick (1 - v.h)^5."""
    a = roughness ** 2
    D = a ** 2 / (np.pi * ((nh ** 2) * (a ** 2 - 1) + 1) ** 2)
    V = 1 / ((nl * np.sqrt(nv ** 2 * (1 - a ** 2) + a ** 2)) + (nv * np.sqrt(nl ** 2 * (1 - a ** 2) + a ** 2))) / 2
    specular = V * D
    f_metal = c + (1 - c) * (1 - vh) ** 5
    f_dielectric = 0.04 + 0.96 * (1 - vh) ** 5
    metal_brdf = f_metal * specular
    dielectric_brdf = (1 - f_dielectric) * c / np.pi + f_dielectric * specular
    return (1 - metallic) * dielectric_brdf + metallic * metal_brdf


def test_reflected_is_the_spec_brdf_without_multiscattering():
    nl, nv, nh, vh = random_geometry(400)
    rough = RNG.uniform(brdf.MIN_ROUGHNESS, 1.0, 400)
    metal = RNG.uniform(0, 1, 400)
    c = RNG.uniform(0, 1, 400)
    for i in range(400):
        vd, s = brdf.direct_terms(nl[i], nv[i], nh[i], vh[i], rough[i], False)
        got = brdf.reflected(c[i], metal[i], vd, s, 0.0, 1.0, 0.04, 0.04 + (c[i] - 0.04) * metal[i], 1.0, 0.0, 0.0)
        want = spec_brdf(c[i], metal[i], rough[i], nl[i], nv[i], nh[i], vh[i])
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_terms_match_the_spec_formulas():
    nl, nv, nh, vh = random_geometry(300)
    alpha = RNG.uniform(0.01, 1, 300)
    for i in range(300):
        a2 = alpha[i] ** 2
        assert brdf.d_ggx(alpha[i], nh[i]) == pytest.approx(a2 / (np.pi * (nh[i] ** 2 * (a2 - 1) + 1) ** 2), rel=1e-12)
        g = nl[i] * np.sqrt(nv[i] ** 2 * (1 - a2) + a2) + nv[i] * np.sqrt(nl[i] ** 2 * (1 - a2) + a2)
        assert brdf.v_smith(alpha[i], nl[i], nv[i]) == pytest.approx(0.5 / max(g, 1e-6), rel=1e-12)
        assert brdf.fresnel_weight(vh[i], False) == pytest.approx((1 - vh[i]) ** 5, rel=1e-12, abs=1e-15)
        # three r187 (SC/common.glsl.js F_Schlick): the spherical-Gaussian approximation.
        assert brdf.fresnel_weight(vh[i], True) == pytest.approx(2 ** ((-5.55473 * vh[i] - 6.98316) * vh[i]), rel=1e-12)


@pytest.mark.parametrize("extensions", [False, True])
def test_multiscattering_and_ambient_weight_follow_three(extensions):
    # threeview README: k_ms = 1 + F0m (1 / (A + B) - 1); ambient diffuse weight
    # 1 - FssEss - Fms Ems with FssEss = F0 A + f90 B, Favg = F0 + (1 - F0) / 21.  With
    # KHR_materials_ior and KHR_materials_specular (three's lights_physical_fragment):
    # F0 = min(((ior - 1) / (ior + 1))^2 S_c, 1) S and f90 = mix(S, 1, metallic).
    nl, nv, nh, vh = random_geometry(200)
    for i in range(200):
        rough, metal, c = RNG.uniform(0.05, 1), RNG.uniform(0, 1), RNG.uniform(0, 1)
        ior, strength, tint = (RNG.uniform(1, 3), RNG.uniform(0, 1), RNG.uniform(0, 2)) if extensions else (1.5, 1, 1)
        f0d = min(((ior - 1) / (ior + 1)) ** 2 * tint, 1) * strength
        f90 = strength + (1 - strength) * metal
        fa, fb = brdf.dfg_lookup(brdf.DFG, rough, nv[i])
        inv_ess = 1 / (fa + fb) - 1
        vd, s = brdf.direct_terms(nl[i], nv[i], nh[i], vh[i], rough, True)
        f0m = f0d + (c - f0d) * metal
        fresnel = f0m * (1 - s) + f90 * s
        want = fresnel * vd * (1 + f0m * inv_ess) + c * (1 - metal) / np.pi * (1 - (f0d * (1 - s) + f90 * s))
        assert brdf.reflected(c, metal, vd, s, inv_ess, 1.0, f0d, f0m, f90, 0.0, 0.0) == pytest.approx(want, rel=1e-9)
        fss_ess = f0d * fa + f90 * fb
        ems = 1 - (fa + fb)
        favg = f0d + (1 - f0d) / 21
        fms = fss_ess * favg / (1 - ems * favg)
        assert brdf.ambient_diffuse_weight(f0d, f90, fa, fb) == pytest.approx(1 - fss_ess - fms * ems, rel=1e-9)


def test_dielectric_f0_of_an_ior():
    assert brdf.dielectric_f0(1.5) == 0.04  # exactly glTF's constant
    for ior in RNG.uniform(1, 4, 20):
        assert brdf.dielectric_f0(ior) == pytest.approx(((ior - 1) / (ior + 1)) ** 2, rel=1e-15)


def test_dfg_lookup_is_bilinear_with_clamp_to_edge():
    # A LINEAR, CLAMP_TO_EDGE 16x16 texture sampled at (roughness, n.v): texel centres at
    # (i + 0.5) / 16 return the texel itself, midpoints the mean of two neighbours.
    table = brdf.DFG.astype(np.float64)
    for _ in range(50):
        i, j = RNG.integers(0, 16, 2)
        assert brdf.dfg_lookup(brdf.DFG, (i + 0.5) / 16, (j + 0.5) / 16) == pytest.approx(tuple(table[j, i]), rel=1e-6)
        if i < 15:
            mid = (table[j, i] + table[j, i + 1]) / 2
            assert brdf.dfg_lookup(brdf.DFG, (i + 1) / 16, (j + 0.5) / 16) == pytest.approx(tuple(mid), rel=1e-6)
    assert brdf.dfg_lookup(brdf.DFG, -1.0, 2.0) == pytest.approx(tuple(table[15, 0]), rel=1e-6)
    # Smooth, head-on: all energy in the single-scattering lobe (A + B ~ 1, B ~ 0).
    a, b = brdf.dfg_lookup(brdf.DFG, 0.0, 1.0)
    assert a == pytest.approx(1.0, abs=2e-3) and b == pytest.approx(0.0, abs=2e-3)


def test_charlie_sheen_distribution_is_normalized():
    # A normal distribution integrates to 1 against n.h over the hemisphere; three's floor on
    # sin^2 h (2^-7) moves that by < 1e-3 at these roughnesses.
    t = np.linspace(0.0, np.pi / 2, 4001)
    for rough in (0.3, 0.5, 0.7, 1.0):
        d = np.array([brdf.d_charlie(rough, np.cos(x)) for x in t])
        total = np.trapezoid(d * np.cos(t) * np.sin(t) * 2 * np.pi, t)
        assert total == pytest.approx(1.0, abs=1e-3)


def test_sheen_terms_match_three_formulas():
    # lights_physical_pars_fragment.glsl.js (three r187): D_Charlie, V_Neubelt, IBLSheenBRDF.
    nl, nv, nh, _ = random_geometry(300)
    rough = RNG.uniform(1e-2, 1.0, 300)
    for i in range(300):
        inv_a = 1.0 / rough[i] ** 2
        want_d = (2 + inv_a) * max(1 - nh[i] ** 2, 0.0078125) ** (inv_a / 2) / (2 * np.pi)
        assert brdf.d_charlie(rough[i], nh[i]) == pytest.approx(want_d, rel=1e-12)
        assert brdf.v_neubelt(nv[i], nl[i]) == pytest.approx(np.clip(1 / (4 * (nl[i] + nv[i] - nl[i] * nv[i])), 0, 1),
                                                          rel=1e-12)
        r = rough[i]
        a = -1.9362 + 1.0678 * r + 0.4573 * r * r - 0.8469 / (r + 0.1)
        b = -0.6014 + 0.5538 * r - 0.4670 * r * r - 0.1255 / (r + 0.1)
        assert brdf.sheen_albedo(nv[i], r) == pytest.approx(np.clip(np.exp(a * nv[i] + b), 0, 1), rel=1e-12)


def test_anisotropic_lobe_is_the_anisotropic_ggx_and_reduces_to_the_isotropic_one():
    # KHR_materials_anisotropy's lobe in its textbook form: D = 1 / (pi a_t a_b ((t.h / a_t)^2 +
    # (b.h / a_b)^2 + (n.h)^2)^2), V the height-correlated Smith term with a_t t.x and a_b b.x
    # (three writes D through a_t a_b w^2 instead), in random orthonormal frames (t, b, n).
    def unit(x):
        return x / np.linalg.norm(x, axis=-1, keepdims=True)

    n_cases = 300
    nrm = unit(RNG.normal(size=(n_cases, 3)))
    t = unit(np.cross(nrm, RNG.normal(size=(n_cases, 3))))
    b = np.cross(nrm, t)
    def above(x):
        x = unit(x)
        return np.where((np.einsum("ij,ij->i", x, nrm) < 0)[:, None], -x, x)
    l, v = above(RNG.normal(size=(n_cases, 3))), above(RNG.normal(size=(n_cases, 3)))
    h = unit(l + v)
    dot = lambda x, y: np.einsum("ij,ij->i", x, y)  # noqa: E731
    a_b = RNG.uniform(0.05, 1.0, n_cases)
    a_t = np.minimum(a_b + RNG.uniform(0, 1, n_cases), 1.0)
    nl, nv, nh = dot(nrm, l), dot(nrm, v), dot(nrm, h)
    D = 1 / (np.pi * a_t * a_b * ((dot(t, h) / a_t) ** 2 + (dot(b, h) / a_b) ** 2 + nh ** 2) ** 2)
    V = 0.5 / (nl * np.sqrt((a_t * dot(t, v)) ** 2 + (a_b * dot(b, v)) ** 2 + nv ** 2)
               + nv * np.sqrt((a_t * dot(t, l)) ** 2 + (a_b * dot(b, l)) ** 2 + nl ** 2))
    for i in range(n_cases):
        args = (nl[i], nv[i], nh[i], dot(t, l)[i], dot(t, v)[i], dot(t, h)[i], dot(b, l)[i], dot(b, v)[i],
                dot(b, h)[i])
        assert brdf.vd_anisotropic(a_t[i], a_b[i], *args) == pytest.approx(V[i] * D[i], rel=1e-9)
        iso = brdf.v_smith(a_b[i], nl[i], nv[i]) * brdf.d_ggx(a_b[i], nh[i])
        assert brdf.vd_anisotropic(a_b[i], a_b[i], *args) == pytest.approx(iso, rel=1e-9)


def _eval_iridescence(eta2, cos1, thickness, base_f0, three):
    """three r187's evalIridescence (iridescence_fragment.glsl.js) transcribed with its vec3
    arithmetic: NumPy arrays of 3 for the vec3s, the XYZ -> sRGB matrix column-major as GLSL
    builds it."""
    def schlick(f0, x):
        w = np.exp2((-5.55473 * x - 6.98316) * x) if three else (1 - x) ** 5
        return f0 * (1 - w) + w

    xyz_to_rec709 = np.array([3.2404542, -0.9692660, 0.0556434, -1.5371385, 1.8760108, -0.2040259,
                              -0.4985314, 0.0415560, 1.0572252]).reshape(3, 3).T

    def sensitivity(opd, shift):
        phase = 2 * np.pi * opd * 1e-9
        val = np.array([5.4856e-13, 4.4201e-13, 5.2481e-13])
        pos = np.array([1.6810e+06, 1.7953e+06, 2.2084e+06])
        var = np.array([4.3278e+09, 9.3046e+09, 6.6121e+09])
        xyz = val * np.sqrt(2 * np.pi * var) * np.cos(pos * phase + shift) * np.exp(-phase ** 2 * var)
        xyz[0] += 9.7470e-14 * np.sqrt(2 * np.pi * 4.5282e+09) * np.cos(2.2399e+06 * phase + shift[0]) * np.exp(
            -4.5282e+09 * phase ** 2)
        return xyz_to_rec709 @ (xyz / 1.0685e-7)

    t = np.clip(thickness / 0.03, 0, 1)
    ior = 1.0 + (eta2 - 1.0) * t * t * (3 - 2 * t)
    cos2_sq = 1 - (1 / ior) ** 2 * (1 - cos1 ** 2)
    if cos2_sq < 0:
        return np.ones(3)
    cos2 = np.sqrt(cos2_sq)
    r12 = schlick(((ior - 1) / (ior + 1)) ** 2, cos1)
    t121 = 1 - r12
    phi21 = np.pi - (np.pi if ior < 1 else 0.0)
    sq = np.sqrt(np.clip(base_f0, 0, 0.9999))
    base_ior = (1 + sq) / (1 - sq)
    r23 = schlick(((base_ior - ior) / (base_ior + ior)) ** 2, cos2)
    phi = phi21 + np.where(base_ior < ior, np.pi, 0.0)
    opd = 2 * ior * thickness * cos2
    r123 = np.clip(r12 * r23, 1e-5, 0.9999)
    rs = t121 ** 2 * r23 / (1 - r123)
    out, cm = r12 + rs, rs - t121
    for m in (1, 2):
        cm = cm * np.sqrt(r123)
        out = out + cm * 2 * sensitivity(m * opd, m * phi)
    return np.maximum(out, 0)


@pytest.mark.parametrize("three", [True, False])
def test_iridescence_is_three_s_thin_film(three):
    # Bases with channels on both sides of the film's index (so the channels' phase shifts
    # differ, which three pairs with X, Y and Z), thin and thick films, grazing to normal views.
    for _ in range(300):
        eta = RNG.uniform(1.0, 2.3)
        f0 = RNG.choice([RNG.uniform(0, 0.02), RNG.uniform(0.02, 0.2), RNG.uniform(0.2, 1.0)], size=3)
        cos1, thickness = RNG.uniform(0, 1), RNG.choice([RNG.uniform(0, 0.05), RNG.uniform(0, 1200)])
        got = brdf.iridescence_fresnel(eta, cos1, thickness, f0[0], f0[1], f0[2], three)
        assert np.allclose(got, _eval_iridescence(eta, cos1, thickness, f0, three), rtol=1e-9, atol=1e-12)
    f = np.array(brdf.iridescence_fresnel(1.3, 0.7, 300.0, 0.04, 0.04, 0.04, True))
    assert f.max() - f.min() > 0.01  # a film of 300 nm over glass has a colour


def test_schlick_to_f0_inverts_schlick():
    for _ in range(200):
        f0, x = RNG.uniform(0, 1), RNG.uniform(0.01, 1)
        f = f0 + (1 - f0) * (1 - x) ** 5
        assert brdf.schlick_to_f0(f, 1.0, x) == pytest.approx(f0, rel=1e-9, abs=1e-12)

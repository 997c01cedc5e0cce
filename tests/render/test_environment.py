"""The studio environment: octahedral mapping, spherical-harmonic irradiance, GGX prefiltering."""

import numpy as np

from animkit.render import environment as env
from animkit.render.shading_pass import _env, _sh_irradiance


def test_octahedral_lookup_inverts_the_texel_directions():
    # The shading pass's lookup at a texel centre's direction returns exactly that texel.
    rng = np.random.default_rng(5)
    n = 16
    d, omega = env.direction_of(n)
    assert np.allclose(np.linalg.norm(d, axis=-1), 1) and np.isclose(omega.sum(), 4 * np.pi)
    level = rng.uniform(size=(n, n, 3))
    for j, i in rng.integers(0, n, (60, 2)):
        assert np.allclose(_env(level, *d[j, i]), level[j, i], atol=1e-9)


def test_sh_irradiance_matches_the_cosine_integral():
    # E(n) = sum L(l) max(n.l, 0) dOmega by direct quadrature over the room, against the 9
    # coefficients evaluated by the shading pass: order-2 SH holds irradiance within a few percent.
    rad = env.room_radiance(24)
    d, omega = env.direction_of(24)
    dirs = d.reshape(-1, 3)
    brute = (np.maximum(dirs @ dirs.T, 0) * omega.reshape(1, -1)) @ rad.reshape(-1, 3)
    sh = env.irradiance_sh(rad)
    got = np.array([_sh_irradiance(sh, *v) for v in dirs])
    assert np.abs(got - brute).max() <= 0.05 * brute.max()
    # A constant environment L gives E = pi L everywhere.
    flat = env.irradiance_sh(np.full((24, 24, 3), 0.7))
    assert np.allclose([_sh_irradiance(flat, *v) for v in dirs[::37]], np.pi * 0.7, rtol=1e-3)


def test_prefiltering_blurs_with_roughness_and_keeps_energy():
    rad = env.room_radiance(16)
    _, omega = env.direction_of(16)
    levels = [env.prefilter(rad, r) for r in (0.0, 0.5, 1.0)]
    assert np.array_equal(levels[0], rad)
    spread = [lv[..., 0].std() for lv in levels]
    assert spread[0] > spread[1] > spread[2]
    # A normalized filter: a constant environment stays constant at any roughness.
    assert np.allclose(env.prefilter(np.full((16, 16, 3), 2.0), 0.6), 2.0)

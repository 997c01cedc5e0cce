"""The shading pass's sRGB store: a table count that must equal GL's round(255 encode(c))."""

import numpy as np

from animkit.render.shading_pass import _SRGB_BUCKETS, _SRGB_STEPS, _encode_byte


def srgb_encode(c):
    """IEC 61966-2-1, written out here as the oracle."""
    c = np.asarray(c, float)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def encode(c):
    return int(_encode_byte(float(c), _SRGB_STEPS, _SRGB_BUCKETS))


def test_random_values_store_what_the_formula_rounds_to():
    c = np.random.default_rng(7).random(20000)
    want = np.floor(srgb_encode(c) * 255 + 0.5).astype(int)
    assert [encode(x) for x in c] == want.tolist()


def test_every_threshold_steps_up_exactly_there():
    # One step per bucket at most is what lets the count stop after one comparison.
    assert np.diff(_SRGB_STEPS[:-1]).min() > 1.0 / len(_SRGB_BUCKETS)
    for k, t in enumerate(_SRGB_STEPS[:-1]):
        assert encode(t) == k + 1
        assert encode(np.nextafter(t, -np.inf)) == k


def test_out_of_range_and_nan_clamp():
    assert [encode(x) for x in (-0.5, 0.0, 1.0, 7.0, np.nan)] == [0, 0, 255, 255, 0]

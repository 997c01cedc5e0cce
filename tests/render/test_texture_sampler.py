"""The shading pass's sampler (where to read, footprint_gl, then reading, fetch_gl) against the
tile kernel's (texture.sample): two implementations of the GL filter rules, bit for bit."""

import numpy as np
import pytest

from animkit.render.texture import MIN_MODES, fetch_gl, footprint_gl, prepare_texture, sample

#: texture.sample's filter codes as (mag linear, min filter) of glTF samplers.
FILTERS = {0: (False, 9728), 1: (True, 9729), 2: (True, 9987)}


@pytest.mark.parametrize("filt", [0, 1, 2])
@pytest.mark.parametrize("wrap", [0, 1, 2])
@pytest.mark.parametrize("shape", [(16, 16), (12, 20)])
def test_footprint_then_fetch_is_sample(filt, wrap, shape):
    rng = np.random.default_rng(filt * 10 + wrap)
    image = rng.integers(0, 256, shape + (4,), dtype=np.uint8)
    texels, levels, lut = prepare_texture(image, srgb=True, mipmaps=True)
    # The texture sits in an atlas after another one's texels: the footprint is relative to it.
    pad = 37
    atlas, shifted = np.concatenate([np.zeros(pad, np.uint32), texels]), levels.copy()
    shifted[:, 0] += pad
    mag_linear, min_filter = FILTERS[filt]
    min_linear, mip = MIN_MODES[min_filter]
    taps, weights = np.zeros(10, np.int64), np.zeros(5)
    for u, v, lod in zip(rng.uniform(-2, 3, 300), rng.uniform(-2, 3, 300), rng.uniform(-1.5, 6, 300)):
        footprint_gl(shifted, 0, len(levels), u, v, lod, mag_linear, min_linear, mip, wrap, wrap, taps, weights)
        got = fetch_gl(atlas, pad, lut, taps, weights, True)
        want = sample(texels, levels if filt == 2 else levels[:1], lut, u, v, lod, filt, wrap, wrap)
        assert got == want

"""Plot helpers: 1-2-5 ticks that cover the data, PNGs of the requested size, NaN handling."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from animkit.compare import plots


@pytest.mark.parametrize("lo, hi", [(0.0, 1.0), (-3.7, 12.2), (1e-7, 3e-7), (5.0, 5.0), (-2e5, -1e5)])
def test_nice_ticks_cover_the_range_with_1_2_5_steps(lo, hi):
    ticks = plots.nice_ticks(lo, hi)
    assert ticks[0] <= lo and ticks[-1] >= hi
    steps = np.diff(ticks)
    np.testing.assert_allclose(steps, steps[0], rtol=1e-9)
    mantissa = steps[0] / 10.0 ** np.floor(np.log10(steps[0]))
    assert min(abs(mantissa - m) for m in (1, 2, 5, 10)) < 1e-9
    assert 2 <= len(ticks) <= 13


def test_pngs_of_the_requested_size(tmp_path):
    x = np.linspace(0, 2, 50)
    path = plots.line_plot(tmp_path / "l.png", [("a", x, np.sin(x)), ("b", x, np.where(x > 1, np.nan, x))],
                           title="t", xlabel="time (s)", ylabel="rad/s", size=(400, 300), vlines=[0.5])
    assert Image.open(path).size == (400, 300)
    # Non-positive values are left out of a log plot instead of failing.
    path = plots.line_plot(tmp_path / "g.png", [("a", x + 0.1, x - 0.5)], title="t", xlabel="d", ylabel="r",
                           logx=True, logy=True)
    assert Image.open(path).format == "PNG"
    path = plots.bar_plot(tmp_path / "b.png", ["x", "y"], [3.0, np.nan], title="t", ylabel="ns")
    assert Image.open(path).format == "PNG"


def test_heatmap_marks_empty_pixels_grey(tmp_path):
    data = np.full((10, 20), np.nan)
    data[:, 10:] = np.linspace(0, 1, 10)[:, None]
    img = np.asarray(Image.open(plots.heatmap(tmp_path / "h.png", data, title="t", unit="texels")).convert("RGB"))
    if not plots.HAVE_MATPLOTLIB:
        # Body pasted at (10, 30), magnified twice: pixel (row 0, col 0) of the data is grey.
        assert tuple(img[31, 11]) == (128, 128, 128)
        assert tuple(img[31, 10 + 2 * 15]) != (128, 128, 128)

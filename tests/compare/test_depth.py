"""animkit depth-precision: curves and table agree with depth_resolution and the course's formulas."""

from __future__ import annotations

import argparse
import csv
import json

import numpy as np
import pytest

from animkit.compare import depth
from animkit.spatial.projection import depth_resolution


def test_curves_agree_with_depth_resolution_and_the_integer_formula():
    near, far = 0.5, 2000.0
    result = depth.depth_precision(near, far, (16, 24, 32), n=64)
    d = result.depths
    assert d[0] == pytest.approx(depth.START * near) and d[-1] == pytest.approx(far / depth.START)
    for label, spec in result.specs.items():
        expected = np.broadcast_to(depth_resolution(d, near, spec["far"], spec["bits"], spec["depth"],
                                                    spec["depth_buffer"]), d.shape)
        np.testing.assert_array_equal(result.curves[label], expected, err_msg=label)
    # The course's integer z-buffer precision, written out: (f - n) d² / (f n (2^b - 1)), and the
    # uniform W-buffer step (f - n) / (2^b - 1).
    for b in (16, 24):
        step = 2.0**b - 1.0
        np.testing.assert_allclose(result.curves[f"{b}-bit z gl"], (far - near) * d**2 / (far * near * step), rtol=1e-12)
        np.testing.assert_allclose(result.curves[f"{b}-bit z dx"], (far - near) * d**2 / (far * near * step), rtol=1e-12)
        np.testing.assert_allclose(result.curves[f"{b}-bit z gl, infinite far"], d**2 / (near * step), rtol=1e-12)
        np.testing.assert_allclose(result.curves[f"{b}-bit w"], (far - near) / step, rtol=1e-12)
    # Float reversed-Z beats float GL depth far away by orders of magnitude.
    assert result.curves["float32 reversed"][-1] < 1e-2 * result.curves["float32 z gl"][-1]


def test_command_writes_plot_and_tables(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    depth.add_arguments(parser)
    args = parser.parse_args(["--near", "0.1", "--far", "100", "--bits", "16,32", "-o", str(tmp_path)])
    assert depth.run(args) == 0
    for b in (16, 32):
        assert (tmp_path / f"depth_precision_{b}.png").read_bytes()[:4] == b"\x89PNG"
    rows = list(csv.reader((tmp_path / "depth_precision.csv").open()))
    header, body = rows[0], rows[1:]
    specs = json.loads((tmp_path / "depth_precision.json").read_text())["specs"]
    assert header[1:] == list(specs)
    for row in body:
        z = float(row[0])
        for label, value in zip(header[1:], row[1:]):
            s = specs[label]
            assert float(value) == float(depth_resolution(z, 0.1, s["far"], s["bits"], s["depth"], s["depth_buffer"]))
    assert "| eye depth |" in capsys.readouterr().out


def test_bad_planes():
    with pytest.raises(ValueError):
        depth.depth_precision(1.0, 0.5)

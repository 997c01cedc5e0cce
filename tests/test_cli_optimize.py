"""`animkit optimize` end to end: the reduced file renders like the original; figures and errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import animkit
import animkit.bundled
from animkit.cli import main
from animkit.optimize import parse_tolerance

CLIP = "robot_arm"  # the project's own: a three-joint chain, cheap to draw


def frames(folder: Path) -> list:
    return [np.asarray(Image.open(p).convert("RGBA"), dtype=np.int16) for p in sorted(folder.glob("frame_*.png"))]


def test_optimized_clip_renders_within_one_level(tmp_path, capsys):
    out = tmp_path / "small.glb"
    assert main(["optimize", CLIP, "-o", str(out), "--report", str(tmp_path / "r.json")]) == 0
    text = capsys.readouterr().out
    assert "keys" in text and "bytes" in text and "p99" in text
    report = json.loads((tmp_path / "r.json").read_text())
    row = report["clips"][0]
    assert row["keys_after"] < row["keys_before"]
    assert max(row["points_max"], row["vertices_max"]) <= row["tolerance"]
    for name, src in (("a", CLIP), ("b", str(out))):
        assert main(["render", src, "-o", str(tmp_path / name), "--fps", "3", "--size", "40x24", "--quiet"]) == 0
    before, after = frames(tmp_path / "a"), frames(tmp_path / "b")
    assert len(before) == len(after) >= 6
    for k, (x, y) in enumerate(zip(before, after)):
        assert np.abs(x - y).max() <= 1, f"frame {k}"


def test_cubic_and_absolute_tolerance(tmp_path):
    out = tmp_path / "small.gltf"
    assert main(["optimize", CLIP, "-o", str(out), "--fit", "cubic", "--tolerance", "0.1mm",
                 "--report", str(tmp_path / "r.json")]) == 0
    assert (tmp_path / "small.bin").is_file()
    row = json.loads((tmp_path / "r.json").read_text())["clips"][0]
    assert row["tolerance"] == pytest.approx(1e-4)
    assert max(row["points_max"], row["vertices_max"]) <= 1e-4
    assert len(animkit.load(out).clips[0].tracks) == len(animkit.load(animkit.bundled.resolve(CLIP)).clips[0].tracks)


def test_tolerance_parsing_and_bad_usage(tmp_path, capsys):
    assert parse_tolerance("1e-4") == (1e-4, True)
    assert parse_tolerance("0.1mm") == (pytest.approx(1e-4), False)
    assert parse_tolerance("2cm") == (pytest.approx(0.02), False)
    for bad in ("abc", "-1", "0", "1e-4 parsecs"):
        with pytest.raises(ValueError):
            parse_tolerance(bad)
    assert main(["optimize", CLIP, "-o", str(tmp_path / "x.glb"), "--tolerance", "abc"]) == 1
    assert "--tolerance" in capsys.readouterr().err
    assert not (tmp_path / "x.glb").exists()

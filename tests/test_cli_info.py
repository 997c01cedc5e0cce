"""``animkit info``: runs on every copied sample, --json parses and agrees with the file."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import animkit
from animkit.cli import main

DATA = Path(__file__).resolve().parent / "data"
SAMPLES = sorted(p for p in DATA.rglob("*") if p.suffix in (".gltf", ".glb") and "golden" not in p.parts)


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: str(p.relative_to(DATA)))
def test_info_json_on_every_sample(path, capsys):
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    doc = None
    if path.suffix == ".gltf":
        doc = json.loads(path.read_text())
        assert len(info["nodes"]) == len(doc.get("nodes", []))
        # Channels that target a node or a KHR_animation_pointer, less those the loader skipped
        # (each named by its JSON pointer in a warning).
        skipped = {m.group(0) for w in info["warnings"] for m in [re.match(r"/animations/\d+/channels/\d+", w)]
                   if m and w.endswith("skipped")}
        assert [a["n_channels"] for a in info["animations"]] == [
            sum(("node" in c.get("target", {}) or "KHR_animation_pointer" in c.get("target", {}).get("extensions", {}))
                and f"/animations/{i}/channels/{j}" not in skipped for j, c in enumerate(a["channels"]))
            for i, a in enumerate(doc.get("animations", []))]
        assert info["extensions_used"] == doc.get("extensionsUsed", [])
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("file: ") and "animations:" in text


def test_info_reports_animation_ranges(capsys):
    path = DATA / "BoxAnimated" / "glTF" / "BoxAnimated.gltf"
    doc = json.loads(path.read_text())
    assert main(["info", str(path), "--json"]) == 0
    anim = json.loads(capsys.readouterr().out)["animations"][0]
    inputs = [doc["accessors"][s["input"]] for s in doc["animations"][0]["samplers"]]
    assert anim["start"] == pytest.approx(min(a["min"][0] for a in inputs))
    assert anim["end"] == pytest.approx(max(a["max"][0] for a in inputs))
    assert anim["channels"] == {"rotation/LINEAR": 1, "translation/LINEAR": 1}


def test_errors_are_one_line_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.gltf"
    bad.write_text('{"asset": {"version": "2.0"}, "nodes": [{"mesh": 3}]}')
    assert main(["info", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "INVALID_INDEX" in err and "/nodes/0/mesh" in err
    assert main(["info", str(tmp_path / "missing.glb")]) == 1
    assert "Traceback" not in capsys.readouterr().err


def test_usage_errors_exit_2(capsys):
    assert main([]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["info"])
    assert exc.value.code == 2


def test_version():
    out = subprocess.run([sys.executable, "-m", "animkit.cli", "--version"], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0 and out.stdout.strip() == f"animkit {animkit.__version__}"

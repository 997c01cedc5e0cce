"""The README's quick start, its Python API example and its command-line examples, run as written.

The Python block is saved as a plain script and run in a subprocess, from a folder where
``clips/`` is the repository's, so it runs exactly as a user pasting it would (no main guard).
The shell examples run through the real ``animkit`` console script with a small size (and a low
frame rate) appended where the command takes one; everything else is as written.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
ANIMKIT = shutil.which("animkit")

# Appended to each example so that it is cheap; argparse lets a later option win.  One render
# process unless the example asks for more: starting a pool costs more than these tiny frames.
SMALL = {
    "render": ["--size", "32x18", "--fps", "2", "--quiet"],
    "demo": ["--size", "32x18", "--fps", "2", "--quiet", "--workers", "1"],
    "compare": ["--size", "32x18", "--frames", "1"],
    "compare-raster": ["--size", "32x18"],
    "play": ["--mode", "terminal", "--frames", "2", "--size", "16x8"],
}


def fenced(after_heading: str, language: str = "") -> list[str]:
    """The fenced blocks of one README section, in order."""
    section = README.split(f"\n## {after_heading}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(rf"```{language}\n(.*?)```", section, flags=re.S)


@pytest.fixture
def workdir(tmp_path):
    (tmp_path / "clips").symlink_to(ROOT / "clips", target_is_directory=True)
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "data").symlink_to(ROOT / "tests" / "data", target_is_directory=True)
    return tmp_path


def run_animkit(line: str, cwd: Path):
    argv = shlex.split(line, comments=True)
    assert argv[0] == "animkit", line
    extra = SMALL.get(argv[1], [])
    if argv[1] == "render" and "--workers" not in argv:
        extra = extra + ["--workers", "1"]
    argv = [ANIMKIT, *argv[1:], *extra]
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)


def test_python_api_example_runs_as_a_plain_script(workdir):
    (block,) = fenced("Python API", "python")
    script = workdir / "example.py"
    script.write_text(block, encoding="utf-8")
    done = subprocess.run([sys.executable, str(script)], cwd=workdir, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "Error" not in done.stderr
    # The export line: 13 frames sampled at 12 fps play for 13/12 s.
    with Image.open(workdir / "renders" / "gimbal.webp") as im:
        assert im.size == (160, 90)
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            im.convert("RGBA")
            durations.append(im.info["duration"])
    assert sum(durations) == round(13 * 1000 / 12)


@pytest.mark.skipif(ANIMKIT is None, reason="the animkit console script is not installed")
def test_quick_start_and_command_line_examples_run(workdir):
    # Set up: "pip install -e . && animkit demo -o renders/" -- the install is the test's own.
    quick = [part.strip() for part in fenced("Set up")[0].split("&&") if part.strip().startswith("animkit")]
    assert quick == ["animkit demo -o renders/"]
    examples = [line for line in fenced("Command line")[1].splitlines() if line.strip()]
    assert any(line.startswith("animkit render") for line in examples)
    for line in quick + examples:
        done = run_animkit(line, workdir)
        assert done.returncode in (0, 1 if line.startswith("animkit lint") else 0), (line, done.stderr)
        assert "Traceback" not in done.stderr, (line, done.stderr)
    renders = workdir / "renders"
    assert (renders / "contact_sheet.png").is_file()
    assert (renders / "arm.gif").is_file() and (renders / "die" / "manifest.json").is_file()
    assert sorted(p.name for p in renders.glob("fox_*.webp")) == ["fox_00_Survey.webp", "fox_01_Walk.webp",
                                                                  "fox_02_Run.webp"]
    assert (renders / "compare_tumbling_die" / "report.html").is_file()

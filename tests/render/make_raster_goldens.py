"""Regenerate tests/data/golden/raster_*.png with glref (Mesa llvmpipe), an independent renderer.

    bash ../shared/tools/glref/setup.sh      # once
    python3 tests/render/make_raster_goldens.py [--glref DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from raster_scenes import golden_scenes  # noqa: E402

GOLDEN = os.path.join(os.path.dirname(HERE), "data", "golden")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--glref", default=os.environ.get("GLREF_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "tools", "glref")))
    a = ap.parse_args()
    os.makedirs(GOLDEN, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        for name, sc in golden_scenes().items():
            npz = os.path.join(d, name + ".npz")
            np.savez(npz, **sc)
            png = os.path.join(GOLDEN, f"raster_{name}.png")
            subprocess.run([sys.executable, os.path.join(a.glref, "glref.py"), "render", npz, "--png", png],
                           check=True)
            print("wrote", png)


if __name__ == "__main__":
    main()

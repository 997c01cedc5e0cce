"""Compiling the shade ahead (animkit._jit.compile_ahead): a child process compiles a kernel
into numba's cache, the process loads it from there; and the placeholders the renderer gives
it have exactly the types the frame's shade is called with, so the child compiles the kernel
the frame runs."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import animkit
from animkit.render import shading_pass
from animkit.render.scene_renderer import _shade_placeholders

DATA = Path(__file__).parents[1] / "data"
ROOT = Path(__file__).parents[2]

# In a fresh cache: compile anim.tables._hermite ahead, wait, call it; report whether the call
# compiled (a cache miss) or loaded what the child wrote (a hit), and what it returned.
_PROBE = r"""
import json, sys
from animkit import _jit
from animkit.anim.tables import _hermite
_jit.compile_ahead(_hermite, lambda: (0.25,))
started = _hermite in _jit._ahead
_jit.await_ahead(_hermite)
value = _hermite(0.25)
print(json.dumps({"started": started, "hits": sum(_hermite.stats.cache_hits.values()),
                  "misses": sum(_hermite.stats.cache_misses.values()), "value": list(value)}))
"""


def _probe(tmp_path, **env):
    run = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, cwd=ROOT, check=True,
                         env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), **env))
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="compile_ahead starts nothing on one CPU")
def test_the_process_loads_what_the_child_compiled(tmp_path):
    cold = _probe(tmp_path)
    assert cold["started"] and cold["hits"] == 1 and cold["misses"] == 0
    u = 0.25  # glTF's Hermite basis (Appendix C) at u
    assert cold["value"] == pytest.approx([2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, 3 * u**2 - 2 * u**3,
                                           u**3 - u**2], abs=1e-15)
    warm = _probe(tmp_path)  # cached now: no child, the call loads it
    assert not warm["started"] and warm["hits"] == 1


def test_switched_off_it_starts_nothing(tmp_path):
    off = _probe(tmp_path, ANIMKIT_COMPILE_AHEAD="0")
    assert not off["started"] and off["misses"] == 1 and off["hits"] == 0


_POOL_PROBE = r"""
import multiprocessing


def started():
    from animkit import _jit
    from animkit.anim.tables import _hermite
    _jit.compile_ahead(_hermite, lambda: (0.25,))
    return _hermite in _jit._ahead


if __name__ == "__main__":
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        print(pool.apply(started))
"""


def test_a_pool_worker_starts_nothing(tmp_path):
    # Its siblings compile beside it (a parallel export): a child each would oversubscribe the cores.
    script = tmp_path / "pool_probe.py"
    script.write_text(_POOL_PROBE)
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=ROOT, check=True,
                         env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
                                  PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])))
    assert run.stdout.strip().splitlines()[-1] == "False"


def _material_box(tmp_path, extension, body):
    doc = json.loads((DATA / "BoxTextured" / "glTF-Embedded" / "BoxTextured.gltf").read_text())
    doc["materials"][0].setdefault("extensions", {})[extension] = body
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {extension})
    path = tmp_path / f"{extension}.gltf"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("model, lighting", [
    ("CesiumMan", "key"), ("CesiumMan", "studio"), ("CesiumMan", "unlit"), ("BoxAnimated", "file"),
    ("sheen", "key"), ("sheen", "studio"), ("transmission", "studio"),
])
def test_the_placeholders_have_the_frame_shades_types(tmp_path, model, lighting):
    if model == "sheen":
        path = _material_box(tmp_path, "KHR_materials_sheen", {"sheenColorFactor": [1, 0.5, 0], "sheenRoughnessFactor": 0.4})
    elif model == "transmission":
        path = _material_box(tmp_path, "KHR_materials_transmission", {"transmissionFactor": 0.8})
    else:
        path = next((DATA / model).glob("glTF*/*.gl*"))
    asset = animkit.load(path)
    animkit.render_frame(asset, 0.0, size=(32, 24), lighting=lighting, aa=1)
    kernel = shading_pass._shade_rows
    args = (0, 0) + shading_pass._shade_arguments(*_shade_placeholders(asset, lighting))
    signature = tuple(kernel.typeof_pyval(a) for a in args)
    assert signature in kernel.overloads
    # and the placeholders decide what the variants differ in, as the frame does
    layered = model == "sheen"  # (transmission is the layers after the opaque pass: behind, not layers)
    assert (args[9] is None) != layered  # layers
    assert (args[16] is None) == (lighting == "studio")  # lights
    assert (args[19] is None) != (lighting == "studio")  # the environment

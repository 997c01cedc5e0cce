"""Mutation fuzzing: whatever the bytes, load either succeeds or raises AnimkitError, quickly.

2,400 mutated inputs in all (byte flips, truncations, JSON field mutations) of tiny samples,
derandomized so CI runs the same inputs every time.
"""

from __future__ import annotations

import base64
import copy
import json
import time
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import animkit
from animkit.errors import AnimkitError

from gltf_files import sample

SOURCES = {
    "triangle.gltf": sample("Triangle", "glTF-Embedded").read_bytes(),
    "boxanimated.glb": sample("BoxAnimated", "glTF-Binary").read_bytes(),
    "simpleskin.gltf": sample("SimpleSkin", "glTF-Embedded").read_bytes(),
}
SKIN_GLTF = sample("SimpleSkin", "glTF")
SKIN_JSON = SKIN_GLTF.read_bytes()
SKIN_BIN_NAME = json.loads(SKIN_JSON)["buffers"][0]["uri"]
SKIN_BIN = (SKIN_GLTF.parent / SKIN_BIN_NAME).read_bytes()
DOCS = {name: json.loads(data) for name, data in SOURCES.items() if name.endswith(".gltf")}



def fuzz(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


MAX_SECONDS = 5.0


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def must_not_crash(path):
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            asset = animkit.load(path, max_bytes=2**26)
            for image in asset.images:  # decoded lazily: corrupt pixels surface here
                assert image.ndim == 3
        except AnimkitError as exc:
            # INTERNAL is the safety net for a validation slip: a fuzz input must never reach it
            assert getattr(exc, "code", None) != "INTERNAL", str(exc)
    assert time.perf_counter() - start < MAX_SECONDS


def flipped(data: bytes, edits) -> bytes:
    """``data`` with each ``(where, xor)`` edit applied at fraction ``where`` of its length."""
    out = bytearray(data)
    for where, xor in edits:
        out[int(where * len(out))] ^= xor
    return bytes(out)


flips = st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=8)


@fuzz(700)
@given(name=st.sampled_from(sorted(SOURCES)), edits=flips)
def test_byte_flips(fuzz_dir, name, edits):
    data = flipped(SOURCES[name], edits)
    path = fuzz_dir / name
    path.write_bytes(data)
    must_not_crash(path)


@fuzz(300)
@given(edits=flips)
def test_external_buffer_flips(fuzz_dir, edits):
    data = flipped(SKIN_BIN, edits)
    (fuzz_dir / SKIN_BIN_NAME).write_bytes(data)
    (fuzz_dir / "skin.gltf").write_bytes(SKIN_JSON)
    must_not_crash(fuzz_dir / "skin.gltf")


@fuzz(300)
@given(name=st.sampled_from(sorted(SOURCES)), cut=st.floats(0, 1, exclude_max=True))
def test_truncations(fuzz_dir, name, cut):
    data = SOURCES[name]
    path = fuzz_dir / name
    path.write_bytes(data[: int(cut * len(data))])
    must_not_crash(path)


def _paths(node, prefix=()):
    """Every (path) to a value in a JSON tree, skipping the big base64 strings' contents."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:16]):
            out += _paths(v, prefix + (i,))
    return out


PATHS = {name: _paths(doc)[1:] for name, doc in DOCS.items()}
REPLACEMENTS = st.one_of(
    st.sampled_from([None, True, False, 0, 1, -1, 2, 3, 4, 7, 255, 65535, 2**31, 2**32 + 1, 10**18, -(10**18), 0.5,
                     -0.0, 1e308, -1e308, 5126, 5125, 5123, 5121, 5120, 5122, 34962, "", "x", "SCALAR", "VEC3",
                     "MAT4", "LINEAR", "CUBICSPLINE", "STEP", "rotation", "weights", "../x.bin", "/etc/passwd",
                     "data:application/octet-stream;base64,AAAA", "data:image/png;base64,iVBORw0KGgo=",
                     [], [0], [0, 0, 0], [0, 0, 0, 0], [1, 0, 0, 0] * 4, {}, {"bufferView": 0}]),
    st.integers(-5, 70),
)


@fuzz(900)
@given(name=st.sampled_from(sorted(DOCS)), data=st.data())
def test_json_field_mutations(fuzz_dir, name, data):
    doc = copy.deepcopy(DOCS[name])
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(PATHS[name]))
        parent = doc
        try:
            for key in path[:-1]:
                parent = parent[key]
            if data.draw(st.booleans()) or not isinstance(parent, (dict, list)):
                parent[path[-1]] = data.draw(REPLACEMENTS)
            else:
                del parent[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this path
    target = fuzz_dir / f"json_{name}"
    target.write_text(json.dumps(doc))
    must_not_crash(target)


COMPRESSED = {  # the decoders' inputs: a meshopt GLB, a Draco stream (in the data: URI of a .gltf)
    "meshopt.glb": sample("BoxAnimated", "glTF-Meshopt", ".glb").read_bytes(),
    "draco.bin": (sample("Box", "glTF-Draco").parent / "Box.bin").read_bytes(),
}
DRACO_DOC = json.loads(sample("Box", "glTF-Draco").read_text())


@fuzz(200)
@given(name=st.sampled_from(sorted(COMPRESSED)), edits=flips)
def test_compressed_byte_flips(fuzz_dir, name, edits):
    """DracoPy and meshoptimizer get corrupt streams: still only AnimkitError (no crash, no INTERNAL)."""
    data = flipped(COMPRESSED[name], edits)
    if name == "meshopt.glb":
        path = fuzz_dir / name
        path.write_bytes(data)
    else:
        doc = copy.deepcopy(DRACO_DOC)
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
        path = fuzz_dir / "draco.gltf"
        path.write_text(json.dumps(doc))
    must_not_crash(path)

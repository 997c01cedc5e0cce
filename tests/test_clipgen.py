"""The clip generator: reproducible bytes and valid, purposeful glTF 2.0 files.

The oracles are independent of animkit: a GLB reader and accessor decoder written here from the
glTF 2.0 specification, pygltflib's parser, Pillow's PNG decoder and scipy's rotations.
"""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from PIL import Image
from scipy import ndimage
from scipy.spatial.transform import Rotation, Slerp

from animkit.clipgen import CLIP_BUILDERS, build_clip, main, write_clips
from animkit.errors import AnimkitError

CLIPS = Path(__file__).resolve().parent.parent / "clips"

# name -> (number of channels, clip duration in seconds), as documented in clips/README.md
DOCUMENTED = {
    "robot_arm": (7, 4.0),
    "gimbal": (4, 6.0),
    "tumbling_die": (1, 5.0),
    "checker_flyover": (2, 8.0),
    "interpolation_trio": (6, 4.0),
    "solar_system": (4, 6.0),
}
NAMES = list(DOCUMENTED)

_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


# --------------------------------------------------------------------------- spec-level reader


def read_glb(data: bytes):
    """(json dict, BIN chunk bytes) of a GLB, checking the container layout of the spec."""
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2 and length == len(data)
    json_len, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == 0x4E4F534A and json_len % 4 == 0
    doc = json.loads(data[20:20 + json_len].decode("utf-8"))
    bin_at = 20 + json_len
    bin_len, bin_type = struct.unpack_from("<II", data, bin_at)
    assert bin_type == 0x004E4942 and bin_len % 4 == 0
    assert bin_at + 8 + bin_len == len(data)
    return doc, data[bin_at + 8:bin_at + 8 + bin_len]


def accessor(doc, blob, index) -> np.ndarray:
    """Decode accessor ``index`` as (count, width) (non-sparse, as the generator writes them)."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = np.dtype(_COMPONENTS[acc["componentType"]]).newbyteorder("<")
    width = _WIDTH[acc["type"]]
    stride = view.get("byteStride", width * dtype.itemsize)
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    assert start % dtype.itemsize == 0
    end = start + stride * (acc["count"] - 1) + width * dtype.itemsize
    assert end <= view.get("byteOffset", 0) + view["byteLength"]
    raw = np.frombuffer(blob, dtype=np.uint8, count=end - start, offset=start)
    rows = np.lib.stride_tricks.as_strided(
        raw, shape=(acc["count"], width * dtype.itemsize), strides=(stride, 1)
    )
    return np.ascontiguousarray(rows).view(dtype).reshape(acc["count"], width)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("clips")
    write_clips(out)
    return out


@pytest.fixture(scope="module")
def parsed():
    return {name: read_glb((CLIPS / f"{name}.glb").read_bytes()) for name in NAMES}


def parents(doc) -> dict[int, int]:
    return {c: p for p, node in enumerate(doc["nodes"]) for c in node.get("children", [])}


def local_matrix(node, overrides) -> np.ndarray:
    t = overrides.get("translation", node.get("translation", [0.0, 0.0, 0.0]))
    q = overrides.get("rotation", node.get("rotation", [0.0, 0.0, 0.0, 1.0]))
    s = overrides.get("scale", node.get("scale", [1.0, 1.0, 1.0]))
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(q).as_matrix() * np.asarray(s)  # R @ diag(s)
    m[:3, 3] = t
    return m


def world_matrices(doc, values: dict[int, dict]) -> list[np.ndarray]:
    par = parents(doc)
    out: dict[int, np.ndarray] = {}

    def world(i):
        if i not in out:
            local = local_matrix(doc["nodes"][i], values.get(i, {}))
            out[i] = local if i not in par else world(par[i]) @ local
        return out[i]

    return [world(i) for i in range(len(doc["nodes"]))]


def channel_keys(doc, blob, anim):
    """Per channel: (node, path, times (K,), key values (K, C), interpolation, raw output)."""
    rows = []
    for ch in anim["channels"]:
        smp = anim["samplers"][ch["sampler"]]
        times = accessor(doc, blob, smp["input"])[:, 0].astype(np.float64)
        out = accessor(doc, blob, smp["output"]).astype(np.float64)
        interp = smp.get("interpolation", "LINEAR")
        keys = out[1::3] if interp == "CUBICSPLINE" else out
        rows.append((ch["target"]["node"], ch["target"]["path"], times, keys, interp, out))
    return rows


def key_angles(q) -> np.ndarray:
    """Angles (degrees) between consecutive key rotations, by scipy."""
    r = Rotation.from_quat(q)
    return np.degrees((r[1:] * r[:-1].inv()).magnitude())


def by_name(doc) -> dict[str, int]:
    return {node.get("name"): i for i, node in enumerate(doc["nodes"])}


# --------------------------------------------------------------------------- reproducibility


def test_generator_reproduces_the_committed_clips_byte_for_byte(generated):
    assert sorted(p.name for p in generated.iterdir()) == sorted(f"{n}.glb" for n in NAMES)
    for name in NAMES:
        assert (generated / f"{name}.glb").read_bytes() == (CLIPS / f"{name}.glb").read_bytes(), name


def test_builders_are_the_documented_clips():
    assert list(CLIP_BUILDERS) == NAMES


def test_build_clip_unknown_name_lists_the_known_ones():
    with pytest.raises(AnimkitError, match="robot_arm"):
        build_clip("robot_leg")


def test_command_line_writes_into_the_given_folder(tmp_path, capsys):
    assert main([str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "gimbal.glb").read_bytes() == (CLIPS / "gimbal.glb").read_bytes()
    assert "gimbal.glb" in capsys.readouterr().out


# --------------------------------------------------------------------------- structure


@pytest.mark.parametrize("name", NAMES)
def test_clip_is_small_and_parses_with_pygltflib(name):
    data = (CLIPS / f"{name}.glb").read_bytes()
    assert len(data) <= 200 * 1024
    doc = pygltflib.GLTF2.load_from_bytes(data)
    assert doc.asset.version == "2.0"
    assert len(doc.binary_blob()) >= doc.buffers[0].byteLength


@pytest.mark.parametrize("name", NAMES)
def test_buffer_views_are_aligned_and_inside_the_buffer(name, parsed):
    doc, blob = parsed[name]
    assert len(doc["buffers"]) == 1 and "uri" not in doc["buffers"][0]
    # The BIN chunk may only pad the buffer to a multiple of four bytes.
    assert 0 <= len(blob) - doc["buffers"][0]["byteLength"] < 4
    for view in doc["bufferViews"]:
        assert view.get("byteOffset", 0) % 4 == 0
        assert view.get("byteOffset", 0) + view["byteLength"] <= doc["buffers"][0]["byteLength"]


@pytest.mark.parametrize("name", NAMES)
def test_meshes_have_bounds_normals_and_outward_winding(name, parsed):
    doc, blob = parsed[name]
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            attrs = prim["attributes"]
            pos = accessor(doc, blob, attrs["POSITION"])
            acc = doc["accessors"][attrs["POSITION"]]
            assert acc["min"] == pos.min(axis=0).tolist() and acc["max"] == pos.max(axis=0).tolist()
            nrm = accessor(doc, blob, attrs["NORMAL"]).astype(np.float64)
            np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-6)
            assert "COLOR_0" in attrs or "TEXCOORD_0" in attrs
            for key in ("COLOR_0", "TEXCOORD_0"):
                if key in attrs:
                    assert accessor(doc, blob, attrs[key]).shape[0] == pos.shape[0]
            if "COLOR_0" in attrs:
                col = accessor(doc, blob, attrs["COLOR_0"])
                assert col.min() >= 0.0 and col.max() <= 1.0
            idx = accessor(doc, blob, prim["indices"])[:, 0].astype(np.int64).reshape(-1, 3)
            assert prim.get("mode", 4) == 4 and idx.max() < len(pos)
            p = pos.astype(np.float64)[idx]
            face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
            assert np.all(np.linalg.norm(face, axis=1) > 1e-9), "degenerate triangle"
            # Counter-clockwise from outside: the face normal agrees with the vertex normals.
            assert np.all(np.einsum("ij,ij->i", face, nrm[idx].sum(axis=1)) > 0.0)
    assert sum(len(m["primitives"]) for m in doc["meshes"]) >= 1
    assert len(doc["nodes"]) >= 2  # a hierarchy or at least a mesh and a camera


@pytest.mark.parametrize("name", NAMES)
def test_animation_samplers_are_valid(name, parsed):
    doc, blob = parsed[name]
    assert len(doc["animations"]) == 1
    anim = doc["animations"][0]
    n_channels, duration = DOCUMENTED[name]
    assert len(anim["channels"]) == n_channels
    ends = []
    for smp in anim["samplers"]:
        acc = doc["accessors"][smp["input"]]
        times = accessor(doc, blob, smp["input"])[:, 0]
        assert acc["min"] == [float(times.min())] and acc["max"] == [float(times.max())]
        assert np.all(np.diff(times) > 0) and times[0] >= 0
        n_out = doc["accessors"][smp["output"]]["count"]
        interp = smp.get("interpolation", "LINEAR")
        assert n_out == (3 * len(times) if interp == "CUBICSPLINE" else len(times))
        ends.append(float(times[-1]))
    assert max(ends) == pytest.approx(duration)
    targets = set()
    for node, path, times, keys, interp, out in channel_keys(doc, blob, anim):
        assert (node, path) not in targets
        targets.add((node, path))
        assert "matrix" not in doc["nodes"][node]
        if path == "rotation":
            np.testing.assert_allclose(np.linalg.norm(keys, axis=1), 1.0, atol=1e-6)
            # Consecutive keys in one hemisphere, so that nlerp and slerp take the same arc.
            assert np.all(np.einsum("ij,ij->i", keys[1:], keys[:-1]) >= 0)
            assert np.all(key_angles(keys) < 180.0)


@pytest.mark.parametrize("name", NAMES)
def test_textures_are_small_pngs_inside_the_glb(name, parsed):
    doc, blob = parsed[name]
    for image in doc.get("images", []):
        view = doc["bufferViews"][image["bufferView"]]
        data = blob[view.get("byteOffset", 0):view.get("byteOffset", 0) + view["byteLength"]]
        assert image["mimeType"] == "image/png"
        with Image.open(io.BytesIO(data)) as im:
            im.load()
            assert im.format == "PNG" and 64 <= min(im.size) and max(im.size) <= 256
    for mat in doc["materials"]:
        info = mat["pbrMetallicRoughness"].get("baseColorTexture")
        if info is not None:
            tex = doc["textures"][info["index"]]
            assert tex["source"] < len(doc["images"]) and tex["sampler"] < len(doc["samplers"])


@pytest.mark.parametrize("name", [n for n in NAMES if n != "checker_flyover"])
def test_static_camera_frames_the_scene_at_every_common_key(name, parsed):
    doc, blob = parsed[name]
    cams = [i for i, n in enumerate(doc["nodes"]) if "camera" in n]
    assert len(cams) == 1 and cams[0] in doc["scenes"][doc["scene"]]["nodes"]
    persp = doc["cameras"][doc["nodes"][cams[0]]["camera"]]["perspective"]
    tan_y = np.tan(persp["yfov"] / 2.0)
    tan_x = tan_y * persp["aspectRatio"]
    rows = channel_keys(doc, blob, doc["animations"][0])
    assert all(node != cams[0] for node, *_ in rows)
    right = Rotation.from_quat(doc["nodes"][cams[0]]["rotation"]).apply([1.0, 0.0, 0.0])
    assert abs(right[1]) < 1e-6  # no roll: the horizon stays level
    common = set(np.round(rows[0][2], 6))
    for row in rows[1:]:
        common &= set(np.round(row[2], 6))
    assert common
    for t in sorted(common):
        values: dict[int, dict] = {}
        for node, path, times, keys, interp, out in rows:
            k = int(np.argmin(np.abs(times - t)))
            values.setdefault(node, {})[path] = keys[k]
        worlds = world_matrices(doc, values)
        view = np.linalg.inv(worlds[cams[0]])
        for i, node in enumerate(doc["nodes"]):
            if "mesh" not in node:
                continue
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                pos = accessor(doc, blob, prim["attributes"]["POSITION"]).astype(np.float64)
                eye = (view @ worlds[i] @ np.c_[pos, np.ones(len(pos))].T)[:3]
                depth = -eye[2]
                assert np.all(depth > persp["znear"]) and np.all(depth < persp["zfar"])
                assert np.all(np.abs(eye[0]) < tan_x * depth), (t, node.get("name"))
                assert np.all(np.abs(eye[1]) < tan_y * depth), (t, node.get("name"))


# --------------------------------------------------------------------------- the ideas


def test_robot_arm_is_a_five_link_chain_with_large_single_axis_keys(parsed):
    doc, blob = parsed["robot_arm"]
    idx = by_name(doc)
    par = parents(doc)
    chain = ["base", "shoulder", "upper_arm", "forearm", "hand"]
    assert chain[0] in [doc["nodes"][i]["name"] for i in doc["scenes"][0]["nodes"]]
    for parent, child in zip(chain, chain[1:]):
        assert par[idx[child]] == idx[parent]
    rows = {doc["nodes"][n]["name"]: (path, keys) for n, path, _, keys, _, _ in
            channel_keys(doc, blob, doc["animations"][0])}
    largest = 0.0
    for link in chain:
        path, keys = rows[link]
        assert path == "rotation"
        axes = keys[:, :3][np.linalg.norm(keys[:, :3], axis=1) > 1e-6]
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        assert np.allclose(np.abs(axes @ axes[0]), 1.0, atol=1e-6)  # one joint axis per link
        assert Rotation.from_quat(keys[0]).approx_equal(Rotation.from_quat(keys[-1]))  # loops
        largest = max(largest, key_angles(keys).max())
    assert largest > 90.0
    assert rows["finger_left"][0] == "translation" and rows["finger_right"][0] == "translation"


def test_gimbal_rings_are_euler_and_the_twin_slerps_their_composition(parsed):
    doc, blob = parsed["gimbal"]
    idx = by_name(doc)
    par = parents(doc)
    assert par[idx["middle_pitch"]] == idx["outer_yaw"] and par[idx["inner_roll"]] == idx["middle_pitch"]
    rows = {doc["nodes"][n]["name"]: (times, keys, interp) for n, _, times, keys, interp, _ in
            channel_keys(doc, blob, doc["animations"][0])}
    angles = {}
    for ring, axis in [("outer_yaw", 1), ("middle_pitch", 0), ("inner_roll", 2)]:
        times, keys, interp = rows[ring]
        assert interp == "LINEAR"
        others = [a for a in range(3) if a != axis]
        np.testing.assert_allclose(keys[:, others], 0.0, atol=1e-7)
        angles[ring] = np.degrees(2.0 * np.arctan2(keys[:, axis], keys[:, 3]))
    assert np.isclose(np.abs(angles["middle_pitch"]), 90.0, atol=1e-4).any()  # gimbal lock
    times, twin, interp = rows["twin_slerp"]
    assert interp == "LINEAR"
    np.testing.assert_array_equal(times, rows["outer_yaw"][0])
    ypr = np.stack([angles["outer_yaw"], angles["middle_pitch"], angles["inner_roll"]], -1)
    expected = Rotation.from_euler("YXZ", ypr, degrees=True)  # intrinsic: Ry Rx Rz
    assert np.all((Rotation.from_quat(twin) * expected.inv()).magnitude() < 1e-6)
    assert doc["nodes"][idx["twin_slerp"]]["mesh"] == doc["nodes"][idx["gimbal_payload"]]["mesh"]
    # Between keys the gimbal (ring angles lerped) and the twin (slerp) part visibly, except
    # while locked (t = 2..3 s), where both turn about one world axis.
    mid = times[:-1] + np.diff(times) / 2.0
    euler = Rotation.from_euler("YXZ", np.stack([np.interp(mid, times, a) for a in ypr.T], -1), degrees=True)
    apart = np.degrees((Slerp(times, Rotation.from_quat(twin))(mid) * euler.inv()).magnitude())
    assert apart.max() > 10.0 and apart[2] < 1e-3


def test_tumbling_die_has_large_keys_and_a_six_face_atlas(parsed):
    doc, blob = parsed["tumbling_die"]
    ((node, path, times, keys, interp, _),) = channel_keys(doc, blob, doc["animations"][0])
    assert path == "rotation" and interp == "LINEAR"
    steps = key_angles(keys)
    assert np.all(steps >= 120.0 - 1e-4) and np.all(steps <= 170.0)
    # A quarter into each step, nlerp lags slerp by degrees and Euler-angle lerp strays far.
    quarter = times[:-1] + np.diff(times) / 4.0
    slerp = Slerp(times, Rotation.from_quat(keys))(quarter)
    lerp = 0.75 * keys[:-1] + 0.25 * keys[1:]
    nlerp = Rotation.from_quat(lerp / np.linalg.norm(lerp, axis=1, keepdims=True))
    xyz = Rotation.from_quat(keys).as_euler("XYZ")
    euler = Rotation.from_euler("XYZ", 0.75 * xyz[:-1] + 0.25 * xyz[1:])
    assert np.degrees((nlerp * slerp.inv()).magnitude()).max() > 4.0
    assert np.degrees((euler * slerp.inv()).magnitude()).max() > 45.0
    prim = doc["meshes"][doc["nodes"][node]["mesh"]]["primitives"][0]
    assert "baseColorTexture" in doc["materials"][prim["material"]]["pbrMetallicRoughness"]
    uv = accessor(doc, blob, prim["attributes"]["TEXCOORD_0"]).reshape(6, 4, 2)
    assert uv.min() >= 0.0 and uv.max() <= 1.0
    rects = {tuple(np.round(np.r_[f.min(axis=0), f.max(axis=0)], 5)) for f in uv}
    assert len(rects) == 6  # every face shows its own atlas cell


def test_die_faces_show_one_to_six_pips_and_opposite_faces_sum_to_seven(parsed):
    doc, blob = parsed["tumbling_die"]
    prim = doc["meshes"][0]["primitives"][0]
    uv = accessor(doc, blob, prim["attributes"]["TEXCOORD_0"]).reshape(6, 4, 2)
    normals = accessor(doc, blob, prim["attributes"]["NORMAL"]).reshape(6, 4, 3)[:, 0]
    view = doc["bufferViews"][doc["images"][0]["bufferView"]]
    png = blob[view["byteOffset"]:view["byteOffset"] + view["byteLength"]]
    with Image.open(io.BytesIO(png)) as im:
        texels = np.asarray(im.convert("L"), dtype=np.float64)
    h, w = texels.shape
    values = []
    for face in uv:
        (u0, v0), (u1, v1) = face.min(axis=0), face.max(axis=0)
        cell = texels[int(round(v0 * h)) + 4:int(round(v1 * h)) - 4, int(round(u0 * w)) + 4:int(round(u1 * w)) - 4]
        values.append(ndimage.label(cell < 128)[1])  # dark blobs inside the border: the pips
    assert sorted(values) == [1, 2, 3, 4, 5, 6]
    for i, j in zip(*np.nonzero(normals @ normals.T < -0.5)):
        assert values[i] + values[j] == 7


def test_checker_flyover_camera_skims_a_repeating_plane(parsed):
    doc, blob = parsed["checker_flyover"]
    idx = by_name(doc)
    cam = idx["camera"]
    assert "camera" in doc["nodes"][cam]
    rows = {path: (times, keys) for n, path, times, keys, _, _ in channel_keys(doc, blob, doc["animations"][0])
            if n == cam}
    assert set(rows) == {"translation", "rotation"}
    sampler = doc["samplers"][doc["textures"][0]["sampler"]]
    assert sampler["wrapS"] == 10497 and sampler["wrapT"] == 10497
    ground = doc["meshes"][doc["nodes"][idx["ground"]]["mesh"]]["primitives"][0]["attributes"]
    assert accessor(doc, blob, ground["TEXCOORD_0"]).max() > 10.0
    pos = accessor(doc, blob, ground["POSITION"])
    height = rows["translation"][1][:, 1]
    assert np.all(height > 0.2) and np.all(height < 2.0)
    xz = rows["translation"][1][:, [0, 2]]
    assert np.all(xz > pos[:, [0, 2]].min(axis=0)) and np.all(xz < pos[:, [0, 2]].max(axis=0))
    forward = Rotation.from_quat(rows["rotation"][1]).apply([0.0, 0.0, -1.0])
    below_horizon = -np.degrees(np.arcsin(forward[:, 1]))
    assert np.all(below_horizon > 2.0) and np.all(below_horizon < 20.0)  # grazing


def test_interpolation_trio_shares_keys_across_the_three_modes(parsed):
    doc, blob = parsed["interpolation_trio"]
    rows = channel_keys(doc, blob, doc["animations"][0])
    modes = {}
    for node, path, times, keys, interp, out in rows:
        modes.setdefault(doc["nodes"][node]["name"], {})[path] = (times, keys, interp, out)
    assert {m["translation"][2] for m in modes.values()} == {"STEP", "LINEAR", "CUBICSPLINE"}
    ref = modes["linear"]
    for name in ("step", "cubicspline"):
        for path in ("translation", "rotation"):
            times, keys, interp, _ = modes[name][path]
            assert interp == modes[name]["translation"][2]
            np.testing.assert_array_equal(times, ref[path][0])
            shift = keys - ref[path][1]
            if path == "translation":  # side by side: only x differs, by a constant
                assert np.ptp(shift[:, 0]) < 1e-6 and abs(shift[0, 0]) > 1.0
                shift = shift[:, 1:]
            np.testing.assert_allclose(shift, 0.0, atol=1e-7)
    for path in ("translation", "rotation"):
        out = modes["cubicspline"][path][3].reshape(-1, 3, modes["cubicspline"][path][3].shape[1])
        tangents = out[:, [0, 2]]
        assert np.abs(tangents).max() > 0.1
    t_out = modes["cubicspline"]["translation"][3].reshape(-1, 3, 3)
    assert np.abs(t_out[:, 0] - t_out[:, 2]).max() > 1.0  # a kink: in- and out-tangents differ


def test_solar_system_nests_pivots_and_pulses_the_sun(parsed):
    doc, blob = parsed["solar_system"]
    idx = by_name(doc)
    par = parents(doc)
    chain = ["planet_orbit", "planet", "moon_tilt", "moon_orbit", "moon"]
    for parent, child in zip(chain, chain[1:]):
        assert par[idx[child]] == idx[parent]
    assert idx["sun"] not in par and idx["planet_orbit"] not in par
    rows = {(doc["nodes"][n]["name"], path): keys for n, path, _, keys, _, _ in
            channel_keys(doc, blob, doc["animations"][0])}
    assert np.ptp(rows[("sun", "scale")], axis=0).min() > 0.1
    for pivot in ("planet_orbit", "moon_orbit"):
        keys = rows[(pivot, "rotation")]
        np.testing.assert_allclose(keys[:, [0, 2]], 0.0, atol=1e-7)  # orbits about +Y
        assert key_angles(keys).sum() >= 360.0 - 1e-3
    for body in ("sun", "planet", "moon"):
        prim = doc["meshes"][doc["nodes"][idx[body]]["mesh"]]["primitives"][0]
        assert "COLOR_0" in prim["attributes"]

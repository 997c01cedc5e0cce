"""KHR_animation_pointer and KHR_node_visibility in the renderer's state and in rendered frames.

Oracles: the raw files read with json + numpy and the spec's interpolation
(tests/anim/test_pointer.py's RawDoc, tests/anim/gltf_raw.py's spec_sample), the sRGB transfer
function (IEC 61966-2-1) and a pinhole projection written out here, naive recursion for the
visibility of a hierarchy.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.errors import AnimkitError, AnimkitWarning
from animkit.render.animated import animated_state, hierarchy_visible
from animkit.scene.graph import Scene

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "anim"))
from gltf_raw import spec_sample  # noqa: E402
from pointer_raw import POINTER_DIR, RawDoc, gen  # noqa: E402

SIZE = 48


def load(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(POINTER_DIR / name)


def raw_value(name, pointer, t):
    """The spec's value of ``pointer`` at ``t`` from the raw file (the clip's range clamps t)."""
    raw = RawDoc(POINTER_DIR / name)
    for _, p, _, _, track in raw.channels(0):
        if p == pointer:
            return spec_sample(track, t)
    raise KeyError(pointer)


def srgb8(linear):
    """8-bit sRGB code of linear values in [0, 1] (IEC 61966-2-1)."""
    c = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.round(255.0 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055))


def pixel_of(point, eye_z=3.0, yfov=math.radians(40.0), size=SIZE):
    """(row, col) of a world point seen by the test files' camera 0 (at (0, 0, eye_z), looking down -Z)."""
    x, y, z = point
    f = 1.0 / math.tan(yfov / 2)
    ndc_x, ndc_y = f * x / (eye_z - z), f * y / (eye_z - z)
    return int((1 - ndc_y) / 2 * size), int((1 + ndc_x) / 2 * size)


def test_state_applies_material_pointers():
    asset = load("color_step.gltf")
    clip = asset.clips[0]
    before = [m.base_color_factor.copy() for m in asset.materials]
    for t in (0.0, 0.4, 1.0, 1.9, 2.5, 3.0, 3.7):
        state = animated_state(asset, clip.sample(t))
        mat = state.materials[0]
        np.testing.assert_allclose(mat.base_color_factor,
                                   raw_value("color_step.gltf", "/materials/0/pbrMetallicRoughness/baseColorFactor",
                                             t), atol=1e-6)
        np.testing.assert_allclose(mat.emissive_factor, raw_value("color_step.gltf", "/materials/0/emissiveFactor", t),
                                   atol=1e-6)
        assert mat.alpha_cutoff == pytest.approx(raw_value("color_step.gltf", "/materials/0/alphaCutoff",
                                                           min(max(t, 0.0), 4.0))[0], abs=1e-6)
        assert isinstance(mat.alpha_cutoff, float) and mat.unlit and mat.name == asset.materials[0].name
    # the asset's own materials are never changed
    for m, b in zip(asset.materials, before):
        np.testing.assert_array_equal(m.base_color_factor, b)
    rest = animated_state(asset)
    assert rest.materials == asset.materials and rest.visible.all()


def test_state_applies_texture_transform_pointers():
    asset = load("texture_transform.gltf")
    name, base = "texture_transform.gltf", gen.BASE_TT
    for t in np.linspace(0.0, 2.5, 11):
        ref = animated_state(asset, asset.clips[0].sample(t)).materials[0].base_color_texture
        tr = ref.transform
        np.testing.assert_allclose(tr.offset, raw_value(name, f"{base}/offset", t), atol=1e-6)
        assert tr.rotation == pytest.approx(raw_value(name, f"{base}/rotation", t)[0], abs=1e-6)
        np.testing.assert_allclose(tr.scale, raw_value(name, f"{base}/scale", t), atol=1e-6)
        # the extension's matrix T(offset) R(rotation) S(scale), written out
        c, s = math.cos(tr.rotation), math.sin(tr.rotation)
        m = np.array([[c * tr.scale[0], s * tr.scale[1], tr.offset[0]],
                      [-s * tr.scale[0], c * tr.scale[1], tr.offset[1]], [0, 0, 1]])
        np.testing.assert_allclose(tr.matrix(), m, atol=1e-12)
        assert ref.index == 0 and ref.texcoord == 0


def test_state_applies_camera_and_emissive_strength_pointers():
    asset = load("camera_zoom.gltf")
    name = "camera_zoom.gltf"
    for t in (0.0, 0.5, 1.0, 1.3, 2.0):
        state = animated_state(asset, asset.clips[0].sample(t))
        cams = state.cameras
        strength = raw_value(name, "/materials/0/extensions/KHR_materials_emissive_strength/emissiveStrength", t)[0]
        assert state.materials[0].emissive_strength == pytest.approx(strength, abs=1e-6)
        yfov = raw_value(name, "/cameras/0/perspective/yfov", t)[0]
        znear = raw_value(name, "/cameras/0/perspective/znear", t)[0]
        assert cams[0].yfov == pytest.approx(yfov, abs=1e-6) and cams[0].znear == pytest.approx(znear, abs=1e-6)
        p = cams[0].projection()
        assert p[1, 1] == pytest.approx(1 / math.tan(yfov / 2), rel=1e-6)  # glTF's perspective matrix
        assert p[2, 3] == pytest.approx(-2 * znear, rel=1e-6)  # infinite far plane
        xmag = raw_value(name, "/cameras/1/orthographic/xmag", t)[0]
        ymag = raw_value(name, "/cameras/1/orthographic/ymag", t)[0]
        assert (cams[1].xmag, cams[1].ymag) == (pytest.approx(xmag, abs=1e-6), pytest.approx(ymag, abs=1e-6))
        assert cams[1].projection()[0, 0] == pytest.approx(1 / xmag, rel=1e-6)


def test_state_applies_light_pointers():
    asset = load("light_ramp.gltf")
    name, lp = "light_ramp.gltf", "/extensions/KHR_lights_punctual/lights"
    assert [light.type for light in asset.lights] == ["spot", "directional"]
    for t in (0.0, 0.9, 1.5, 2.2, 3.0):
        lights = animated_state(asset, asset.clips[0].sample(t)).lights
        assert lights[0].intensity == pytest.approx(raw_value(name, f"{lp}/0/intensity", t)[0], abs=1e-6)
        np.testing.assert_allclose(lights[0].color, raw_value(name, f"{lp}/0/color", t), atol=1e-6)
        assert lights[0].range == pytest.approx(raw_value(name, f"{lp}/0/range", t)[0], abs=1e-6)
        assert lights[0].inner_cone_angle == pytest.approx(raw_value(name, f"{lp}/0/spot/innerConeAngle", t)[0],
                                                           abs=1e-6)
        assert lights[0].outer_cone_angle == pytest.approx(raw_value(name, f"{lp}/0/spot/outerConeAngle", t)[0],
                                                           abs=1e-6)
        assert lights[1].intensity == pytest.approx(raw_value(name, f"{lp}/1/intensity", min(max(t, 0), 3))[0],
                                                    abs=1e-6)
        assert lights[1].type == "directional" and lights[0].type == "spot"


def test_state_visibility_toggles_and_hides_the_subtree():
    asset = load("visibility.gltf")
    np.testing.assert_array_equal(asset.visible, [True, True, False, True])
    clip = asset.clips[0]
    for t, shown in ((0.0, True), (0.5, True), (1.0, False), (1.5, False), (2.0, True), (2.5, True)):
        visible = animated_state(asset, clip.sample(t)).visible
        np.testing.assert_array_equal(visible, [shown, shown, False, True])  # node 1 follows its parent 0


def test_hierarchy_visible_equals_recursion_on_random_trees():
    rng = np.random.default_rng(13)
    for _ in range(40):
        n = int(rng.integers(1, 40))
        parent = np.array([-1] + [int(rng.integers(-1, k)) for k in range(1, n)])
        perm = rng.permutation(n)  # parents need not come first
        inv = np.argsort(perm)
        parent = np.where(parent[perm] >= 0, inv[np.maximum(parent[perm], 0)], -1)
        own = rng.random(n) < 0.8
        scene = Scene(parent, [""] * n, [-1] * n, [-1] * n, [-1] * n, np.zeros((n, 3)),
                      np.tile([0.0, 0, 0, 1], (n, 1)), np.ones((n, 3)), np.tile(np.eye(4), (n, 1, 1)),
                      np.zeros(n, bool), {})

        def shown(i):
            return bool(own[i]) and (parent[i] < 0 or shown(parent[i]))

        np.testing.assert_array_equal(hierarchy_visible(scene, own), [shown(i) for i in range(n)])


def test_state_rejects_a_batched_pose():
    asset = load("color_step.gltf")
    with pytest.raises(AnimkitError):
        animated_state(asset, asset.clips[0].sample_many([0.0, 1.0]))


def _render(asset, t):
    return np.asarray(animkit.render_frame(asset, t, size=(SIZE, SIZE), camera=0, lighting="unlit"))


def test_rendered_cube_colour_follows_the_stepped_base_color():
    asset = load("color_step.gltf")
    row, col = pixel_of((0.0, 0.0, 0.5))
    for k, t in enumerate((0.5, 1.5, 2.5, 3.5)):
        got = _render(asset, t)[row, col, :3].astype(int)
        want = srgb8(gen.STEP_COLORS[k][:3])  # unlit: the base colour factor, sRGB-encoded
        assert np.abs(got - want).max() <= 1, (t, got, want)


def test_rendered_hidden_node_and_its_child_vanish():
    asset = load("visibility.gltf")
    parent_px, child_px, hidden_px = pixel_of((-0.8, 0, 0.25)), pixel_of((0.8, 0, 0.25)), pixel_of((0, 0, 0.25))
    orange = srgb8([1.0, 0.5, 0.0])
    shown, hidden = _render(asset, 0.5), _render(asset, 1.5)
    background = hidden[0, 0, :3].astype(int)
    for px in (parent_px, child_px):
        assert np.abs(shown[px][:3].astype(int) - orange).max() <= 1
        np.testing.assert_array_equal(hidden[px][:3], background)
    np.testing.assert_array_equal(shown[hidden_px][:3], background)  # node 2: hidden by its own flag
    # nothing but the hidden nodes changed: the frame at 1.5 s is all background
    assert (hidden[..., :3] == background).all()
    np.testing.assert_array_equal(_render(asset, 2.5), shown)  # shown again


def test_rendered_camera_zoom_follows_the_animated_yfov():
    asset = load("camera_zoom.gltf")
    centres = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1  # pixel centres in NDC
    for t in (0.0, 1.0, 1.6):
        yfov = raw_value("camera_zoom.gltf", "/cameras/0/perspective/yfov", t)[0]
        half = 0.5 / (3.0 - 0.5) / math.tan(yfov / 2)  # the front face's half width in NDC (pinhole)
        row = _render(asset, t)[SIZE // 2, :, :3].astype(int)
        covered = np.flatnonzero(np.abs(row - row[0]).max(axis=1) > 0)
        want = np.flatnonzero(np.abs(centres) < half)
        assert abs(len(covered) - len(want)) <= 1 and abs(covered[0] - want[0]) <= 1, (t, covered, want)


def test_rendered_texture_transform_follows_the_animated_offset_rotation_scale():
    asset = load("texture_transform.gltf")
    base = gen.BASE_TT
    f = 1.0 / math.tan(math.radians(20.0))
    ndc = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1
    x = ndc[None, :] * 3.0 / f + 0 * ndc[:, None]  # the quad's plane z = 0, seen from z = 3
    y = -ndc[:, None] * 3.0 / f + 0 * ndc[None, :]  # rows go down
    inside = (np.abs(x) < 0.98) & (np.abs(y) < 0.98)
    uv = np.stack([(x + 1) / 2, (1 - y) / 2, np.ones_like(x)], axis=-1)  # the quad's TEXCOORD_0
    for t in (0.0, 0.6, 1.7):
        offset = raw_value("texture_transform.gltf", f"{base}/offset", t)
        rotation = raw_value("texture_transform.gltf", f"{base}/rotation", t)[0]
        scale = raw_value("texture_transform.gltf", f"{base}/scale", t)
        c, s = math.cos(rotation), math.sin(rotation)
        m = np.array([[1, 0, offset[0]], [0, 1, offset[1]], [0, 0, 1]]) @ np.array(
            [[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ np.diag([scale[0], scale[1], 1.0])  # KHR_texture_transform
        texel = (uv @ m.T)[..., :2] * 8  # 8x8 checker, REPEAT, nearest
        safe = inside & (np.abs(texel - np.round(texel)) > 0.08).all(axis=-1)
        white = (np.floor(texel).sum(axis=-1) % 2) == 1
        want = np.where(white[..., None], [255, 255, 255], [40, 90, 200])
        got = _render(asset, t)[..., :3].astype(int)
        assert safe.sum() > SIZE * SIZE // 4
        assert np.abs(got - want)[safe].max() <= 1, t


def test_rendered_light_ramp_is_affine_in_the_animated_intensity():
    asset = load("light_ramp.gltf")
    row, col = pixel_of((0.0, 0.0, 0.5))
    lp = "/extensions/KHR_lights_punctual/lights"
    times = (1.0, 1.5, 2.0)
    # the spot light's cone misses the front face's centre: only the directional light changes there
    intensity = [raw_value("light_ramp.gltf", f"{lp}/1/intensity", t)[0] for t in times]
    code = [np.asarray(animkit.render_frame(asset, t, size=(SIZE, SIZE), camera=0, lighting="file"))[row, col, 0]
            for t in times]
    c = np.asarray(code, dtype=np.float64) / 255
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    assert linear[0] > linear[1] > linear[2] > 0 and code[0] < 255
    ratio = (linear[1] - linear[2]) / (linear[0] - linear[2])
    assert ratio == pytest.approx((intensity[1] - intensity[2]) / (intensity[0] - intensity[2]), abs=0.03)


def test_state_ignores_properties_it_does_not_render():
    asset = load("color_step.gltf")
    pose = asset.clips[0].sample(0.5)
    pose.properties.update({"not a pointer": np.ones(4), "/extensions/KHR_lights_punctual/lights/x/color": np.ones(3),
                            "/materials/0/extensions/KHR_materials_clearcoat/clearcoatFactor": np.array(0.5),
                            "/materials/7/alphaCutoff": np.array(0.1)})
    state = animated_state(asset, pose)
    np.testing.assert_allclose(state.materials[0].base_color_factor, gen.STEP_COLORS[0])
    assert len(state.materials) == len(asset.materials)

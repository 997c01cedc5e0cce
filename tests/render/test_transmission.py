"""What a transmissive surface sees (:mod:`animkit.render.transmission`): the mip chain of the
opaque frame and three's mipped bicubic read of it, against the cubic B-spline written out."""

import numpy as np
import pytest

from animkit.render.texture import srgb_to_linear
from animkit.render.transmission import behind_image, behind_sample


def _frame(seed, h=12, w=20):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)


def test_behind_image_is_the_linear_frame_bottom_up_with_box_mips():
    out = _frame(1)
    texels, levels = behind_image(out)
    assert levels.tolist() == [[0, 20, 12], [240, 10, 6], [300, 5, 3], [315, 2, 1], [317, 1, 1]]
    linear = srgb_to_linear(out[::-1, :, :3] / 255.0)
    level0 = texels[:240].reshape(12, 20, 3)
    np.testing.assert_allclose(level0, linear, rtol=1e-6)
    np.testing.assert_allclose(texels[240:300].reshape(6, 10, 3),
                               linear.reshape(6, 2, 10, 2, 3).mean((1, 3)), rtol=1e-5)
    # odd sizes drop their last row or column: 3 -> 1 averages rows 0 and 1
    level2 = texels[300:315].reshape(3, 5, 3)
    np.testing.assert_allclose(texels[315:317].reshape(1, 2, 3), level2[:2, :4].reshape(1, 2, 2, 2, 3).mean((1, 3)),
                               rtol=1e-5)


def _bspline(a):
    """The uniform cubic B-spline's four weights at fraction a (the textbook basis)."""
    return np.array([(1 - a) ** 3, 3 * a ** 3 - 6 * a ** 2 + 4, -3 * a ** 3 + 3 * a ** 2 + 3 * a + 1, a ** 3]) / 6


def _direct(img, x, y):
    """16-tap B-spline of an (h, w, 3) image at normalized (x, y), texel centres at (i + 0.5) / w."""
    h, w = img.shape[:2]
    s, t = x * w - 0.5, y * h - 0.5
    i, j = int(np.floor(s)), int(np.floor(t))
    wx, wy = _bspline(s - i), _bspline(t - j)
    return sum(wy[b] * wx[a] * img[j - 1 + b, i - 1 + a] for a in range(4) for b in range(4))


@pytest.mark.parametrize("seed", range(4))
def test_bicubic_read_is_the_cubic_b_spline(seed):
    rng = np.random.default_rng(seed)
    texels, levels = behind_image(_frame(seed, 32, 48))
    img0 = texels[:32 * 48].reshape(32, 48, 3).astype(np.float64)
    img1 = texels[levels[1, 0]:levels[2, 0]].reshape(16, 24, 3).astype(np.float64)
    for _ in range(20):
        # away from the border (no clamping), at level 0, then between levels 0 and 1
        x, y = rng.uniform(0.2, 0.8, 2)
        got = np.array(behind_sample((texels, levels), x, y, 0.0))
        np.testing.assert_allclose(got, _direct(img0, x, y), rtol=1e-5, atol=1e-6)
        rough = rng.uniform(0.01, 0.99) / np.log2(48)  # lod in (0, 1)
        lod = np.log2(48) * rough
        want = _direct(img0, x, y) * (1 - lod) + _direct(img1, x, y) * lod
        np.testing.assert_allclose(behind_sample((texels, levels), x, y, rough), want, rtol=1e-5, atol=1e-6)


def test_a_pixel_centre_reads_the_1_4_1_blur():
    # At lod 0 and a pixel's centre the B-spline is the separable (1, 4, 1) / 6 kernel.
    texels, levels = behind_image(_frame(7))
    img = texels[:240].reshape(12, 20, 3).astype(np.float64)
    k = np.array([1, 4, 1]) / 6
    px, py = 9, 5
    want = np.einsum("i,j,ijc->c", k, k, img[py - 1:py + 2, px - 1:px + 2])
    np.testing.assert_allclose(behind_sample((texels, levels), (px + 0.5) / 20, (py + 0.5) / 12, 0.0), want,
                               rtol=1e-5)


def _glass_scene(tmp_path, name, glass, *, red=True, glass_z=0.5, glass_scale=0.5):
    """A red quad at z = 0 (optional) and a quad glass_scale its size at glass_z (camera at
    z = 2) whose material is updated by ``glass``."""
    import json

    from test_frame import quad_gltf
    path = quad_gltf(tmp_path, (0.9, 0.1, 0.1, 1.0), unlit=False, name=name)
    doc = json.loads(path.read_text())
    doc["materials"].append({"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.9, 0.7, 1.0], "metallicFactor": 0.0,
                                                      "roughnessFactor": 0.2}, **glass})
    doc["meshes"].append({"primitives": [dict(doc["meshes"][0]["primitives"][0], material=1)]})
    doc["nodes"].append({"mesh": 1, "translation": [0, 0, glass_z], "scale": [glass_scale, glass_scale, 1.0]})
    doc["scenes"][0]["nodes"] = ([0] if red else []) + [1, len(doc["nodes"]) - 1]
    doc["extensionsUsed"] = sorted({"KHR_materials_transmission", *glass.get("extensions", {})})
    path.write_text(json.dumps(doc))
    return path


def _frame_of(path):
    import animkit
    return np.asarray(animkit.render_frame(animkit.load(path), 0.0, size=(48, 36), lighting="key", aa=1,
                                           background=(0, 0, 0)))


_GLASS = {"extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}}}


def test_fully_transmissive_glass_over_nothing_shows_only_its_reflection(tmp_path):
    # With nothing behind it, a fully transmissive dielectric keeps its specular reflection and
    # loses its diffuse layer: the frame of a black opaque dielectric, bit for bit.
    black = {"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0, "roughnessFactor": 0.2}}
    glass = _frame_of(_glass_scene(tmp_path, "g.gltf", _GLASS, red=False))
    assert np.array_equal(glass, _frame_of(_glass_scene(tmp_path, "b.gltf", black, red=False)))
    assert glass[18, 24, :3].max() > 0  # the reflection is there


def test_glass_shows_what_lies_behind_it_and_hides_behind_opaque_surfaces(tmp_path):
    alone = _frame_of(_glass_scene(tmp_path, "a.gltf", _GLASS, red=False))
    over_red = _frame_of(_glass_scene(tmp_path, "r.gltf", _GLASS))
    centre = over_red[18, 24, :3].astype(int) - alone[18, 24, :3]
    assert centre[0] > 60 and centre[0] > 4 * max(centre[1], centre[2])  # the red quad, seen through
    # glass behind the red quad: not drawn (depth-tested against the opaque pass)
    red_only = _frame_of(_glass_scene(tmp_path, "o.gltf", {"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 0]}},
                                      glass_z=-5.0))
    hidden = _frame_of(_glass_scene(tmp_path, "h.gltf", _GLASS, glass_z=-0.5))
    assert np.array_equal(hidden, red_only)


def test_dispersion_refracts_each_channel_with_an_ior_of_its_own(tmp_path):
    # KHR_materials_dispersion: red and blue are refracted with iors (ior - 1) dispersion / 40
    # below and above the material's (three's halfSpread), green with the material's own, so
    # through a thick pane larger than the red quad behind it the green channel stays as it
    # was, bit for bit, and the red and blue channels move apart at the quad's edges.
    volume = {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.5},
              "KHR_materials_volume": {"thicknessFactor": 1.0}}
    plain = _frame_of(_glass_scene(tmp_path, "p.gltf", {"extensions": volume}, glass_scale=1.5))
    spread = {**volume, "KHR_materials_dispersion": {"dispersion": 20.0}}
    apart = _frame_of(_glass_scene(tmp_path, "d.gltf", {"extensions": spread}, glass_scale=1.5))
    assert np.array_equal(apart[..., 1], plain[..., 1])
    assert (apart[..., 0] != plain[..., 0]).sum() >= 10 and (apart[..., 2] != plain[..., 2]).sum() >= 10


def _refract(i, n, eta):
    """GLSL refract(), written out (OpenGL Shading Language 4.60, 8.5)."""
    k = 1 - eta ** 2 * (1 - np.dot(n, i) ** 2)
    return np.zeros(3) if k < 0 else eta * i - (eta * np.dot(n, i) + np.sqrt(k)) * n


def test_refracted_exit_is_three_s_volume_ray():
    from animkit.render.transmission import refracted_exit
    from animkit.spatial import quat
    rng = np.random.default_rng(3)
    proj = np.array([[1.2, 0, 0.1, 0], [0, 1.8, -0.05, 0], [0, 0, -1.02, -0.2], [0, 0, -1, 0]])
    for _ in range(30):
        rot = quat.to_matrix(quat.normalize(rng.normal(size=4)))  # view -> world
        p = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-6, -2)])
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        v = -p / np.linalg.norm(p)
        n = n if n @ v > 0 else -n
        scale, ior, thickness = rng.uniform(0.5, 2, 3), rng.uniform(1, 2.5), rng.uniform(0.05, 0.5)
        # three: in world space, ray = normalize(refract(-v, n, 1 / ior)) * thickness * modelScale
        r = _refract(-(rot @ v), rot @ n, 1 / ior)
        ray = r / np.linalg.norm(r) * thickness * scale
        clip = proj @ np.append(p + rot.T @ ray, 1.0)
        want = (clip[0] / clip[3] + 1) / 2, (clip[1] / clip[3] + 1) / 2, np.linalg.norm(ray)
        got = refracted_exit(proj, scale, rot, *p, *n, *v, ior, thickness)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)

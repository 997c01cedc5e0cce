"""Material binding: the texture table the shading pass reads."""

from types import SimpleNamespace

import numpy as np

from animkit.io.materials import Material, TextureRef
from animkit.render.binding import SLOTS, TextureAtlas, bind_materials

N = len(SLOTS)  # the table's three blocks: records, coordinate sources, footprint sources


def _textures(n):
    return [SimpleNamespace(image=np.full((4, 4, 4), 200, np.uint8), wrap_s=10497, wrap_t=10497, mag_filter=9729,
                            min_filter=9987) for _ in range(n)]


def _material(emissive_factor=(0.0, 0.0, 0.0), metallic=1.0, roughness=1.0, occlusion_strength=1.0):
    ref = lambda i, uv=0, scale=1.0: TextureRef(i, uv, None, scale)  # noqa: E731
    return Material("m", np.ones(4), ref(0), np.asarray(emissive_factor, float), "OPAQUE", 0.5, False, False,
                    metallic_factor=metallic, roughness_factor=roughness, metallic_roughness_texture=ref(1),
                    normal_texture=ref(2, 1), occlusion_texture=ref(1, scale=occlusion_strength), emissive_texture=ref(2))


DEFAULT = Material("default", np.ones(4), None, np.zeros(3), "OPAQUE", 0.5, False, False)


def test_slots_share_coordinates_and_samples_and_drop_textures_without_effect():
    b = bind_materials([_material(), _material(emissive_factor=(1.0, 0.5, 0.0))], DEFAULT, TextureAtlas(_textures(3)))
    # Records: base colour 0 (sRGB), metallic-roughness 1, normal 2 (TEXCOORD_1), occlusion the
    # metallic-roughness sample (-2 - 1); the emissive texture is dropped while its factor is 0.
    assert b.textures[0, :5].tolist() == [0, 1, 2, -3, -1]
    # Coordinates: every TEXCOORD_0 slot shares slot 0's; the normal map has its own.
    assert b.textures[0, N:N + 5].tolist() == [0, 0, 2, 0, 4]
    # Footprints: the 4x4 textures with one sampler at the same coordinates read at slot 0's
    # places; the normal map (TEXCOORD_1) finds its own; slots not sampled keep their own.
    assert b.textures[0, 2 * N:2 * N + 5].tolist() == [0, 0, 2, 3, 4]
    assert b.textures[1, :5].tolist() == [0, 1, 2, -3, 3]  # texture 2 decoded as sRGB
    assert b.textures[1, N:N + 5].tolist() == [0, 0, 2, 0, 0]
    assert b.textures[1, 2 * N:2 * N + 5].tolist() == [0, 0, 2, 3, 0]
    assert b.textures[2].tolist() == [-1] * N + list(range(N)) * 2


def test_footprints_are_shared_only_by_the_same_level_sizes_and_sampler():
    textures = _textures(3)
    textures[1].image = np.full((8, 4, 4), 9, np.uint8)  # metallic-roughness: other level sizes
    textures[2].min_filter = 9729  # normal / emissive: no mipmaps used
    b = bind_materials([_material(emissive_factor=(1.0, 1.0, 1.0))], DEFAULT, TextureAtlas(textures))
    assert b.textures[0, :5].tolist() == [0, 1, 2, -3, 3]
    assert b.textures[0, 2 * N:2 * N + 5].tolist() == [0, 1, 2, 3, 4]


def test_metallic_roughness_and_occlusion_dropped_only_when_their_factors_are_zero():
    atlas = TextureAtlas(_textures(3))
    row = lambda m: bind_materials([m], DEFAULT, atlas).textures[0, :5].tolist()  # noqa: E731
    assert row(_material(metallic=0.0))[1] == 1  # roughness still read
    assert row(_material(metallic=0.0, roughness=0.0))[1] == -1
    assert row(_material(metallic=0.0, roughness=0.0))[3] == 1  # occlusion samples on its own
    assert row(_material(occlusion_strength=0.0))[3] == -1


def test_sheen_slots_and_factors():
    import dataclasses

    from animkit.render.binding import MAT
    ref = lambda i: TextureRef(i, 0, None, 1.0)  # noqa: E731
    sheen = dataclasses.replace(_material(), sheen_color_factor=np.array([1.0, 0.5, 0.0]), sheen_roughness_factor=0.25,
                                sheen_color_texture=ref(0), sheen_roughness_texture=ref(1))
    atlas = TextureAtlas(_textures(3))
    b = bind_materials([sheen, dataclasses.replace(sheen, sheen_color_factor=np.zeros(3))], DEFAULT, atlas)
    col, rough = SLOTS.index("sheen_color_texture"), SLOTS.index("sheen_roughness_texture")
    # The colour texture is the base colour's texture at its coordinates and in sRGB: the same
    # sample; the roughness texture is the metallic-roughness one (linear).
    assert (b.textures[0, col], b.textures[0, rough]) == (-2, -3)
    assert b.table[0, MAT.SHEEN_COLOR:MAT.SHEEN_COLOR + 3].tolist() == [1.0, 0.5, 0.0]
    assert b.table[0, MAT.SHEEN_ROUGHNESS] == 0.25
    # Without a sheen colour neither texture can change the shade: both are dropped.
    assert (b.textures[1, col], b.textures[1, rough]) == (-1, -1)


def test_clear_coat_slots_and_factors():
    import dataclasses

    from animkit.render.binding import MAT
    ref = lambda i: TextureRef(i, 0, None, 1.0)  # noqa: E731
    coat = dataclasses.replace(_material(), clearcoat_factor=0.75, clearcoat_roughness_factor=0.5,
                               clearcoat_texture=ref(1), clearcoat_roughness_texture=ref(1))
    b = bind_materials([coat, dataclasses.replace(coat, clearcoat_factor=0.0)], DEFAULT, TextureAtlas(_textures(3)))
    factor, rough = SLOTS.index("clearcoat_texture"), SLOTS.index("clearcoat_roughness_texture")
    # Both read the metallic-roughness texture at its coordinates (linear): its sample.
    assert (b.textures[0, factor], b.textures[0, rough]) == (-3, -3)
    assert (b.table[0, MAT.CLEARCOAT], b.table[0, MAT.CLEARCOAT_ROUGHNESS]) == (0.75, 0.5)
    assert (b.textures[1, factor], b.textures[1, rough]) == (-1, -1)  # no coat: dropped


def test_transmission_slot_and_factor():
    import dataclasses

    from animkit.render.binding import MAT
    ref = lambda i: TextureRef(i, 0, None, 1.0)  # noqa: E731
    glass = dataclasses.replace(_material(), transmission_factor=0.5, transmission_texture=ref(2))
    b = bind_materials([glass, dataclasses.replace(glass, transmission_factor=0.0)], DEFAULT,
                       TextureAtlas(_textures(3)))
    slot = SLOTS.index("transmission_texture")
    assert b.table[0, MAT.TRANSMISSION] == 0.5 and b.textures[0, slot] >= 0
    assert b.table[1, MAT.TRANSMISSION] == 0.0 and b.textures[1, slot] == -1  # no transmission: dropped


def test_ior_and_specular_columns():
    import dataclasses

    from animkit.render.binding import MAT
    ref = lambda i: TextureRef(i, 0, None, 1.0)  # noqa: E731
    shiny = dataclasses.replace(_material(), ior=2.0, specular_factor=0.5, specular_color_factor=np.array([1.0, 0.5, 0.0]),
                                specular_texture=ref(2), specular_color_texture=ref(2))
    b = bind_materials([shiny, dataclasses.replace(shiny, ior=0.0, specular_factor=0.0), _material()], DEFAULT,
                       TextureAtlas(_textures(3)))
    assert (b.table[0, MAT.IOR], b.table[0, MAT.F0], b.table[0, MAT.SPECULAR]) == (2.0, (1 / 3) ** 2, 0.5)
    assert b.table[0, MAT.SPECULAR_COLOR:MAT.SPECULAR_COLOR + 3].tolist() == [1.0, 0.5, 0.0]
    spec, colour = SLOTS.index("specular_texture"), SLOTS.index("specular_color_texture")
    assert b.textures[0, spec] >= 0 and b.textures[0, colour] >= 0
    # an ior of 0 reads as 1000 (three.js); a specular factor of 0 drops both textures
    assert b.table[1, MAT.IOR] == 1000.0 and (b.textures[1, spec], b.textures[1, colour]) == (-1, -1)
    assert (b.table[2, MAT.IOR], b.table[2, MAT.F0]) == (1.5, 0.04)  # the defaults, 0.04 exactly


def test_the_shading_pass_agrees_with_the_slot_order():
    # The shading pass reads slots and UV columns by number (compiled code cannot look names up).
    from animkit.render import shading_pass as sp
    from animkit.render.shading_pass import A
    assert A.SIZE == A.UV + 2 * len(SLOTS)
    assert SLOTS[sp._BASE_SLOT] == "base_color_texture"
    assert SLOTS[sp._SHEEN_ROUGHNESS_SLOT] == "sheen_roughness_texture"
    assert SLOTS[sp._CORE_SLOTS:sp._SHEEN_SLOTS] == ("sheen_color_texture", "sheen_roughness_texture")
    assert SLOTS[sp._SHEEN_SLOTS:] == ("clearcoat_texture", "clearcoat_roughness_texture", "transmission_texture",
                                       "specular_texture", "specular_color_texture", "thickness_texture",
                                       "clearcoat_normal_texture", "anisotropy_texture", "iridescence_texture",
                                       "iridescence_thickness_texture", "bump_texture")
    assert SLOTS[sp._TRANSMISSION_SLOT] == "transmission_texture"
    assert SLOTS[sp._SPECULAR_SLOT] == "specular_texture"
    assert SLOTS[sp._THICKNESS_SLOT] == "thickness_texture"
    assert (SLOTS[sp._NORMAL_SLOT], SLOTS[sp._COAT_NORMAL_SLOT]) == ("normal_texture", "clearcoat_normal_texture")
    assert SLOTS[sp._BUMP_SLOT] == "bump_texture"
    # ... and material columns by number: these are the ones its shade reads for the layers.
    from animkit.render.binding import MAT
    assert (MAT.SHEEN_COLOR, MAT.SHEEN_ROUGHNESS, MAT.CLEARCOAT, MAT.CLEARCOAT_ROUGHNESS, MAT.TRANSMISSION) == \
        (15, 18, 19, 20, 21)
    assert (MAT.IOR, MAT.F0, MAT.SPECULAR, MAT.SPECULAR_COLOR) == (22, 23, 24, 25)
    assert (MAT.THICKNESS, MAT.ATTENUATION_DISTANCE, MAT.ATTENUATION_COLOR) == (28, 29, 30)
    assert (MAT.CLEARCOAT_NORMAL_SCALE, MAT.DISPERSION, MAT.ANISOTROPY, MAT.BUMP, MAT.SIZE) == (33, 34, 35, 41, 42)
    assert (MAT.IRIDESCENCE, MAT.IRIDESCENCE_IOR, MAT.IRIDESCENCE_THICKNESS) == (37, 38, 39)
    assert SLOTS[sp._IRIDESCENCE_SLOT:sp._IRIDESCENCE_SLOT + 2] == ("iridescence_texture",
                                                                   "iridescence_thickness_texture")
    assert SLOTS[sp._ANISOTROPY_SLOT] == "anisotropy_texture"

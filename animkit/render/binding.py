"""Material binding: glTF materials and textures as the tables the shading pass reads.

A :class:`TextureAtlas` holds every texture a frame samples, prepared once per asset (8-bit
texels with their mip chains, one decode table per colour space: base colour and emissive are
sRGB, the other slots linear) with its sampler (wrap, magnification, minification).  A
:class:`MaterialBinding` is the frozen per-frame view of the materials: one row of
:data:`MAT` columns and one texture record per slot (:data:`SLOTS`) per material.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .brdf import dielectric_f0
from .texture import MIN_MODES, WRAPS, prepare_texture

__all__ = ["SLOTS", "SRGB_SLOTS", "MAT", "TextureAtlas", "MaterialBinding", "bind_materials"]

#: Texture slots in kernel order and the Material attribute of each.
SLOTS = ("base_color_texture", "metallic_roughness_texture", "normal_texture", "occlusion_texture",
         "emissive_texture", "sheen_color_texture", "sheen_roughness_texture", "clearcoat_texture",
         "clearcoat_roughness_texture", "transmission_texture", "specular_texture", "specular_color_texture",
         "thickness_texture", "clearcoat_normal_texture", "anisotropy_texture", "iridescence_texture",
         "iridescence_thickness_texture", "bump_texture")
#: Slots whose texels are sRGB-encoded colours (glTF 2.0, 3.9.2 and 3.9.5; KHR_materials_sheen and
#: KHR_materials_specular).
SRGB_SLOTS = frozenset({"base_color_texture", "emissive_texture", "sheen_color_texture", "specular_color_texture"})
_ALPHA = {"OPAQUE": 0.0, "MASK": 1.0, "BLEND": 2.0}
_NEAREST = 9728


class MAT:
    """Columns of the material table (the shading pass reads them by number)."""

    BASE, METALLIC, ROUGHNESS, NORMAL_SCALE, OCCLUSION, EMISSIVE = 0, 4, 5, 6, 7, 8
    CUTOFF, ALPHA, UNLIT, DOUBLE_SIDED = 11, 12, 13, 14
    SHEEN_COLOR, SHEEN_ROUGHNESS, CLEARCOAT, CLEARCOAT_ROUGHNESS, TRANSMISSION = 15, 18, 19, 20, 21
    # KHR_materials_ior and KHR_materials_specular: the ior, the dielectric F0 it gives
    # (((ior - 1) / (ior + 1))^2), the specular factor and colour
    IOR, F0, SPECULAR, SPECULAR_COLOR = 22, 23, 24, 25
    # KHR_materials_volume: thickness, attenuation distance (inf: none) and colour
    THICKNESS, ATTENUATION_DISTANCE, ATTENUATION_COLOR = 28, 29, 30
    CLEARCOAT_NORMAL_SCALE = 33
    # KHR_materials_dispersion
    DISPERSION = 34
    # KHR_materials_anisotropy: strength x (cos, sin) of the rotation (three's anisotropyVector)
    ANISOTROPY = 35
    # KHR_materials_iridescence: the film's share, its ior and its thickness range (nm)
    IRIDESCENCE, IRIDESCENCE_IOR, IRIDESCENCE_THICKNESS = 37, 38, 39
    # EXT_materials_bump: the height of the bump texture's R = 1
    BUMP = 41
    SIZE = 42


class TextureAtlas:
    """Every (texture, colour space) a frame samples, concatenated for the kernel.

    Records are added on first use (:meth:`record`) and :meth:`arrays` gives the packed
    arrays: ``texels`` (n,) uint32, ``levels`` (L, 3) int64 (offset, width, height of every mip
    level of every texture), ``luts`` (K, 2, 256) float64 and ``records`` (R, 8) int64 = (first
    level row, level count, lut row, wrap_s, wrap_t, mag linear, min linear, mip mode).
    """

    def __init__(self, textures):
        self._textures = textures
        self._index = {}
        self._texels, self._levels, self._luts, self._records = [], [], [], []
        self._n_texels = 0
        self._n_levels = 0
        self._packed = None

    def record(self, texture: int, srgb: bool) -> int:
        """Row of ``records`` for ``textures[texture]`` decoded as sRGB or linear."""
        key = (int(texture), bool(srgb))
        if key not in self._index:
            tex = self._textures[texture]
            texels, levels, lut = prepare_texture(tex.image, srgb=srgb, mipmaps=True)
            levels = levels.copy()
            levels[:, 0] += self._n_texels
            min_linear, mip = MIN_MODES.get(tex.min_filter, (True, 2))
            self._records.append([self._n_levels, len(levels), len(self._luts), WRAPS[tex.wrap_s], WRAPS[tex.wrap_t],
                                  int(tex.mag_filter != _NEAREST), int(min_linear), mip])
            self._texels.append(texels)
            self._levels.append(levels)
            self._luts.append(lut)
            self._n_texels += len(texels)
            self._n_levels += len(levels)
            self._index[key] = len(self._records) - 1
            self._packed = None
        return self._index[key]

    def footprint_key(self, record: int) -> tuple:
        """What decides where a sample of ``record`` reads, besides its coordinates: the level
        sizes (level 0's and the count: each level halves the one before) and the sampler."""
        first, count, _, *sampler = self._records[record]
        return (count, *self._levels[record][0, 1:].tolist(), *sampler)

    def arrays(self):
        """(texels, levels, luts, records) for :func:`~animkit.render.shading_pass.shade_pixels`."""
        if self._packed is None:
            if not self._records:
                self._packed = (np.zeros(1, np.uint32), np.array([[0, 1, 1]], np.int64),
                                np.zeros((1, 2, 256)), np.zeros((1, 8), np.int64))
            else:
                self._packed = (np.concatenate(self._texels), np.concatenate(self._levels),
                                np.stack(self._luts), np.array(self._records, np.int64))
        return self._packed


@dataclass(frozen=True)
class MaterialBinding:
    """The materials of one frame as kernel tables.

    Attributes
    ----------
    table : ndarray, shape (M, MAT.SIZE), float64
        Factors per material (see :class:`MAT`); row M - 1 is the default material.
    textures : ndarray, shape (M, 3 len(SLOTS)), int64
        Atlas record per :data:`SLOTS` entry, -1 for none, ``-2 - j`` for the same record at the
        same coordinates as slot j (sampled once); then, per slot, the first slot with the same
        coordinates (itself if none: their UVs, derivatives and LOD are computed once); then,
        per slot, the first slot with the same coordinates, level sizes and sampler (itself if
        none: where their texels are read is found once, :func:`~.texture.footprint_gl`).
    refs : tuple of tuple
        The :class:`~animkit.io.materials.TextureRef` (or None) per material and slot, for
        the texture coordinates each slot samples with.
    """

    table: np.ndarray
    textures: np.ndarray
    refs: tuple

    def row(self, material: int | None) -> int:
        """Table row of a primitive's material index (None: the default material)."""
        return len(self.refs) - 1 if material is None else int(material)


def _same_coords(a, b) -> bool:
    """Whether two texture references sample at the same coordinates."""
    if a.texcoord != b.texcoord or (a.transform is None) != (b.transform is None):
        return False
    return a.transform is None or np.array_equal(a.transform.matrix(), b.transform.matrix())


def _no_effect(slot: str, factors) -> bool:
    """Whether a slot's texels cannot change the shade: every factor that scales them is 0
    (metallic and roughness, occlusion strength, emissive colour x strength, sheen colour for
    both sheen textures, the clear coat for the three clear-coat textures, the transmission, the
    specular factor for both specular textures and the specular colour for its texture, the
    thickness, the anisotropy strength, the iridescence, the bump factor)."""
    if slot == "metallic_roughness_texture":
        return factors[MAT.METALLIC] == 0.0 and factors[MAT.ROUGHNESS] == 0.0
    if slot == "occlusion_texture":
        return factors[MAT.OCCLUSION] == 0.0
    if slot == "emissive_texture":
        return not np.any(factors[MAT.EMISSIVE:MAT.EMISSIVE + 3])
    if slot in ("sheen_color_texture", "sheen_roughness_texture"):
        return not np.any(factors[MAT.SHEEN_COLOR:MAT.SHEEN_COLOR + 3])
    if slot in ("clearcoat_texture", "clearcoat_roughness_texture", "clearcoat_normal_texture"):
        return factors[MAT.CLEARCOAT] == 0.0
    if slot == "transmission_texture":
        return factors[MAT.TRANSMISSION] == 0.0
    if slot == "specular_texture":
        return factors[MAT.SPECULAR] == 0.0
    if slot == "specular_color_texture":
        return factors[MAT.SPECULAR] == 0.0 or not np.any(factors[MAT.SPECULAR_COLOR:MAT.SPECULAR_COLOR + 3])
    if slot == "thickness_texture":
        return factors[MAT.THICKNESS] == 0.0
    if slot == "anisotropy_texture":
        return not np.any(factors[MAT.ANISOTROPY:MAT.ANISOTROPY + 2])
    if slot in ("iridescence_texture", "iridescence_thickness_texture"):
        return factors[MAT.IRIDESCENCE] == 0.0
    if slot == "bump_texture":
        return factors[MAT.BUMP] == 0.0
    return False


def bind_materials(materials, default_material, atlas: TextureAtlas) -> MaterialBinding:
    """Tables of ``materials + [default_material]``; textures are added to ``atlas``.

    A texture reference to a missing texture index is ignored (the slot stays empty), and so
    is one whose factors are all 0 (:func:`_no_effect`: the shade is the same without it).
    """
    mats = list(materials) + [default_material]
    table = np.zeros((len(mats), MAT.SIZE))
    n_slots = len(SLOTS)
    textures = np.full((len(mats), 3 * n_slots), -1, np.int64)
    textures[:, n_slots:] = np.tile(np.arange(n_slots), 2)
    refs = []
    n_tex = len(atlas._textures)
    for i, m in enumerate(mats):
        table[i, MAT.BASE:MAT.BASE + 4] = m.base_color_factor
        table[i, MAT.METALLIC] = m.metallic_factor
        table[i, MAT.ROUGHNESS] = m.roughness_factor
        slots = tuple(getattr(m, s) for s in SLOTS)
        table[i, MAT.NORMAL_SCALE] = slots[2].scale if slots[2] is not None else 1.0
        table[i, MAT.OCCLUSION] = slots[3].scale if slots[3] is not None else 1.0
        table[i, MAT.EMISSIVE:MAT.EMISSIVE + 3] = np.asarray(m.emissive_factor) * m.emissive_strength
        table[i, MAT.CUTOFF] = m.alpha_cutoff
        table[i, MAT.ALPHA] = _ALPHA[m.alpha_mode]
        table[i, MAT.UNLIT] = m.unlit
        table[i, MAT.DOUBLE_SIDED] = m.double_sided
        table[i, MAT.SHEEN_COLOR:MAT.SHEEN_COLOR + 3] = m.sheen_color_factor
        table[i, MAT.SHEEN_ROUGHNESS] = m.sheen_roughness_factor
        table[i, MAT.CLEARCOAT] = m.clearcoat_factor
        table[i, MAT.CLEARCOAT_ROUGHNESS] = m.clearcoat_roughness_factor
        ref = m.clearcoat_normal_texture
        table[i, MAT.CLEARCOAT_NORMAL_SCALE] = ref.scale if ref is not None else 1.0
        table[i, MAT.TRANSMISSION] = m.transmission_factor
        # an ior of 0 (the spec's "infinite") is 1000, as three.js reads it
        table[i, MAT.IOR] = 1000.0 if m.ior == 0.0 else m.ior
        table[i, MAT.F0] = dielectric_f0(table[i, MAT.IOR])
        table[i, MAT.SPECULAR] = m.specular_factor
        table[i, MAT.SPECULAR_COLOR:MAT.SPECULAR_COLOR + 3] = m.specular_color_factor
        table[i, MAT.THICKNESS] = m.thickness_factor
        table[i, MAT.ATTENUATION_DISTANCE] = m.attenuation_distance
        table[i, MAT.ATTENUATION_COLOR:MAT.ATTENUATION_COLOR + 3] = m.attenuation_color
        table[i, MAT.DISPERSION] = m.dispersion
        table[i, MAT.ANISOTROPY:MAT.ANISOTROPY + 2] = m.anisotropy_strength * np.array(
            [np.cos(m.anisotropy_rotation), np.sin(m.anisotropy_rotation)])
        table[i, MAT.IRIDESCENCE] = m.iridescence_factor
        table[i, MAT.IRIDESCENCE_IOR] = m.iridescence_ior
        table[i, MAT.IRIDESCENCE_THICKNESS:MAT.IRIDESCENCE_THICKNESS + 2] = (m.iridescence_thickness_minimum,
                                                                           m.iridescence_thickness_maximum)
        table[i, MAT.BUMP] = m.bump_factor
        slots = tuple(ref if ref is not None and 0 <= ref.index < n_tex else None for ref in slots)
        for k, ref in enumerate(slots):
            if ref is not None and not _no_effect(SLOTS[k], table[i]):
                textures[i, k] = atlas.record(ref.index, SLOTS[k] in SRGB_SLOTS)
                coords = [j for j in range(k) if slots[j] is not None and _same_coords(slots[j], ref)]
                if coords:
                    textures[i, n_slots + k] = coords[0]
                same = [j for j in coords if textures[i, j] == textures[i, k]]
                if same:
                    textures[i, k] = -2 - same[0]
                    continue
                key = atlas.footprint_key(textures[i, k])
                shared = [j for j in coords if textures[i, j] >= 0 and textures[i, 2 * n_slots + j] == j
                          and atlas.footprint_key(textures[i, j]) == key]
                if shared:
                    textures[i, 2 * n_slots + k] = shared[0]
        refs.append(slots)
    return MaterialBinding(table, textures, tuple(refs))

"""glTF materials, textures, samplers and images (decoded by Pillow: PNG, JPEG, WebP).

Images become ``(h, w, 4)`` uint8 RGBA arrays, top row first (as Pillow decodes them).  At load
time the header is read (:mod:`animkit.io.image_header`) and the pixel count checked against a
limit and the decoding peak charged to the byte budget, so a decompression bomb is an error
(``IMAGE_TOO_LARGE`` / ``SIZE_LIMIT_EXCEEDED``), not an allocation; the pixels are decoded on
first access (see :class:`Images`).  A missing image file is a warning and a 1x1 white image,
not a failed load (an error under ``load(strict=True)``).  EXT_texture_webp sources are used;
KHR_texture_basisu textures use their PNG/JPEG fallback source.
"""

from __future__ import annotations

import io
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from PIL import Image

from ..errors import GltfError
from .accessors import Accessors
from .container import IMAGE_MIME_TYPES, Budget, read_uri
from .image_header import image_header
from .schema import (MISSING, child, get_bool, get_enum, get_index, get_int, get_list, get_number,
                     get_numbers, get_obj, get_str)

__all__ = ["TextureTransform", "TextureRef", "Material", "Texture", "Images", "DEFAULT_MATERIAL",
           "WRAP_MODES", "MAG_FILTERS", "MIN_FILTERS", "MAX_IMAGE_PIXELS",
           "check_image", "read_images", "read_textures", "read_materials"]

#: glTF sampler wrap modes.
WRAP_MODES = {10497: "REPEAT", 33071: "CLAMP_TO_EDGE", 33648: "MIRRORED_REPEAT"}
#: glTF sampler magnification filters.
MAG_FILTERS = {9728: "NEAREST", 9729: "LINEAR"}
#: glTF sampler minification filters.
MIN_FILTERS = {9728: "NEAREST", 9729: "LINEAR", 9984: "NEAREST_MIPMAP_NEAREST", 9985: "LINEAR_MIPMAP_NEAREST",
               9986: "NEAREST_MIPMAP_LINEAR", 9987: "LINEAR_MIPMAP_LINEAR"}
ALPHA_MODES = {"OPAQUE", "MASK", "BLEND"}

#: Largest image accepted, in pixels (256 megapixels).
MAX_IMAGE_PIXELS = 1 << 28


@dataclass(frozen=True)
class TextureTransform:
    """KHR_texture_transform of a texture reference.

    Attributes
    ----------
    offset : ndarray, shape (2,)
    rotation : float
        Radians, counter-clockwise in UV space.
    scale : ndarray, shape (2,)
    texcoord : int or None
        Overrides the reference's ``texCoord`` when set.
    """

    offset: np.ndarray
    rotation: float
    scale: np.ndarray
    texcoord: int | None

    def matrix(self) -> np.ndarray:
        """The (3, 3) UV matrix ``T @ R @ S`` of the extension: ``uv' = M @ [u, v, 1]``."""
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        t = np.array([[1.0, 0.0, self.offset[0]], [0.0, 1.0, self.offset[1]], [0.0, 0.0, 1.0]])
        r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        return t @ r @ np.diag([self.scale[0], self.scale[1], 1.0])

    def apply(self, uv) -> np.ndarray:
        """Transformed texture coordinates ``(M @ [u, v, 1])[:2]``.

        Parameters
        ----------
        uv : array_like, shape (..., 2)

        Returns
        -------
        ndarray, shape (..., 2), float64
        """
        m = self.matrix()
        return np.asarray(uv, dtype=np.float64) @ m[:2, :2].T + m[:2, 2]


@dataclass(frozen=True)
class TextureRef:
    """A material's reference to a texture.

    Attributes
    ----------
    index : int
        Index into ``asset.textures``.
    texcoord : int
        Which TEXCOORD_n set to use (after ``transform.texcoord`` overrides).
    transform : TextureTransform or None
    scale : float
        ``normalTexture.scale`` or ``occlusionTexture.strength`` (1 for the other slots).
    """

    index: int
    texcoord: int
    transform: TextureTransform | None
    scale: float = 1.0

    def uv(self, texcoords) -> np.ndarray | None:
        """The texture coordinates this reference samples with: its TEXCOORD set, transformed.

        Parameters
        ----------
        texcoords : list of ndarray, shape (N, 2)
            A primitive's TEXCOORD_0, TEXCOORD_1, ...

        Returns
        -------
        ndarray, shape (N, 2), or None when the primitive lacks the set.
        """
        if self.texcoord >= len(texcoords):
            return None
        uv = texcoords[self.texcoord]
        return uv if self.transform is None else self.transform.apply(uv)


@dataclass(frozen=True)
class Material:
    """The parts of a glTF material the renderer uses.

    Attributes
    ----------
    name : str
    base_color_factor : ndarray, shape (4,)
        Linear RGBA.
    base_color_texture : TextureRef or None
    emissive_factor : ndarray, shape (3,)
    alpha_mode : str
        ``"OPAQUE"``, ``"MASK"`` or ``"BLEND"``.
    alpha_cutoff : float
        MASK threshold (0.5 by default).
    double_sided : bool
    unlit : bool
        KHR_materials_unlit.
    metallic_factor, roughness_factor : float
        ``pbrMetallicRoughness`` factors (1 by default).
    metallic_roughness_texture : TextureRef or None
        B = metalness, G = roughness, linear.
    normal_texture : TextureRef or None
        Tangent-space normal map, its ``scale`` in ``normal_texture.scale``.
    occlusion_texture : TextureRef or None
        R = occlusion, ``strength`` in ``occlusion_texture.scale``.
    emissive_texture : TextureRef or None
        sRGB.
    emissive_strength : float
        KHR_materials_emissive_strength (1 by default).
    sheen_color_factor : ndarray, shape (3,)
        KHR_materials_sheen colour, linear (0 without the extension: no sheen).
    sheen_roughness_factor : float
        KHR_materials_sheen roughness (0 by default).
    sheen_color_texture : TextureRef or None
        sRGB; RGB scales the sheen colour.
    sheen_roughness_texture : TextureRef or None
        A scales the sheen roughness, linear.
    clearcoat_factor, clearcoat_roughness_factor : float
        KHR_materials_clearcoat (0 and 0 by default: no clear coat).
    clearcoat_texture, clearcoat_roughness_texture : TextureRef or None
        R scales the clear coat, G its roughness; linear.
    clearcoat_normal_texture : TextureRef or None
        The coat's tangent-space normal map (``scale`` in ``clearcoat_normal_texture.scale``);
        without one the coat takes the surface's normal before its normal map.
    transmission_factor : float
        KHR_materials_transmission (0 by default: an opaque surface).
    transmission_texture : TextureRef or None
        R scales the transmission, linear.
    ior : float
        KHR_materials_ior (1.5 by default; 0, the spec's "infinite" index, is kept as 0).
    specular_factor : float
        KHR_materials_specular strength of the dielectric reflection (1 by default).
    specular_color_factor : ndarray, shape (3,)
        KHR_materials_specular colour of the dielectric reflection at normal incidence, linear
        (1 by default; may exceed 1).
    specular_texture : TextureRef or None
        A scales the specular factor, linear.
    specular_color_texture : TextureRef or None
        sRGB; RGB scales the specular colour.
    thickness_factor : float
        KHR_materials_volume thickness in the node's space (0 by default: a thin surface).
    thickness_texture : TextureRef or None
        G scales the thickness, linear.
    attenuation_distance : float
        KHR_materials_volume distance light travels in the medium before it is tinted to
        ``attenuation_color`` (infinite by default: no absorption).
    attenuation_color : ndarray, shape (3,)
        Linear (1 by default).
    dispersion : float
        KHR_materials_dispersion: 20 over the Abbe number of the volume (0 by default: every
        wavelength refracts alike).
    anisotropy_strength : float
        KHR_materials_anisotropy strength in [0, 1] (0 by default: an isotropic highlight).
    anisotropy_rotation : float
        Radians, counter-clockwise from the tangent towards the bitangent.
    anisotropy_texture : TextureRef or None
        Linear: RG the direction in tangent space (``2 rg - 1``), B scales the strength.
    iridescence_factor : float
        KHR_materials_iridescence share of the thin film in [0, 1] (0 by default: none).
    iridescence_texture : TextureRef or None
        R scales the factor, linear.
    iridescence_ior : float
        The film's index of refraction (1.3 by default).
    iridescence_thickness_minimum, iridescence_thickness_maximum : float
        The film's thickness in nanometres where its texture's G is 0 and 1 (100 and 400 by
        default; the maximum everywhere without the texture).
    iridescence_thickness_texture : TextureRef or None
        G picks the thickness between the two, linear.
    bump_factor : float
        EXT_materials_bump: the height the bump texture's R = 1 stands for (1 by default).
    bump_texture : TextureRef or None
        R the height, linear; shaded where the material has no normal texture (as three.js).
    """

    name: str
    base_color_factor: np.ndarray
    base_color_texture: TextureRef | None
    emissive_factor: np.ndarray
    alpha_mode: str
    alpha_cutoff: float
    double_sided: bool
    unlit: bool
    metallic_factor: float = 1.0
    roughness_factor: float = 1.0
    metallic_roughness_texture: TextureRef | None = None
    normal_texture: TextureRef | None = None
    occlusion_texture: TextureRef | None = None
    emissive_texture: TextureRef | None = None
    emissive_strength: float = 1.0
    sheen_color_factor: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sheen_roughness_factor: float = 0.0
    sheen_color_texture: TextureRef | None = None
    sheen_roughness_texture: TextureRef | None = None
    clearcoat_factor: float = 0.0
    clearcoat_roughness_factor: float = 0.0
    clearcoat_texture: TextureRef | None = None
    clearcoat_roughness_texture: TextureRef | None = None
    clearcoat_normal_texture: TextureRef | None = None
    transmission_factor: float = 0.0
    transmission_texture: TextureRef | None = None
    ior: float = 1.5
    specular_factor: float = 1.0
    specular_color_factor: np.ndarray = field(default_factory=lambda: np.ones(3))
    specular_texture: TextureRef | None = None
    specular_color_texture: TextureRef | None = None
    thickness_factor: float = 0.0
    thickness_texture: TextureRef | None = None
    attenuation_distance: float = math.inf
    attenuation_color: np.ndarray = field(default_factory=lambda: np.ones(3))
    dispersion: float = 0.0
    anisotropy_strength: float = 0.0
    anisotropy_rotation: float = 0.0
    anisotropy_texture: TextureRef | None = None
    iridescence_factor: float = 0.0
    iridescence_texture: TextureRef | None = None
    iridescence_ior: float = 1.3
    iridescence_thickness_minimum: float = 100.0
    iridescence_thickness_maximum: float = 400.0
    iridescence_thickness_texture: TextureRef | None = None
    bump_factor: float = 1.0
    bump_texture: TextureRef | None = None


#: The spec's default material, for primitives without one.
DEFAULT_MATERIAL = Material("default", np.ones(4), None, np.zeros(3), "OPAQUE", 0.5, False, False)


class Images(Sequence):
    """The document's images, decoded on first access and then cached.

    At load time every image's bytes are read and its header parsed (:mod:`animkit.io.image_header`,
    no decoder involved): the format (PNG, JPEG, WebP), the pixel limit and the byte budget
    (the decoding peak, charged before anything is decoded) are checked then.  The pixels are
    decoded by Pillow when an item is first read, so loading stays cheap for callers that never
    render (``animkit info``, animation sampling).  Items are ``(h, w, 4)`` uint8 RGBA arrays,
    top row first, read-only.

    Raises
    ------
    GltfError
        ``IMAGE_DATA_INVALID`` from ``images[i]`` when the pixel data turns out corrupt
        (e.g. a truncated PNG whose header was fine).
    """

    def __init__(self, sources: list):
        self._sources = sources  # (bytes or None for a missing / undecodable image, pointer)
        self._decoded: list = [None] * len(sources)

    def __len__(self) -> int:
        return len(self._sources)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        if self._decoded[index] is None:
            data, pointer = self._sources[index]
            self._decoded[index] = _white() if data is None else _decode_pixels(data, pointer)
        return self._decoded[index]


@dataclass(frozen=True)
class Texture:
    """A texture: an image and how to sample it.

    Attributes
    ----------
    image : ndarray, shape (h, w, 4), uint8
        RGBA, top row first, read-only (``asset.images[source]``, decoded on first access; a
        texture without a source gets a 1x1 white image).
    wrap_s, wrap_t : int
        glTF enums: 10497 REPEAT (default), 33071 CLAMP_TO_EDGE, 33648 MIRRORED_REPEAT.
    mag_filter, min_filter : int or None
        glTF filter enums (9728 NEAREST, 9729 LINEAR, 9984..9987 mipmapped); None when unset.
    source : int
        Index into ``asset.images`` (-1 for none): the EXT_texture_webp source when the texture
        has one, else ``source`` (for KHR_texture_basisu, the PNG/JPEG fallback).
    name : str
    """

    images: Images = field(repr=False)
    wrap_s: int
    wrap_t: int
    mag_filter: int | None
    min_filter: int | None
    source: int
    name: str = ""

    @property
    def image(self) -> np.ndarray:
        return self.images[self.source] if self.source >= 0 else _white()


#: Bytes per pixel charged before decoding an image: the peak of :func:`_decode_pixels` is 12
#: (measured with resource.getrusage for RGB, RGBA and grey PNGs: Pillow's 4-byte pixels, the
#: RGBA conversion, and the chunks ``tobytes`` joins for the array), plus the decoder's buffers.
DECODE_BYTES_PER_PIXEL = 16
#: MIME types of images that cannot be decoded here (KHR_texture_basisu's KTX2).
UNDECODABLE_MIME_TYPES = frozenset({"image/ktx2"})


def _white() -> np.ndarray:
    img = np.full((1, 1, 4), 255, dtype=np.uint8)
    img.flags.writeable = False
    return img


def check_image(data: bytes, pointer: str, budget: Budget) -> tuple[int, int]:
    """Read an image header; return ``(width, height)`` once format, pixel limit and budget pass.

    The size comes from the header itself (:func:`~animkit.io.image_header.image_header`), so
    the decoding peak (:data:`DECODE_BYTES_PER_PIXEL` per pixel) is charged to the budget
    before any decoder sees the data.

    Raises
    ------
    GltfError
        ``IMAGE_DATA_INVALID`` for data that is not PNG, JPEG or WebP, ``IMAGE_TOO_LARGE`` when
        the header's size exceeds :data:`MAX_IMAGE_PIXELS`, ``SIZE_LIMIT_EXCEEDED`` past the budget.
    """
    header = image_header(data)
    if header is None:
        raise GltfError("IMAGE_DATA_INVALID", pointer, f"expected PNG, JPEG or WebP data, found {bytes(data[:12])!r}")
    _, w, h = header
    if w < 1 or h < 1 or w * h > MAX_IMAGE_PIXELS:
        raise GltfError("IMAGE_TOO_LARGE" if w * h else "IMAGE_DATA_INVALID", pointer,
                        f"{w}x{h} pixels (from the header) is outside 1..{MAX_IMAGE_PIXELS} pixels")
    budget.charge(w * h * DECODE_BYTES_PER_PIXEL, pointer, f"decoding a {w}x{h} image")
    return w, h


def _decode_pixels(data: bytes, pointer: str) -> np.ndarray:
    """``(h, w, 4)`` uint8 RGBA pixels of data that :func:`check_image` accepted."""
    fmt, w, h = image_header(data)
    with warnings.catch_warnings():
        # check_image's limit (below Pillow's error limit) replaces Pillow's bomb warning.
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        try:
            im = Image.open(io.BytesIO(data), formats=[fmt])
            if im.size != (w, h):
                raise ValueError(f"decoder says {im.size}, header {w}x{h}")
            im = im.convert("RGBA")  # the decoded original is freed here, before the array copy
            rgba = np.asarray(im)
        except Exception as exc:
            raise GltfError("IMAGE_DATA_INVALID", pointer, f"cannot decode image: {exc}") from None
    rgba = np.ascontiguousarray(rgba, dtype=np.uint8)
    rgba.flags.writeable = False
    return rgba


def read_images(doc: dict, acc: Accessors, base_dir, budget: Budget, warn) -> Images:
    """Read and check ``doc["images"]`` (URI or bufferView + mimeType); pixels decode lazily.

    ``base_dir`` is the folder URIs resolve against, or an object with a ``base_dir`` attribute
    (a :class:`~animkit.io.container.Container`, read only when an image has a URI).
    ``warn(message, code, pointer)`` is called for a missing image file, which becomes a 1x1
    white image (an error under ``strict``).  KTX2 images (KHR_texture_basisu) are not read:
    a texture uses its fallback source instead (:func:`read_textures`).
    """
    sources = []
    for i, image in enumerate(get_list(doc, "images", "")):
        ptr = f"/images/{i}"
        if not isinstance(image, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        uri = get_str(image, "uri", ptr, None)
        mime = get_str(image, "mimeType", ptr, None)
        if mime in UNDECODABLE_MIME_TYPES or (uri is not None and uri.lower().endswith(".ktx2")):
            sources.append((None, ptr))
            continue
        if uri is not None:
            if "bufferView" in image:
                raise GltfError("IMAGE_BUFFER_VIEW_WITH_URI", ptr, "an image has either uri or bufferView")
            try:
                folder = base_dir if isinstance(base_dir, str) else base_dir.base_dir
                data, _ = read_uri(uri, folder, child(ptr, "uri"), IMAGE_MIME_TYPES, budget, warn)
            except GltfError as exc:
                if exc.code != "FILE_NOT_FOUND":
                    raise
                warn(f"image {i} ({uri!r}) is missing ({exc.message}); using a white texture", "IMAGE_MISSING",
                     child(ptr, "uri"))
                sources.append((None, ptr))
                continue
        else:
            view = get_index(image, "bufferView", ptr, acc.n_views, "bufferViews", default=MISSING)
            get_enum(image, "mimeType", ptr, IMAGE_MIME_TYPES)
            data = acc.view_bytes(view)
        check_image(data, ptr, budget)
        sources.append((data, ptr))
    return Images(sources)


def _texture_source(tex: dict, ptr: str, n_images: int, warn) -> int | None:
    """The image a texture shows: EXT_texture_webp's source, else ``source`` (also the
    KHR_texture_basisu fallback; a basisu texture without one is white, with a warning)."""
    eptr = child(ptr, "extensions")
    extensions = get_obj(tex, "extensions", ptr, {})
    webp = get_obj(extensions, "EXT_texture_webp", eptr, None)
    if webp is not None:
        return get_index(webp, "source", child(eptr, "EXT_texture_webp"), n_images, "images", default=MISSING)
    source = get_index(tex, "source", ptr, n_images, "images")
    if source is None and "KHR_texture_basisu" in extensions and warn is not None:
        warn(f"{ptr}: KHR_texture_basisu (KTX2) cannot be decoded here and the texture has no PNG/JPEG "
             "fallback source; using white", "TEXTURE_BASISU_NO_FALLBACK", child(eptr, "KHR_texture_basisu"))
    return source


def read_textures(doc: dict, images: Images, warn=None) -> list[Texture]:
    """Resolve ``doc["textures"]`` against the decoded images and ``doc["samplers"]``.

    ``warn(message, code, pointer)`` is told of KHR_texture_basisu textures without a fallback.
    """
    samplers = []
    for i, sampler in enumerate(get_list(doc, "samplers", "")):
        ptr = f"/samplers/{i}"
        if not isinstance(sampler, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        samplers.append((
            get_enum(sampler, "wrapS", ptr, WRAP_MODES, 10497),
            get_enum(sampler, "wrapT", ptr, WRAP_MODES, 10497),
            get_enum(sampler, "magFilter", ptr, MAG_FILTERS, None),
            get_enum(sampler, "minFilter", ptr, MIN_FILTERS, None),
        ))
    textures = []
    for i, tex in enumerate(get_list(doc, "textures", "")):
        ptr = f"/textures/{i}"
        if not isinstance(tex, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        source = _texture_source(tex, ptr, len(images), warn)
        s = get_index(tex, "sampler", ptr, len(samplers), "samplers")
        wrap_s, wrap_t, mag, mn = samplers[s] if s is not None else (10497, 10497, None, None)
        textures.append(Texture(images, wrap_s, wrap_t, mag, mn, -1 if source is None else source,
                                get_str(tex, "name", ptr, "")))
    return textures


def _texture_ref(info, ptr: str, n_textures: int, scale_key: str | None = None) -> TextureRef:
    if not isinstance(info, dict):
        raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
    index = get_index(info, "index", ptr, n_textures, "textures", default=MISSING)
    texcoord = get_int(info, "texCoord", ptr, 0, minimum=0)
    scale = 1.0
    if scale_key == "strength":
        scale = get_number(info, "strength", ptr, 1.0, minimum=0.0, maximum=1.0)
    elif scale_key == "scale":
        scale = get_number(info, "scale", ptr, 1.0)
    ext = get_obj(get_obj(info, "extensions", ptr, {}), "KHR_texture_transform", child(ptr, "extensions"), None)
    transform = None
    if ext is not None:
        eptr = child(child(ptr, "extensions"), "KHR_texture_transform")
        transform = TextureTransform(
            get_numbers(ext, "offset", eptr, 2, (0.0, 0.0)),
            get_number(ext, "rotation", eptr, 0.0),
            get_numbers(ext, "scale", eptr, 2, (1.0, 1.0)),
            get_int(ext, "texCoord", eptr, None, minimum=0),
        )
        if transform.texcoord is not None:
            texcoord = transform.texcoord
    return TextureRef(index, texcoord, transform, float(scale))


def _extension(extensions: dict, eptr: str, name: str) -> tuple[dict, str]:
    """A material extension's object ({} when absent) and its JSON pointer."""
    return get_obj(extensions, name, eptr, {}), child(eptr, name)


def _optional_ref(obj: dict, key: str, ptr: str, n_textures: int, scale_key: str | None = None):
    info = obj.get(key)
    return None if info is None else _texture_ref(info, child(ptr, key), n_textures, scale_key)


def read_materials(doc: dict, n_textures: int) -> list[Material]:
    """Decode ``doc["materials"]``: metallic-roughness, normal, occlusion, emissive (with
    KHR_materials_emissive_strength), alpha, double-sided, unlit, KHR_materials_sheen,
    KHR_materials_clearcoat, KHR_materials_transmission, KHR_materials_ior,
    KHR_materials_specular, KHR_materials_volume, KHR_materials_dispersion,
    KHR_materials_anisotropy, KHR_materials_iridescence, EXT_materials_bump; KHR_texture_transform on every texture
    reference."""
    materials = []
    for i, mat in enumerate(get_list(doc, "materials", "")):
        ptr = f"/materials/{i}"
        if not isinstance(mat, dict):
            raise GltfError("TYPE_MISMATCH", ptr, "expected an object")
        pbr = get_obj(mat, "pbrMetallicRoughness", ptr, {})
        pptr = child(ptr, "pbrMetallicRoughness")
        extensions = get_obj(mat, "extensions", ptr, {})
        eptr = child(ptr, "extensions")
        strength = get_obj(extensions, "KHR_materials_emissive_strength", eptr, {})
        sheen, sptr = _extension(extensions, eptr, "KHR_materials_sheen")
        coat, cptr = _extension(extensions, eptr, "KHR_materials_clearcoat")
        transmission, tptr = _extension(extensions, eptr, "KHR_materials_transmission")
        specular, spptr = _extension(extensions, eptr, "KHR_materials_specular")
        volume, vptr = _extension(extensions, eptr, "KHR_materials_volume")
        ior_ext, iptr = _extension(extensions, eptr, "KHR_materials_ior")
        dispersion, dptr = _extension(extensions, eptr, "KHR_materials_dispersion")
        anisotropy, aptr = _extension(extensions, eptr, "KHR_materials_anisotropy")
        film, fptr = _extension(extensions, eptr, "KHR_materials_iridescence")
        bump, bptr = _extension(extensions, eptr, "EXT_materials_bump")
        ior = float(get_number(ior_ext, "ior", iptr, 1.5, minimum=0.0))
        if 0.0 < ior < 1.0:
            raise GltfError("VALUE_NOT_IN_RANGE", child(iptr, "ior"), f"expected 0 or at least 1, found {ior}")
        materials.append(Material(
            name=get_str(mat, "name", ptr, ""),
            base_color_factor=get_numbers(pbr, "baseColorFactor", pptr, 4, (1.0, 1.0, 1.0, 1.0), minimum=0.0,
                                          maximum=1.0),
            base_color_texture=_optional_ref(pbr, "baseColorTexture", pptr, n_textures),
            emissive_factor=get_numbers(mat, "emissiveFactor", ptr, 3, (0.0, 0.0, 0.0), minimum=0.0, maximum=1.0),
            alpha_mode=get_enum(mat, "alphaMode", ptr, ALPHA_MODES, "OPAQUE"),
            alpha_cutoff=get_number(mat, "alphaCutoff", ptr, 0.5, minimum=0.0),
            double_sided=get_bool(mat, "doubleSided", ptr, False),
            unlit="KHR_materials_unlit" in extensions,
            metallic_factor=float(get_number(pbr, "metallicFactor", pptr, 1.0, minimum=0.0, maximum=1.0)),
            roughness_factor=float(get_number(pbr, "roughnessFactor", pptr, 1.0, minimum=0.0, maximum=1.0)),
            metallic_roughness_texture=_optional_ref(pbr, "metallicRoughnessTexture", pptr, n_textures),
            normal_texture=_optional_ref(mat, "normalTexture", ptr, n_textures, "scale"),
            occlusion_texture=_optional_ref(mat, "occlusionTexture", ptr, n_textures, "strength"),
            emissive_texture=_optional_ref(mat, "emissiveTexture", ptr, n_textures),
            emissive_strength=float(get_number(strength, "emissiveStrength",
                                               child(eptr, "KHR_materials_emissive_strength"), 1.0, minimum=0.0)),
            sheen_color_factor=get_numbers(sheen, "sheenColorFactor", sptr, 3, (0.0, 0.0, 0.0), minimum=0.0,
                                           maximum=1.0),
            sheen_roughness_factor=float(get_number(sheen, "sheenRoughnessFactor", sptr, 0.0, minimum=0.0,
                                                    maximum=1.0)),
            sheen_color_texture=_optional_ref(sheen, "sheenColorTexture", sptr, n_textures),
            sheen_roughness_texture=_optional_ref(sheen, "sheenRoughnessTexture", sptr, n_textures),
            clearcoat_factor=float(get_number(coat, "clearcoatFactor", cptr, 0.0, minimum=0.0, maximum=1.0)),
            clearcoat_roughness_factor=float(get_number(coat, "clearcoatRoughnessFactor", cptr, 0.0, minimum=0.0,
                                                        maximum=1.0)),
            clearcoat_texture=_optional_ref(coat, "clearcoatTexture", cptr, n_textures),
            clearcoat_roughness_texture=_optional_ref(coat, "clearcoatRoughnessTexture", cptr, n_textures),
            clearcoat_normal_texture=_optional_ref(coat, "clearcoatNormalTexture", cptr, n_textures, "scale"),
            transmission_factor=float(get_number(transmission, "transmissionFactor", tptr, 0.0, minimum=0.0,
                                                 maximum=1.0)),
            transmission_texture=_optional_ref(transmission, "transmissionTexture", tptr, n_textures),
            ior=ior,
            specular_factor=float(get_number(specular, "specularFactor", spptr, 1.0, minimum=0.0, maximum=1.0)),
            specular_color_factor=get_numbers(specular, "specularColorFactor", spptr, 3, (1.0, 1.0, 1.0), minimum=0.0),
            specular_texture=_optional_ref(specular, "specularTexture", spptr, n_textures),
            specular_color_texture=_optional_ref(specular, "specularColorTexture", spptr, n_textures),
            thickness_factor=float(get_number(volume, "thicknessFactor", vptr, 0.0, minimum=0.0)),
            thickness_texture=_optional_ref(volume, "thicknessTexture", vptr, n_textures),
            attenuation_distance=float(get_number(volume, "attenuationDistance", vptr, math.inf,
                                                  exclusive_minimum=0.0)),
            attenuation_color=get_numbers(volume, "attenuationColor", vptr, 3, (1.0, 1.0, 1.0), minimum=0.0,
                                          maximum=1.0),
            dispersion=float(get_number(dispersion, "dispersion", dptr,
                                        0.0, minimum=0.0)),
            anisotropy_strength=float(get_number(anisotropy, "anisotropyStrength", aptr, 0.0, minimum=0.0,
                                                 maximum=1.0)),
            anisotropy_rotation=float(get_number(anisotropy, "anisotropyRotation", aptr, 0.0)),
            anisotropy_texture=_optional_ref(anisotropy, "anisotropyTexture", aptr, n_textures),
            iridescence_factor=float(get_number(film, "iridescenceFactor", fptr, 0.0, minimum=0.0, maximum=1.0)),
            iridescence_texture=_optional_ref(film, "iridescenceTexture", fptr, n_textures),
            iridescence_ior=float(get_number(film, "iridescenceIor", fptr, 1.3, minimum=1.0)),
            iridescence_thickness_minimum=float(get_number(film, "iridescenceThicknessMinimum", fptr, 100.0,
                                                           minimum=0.0)),
            iridescence_thickness_maximum=float(get_number(film, "iridescenceThicknessMaximum", fptr, 400.0,
                                                           minimum=0.0)),
            iridescence_thickness_texture=_optional_ref(film, "iridescenceThicknessTexture", fptr, n_textures),
            bump_factor=float(get_number(bump, "bumpFactor", bptr, 1.0)),
            bump_texture=_optional_ref(bump, "bumpTexture", bptr, n_textures),
        ))
    return materials

"""The frame-level scene renderer: every primitive of a posed glTF scene -> one RGBA image.

Stages, in order:

1. **Draws** (:func:`scene_draws`): each visible node's primitives, morphed, skinned and
   instanced, in view space: clip position, the attribute columns of
   :class:`~animkit.render.shading_pass.A` (normal, tangent frame, colour, one transformed UV
   set per texture slot), its material row and flags.
2. **Visibility** (:class:`~animkit.render.visibility.VisibilityBuffer`): opaque and MASK
   draws into one buffer (triangle ids are global over the frame, MASK draws alpha-tested).
3. **Shading** (:func:`~animkit.render.shading_pass.shade_pixels`): one parallel pass over
   the visible samples, resolved in linear light and sRGB-encoded.
4. **Lines and points** (:mod:`~animkit.render.lines`): one-pixel GL lines and points,
   unlit, depth-tested against the opaque surfaces.
5. **Transmissive** draws (KHR_materials_transmission, :mod:`~animkit.render.transmission`):
   one layer in front of the opaque depth that sees the image so far, then the lines again.
6. **BLEND** draws, back to front by their node's depth (three.js sorts objects the same way),
   each its own layer in front of the opaque depth, shaded and blended onto the image.
"""

from __future__ import annotations

import weakref
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..anim.morph import morph
from ..anim.skinning import joint_matrices, skin_vertices
from ..spatial import mat4
from .binding import MAT, SLOTS, TextureAtlas, bind_materials
from .framebuffer import _threads
from .lighting import lighting as frame_lighting
from .lines import LineDraw, draw_lines
from .shading_pass import (GENERATED_TANGENTS, HAS_NORMALS, HAS_TANGENTS, MIRRORED, MODE, ORTHO, A, _normalize,
                           edge_planes, shade_ahead, shade_pixels)
from .tangents import generate_tangents
from .texture import prepare_texture
from .transmission import behind_image
from .visibility import CULL_BACK, CULL_NONE, AlphaMask, VisibilityBuffer

__all__ = ["Draw", "deformed", "scene_draws", "scene_lines", "render_scene"]

_NORMAL_SLOT = SLOTS.index("normal_texture")
_POS, _NORMAL, _TANGENT, _BITANGENT, _COLOR = A.POS, A.NORMAL, A.TANGENT, A.BITANGENT, A.COLOR


class _AssetCache:
    """What a frame reuses from the last one: the texture atlas, generated tangents, the
    material binding and visibility buffers."""

    def __init__(self, asset):
        self.atlas = TextureAtlas(asset.textures)
        self.tangents = {}
        self.mask_textures = {}
        self._buffers = ((), [])  # (width, height, samples) and the idle buffers of that size
        self._binding = None  # (materials, their MaterialBinding) of the last frame

    def binding(self, materials, default_material):
        """:func:`bind_materials` of these materials, or the last frame's binding when they are
        the same (frozen) objects, as they are unless a material property is animated."""
        mats = (*materials, default_material)
        last = self._binding
        if last is None or len(last[0]) != len(mats) or any(a is not b for a, b in zip(last[0], mats)):
            self._binding = last = (mats, bind_materials(materials, default_material, self.atlas))
        return last[1]

    @contextmanager
    def visibility_buffer(self, width, height, samples, threads):
        """A cleared :class:`VisibilityBuffer` without barycentrics, idle in the pool or new,
        and back into the pool after the frame.  Fresh buffers cost a page fault per 4 KiB
        every frame (0.2 ms at 640x360); concurrent frames of one asset each pop their own
        (list pop and append are atomic), and only the last size used is kept."""
        key = (width, height, samples)
        if self._buffers[0] != key:
            self._buffers = (key, [])
        pool = self._buffers[1]
        try:
            vis = pool.pop()
            vis.clear()
            vis.threads = threads
        except IndexError:
            vis = VisibilityBuffer(width, height, samples, threads=threads, barycentrics=False)
        try:
            yield vis
        finally:
            pool.append(vis)


_caches: dict = {}


def _cache(asset):
    key = id(asset)
    if key not in _caches:
        _caches[key] = _AssetCache(asset)
        weakref.finalize(asset, _caches.pop, key, None)
    return _caches[key]


@dataclass(frozen=True)
class Draw:
    """One primitive (all its instances) ready for the visibility and shading passes.

    Attributes
    ----------
    clip : ndarray, shape (N, 4)
        OpenGL clip coordinates.
    attrs : ndarray, shape (N, A.SIZE)
        View-space attributes.
    tris : ndarray, shape (M, 3), int64
        Vertex indices into this draw's arrays.
    material : int
        Row of the frame's :class:`~animkit.render.binding.MaterialBinding`.
    flags : int
        Has normals, has tangents, mirrored, orthographic projection.
    alpha_mode : str
    double_sided : bool
    depth_key : float
        NDC z of the node's origin (BLEND draws are drawn far to near by it).
    uv_base : ndarray, shape (N, 2), or None
        Base-colour texture coordinates (the MASK test samples them).
    node : int
        The glTF node drawn (its world matrix scales a KHR_materials_volume thickness).
    """

    clip: np.ndarray
    attrs: np.ndarray
    tris: np.ndarray
    material: int
    flags: int
    alpha_mode: str
    double_sided: bool
    depth_key: float
    uv_base: np.ndarray | None
    node: int


def deformed(asset, node, prim, pose, world, tangents=None):
    """Morphed and skinned positions, normals and tangents of one primitive, and its model matrix.

    Parameters
    ----------
    tangents : ndarray, shape (N, 4), optional
        Tangents to deform with the normals (the file's or generated ones).

    Returns
    -------
    positions : ndarray, shape (N, 3)
    normals : ndarray, shape (N, 3), or None
    tangents : ndarray, shape (N, 4), or None
    model : ndarray, shape (4, 4)
        Identity for skinned primitives (joint matrices give world space, per glTF).
    """
    positions, normals = prim.positions, prim.normals
    weights = pose.weights.get(int(node)) if pose is not None else None
    if prim.targets and weights is not None and np.any(weights):
        w = weights[: len(prim.targets)]
        if any("POSITION" in t for t in prim.targets):
            deltas = np.stack([t.get("POSITION", np.zeros_like(positions)) for t in prim.targets])
            positions = morph(positions, deltas, w)
        if normals is not None and any("NORMAL" in t for t in prim.targets):
            deltas = np.stack([t.get("NORMAL", np.zeros_like(normals)) for t in prim.targets])
            normals = morph(normals, deltas, w)
    skin = asset.scene.skin[node]
    if skin >= 0 and prim.joints is not None and prim.weights is not None:
        mats = joint_matrices(world, asset.skins[skin])
        if tangents is None:
            positions, normals = skin_vertices(positions, normals, prim.joints, prim.weights, mats)
        else:
            # Tangents are directions: skin the segment p -> p + t and take the difference.
            n = len(positions)
            both, normals2 = skin_vertices(np.concatenate([positions, positions + tangents[:, :3]]),
                                           None if normals is None else np.concatenate([normals, normals]),
                                           np.concatenate([prim.joints, prim.joints]),
                                           np.concatenate([prim.weights, prim.weights]), mats)
            positions, normals = both[:n], None if normals2 is None else normals2[:n]
            tangents = np.concatenate([both[n:] - both[:n], tangents[:, 3:]], axis=1)
        return positions, normals, tangents, np.eye(4)
    return positions, normals, tangents, world[node]


@kernel(nogil=True)
def _view_attributes(mv, nm, positions, normals, tangents, colors, proj, attrs, clip):
    """The vertex stage of one draw, for instance k and vertex v into row ``k * N + v``.

    attrs gets the view-space position ``mv[k] @ (p, 1)``, the unit normal ``nm[k] @ n``, the
    unit tangent ``mv[k][:3, :3] @ t`` and the bitangent ``unit(n' x t' * w)`` (when normals and
    tangents have rows; tangents are (N, 4) with the handedness w), and the colour (white
    when colours has no rows); clip gets ``proj @ (position, 1)``.  Other columns are left
    as they are.  One pass instead of some twenty NumPy operations, each of which cost more
    to set up than to run on a frame's few thousand vertices.
    """
    N = positions.shape[0]
    for k in range(mv.shape[0]):
        m, q = mv[k], nm[k]
        for v in range(N):
            i = k * N + v
            x, y, z = positions[v, 0], positions[v, 1], positions[v, 2]
            px = m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3]
            py = m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3]
            pz = m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3]
            attrs[i, _POS], attrs[i, _POS + 1], attrs[i, _POS + 2] = px, py, pz
            for r in range(4):
                clip[i, r] = proj[r, 0] * px + proj[r, 1] * py + proj[r, 2] * pz + proj[r, 3]
            if normals.shape[0] > 0:
                a, b, c = normals[v, 0], normals[v, 1], normals[v, 2]
                nx, ny, nz = _normalize(q[0, 0] * a + q[0, 1] * b + q[0, 2] * c,
                                        q[1, 0] * a + q[1, 1] * b + q[1, 2] * c,
                                        q[2, 0] * a + q[2, 1] * b + q[2, 2] * c)
                attrs[i, _NORMAL], attrs[i, _NORMAL + 1], attrs[i, _NORMAL + 2] = nx, ny, nz
                if tangents.shape[0] > 0:
                    a, b, c, w = tangents[v, 0], tangents[v, 1], tangents[v, 2], tangents[v, 3]
                    tx, ty, tz = _normalize(m[0, 0] * a + m[0, 1] * b + m[0, 2] * c,
                                            m[1, 0] * a + m[1, 1] * b + m[1, 2] * c,
                                            m[2, 0] * a + m[2, 1] * b + m[2, 2] * c)
                    attrs[i, _TANGENT], attrs[i, _TANGENT + 1], attrs[i, _TANGENT + 2] = tx, ty, tz
                    bx, by, bz = _normalize((ny * tz - nz * ty) * w, (nz * tx - nx * tz) * w, (nx * ty - ny * tx) * w)
                    attrs[i, _BITANGENT], attrs[i, _BITANGENT + 1], attrs[i, _BITANGENT + 2] = bx, by, bz
            for r in range(4):
                attrs[i, _COLOR + r] = colors[v, r] if colors.shape[0] > 0 else 1.0


def _rows(a, width):
    """a as a C-contiguous float64 (N, width) array; no rows for None (the vertex stage's
    "absent")."""
    return np.zeros((0, width)) if a is None else np.ascontiguousarray(a, np.float64)


def _prim_tangents(cache, key, prim, material):
    """The file's TANGENT, or generated ones when the material has a normal map (on its UV set)
    or an anisotropy (KHR_materials_anisotropy: on its texture's set, or TEXCOORD_0), else None."""
    if prim.tangents is not None:
        return prim.tangents
    ref = material.normal_texture
    if ref is not None:
        texcoord = ref.texcoord
    elif material.anisotropy_strength > 0.0:
        texcoord = 0 if material.anisotropy_texture is None else material.anisotropy_texture.texcoord
    else:
        return None
    if prim.normals is None or texcoord >= len(prim.texcoords):
        return None
    if key not in cache.tangents:
        cache.tangents[key] = generate_tangents(prim.positions, prim.normals, prim.texcoords[texcoord], prim.indices)
    return cache.tangents[key]


def _mesh_nodes(asset, state):
    """The visible nodes of the default scene that have a mesh, and the asset's instancing
    (node -> (K, 4, 4) instance matrices, EXT_mesh_gpu_instancing)."""
    nodes = asset.scene_nodes()
    nodes = nodes[(asset.scene.mesh[nodes] >= 0) & state.visible[nodes]]
    return nodes, getattr(asset, "instances", {}) or {}


def scene_draws(asset, state, pose, world, view, proj, binding, cache):
    """The :class:`Draw` of every visible primitive of the default scene.

    Parameters
    ----------
    asset : Asset
    state : AnimatedState
        Materials and node visibility at this pose.
    pose : Pose or None
    world : ndarray, shape (n_nodes, 4, 4)
    view, proj : ndarray, shape (4, 4)
    binding : MaterialBinding
    cache : per-asset cache (generated tangents)

    Returns
    -------
    list of Draw
    """
    scene = asset.scene
    nodes, instances = _mesh_nodes(asset, state)
    ortho = proj[3, 3] == 1.0
    draws = []
    for node in nodes:
        node = int(node)
        for j, prim in enumerate(asset.meshes[scene.mesh[node]].primitives):
            if len(prim.indices) == 0:
                continue
            material = state.material(prim.material)
            tangents = _prim_tangents(cache, (int(scene.mesh[node]), j), prim, material)
            positions, normals, tangents, model = deformed(asset, node, prim, pose, world, tangents)
            inst = instances.get(node)
            skinned = scene.skin[node] >= 0 and prim.joints is not None and prim.weights is not None
            models = model[None] if inst is None or skinned else model @ np.asarray(inst)
            modelview = view @ models  # (K, 4, 4)
            k, n = len(modelview), len(positions)
            flags = ORTHO if ortho else 0
            if normals is not None:
                flags |= HAS_NORMALS
                if tangents is not None:
                    flags |= HAS_TANGENTS if prim.tangents is not None else HAS_TANGENTS | GENERATED_TANGENTS
            else:
                tangents = None  # no normal, no tangent frame
            attrs, clip = np.zeros((k * n, A.SIZE)), np.empty((k * n, 4))
            nm, det = mat4.normal_matrix(modelview, return_det=True)
            _view_attributes(modelview, nm, _rows(positions, 3), _rows(normals, 3),
                             _rows(tangents, 4), _rows(prim.colors, 4), proj, attrs, clip)
            row = binding.row(prim.material)
            uv_base = None
            for s, ref in enumerate(binding.refs[row]):
                uv = None if ref is None else ref.uv(prim.texcoords)
                if uv is not None:
                    attrs.reshape(k, n, A.SIZE)[:, :, A.UV + 2 * s:A.UV + 2 * s + 2] = uv
                    if s == 0:
                        uv_base = np.ascontiguousarray(attrs[:, A.UV:A.UV + 2])
            if det[0] < 0:
                flags |= MIRRORED
            origin = proj @ modelview[0, :, 3]
            tris = np.array(prim.indices, np.int64)  # writable: kernels specialize on read-only arrays
            if k > 1:
                tris = (tris[None] + (np.arange(k) * n)[:, None, None]).reshape(-1, 3)
            draws.append(Draw(clip, attrs, tris, row, flags, material.alpha_mode, bool(material.double_sided),
                              float(origin[2] / origin[3]) if origin[3] != 0 else 0.0, uv_base, node))
    return draws


def scene_lines(asset, state, pose, world, view, proj):
    """The :class:`~animkit.render.lines.LineDraw` of every visible line and point primitive.

    Same arguments as :func:`scene_draws` (without the material binding: lines and points
    are unlit, in their base colour).
    """
    scene = asset.scene
    nodes, instances = _mesh_nodes(asset, state)
    out = []
    for node in nodes:
        node = int(node)
        for prim in asset.meshes[scene.mesh[node]].primitives:
            if prim.lines is None and prim.points is None:
                continue
            positions, _, _, model = deformed(asset, node, prim, pose, world)
            inst = instances.get(node)
            models = model[None] if inst is None or scene.skin[node] >= 0 else model @ np.asarray(inst)
            k, n = len(models), len(positions)
            mvp = proj @ view @ models  # (K, 4, 4)
            clip = (np.einsum("kij,nj->kni", mvp[:, :, :3], positions) + mvp[:, None, :, 3]).reshape(-1, 4)
            material = state.material(prim.material)
            rgba = np.tile(np.asarray(material.base_color_factor, np.float64), (n, 1))
            if prim.colors is not None:
                rgba = rgba * prim.colors
            if material.alpha_mode != "BLEND":
                rgba[:, 3] = 1.0
            offsets = np.arange(k) * n
            segs = np.zeros((0, 2), np.int64) if prim.lines is None else \
                (np.asarray(prim.lines, np.int64)[None] + offsets[:, None, None]).reshape(-1, 2)
            pts = np.zeros(0, np.int64) if prim.points is None else \
                (np.asarray(prim.points, np.int64)[None] + offsets[:, None]).reshape(-1)
            out.append(LineDraw(np.ascontiguousarray(clip), np.ascontiguousarray(np.tile(rgba, (k, 1))), segs, pts))
    return out


def _mask(draw, binding, cache, atlas_textures):
    """The visibility pass's AlphaMask of a MASK draw (its base-colour alpha)."""
    table = binding.table
    ref = binding.refs[draw.material][0]
    tex = None
    filt = "linear"
    wrap = ("repeat", "repeat")
    if ref is not None and draw.uv_base is not None:
        texture = atlas_textures[ref.index]
        key = ref.index
        if key not in cache.mask_textures:
            cache.mask_textures[key] = prepare_texture(texture.image, srgb=True, mipmaps=True)
        tex = cache.mask_textures[key]
        filt = "nearest" if texture.mag_filter == 9728 and texture.min_filter in (9728, 9984) else "trilinear"
        wrap = (texture.wrap_s, texture.wrap_t)
    return AlphaMask(cutoff=float(table[draw.material, 11]), base_alpha=float(table[draw.material, 3]),
                     vertex_alpha=np.ascontiguousarray(draw.attrs[:, A.COLOR + 3]), uv=draw.uv_base if tex is not None else None,
                     texture=tex, filter=filt, wrap=wrap)


def _cull_key(draw):
    return (draw.double_sided, bool(draw.flags & MIRRORED))


def _visibility_order(draws):
    """Opaque draws grouped by culling (stable), then MASK, then BLEND draws."""
    rank = {"OPAQUE": 0, "MASK": 1, "BLEND": 2}
    return sorted(draws, key=lambda d: (rank[d.alpha_mode], _cull_key(d) if d.alpha_mode == "OPAQUE" else ()))


def _opaque_batches(draws, see_through):
    """``(first, end)`` draw ranges for the visibility pass: runs of OPAQUE draws with the same
    culling, each MASK draw on its own (it has its own alpha test); transmissive draws
    (``see_through[i]``) are left out."""
    out = []
    for i, d in enumerate(draws):
        if d.alpha_mode == "BLEND":
            break
        if see_through[i]:
            continue
        if out and out[-1][1] == i and d.alpha_mode == "OPAQUE" and draws[out[-1][0]].alpha_mode == "OPAQUE" \
                and _cull_key(draws[out[-1][0]]) == _cull_key(d):
            out[-1][1] = i + 1
        else:
            out.append([i, i + 1])
    return out


def _frame_arrays(draws):
    """Concatenated clip, attrs, triangles (global vertex ids), per-triangle draw, draw table."""
    v_off = np.cumsum([0] + [len(d.clip) for d in draws])
    clip = np.concatenate([d.clip for d in draws])
    attrs = np.concatenate([d.attrs for d in draws])
    tris = np.concatenate([d.tris + v_off[i] for i, d in enumerate(draws)])
    tri_draw = np.repeat(np.arange(len(draws)), [len(d.tris) for d in draws])
    table = np.array([[d.material, d.flags] for d in draws], np.int64)
    return clip, np.ascontiguousarray(attrs), tris, tri_draw, table, v_off


def compile_shade_ahead(asset, lighting) -> None:
    """With a cold numba cache, start compiling the opaque pass's shade for ``asset`` in
    ``lighting`` (as :func:`~.lighting.resolve_mode` takes it) in a child process
    (:func:`~.shading_pass.shade_ahead`), to compile while this process samples the clip and
    compiles the passes before the shade: on two cores a cold first frame takes about half as
    long.  A warm call costs a dictionary test."""
    shade_ahead(lambda: _shade_placeholders(asset, lighting))


def _shade_placeholders(asset, lighting) -> tuple:
    """:func:`shade_pixels`' arguments in :func:`render_scene`'s opaque pass, or placeholders
    of the same types, made without compiling or decoding anything (they are what the child
    waits for): the rest pose's materials and lights stand in for the frame's, bound to
    :class:`_UndecodedAtlas`, and the frame's draws, triangles and texture atlas are empty."""
    from .animated import animated_state
    from .lighting import resolve_mode

    nodes = asset.scene_nodes()
    state = animated_state(asset, asset.scene.rest_pose())
    mode = resolve_mode(lighting, asset, state, nodes)
    binding = bind_materials(state.materials, state.default_material, _UndecodedAtlas(asset.textures))
    light = frame_lighting(mode, asset, state, nodes, np.tile(np.eye(4), (asset.scene.n_nodes, 1, 1)), np.eye(4))
    texels, levels, luts, records = TextureAtlas([]).arrays()
    return (VisibilityBuffer(1, 1, barycentrics=False).tri, np.zeros((0, 3), np.int64), np.zeros(0, np.int64),
            np.zeros((0, 10)), np.zeros((0, A.SIZE)), np.zeros((0, 2), np.int64), binding.table, binding.textures,
            records, texels, levels, luts, light.lights, light.ambient, light.mode, light.env_spec, light.env_diffuse,
            light.env_rot, np.zeros(4), False, np.empty((1, 1, 4), np.uint8))


class _UndecodedAtlas:
    """A :class:`TextureAtlas` for :func:`bind_materials` that decodes no image: a record per
    (texture, colour space) as the atlas numbers them, so the binding's tables have the frame's
    types and empty slots (what decides the shade's variant), without the frame's texels."""

    def __init__(self, textures):
        self._textures = textures
        self._records = {}

    def record(self, texture: int, srgb: bool) -> int:
        return self._records.setdefault((int(texture), bool(srgb)), len(self._records))

    def footprint_key(self, record: int) -> tuple:
        return (record,)


def render_scene(asset, state, pose, view, proj, width, height, *, mode, samples=1, background=(0, 0, 0, 1),
                 threads=None):
    """Render the default scene at ``pose`` seen through (view, proj).

    Parameters
    ----------
    asset : Asset
    state : AnimatedState
    pose : Pose or None
    view, proj : ndarray, shape (4, 4)
    width, height : int
    mode : str
        A lighting mode (:mod:`animkit.render.lighting`).
    samples : {1, 4, 16}
    background : array_like, shape (4,)
        Linear RGBA.
    threads : int, optional

    Returns
    -------
    ndarray, shape (height, width, 4), uint8
        sRGB-encoded RGBA, top row first.
    """
    cache = _cache(asset)
    world = asset.scene.world_matrices(pose)
    binding = cache.binding(state.materials, state.default_material)
    draws = scene_draws(asset, state, pose, world, view, proj, binding, cache)
    light = frame_lighting(mode, asset, state, asset.scene_nodes(), world, view)
    texels, levels, luts, records = cache.atlas.arrays()
    lines = scene_lines(asset, state, pose, world, view, proj)
    out = np.empty((height, width, 4), np.uint8)  # every pixel is stored (background or shaded)
    bg = np.asarray(background, np.float64)
    if not draws:
        out[...] = np.floor(_encode_bg(bg) * 255 + 0.5).astype(np.uint8)
        draw_lines(lines, VisibilityBuffer(width, height, samples, barycentrics=False).depth, out)
        return out
    draws = _visibility_order(draws)
    clip, attrs, tris, tri_draw, table, v_off = _frame_arrays(draws)
    t_off = np.cumsum([0] + [len(d.tris) for d in draws])
    args = (tris, tri_draw, edge_planes(tris, clip), attrs, table, binding.table, binding.textures, records, texels, levels,
            luts, light.lights, light.ambient, light.mode, light.env_spec, light.env_diffuse, light.env_rot)
    blend = sorted((i for i, d in enumerate(draws) if d.alpha_mode == "BLEND"), key=lambda i: -draws[i].depth_key)
    # Materials with KHR_materials_transmission (lit): the OPAQUE and MASK ones are drawn after
    # the opaque pass, as one layer that sees it (:mod:`.transmission`), as three does.
    table = binding.table
    clear = [light.mode != MODE["unlit"] and table[d.material, MAT.TRANSMISSION] > 0.0
             and not table[d.material, MAT.UNLIT] for d in draws]
    see_through = [c and d.alpha_mode != "BLEND" for c, d in zip(clear, draws)]
    # The shading pass evaluates barycentrics from the triangles' edge planes: none are stored.
    with _threads(threads), cache.visibility_buffer(width, height, samples, threads) as vis:
        for i, j in _opaque_batches(draws, see_through):
            d = draws[i]
            mask = _mask(d, binding, cache, asset.textures) if d.alpha_mode == "MASK" else None
            # One visibility draw for a run of draws with the same culling: the frame arrays
            # are already consecutive, so the run is one slice of them.
            vs, ve = v_off[i], v_off[j]
            vis.draw(clip[vs:ve], tris[t_off[i]:t_off[j]] - vs, int(t_off[i]),
                     cull=CULL_NONE if d.double_sided else CULL_BACK, front_ccw=not d.flags & MIRRORED, mask=mask)
        shade_pixels(vis.tri, *args, bg, False, out)
        draw_lines(lines, vis.depth, out)
        behind, front = None, vis
        if any(clear):
            # what the transmissive surfaces see, the projection, and every draw's world scale
            # per axis (the lengths of its node's world matrix columns: three's modelScale)
            scales = np.linalg.norm(world[[d.node for d in draws], :3, :3], axis=1)
            behind = (*behind_image(out), np.ascontiguousarray(proj, np.float64), scales)
        if any(see_through):
            front = vis.layer()
            for i in np.flatnonzero(see_through):
                d = draws[i]
                mask = _mask(d, binding, cache, asset.textures) if d.alpha_mode == "MASK" else None
                front.draw(d.clip, d.tris, int(t_off[i]), cull=CULL_NONE if d.double_sided else CULL_BACK,
                           front_ccw=not d.flags & MIRRORED, mask=mask)
            shade_pixels(front.tri, *args, bg, True, out, behind)
            draw_lines(lines, front.depth, out)  # the lines in front of them
        for i in blend:
            d = draws[i]
            layer = front.layer()
            layer.draw(d.clip, d.tris, int(t_off[i]), cull=CULL_NONE if d.double_sided else CULL_BACK,
                       front_ccw=not d.flags & MIRRORED, depth_write=False)
            shade_pixels(layer.tri, *args, bg, True, out, behind)
    return out


def _encode_bg(bg):
    from .texture import linear_to_srgb

    return np.concatenate([linear_to_srgb(bg[:3]), np.clip(bg[3:], 0, 1)])

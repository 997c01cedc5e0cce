"""What ``animkit info`` reports about an asset, as a JSON-ready dict and as text."""

from __future__ import annotations

from collections import Counter

import numpy as np

from .meshes import MODES

__all__ = ["summarize", "format_summary"]


def summarize(asset) -> dict:
    """Describe an :class:`~animkit.asset.Asset`.

    Returns
    -------
    dict
        Keys ``path``, ``scenes`` (roots and the node tree per scene), ``default_scene``,
        ``nodes``, ``meshes`` (primitives with mode, vertices, triangles, lines, points, morph
        targets), ``materials``, ``textures``, ``cameras``, ``skins``, ``animations`` (name,
        start, end, channels counted by ``"path/INTERPOLATION"``), ``extensions_used``,
        ``extensions_ignored`` and ``warnings``.  Only str, int, float, bool, list and dict.
    """
    sc = asset.scene
    nodes = [{
        "index": i,
        "name": sc.names[i],
        "parent": int(sc.parent[i]),
        "mesh": int(sc.mesh[i]),
        "camera": int(sc.camera[i]),
        "skin": int(sc.skin[i]),
    } for i in range(sc.n_nodes)]
    meshes = []
    for m, mesh in enumerate(asset.meshes):
        prims = [{
            "mode": MODES[p.mode],
            "vertices": p.n_vertices,
            "triangles": int(p.indices.shape[0]),
            "lines": 0 if p.lines is None else int(p.lines.shape[0]),
            "points": 0 if p.points is None else int(p.points.shape[0]),
            "material": p.material,
            "attributes": _attributes(p),
            "targets": len(p.targets),
        } for p in mesh.primitives]
        meshes.append({"index": m, "name": mesh.name, "primitives": prims,
                       "vertices": sum(p["vertices"] for p in prims),
                       "triangles": sum(p["triangles"] for p in prims),
                       "morph_targets": mesh.n_targets})
    materials = [{
        "index": i, "name": mat.name, "alpha_mode": mat.alpha_mode, "double_sided": mat.double_sided,
        "unlit": mat.unlit, "base_color_factor": [float(v) for v in mat.base_color_factor],
        "base_color_texture": None if mat.base_color_texture is None else mat.base_color_texture.index,
    } for i, mat in enumerate(asset.materials)]
    textures = [{"index": i, "source": t.source, "width": int(t.image.shape[1]), "height": int(t.image.shape[0]),
                 "wrap_s": t.wrap_s, "wrap_t": t.wrap_t} for i, t in enumerate(asset.textures)]
    cameras = [{"index": i, "name": c.name, "type": c.type, "yfov": c.yfov, "aspect_ratio": c.aspect_ratio,
                "znear": c.znear, "zfar": c.zfar, "xmag": c.xmag, "ymag": c.ymag} for i, c in enumerate(asset.cameras)]
    skins = [{"index": i, "name": s.name, "joints": int(s.joints.shape[0]), "skeleton": s.skeleton}
             for i, s in enumerate(asset.skins)]
    animations = []
    for name, tracks in asset.animations:
        channels = Counter(f"{t.path}/{t.interpolation}" for t in tracks)
        animations.append({
            "name": name,
            "start": min((t.start for t in tracks), default=0.0),
            "end": max((t.end for t in tracks), default=0.0),
            "channels": dict(sorted(channels.items())),
            "n_channels": len(tracks),
            "pointers": [{"channel": t.pointer, "pointer": t.target, "type": t.kind,
                          "interpolation": t.interpolation, "keys": int(t.times.shape[0])}
                         for t in tracks if hasattr(t, "target")],  # KHR_animation_pointer channels
        })
    return {
        "path": asset.path,
        "default_scene": asset.default_scene,
        "scenes": [{"index": s, "roots": [int(r) for r in roots], "tree": _tree(sc, roots)}
                   for s, roots in enumerate(asset.scenes)],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "textures": textures,
        "cameras": cameras,
        "skins": skins,
        "animations": animations,
        "extensions_used": list(asset.extensions_used),
        "extensions_ignored": list(asset.extensions_ignored),
        "warnings": list(asset.warnings),
    }


def _attributes(p) -> list[str]:
    names = ["POSITION"]
    names += ["NORMAL"] if p.normals is not None else []
    names += [f"TEXCOORD_{k}" for k in range(len(p.texcoords))]
    names += ["COLOR_0"] if p.colors is not None else []
    names += ["JOINTS_0"] if p.joints is not None else []
    names += ["WEIGHTS_0"] if p.weights is not None else []
    return names


def _tree(scene, roots) -> list[tuple[int, int]]:
    """(depth below the scene root, node) in depth-first order, without recursion."""
    kids: dict[int, list[int]] = {}
    for node in np.flatnonzero(scene.parent >= 0):
        kids.setdefault(int(scene.parent[node]), []).append(int(node))
    out, stack = [], [(0, int(r)) for r in reversed(list(roots))]
    while stack:
        depth, node = stack.pop()
        out.append([depth, node])
        stack.extend((depth + 1, c) for c in reversed(kids.get(node, [])))
    return out


def format_summary(info: dict, max_tree_lines: int = 200) -> str:
    """Human-readable text of :func:`summarize`'s dict."""
    lines = [f"file: {info['path']}"]
    names = {n["index"]: n for n in info["nodes"]}
    for s in info["scenes"]:
        mark = " (default)" if s["index"] == info["default_scene"] else ""
        lines.append(f"scene {s['index']}{mark}: {len(s['roots'])} root(s), {len(s['tree'])} node(s)")
        for depth, node in s["tree"][:max_tree_lines]:
            n = names[node]
            extra = "".join(f" {k}={n[k]}" for k in ("mesh", "camera", "skin") if n[k] >= 0)
            lines.append(f"  {'  ' * depth}[{node}] {n['name'] or '(unnamed)'}{extra}")
        if len(s["tree"]) > max_tree_lines:
            lines.append(f"  ... {len(s['tree']) - max_tree_lines} more")
    lines.append(f"meshes: {len(info['meshes'])}")
    for m in info["meshes"]:
        lines.append(f"  [{m['index']}] {m['name'] or '(unnamed)'}: {len(m['primitives'])} primitive(s), "
                     f"{m['vertices']} vertices, {m['triangles']} triangles, {m['morph_targets']} morph target(s)")
        for p in m["primitives"]:
            if p["mode"] not in ("TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"):
                lines.append(f"      {p['mode']}: {p['lines']} line(s), {p['points']} point(s) (not rasterized)")
    lines.append(f"materials: {len(info['materials'])}")
    for mat in info["materials"]:
        tex = "" if mat["base_color_texture"] is None else f", texture {mat['base_color_texture']}"
        lines.append(f"  [{mat['index']}] {mat['name'] or '(unnamed)'}: {mat['alpha_mode']}"
                     f"{', double-sided' if mat['double_sided'] else ''}{', unlit' if mat['unlit'] else ''}{tex}")
    lines.append(f"textures: {len(info['textures'])}")
    for t in info["textures"]:
        lines.append(f"  [{t['index']}] image {t['source']}: {t['width']}x{t['height']}")
    lines.append(f"cameras: {len(info['cameras'])}")
    for c in info["cameras"]:
        lines.append(f"  [{c['index']}] {c['name'] or '(unnamed)'}: {c['type']}")
    lines.append(f"skins: {len(info['skins'])}")
    for s in info["skins"]:
        lines.append(f"  [{s['index']}] {s['name'] or '(unnamed)'}: {s['joints']} joints")
    lines.append(f"animations: {len(info['animations'])}")
    for a in info["animations"]:
        chans = ", ".join(f"{k} x{v}" for k, v in a["channels"].items())
        lines.append(f"  {a['name']}: {a['start']:g} .. {a['end']:g} s, {a['n_channels']} channel(s): {chans}")
        lines.extend(f"    pointer {p['pointer']} ({p['type']}, {p['interpolation']}, {p['keys']} keys)"
                     for p in a["pointers"])
    lines.append(f"extensions used: {', '.join(info['extensions_used']) or '-'}")
    lines.append(f"extensions ignored: {', '.join(info['extensions_ignored']) or '-'}")
    lines.append(f"warnings: {len(info['warnings'])}")
    lines.extend(f"  {w}" for w in info["warnings"])
    return "\n".join(lines)

"""``animkit lint``: quaternion hygiene of a glTF file's rotation keys, and ``--fix``.

>>> animkit lint tests/data/AnimatedCube/glTF/AnimatedCube.gltf                 # doctest: +SKIP
>>> animkit lint AnimatedCube.gltf --fix -o AnimatedCube_fixed.glb               # doctest: +SKIP

The keys are read raw, as the accessors store them (:class:`animkit.io.accessors.Accessors`,
normalized integers decoded by the spec's formulas), before the loader renormalizes anything.
Findings, per rotation channel:

``KEY_SIGN_FLIP``
    Consecutive keys with ``q·r < 0``.  As stored they span ``2 acos(q·r) > 180°``; glTF's
    shortest-arc slerp negates ``r`` and turns ``360°`` minus that, about the opposite axis.
    The message gives both turns (angle and axis in the parent frame).
``HALF_TURN_SPAN``
    Consecutive keys whose shortest rotation is within :data:`HALF_TURN_TOLERANCE_DEG` of
    180° (``|q·r| ≈ 0``): the direction of the turn is decided by rounding noise in the keys
    (AnimatedCube's keys have ``q·r = -4.4e-8``); one more key in between makes it definite.
``NON_UNIT_KEY``
    ``| |q| - 1 |`` above the loader's tolerance (it renormalizes them with a warning).
``TANGENT_OFF_SPHERE``
    CUBICSPLINE in/out tangents with a component along their key, ``|q·a| / |a|`` above
    :data:`TANGENT_TOLERANCE`: the derivative of a curve of unit quaternions is orthogonal to
    it, so such tangents pull the Hermite curve off the sphere (the spec then renormalizes).
``ANIMATION_POINTER_*``
    An invalid KHR_animation_pointer channel, which the loader skips (the codes of
    :data:`animkit.anim.properties.WARNING_CODES`: unknown object, index out of range, property
    not animatable or not defined, wrong output type, ...).  Rotation channels by pointer
    (``/nodes/{}/rotation``) get the quaternion checks above.

``--fix -o OUT`` writes a corrected copy: the keys of every LINEAR and STEP rotation sampler
with a sign flip are sign-aligned (each key's sign chosen against the previous one) and
normalized.  Slerp, nlerp, squad and Euler all take the shortest arc, so the copy samples to
the same poses up to quaternion sign.  CUBICSPLINE keys are reported, never changed (a sign
change there moves the curve).  The copy is written by :func:`animkit.io.writer.write`, which
keeps everything else as it was; it is self-contained (all buffers merged into the GLB BIN
chunk, or a ``data:`` URI for ``.gltf``; external images embedded) and written atomically.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import asdict, dataclass, replace

import numpy as np

from ..anim.properties import WARNING_CODES as POINTER_WARNINGS, channel_pointer
from ..errors import AnimkitWarning
from ..io.accessors import Accessors
from ..io.container import Budget, read_container
from ..io.nodes import UNIT_TOLERANCE
from ..spatial import quat
from ..bundled import resolve

__all__ = ["Finding", "RotationChannel", "lint", "fix", "add_arguments", "run",
           "HALF_TURN_TOLERANCE_DEG", "TANGENT_TOLERANCE"]

#: Shortest-arc spans this close to 180° (degrees) are reported as HALF_TURN_SPAN.
HALF_TURN_TOLERANCE_DEG = 0.01
#: Largest accepted ``|q·a| / |a|`` of a CUBICSPLINE tangent ``a`` at unit key ``q``.
TANGENT_TOLERANCE = 1e-4
_MAX_BYTES = 2**31


@dataclass
class Finding:
    """One lint finding.

    Attributes
    ----------
    code : str
        ``KEY_SIGN_FLIP``, ``HALF_TURN_SPAN``, ``NON_UNIT_KEY`` or ``TANGENT_OFF_SPHERE``.
    pointer : str
        JSON pointer of the channel (``/animations/0/channels/1``).
    node : int
        Target node index.
    key : int
        Key index (the second key of a pair for span findings).
    message : str
    fixable : bool
        Whether ``--fix`` corrects it (sign flips of LINEAR and STEP samplers).
    """

    code: str
    pointer: str
    node: int
    key: int
    message: str
    fixable: bool = False


@dataclass
class RotationChannel:
    """Raw keys of one rotation channel.

    Attributes
    ----------
    pointer : str
    node : int
    sampler_pointer : str
    output : int
        Output accessor index.
    interpolation : str
    times : ndarray, shape (K,)
    values : ndarray, shape (K, 4) or (K, 3, 4)
        As stored (CUBICSPLINE: in-tangent, value, out-tangent per key), x y z w.
    """

    pointer: str
    node: int
    sampler_pointer: str
    output: int
    interpolation: str
    times: np.ndarray
    values: np.ndarray


def _read(path):
    budget = Budget(_MAX_BYTES)
    container = read_container(os.fspath(path), budget)
    return container, Accessors(container, budget), budget


def rotation_channels(container, acc, skip=frozenset()) -> list[RotationChannel]:
    """Every rotation channel of the document with its raw key values.

    ``skip``: channel pointers to leave out (invalid pointer channels the loader skipped); a
    rotation pointer channel whose output is not VEC4 is left out too.
    """
    out = []
    for a, anim in enumerate(container.document.get("animations", [])):
        samplers = anim.get("samplers", [])
        for c, channel in enumerate(anim.get("channels", [])):
            target = channel.get("target", {})
            node = _rotation_node(target)
            if node is None or f"/animations/{a}/channels/{c}" in skip:
                continue
            s = channel["sampler"]
            sampler = samplers[s]
            if acc.info(sampler["output"])["type"] != "VEC4":
                continue
            sptr = f"/animations/{a}/samplers/{s}"
            interpolation = sampler.get("interpolation", "LINEAR")
            times = np.asarray(acc.read(sampler["input"], f"{sptr}/input"), dtype=np.float64)
            values = np.asarray(acc.read(sampler["output"], f"{sptr}/output"), dtype=np.float64)
            values = values.reshape((-1, 3, 4) if interpolation == "CUBICSPLINE" else (-1, 4))
            out.append(RotationChannel(f"/animations/{a}/channels/{c}", node, sptr,
                                       int(sampler["output"]), interpolation, times, values))
    return out


def _rotation_node(target: dict) -> int | None:
    """The node a channel target rotates (``path: rotation`` or a ``/nodes/{}/rotation`` pointer)."""
    if target.get("path") == "rotation" and "node" in target:
        return int(target["node"])
    pointer = channel_pointer(target)
    if target.get("path") == "pointer" and isinstance(pointer, str):
        tokens = pointer.split("/")
        if len(tokens) == 4 and tokens[1] == "nodes" and tokens[2].isdigit() and tokens[3] == "rotation":
            return int(tokens[2])
    return None


def _turn_text(q) -> str:
    """``angle° about (axis)`` of a relative rotation as stored: angle ``2 atan2(|v|, w)`` in [0°, 360°]."""
    v = q[:3]
    n = float(np.linalg.norm(v))
    axis = v / n if n > 0 else np.array([1.0, 0.0, 0.0])
    angle = np.degrees(2.0 * np.arctan2(n, q[3]))
    # + 0.0 turns -0 into 0 in the printed axis.
    return f"{angle:.9g}° about ({axis[0] + 0.0:.3g}, {axis[1] + 0.0:.3g}, {axis[2] + 0.0:.3g})"


def _channel_findings(ch: RotationChannel) -> list[Finding]:
    keys = ch.values[:, 1] if ch.interpolation == "CUBICSPLINE" else ch.values
    where = f"{ch.pointer} (node {ch.node}, {ch.interpolation})"
    found = []
    norms = np.linalg.norm(keys, axis=-1)
    for k in np.flatnonzero(np.abs(norms - 1.0) > UNIT_TOLERANCE):
        found.append(Finding("NON_UNIT_KEY", ch.pointer, ch.node, int(k),
                             f"{where}: key {k} has norm {norms[k]:.8g}; the loader renormalizes it",
                             ch.interpolation != "CUBICSPLINE"))
    unit = keys / np.where(norms > 0, norms, 1.0)[:, None]
    q, r = unit[:-1], unit[1:]
    dot = np.einsum("ij,ij->i", q, r)
    # Shortest-arc angle of each span, accurate near 180° (where acos is not).
    shortest = quat.angle(q, r)
    half = np.abs(shortest - np.pi) <= np.radians(HALF_TURN_TOLERANCE_DEG)
    for k in np.flatnonzero(dot < 0):
        stored = quat.mul(quat.conj(q[k]), r[k])
        taken = quat.mul(quat.conj(q[k]), -r[k])
        effect = {"LINEAR": "shortest-arc slerp negates key " + str(k + 1),
                  "STEP": "STEP holds each key (no visible effect), but blending or resampling negates it",
                  "CUBICSPLINE": "the Hermite blend passes near the zero quaternion"}[ch.interpolation]
        found.append(Finding(
            "KEY_SIGN_FLIP", ch.pointer, ch.node, int(k + 1),
            f"{where}: keys {k}→{k + 1} have q·r = {dot[k]:.3g} < 0: as stored they turn {_turn_text(stored)} "
            f"(in key {k}'s frame); {effect} and turns the short way, {_turn_text(taken)}",
            ch.interpolation != "CUBICSPLINE"))
    for k in np.flatnonzero(half):
        found.append(Finding(
            "HALF_TURN_SPAN", ch.pointer, ch.node, int(k + 1),
            f"{where}: keys {k}→{k + 1} are {np.degrees(shortest[k]):.6f}° apart, a half turn: which way "
            f"slerp turns is decided by rounding (q·r = {dot[k]:.3g}); add a key in between"))
    if ch.interpolation == "CUBICSPLINE":
        for side, j in (("in", 0), ("out", 2)):
            tangent = ch.values[:, j]
            length = np.linalg.norm(tangent, axis=-1)
            along = np.abs(np.einsum("ij,ij->i", unit, tangent))
            bad = (length > 0) & (along > TANGENT_TOLERANCE * np.where(length > 0, length, 1.0))
            for k in np.flatnonzero(bad):
                found.append(Finding(
                    "TANGENT_OFF_SPHERE", ch.pointer, ch.node, int(k),
                    f"{where}: {side}-tangent of key {k} has |q·a|/|a| = {along[k] / length[k]:.3g}: it leaves "
                    "the unit sphere (tangents must be orthogonal to their key)"))
    return found


def lint(path) -> tuple[list[RotationChannel], list[Finding]]:
    """Check the rotation keys of a glTF file as stored.

    Parameters
    ----------
    path : str or PathLike
        ``.gltf`` or ``.glb``.

    Returns
    -------
    channels : list of RotationChannel
    findings : list of Finding
        Invalid KHR_animation_pointer channels (``node`` and ``key`` -1), then per rotation
        channel: non-unit keys, sign flips, half turns, off-sphere tangents.
    """
    from ..asset import load

    with warnings.catch_warnings():
        # The full load validates the document (GltfError for anything malformed), so the raw
        # reading below can trust indices and counts; its repair warnings are lint's findings.
        warnings.simplefilter("ignore", AnimkitWarning)
        asset = load(path)
    container, acc, _ = _read(path)
    # invalid pointers: only valid ones reach the rotation checks (the loader skipped the rest)
    skipped = {w.pointer for w in asset.warnings if getattr(w, "code", None) in POINTER_WARNINGS}
    channels = rotation_channels(container, acc, skipped)
    pointers = [Finding(w.code, w.pointer, -1, -1, str(w)) for w in asset.warnings
                if getattr(w, "code", None) in POINTER_WARNINGS]
    return channels, pointers + [f for ch in channels for f in _channel_findings(ch)]


def fix(path, out) -> int:
    """Write a copy of ``path`` with sign-aligned, normalized LINEAR/STEP rotation keys.

    A short client of :func:`animkit.io.writer.write`: the fixed tracks get new float
    accessors, everything else is kept as it was.

    Parameters
    ----------
    path : str or PathLike
        Input ``.gltf`` or ``.glb``.
    out : str or PathLike
        Output file; ``.glb`` writes a binary glTF, anything else a self-contained ``.gltf``
        (its buffer as a ``data:`` URI).

    Returns
    -------
    int
        Number of keys whose sign was flipped.
    """
    from ..anim.clip import Clip
    from ..asset import load
    from ..io.writer import write

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)  # lint reports them; the copy repairs them
        asset = load(path)
    container, acc, _ = _read(path)
    stored = {ch.pointer: ch.values for ch in rotation_channels(container, acc) if ch.interpolation != "CUBICSPLINE"}
    flipped, clips = 0, []
    for clip in asset.clips:
        tracks = []
        for track in clip.tracks:
            keys = stored.get(track.pointer)
            if keys is not None and track.path == "rotation":
                # the loader's keys are the stored ones normalized, with the stored signs
                fixed = quat.continuous(track.values)
                n_flip = int(np.sum(np.einsum("ij,ij->i", fixed, keys) < 0))
                if n_flip or np.any(np.abs(np.linalg.norm(keys, axis=-1) - 1.0) > UNIT_TOLERANCE):
                    track = replace(track, values=fixed)
                    flipped += n_flip
            tracks.append(track)
        clips.append(Clip(clip.name, tracks, clip.rest))
    write(asset, out, clips=clips, embed=True)
    return flipped


def add_arguments(parser) -> None:
    """Add ``animkit lint``'s arguments to an argparse (sub)parser."""
    parser.add_argument("file", help=".gltf/.glb file or a bundled clip name")
    parser.add_argument("--fix", action="store_true", help="write a corrected copy (sign-aligned keys) to -o")
    parser.add_argument("-o", "--output", default=None, help="output file of --fix (.glb or .gltf)")
    parser.add_argument("--json", action="store_true", help="print the findings as JSON")


def run(args) -> int:
    """Run ``animkit lint``: 0 when clean (or fixed), 1 when findings remain."""
    path = str(resolve(args.file))
    if args.fix and not args.output:
        raise ValueError("--fix needs -o OUT (the input is never modified)")
    if args.fix and os.path.abspath(args.output) == os.path.abspath(path):
        raise ValueError("-o must name a new file: the input is never modified")
    channels, findings = lint(path)
    if args.json:
        print(json.dumps({"file": path, "rotation_channels": len(channels),
                          "findings": [asdict(f) for f in findings]}, indent=1))
    else:
        for f in findings:
            print(f"{f.code}: {f.message}")
        print(f"{path}: {len(channels)} rotation channel(s), {len(findings)} finding(s)")
    if args.fix:
        flipped = fix(path, args.output)
        print(f"wrote {args.output}: {flipped} key sign(s) flipped")
        remaining = [f for f in findings if not f.fixable and f.code != "HALF_TURN_SPAN"]
        return 1 if remaining else 0
    return 1 if findings else 0


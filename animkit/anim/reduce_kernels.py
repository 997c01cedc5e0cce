"""Compiled kernels of :mod:`animkit.anim.reduce`: the per-sample and the dense world-space work.

Stage 1's per-node factors (:func:`node_factors`), the hemisphere of
each rotation sample (:func:`continuous_runs`) and the skinned vertex set's distances and
per-joint lists and its identical copies (:func:`influence_distances`, :func:`joint_lists`,
:func:`distinct_rows`); stage 2's greedy LINEAR scan, which fits the curve and bounds of
what it keeps (:func:`greedy_linear_keys`, :func:`splittable_samples`) and, for stages 2 and 3,
each group's samples and candidates, fitted curve, one-track bounds and room for keys
(:func:`group_samples`, :func:`candidate_neighbours`, :func:`segments`, one pass of
:func:`fit_and_bound`, :func:`scatter_tracks`, :func:`room`: one formula each, shared with the
scan); stage 3's error checks (:func:`virtual_point_errors`,
:func:`skinned_vertex_errors`, :func:`chain_bounds`) and its blame (:func:`point_violations`,
:func:`vertex_violations`, :func:`blame_culprits`, :func:`worst_per_segment`).
The helpers that read arrays are compiled without numba's reference counting (``_nrt=False``:
they never allocate), or every call would incref and decref each array argument atomically,
per sample.  The LINEAR curve's slerp is the players' :func:`animkit.spatial.keyframes.slerp_weights`;
numba's on-disk cache checks only this file, so after editing that helper clear these kernels'
caches (``animkit/anim/__pycache__/reduce_kernels.*.nb*``).

Stage 3 of the reducer measures, every round, how far the reduced clip moves every virtual
point and every skinned vertex from where the original puts it.  A virtual point ``p`` of
node ``n`` moves by ``|(W_reduced - W_original)[n] p|``.  A skinned vertex: linear blend
skinning is linear in the joint matrices, so its displacement is the blend of the joints'
matrix differences
``ΔM_j = (W_reduced - W_original)[joint_j] @ inverseBind_j`` applied to the bind-pose vertex:
``|Σ_k w_k ΔM_{j_k} [p, 1]|``.  Done per vertex over its own influences (usually four) it costs
``4 · 12`` multiply-adds per vertex and time, with nothing allocated but what it lists; the NumPy
formulation (:func:`animkit.anim.reduce._vertex_error`, used by the independent ``measure``)
blends through a dense ``(N, J)`` weight matrix instead.
"""

from __future__ import annotations

import numpy as np

from .._jit import helper, kernel
from ..spatial.keyframes import slerp_weights

__all__ = ["ROTATION", "TRANSLATION", "SCALE", "WEIGHTS", "node_factors", "influence_distances", "distinct_rows",
           "joint_lists", "continuous_runs", "greedy_linear_keys", "splittable_samples", "segments", "fit_and_bound",
           "room", "group_samples", "candidate_neighbours", "scatter_tracks", "worst_per_segment",
           "virtual_point_errors", "add_bounds", "chain_bounds", "point_violations", "vertex_violations",
           "skinned_vertex_errors", "blame_culprits"]


@helper(_nrt=False)
def _joint_delta(world, ref_world, k, t, joint_nodes, inverse_bind, j, delta):
    """Stage 1: ``delta[j] = (world[k] - ref_world[t])[joint_nodes[j]] @ inverse_bind[j]``, rows 0-2."""
    n = joint_nodes[j]
    for r in range(3):
        for c in range(4):
            acc = 0.0
            for m in range(4):
                acc += (world[k, n, r, m] - ref_world[t, n, r, m]) * inverse_bind[j, m, c]
            delta[j, r, c] = acc


@helper(_nrt=False)
def _blend_distance(delta, px, py, pz, joints_v, weights_v):
    """Stage 2: the length of ``Σ_k w_k ΔM_{j_k} [p, 1]`` for one vertex."""
    x = y = z = 0.0
    for k in range(joints_v.size):
        w = weights_v[k]
        if w == 0.0:
            continue
        j = joints_v[k]
        x += w * (delta[j, 0, 0] * px + delta[j, 0, 1] * py + delta[j, 0, 2] * pz + delta[j, 0, 3])
        y += w * (delta[j, 1, 0] * px + delta[j, 1, 1] * py + delta[j, 1, 2] * pz + delta[j, 1, 3])
        z += w * (delta[j, 2, 0] * px + delta[j, 2, 1] * py + delta[j, 2, 2] * pz + delta[j, 2, 3])
    return np.sqrt(x * x + y * y + z * z)


@helper(_nrt=False)
def _joint_bounds(world, ref_world, k, t, joint_nodes, shift, stretch):
    """Stage 0: per joint, ``|ΔW[:3, 3]|`` and ``ΔW[:3, :3]``'s Frobenius norm, ``ΔW = world[k] - ref_world[t]``."""
    for j in range(joint_nodes.size):
        n = joint_nodes[j]
        s = f = 0.0
        for r in range(3):
            d = world[k, n, r, 3] - ref_world[t, n, r, 3]
            s += d * d
            for c in range(3):
                d = world[k, n, r, c] - ref_world[t, n, r, c]
                f += d * d
        shift[j], stretch[j] = np.sqrt(s), np.sqrt(f)


@helper
def _grow(a, n):
    """``a`` with room for twice its length, its first ``n`` entries kept."""
    out = np.empty(2 * max(a.size, 1), a.dtype)
    out[:n] = a[:n]
    return out


@kernel
def skinned_vertex_errors(world, ref_world, rows, pos, joints, weights, reach, joint_nodes, inverse_bind, joint_reach,
                          weight_sum, joint_start, joint_vertices, conclusive):
    """Distance between the skinned vertices of two batches of world matrices, where it is over ``conclusive``.

    First bounds: with ``l`` the vertex in joint ``j``'s bind frame, ``ΔM_j [p, 1] =
    ΔW_j [l, 1]``, whose length is at most ``|ΔW_j[:3, 3]| + ‖ΔW_j[:3, :3]‖_F |l|``; blended with
    the weights, that bounds the vertex's error.  At each time, a joint is *hot* when even its
    farthest vertex's bound, times ``weight_sum``, is over ``conclusive``
    (``weight_sum · (|ΔW_j[:3, 3]| + ‖ΔW_j[:3, :3]‖_F · joint_reach_j)``); a vertex weighted to
    no hot joint is within it without being visited.  The others get their own bound, and
    where that is over ``conclusive`` too, the exact blend.  Only the (time, vertex) pairs
    over ``conclusive`` are listed: a stage-3 round looks at nothing else, and the dense
    ``(T, N)`` table of a long clip is hundreds of megabytes.

    Parameters
    ----------
    world : ndarray, shape (R, n_nodes, 4, 4)
        World matrices of the reduced clip at the times ``rows``.
    ref_world : ndarray, shape (T, n_nodes, 4, 4)
        The original clip's, at every time.
    rows : ndarray of intp, shape (R,)
        Ascending times (the others are not measured).
    pos : ndarray, shape (N, 3)
        Bind-pose positions.
    joints : ndarray of intp, shape (N, K)
        Each vertex's joints (indices into ``joint_nodes``).
    weights : ndarray, shape (N, K)
    reach : ndarray, shape (N, K)
        ``|l|``: each vertex's distance from each of its joints in the joint's bind frame.
    joint_nodes : ndarray of intp, shape (J,)
        The skin's joints (node indices).
    inverse_bind : ndarray, shape (J, 4, 4)
    joint_reach : ndarray, shape (J,)
        The largest ``reach`` of the vertices weighted to each joint.
    weight_sum : float
        The largest sum of a vertex's absolute weights.
    joint_start, joint_vertices : ndarray of intp, shapes (J + 1,), (M,)
        The vertices weighted to joint ``j``: ``joint_vertices[joint_start[j]:joint_start[j + 1]]``.
    conclusive : float
        Errors within it are not listed (0: every non-zero error).

    Returns
    -------
    worst : float
        The largest error where one is over ``conclusive``; else at least every error (a bound
        within ``conclusive``).
    time, vertex : ndarray of intp, shape (L,)
        The pairs whose exact error is over ``conclusive``, by time then vertex.
    error : ndarray, shape (L,)
        Their exact errors.
    """
    n_joints, n_vertices = joint_nodes.size, pos.shape[0]
    delta = np.empty((n_joints, 3, 4))
    shift, stretch = np.empty(n_joints), np.empty(n_joints)
    seen = np.full(n_vertices, -1, np.intp)  # the last time each vertex was gathered
    done = np.full(n_joints, -1, np.intp)  # the last time each joint's delta was computed
    t_out, v_out, e_out = np.empty(64, np.intp), np.empty(64, np.intp), np.empty(64)
    n_out, worst = 0, 0.0
    for k in range(rows.size):
        # Room for every vertex at the time before the time's scan, which then never grows the lists: an
        # array reassigned inside the scan's loops would cost two atomic reference-count updates
        # per iteration.
        while t_out.size - n_out < n_vertices:
            t_out, v_out, e_out = _grow(t_out, n_out), _grow(v_out, n_out), _grow(e_out, n_out)
        n_out, worst = _vertex_errors_at(world, ref_world, k, rows[k], pos, joints, weights, reach, joint_nodes,
                                         inverse_bind, joint_reach, weight_sum, joint_start, joint_vertices,
                                         conclusive, delta, shift, stretch, seen, done, t_out, v_out, e_out, n_out,
                                         worst)
    return worst, t_out[:n_out], v_out[:n_out], e_out[:n_out]


@helper(_nrt=False)
def _vertex_errors_at(world, ref_world, k, t, pos, joints, weights, reach, joint_nodes, inverse_bind, joint_reach,
                      weight_sum, joint_start, joint_vertices, conclusive, delta, shift, stretch, seen, done, t_out,
                      v_out, e_out, n_out, worst):
    """:func:`skinned_vertex_errors` at time ``t`` (``world[k]``): its pairs appended at ``n_out``; ``(n_out, worst)``.

    ``delta``, ``shift``, ``stretch``, ``seen`` and ``done`` are the scan's scratch (``seen`` and
    ``done`` hold the last time each vertex was gathered and each joint's delta computed); the
    lists have room for every vertex.
    """
    n_vertices = pos.shape[0]
    _joint_bounds(world, ref_world, k, t, joint_nodes, shift, stretch)
    lo, hi = n_vertices, -1  # the vertices of the hot joints are marked seen at t, within [lo, hi]
    for j in range(joint_nodes.size):
        bound = weight_sum * (shift[j] + stretch[j] * joint_reach[j])
        if bound <= conclusive:
            worst = max(worst, bound)  # bounds every vertex weighted to cold joints only
            continue
        for e in range(joint_start[j], joint_start[j + 1]):
            seen[joint_vertices[e]] = t
        if joint_start[j + 1] > joint_start[j]:
            lo, hi = min(lo, joint_vertices[joint_start[j]]), max(hi, joint_vertices[joint_start[j + 1] - 1])
    for v in range(lo, hi + 1):  # in vertex order: the listing is by time, then vertex
        if seen[v] != t:
            continue
        bound = 0.0
        for i in range(joints.shape[1]):
            j = joints[v, i]
            bound += abs(weights[v, i]) * (shift[j] + stretch[j] * reach[v, i])
        if bound <= conclusive:
            worst = max(worst, bound)
            continue
        for i in range(joints.shape[1]):  # the joints' exact differences, once a vertex needs them
            j = joints[v, i]
            if weights[v, i] != 0.0 and done[j] != t:
                _joint_delta(world, ref_world, k, t, joint_nodes, inverse_bind, j, delta)
                done[j] = t
        err = _blend_distance(delta, pos[v, 0], pos[v, 1], pos[v, 2], joints[v], weights[v])
        worst = max(worst, err)
        if err > conclusive:
            t_out[n_out], v_out[n_out], e_out[n_out] = t, v, err
            n_out += 1
    return n_out, worst


@kernel
def virtual_point_errors(world, ref_world, rows, points, out):
    """Distance between the virtual points placed by two batches of world matrices.

    Parameters
    ----------
    world : ndarray, shape (R, n_nodes, 4, 4)
        At the times ``rows``.
    ref_world : ndarray, shape (T, n_nodes, 4, 4)
    rows : ndarray of intp, shape (R,)
    points : ndarray, shape (n_nodes, P, 4)
        Homogeneous points of every node in its local frame.
    out : ndarray, shape (T, n_nodes, P)
        Receives ``|(world[k] - ref_world[t])[n, :3] @ points[n, p]|`` at ``t = rows[k]`` (the
        other times are left as they are).
    """
    for k in range(rows.size):
        t = rows[k]
        for n in range(world.shape[1]):
            for p in range(points.shape[1]):
                sq = 0.0
                for r in range(3):
                    d = 0.0
                    for c in range(4):
                        d += (world[k, n, r, c] - ref_world[t, n, r, c]) * points[n, p, c]
                    sq += d * d
                out[t, n, p] = np.sqrt(sq)


@kernel
def add_bounds(own, rows, nodes, err):
    """``own[rows[i], nodes[i]] += err[i]``: a group's one-track bounds summed per (time, node)."""
    for i in range(rows.size):
        own[rows[i], nodes[i]] += err[i]


@kernel
def chain_bounds(own, parent, order, threshold, measure, point_err):
    """Per (time, node), the sum of the one-track bounds on its chain, the times where one is over ``threshold``,
    and at the others every virtual point's bound: its node's chain sum.

    Parameters
    ----------
    own : ndarray, shape (T, n)
        The bounds of the tracks of each node, summed (:func:`add_bounds`); receives them summed
        from each node up to its root.
    parent : ndarray of intp, shape (n,)
        -1 for roots.
    order : ndarray of intp, shape (n,)
        The nodes parents first.
    threshold : float
    measure : ndarray of bool, shape (T,)
        Receives whether some node's chain sum is over ``threshold`` (or not finite) at each time.
    point_err : ndarray, shape (T, n, P)
        Receives, at each time not measured, every point's node's chain sum (the other times are
        left as they are: :func:`virtual_point_errors` measures them).

    Returns
    -------
    float
        The largest chain sum at the times not measured (0 for none).
    """
    worst = 0.0
    for t in range(own.shape[0]):
        over = False
        for k in range(order.size):
            n = order[k]
            p = parent[n]
            own[t, n] = own[t, n] + (own[t, p] if p >= 0 else 0.0)  # the parent's chain sum: parents come first
            over = over or not own[t, n] <= threshold
        measure[t] = over
        if over:
            continue
        for n in range(own.shape[1]):
            worst = max(worst, own[t, n])
            for q in range(point_err.shape[2]):
                point_err[t, n, q] = own[t, n]
    return worst


@kernel
def point_violations(point_err, limit, slot, pos, out_t, out_n, out_e):
    """Start a violation list (:func:`_merge`) with the (time, node) pairs whose virtual points are over ``limit``.

    Parameters
    ----------
    point_err : ndarray, shape (T, n_nodes, P)
    limit : float
    slot : ndarray of intp, shape (T * n_nodes,)
        -1 on entry; receives each listed pair's place in the list.
    pos, out_t, out_n : ndarray of intp, shape (T * n_nodes,)
    out_e : ndarray, shape (T * n_nodes,)
        Receive the list (see :func:`_merge`).

    Returns
    -------
    m, p : int
        The list's length and the number of violations seen.
    """
    m = p = 0
    for t in range(point_err.shape[0]):
        for n in range(point_err.shape[1]):
            worst = _node_worst(point_err, t, n)
            if worst > limit:
                m = _merge(t, n, worst, point_err.shape[1], slot, pos, out_t, out_n, out_e, m, p)
                p += 1
    return m, p


@kernel
def vertex_violations(time, vertex, error, limit, joints, weights, joint_nodes, n_nodes, slot, pos, out_t, out_n,
                      out_e, m, p):
    """Add to a violation list (:func:`_merge`) the (time, joint node) pairs of the listed vertex errors over ``limit``.

    Each listed vertex over ``limit`` blames every joint it is weighted to (positive weight).
    ``time``, ``vertex``, ``error`` are a :class:`animkit.anim.reduce._VertexErrors`' listing;
    ``joints``, ``weights`` ``(N, K)`` and ``joint_nodes`` ``(J,)`` its vertex set's; the rest as
    for :func:`point_violations`, whose ``(m, p)`` this continues and returns.
    """
    for i in range(time.size):
        if not error[i] > limit:
            continue
        v = vertex[i]
        for k in range(joints.shape[1]):
            if weights[v, k] > 0:
                m = _merge(time[i], joint_nodes[joints[v, k]], error[i], n_nodes, slot, pos, out_t, out_n, out_e, m, p)
                p += 1
    return m, p


@kernel(_nrt=False)
def _merge(t, n, e, n_nodes, slot, pos, out_t, out_n, out_e, m, p):
    """Violation number ``p``, error ``e`` at (time ``t``, node ``n``), into a list of distinct pairs of length ``m``.

    Each pair is listed once with its largest error and ``pos``, the number of the first
    violation with that error (so that ordering the list by ``pos`` ranks every pair where the
    first of its worst violations came).  Returns the list's new length.
    """
    key = t * n_nodes + n
    s = slot[key]
    if s < 0:
        slot[key] = m
        out_t[m], out_n[m], out_e[m], pos[m] = t, n, e, p
        return m + 1
    if e > out_e[s]:
        out_e[s], pos[s] = e, p
    return m


@helper(_nrt=False)
def _node_worst(point_err, t, n):
    """The largest of node ``n``'s virtual-point errors at time ``t``."""
    worst = point_err[t, n, 0]
    for p in range(1, point_err.shape[2]):
        worst = max(worst, point_err[t, n, p])
    return worst


@kernel
def continuous_runs(rows, index, starts, out):
    """``out[i]``: the quaternion ``rows[index[i]]`` with the sign that puts it in the previous one's hemisphere.

    The sign flips wherever the source's consecutive quaternions have a negative dot product;
    a sample with ``starts`` set begins a run and keeps its own sign.

    Parameters
    ----------
    rows : ndarray, shape (R, 4)
    index, starts : ndarray of intp, bool, shape (S,)
        The row of each sample, and where runs begin.
    out : ndarray, shape (S, 4)
    """
    sign = 1.0
    for i in range(index.size):
        a = index[i]
        if starts[i]:
            sign = 1.0
        else:
            b = index[i - 1]
            dot = rows[a, 0] * rows[b, 0] + rows[a, 1] * rows[b, 1] + rows[a, 2] * rows[b, 2] + rows[a, 3] * rows[b, 3]
            if dot < 0.0:
                sign = -sign
        for c in range(4):
            out[i, c] = sign * rows[a, c]


# --- stage 2 of a LINEAR fit: the greedy key placement (its curve and bound serve evaluations too) -

#: ``mode`` of the kernels below: how a sample's one-track error bound is formed.
ROTATION, TRANSLATION, SCALE, WEIGHTS = 0, 1, 2, 3


@helper(_nrt=False)
def _slerp_terms(y, a, b):
    """``(θ/2, 2 / sin θ, sign)`` of the slerp from sample ``a`` to ``b``, as ``quat.slerp_segments`` has them.

    ``θ = 2 atan2(|q_b - q_a|, |q_b + q_a|)`` (accurate near 0, floored at 1e-9 rad) with
    ``q_b`` taken with ``sign`` (-1 where ``q_a · q_b < 0``, the shorter arc), as the file is played.
    """
    dot = y[a, 0] * y[b, 0] + y[a, 1] * y[b, 1] + y[a, 2] * y[b, 2] + y[a, 3] * y[b, 3]
    sign = -1.0 if dot < 0.0 else 1.0
    d2 = s2 = 0.0
    for c in range(4):
        d = sign * y[b, c] - y[a, c]
        e = sign * y[b, c] + y[a, c]
        d2 += d * d
        s2 += e * e
    theta = max(2.0 * np.arctan2(np.sqrt(d2), np.sqrt(s2)), 1e-9)
    return 0.5 * theta, 2.0 / np.sin(theta), sign


@kernel(_nrt=False)
def _interpolate(y, a, b, u, mode, half, two_over_sin, sign, out, j):
    """``out[j]``: the LINEAR curve from sample ``a`` to ``b`` at ``u``, as the file is played.

    Rotations by the players' slerp (:func:`animkit.spatial.keyframes.slerp_weights` with the
    terms of :func:`_slerp_terms`), everything else by the lerp.
    """
    if mode == ROTATION:
        wa, wb = slerp_weights(half, two_over_sin, u)
        wb *= sign
        for c in range(4):
            out[j, c] = y[a, c] * wa + y[b, c] * wb
    else:
        for c in range(y.shape[1]):
            out[j, c] = y[a, c] + u * (y[b, c] - y[a, c])


@helper(_nrt=False)
def _sample_error(y, fac, i, approx, j, mode):
    """One-track bound of sample ``i`` where the fitted curve gives ``approx[j]`` (see :mod:`animkit.anim.reduce`).

    Rotation ``fac · 2 sin(θ/2)`` with ``θ/2`` the angle between the two 4-vectors (either
    sign): ``sin`` of ``2 atan2(|y - q|, |y + q|)`` is ``2 |y - q| |y + q| / (|y - q|² + |y + q|²)``,
    accurate near 0 (an exact fit measures as 0, not as float noise); translation ``fac |Δ|``;
    scale ``max_c fac_c |Δ_c|``; weights ``Σ_c fac_c |Δ_c|``.
    """
    if mode == ROTATION:
        d2 = s2 = 0.0
        for c in range(4):
            d = y[i, c] - approx[j, c]
            e = y[i, c] + approx[j, c]
            d2 += d * d
            s2 += e * e
        return fac[i, 0] * 4.0 * np.sqrt(d2 * s2) / (d2 + s2) if d2 > 0.0 else 0.0
    total = 0.0
    for c in range(y.shape[1]):
        d = abs(y[i, c] - approx[j, c])
        if mode == TRANSLATION:
            total += d * d
        elif mode == SCALE:
            total = max(total, d * fac[i, c])
        else:
            total += d * fac[i, c]
    return fac[i, 0] * np.sqrt(total) if mode == TRANSLATION else total


@helper(_nrt=False)
def _long_way(y, a, b, mode):
    """Whether the rotation span from sample ``a`` to ``b`` crosses hemispheres (and so must be split)."""
    return mode == ROTATION and b - a > 1 and (
        y[a, 0] * y[b, 0] + y[a, 1] * y[b, 1] + y[a, 2] * y[b, 2] + y[a, 3] * y[b, 3] < 0.0)


@helper(_nrt=False)
def _curve_at(y, fac, time, a, b, span, i, mode, half, two_over_sin, sign, out, j):
    """The LINEAR curve from key ``a`` to ``b`` (``span = time[b] - time[a]``) at sample ``i`` into ``out[j]``
    (:func:`_interpolate`); returns sample ``i``'s one-track bound there (:func:`_sample_error`)."""
    _interpolate(y, a, b, (time[i] - time[a]) / span, mode, half, two_over_sin, sign, out, j)
    return _sample_error(y, fac, i, out, j, mode)


@helper(_nrt=False)
def _segment_fits(y, fac, time, a, b, tau, mode, curve, bound, at):
    """Whether every sample strictly between keys ``a`` and ``b`` is within ``tau`` of their interpolation.

    Sample ``i``'s curve and bound go to ``curve[at + i - a - 1]`` and ``bound[at + i - a - 1]``
    (from the far end down to the first over ``tau``: where the span fits, every one of them).
    """
    if _long_way(y, a, b, mode):
        return False
    half, two_over_sin, sign = _slerp_terms(y, a, b) if mode == ROTATION else (0.0, 0.0, 1.0)
    span = time[b] - time[a]
    for i in range(b - 1, a, -1):  # from the far end: a span too long fails there, the newest samples
        j = at + i - a - 1
        e = _curve_at(y, fac, time, a, b, span, i, mode, half, two_over_sin, sign, curve, j)
        bound[j] = e
        if e > tau:
            return False
    return True


@helper(_nrt=False)
def _place_segment(y, fac, time, a, b, closes, mode, curve, bound, at, approx, err):
    """The kept segment from key ``a`` to ``b``: its samples' LINEAR curve into ``approx`` and bounds into ``err``.

    Its samples are ``a`` up to ``b`` (``b`` too where it ``closes`` its track: a track's last
    sample ends the segment before it), as :func:`fit_and_bound` assigns them.  The samples
    strictly inside come from the span's successful test (``curve`` and ``bound`` from ``at``,
    :func:`_segment_fits`) where there was one (``at >= 0``); the others are computed here
    (``inf`` in a span the long way round, as :func:`fit_and_bound` bounds it).
    """
    half, two_over_sin, sign = _slerp_terms(y, a, b) if mode == ROTATION else (0.0, 0.0, 1.0)
    span, long_way = time[b] - time[a], _long_way(y, a, b, mode)
    computed = b  # samples a up to (not including) this one are computed here: all but a tested span's inside
    if at >= 0:
        for i in range(a + 1, b):
            _copy_row(curve, at + i - a - 1, approx, i)
            err[i] = bound[at + i - a - 1]
        computed = a + 1
    for i in range(a, computed):
        e = _curve_at(y, fac, time, a, b, span, i, mode, half, two_over_sin, sign, approx, i)
        err[i] = np.inf if long_way else e
    if closes:
        e = _curve_at(y, fac, time, a, b, span, b, mode, half, two_over_sin, sign, approx, b)
        err[b] = np.inf if long_way else e


@kernel(nogil=True)
def greedy_linear_keys(y, fac, time, keys, first, last, tau, mode, keep, approx, err):
    """Keep, along each track, keys as far apart as its budget allows (a greedy forward scan), and fit them.

    From each kept key the next one is the farthest candidate key such that every sample in
    between stays within the track's budget, found by doubling the step and then bisecting
    (``O(w log w)`` for a segment of ``w`` samples); the next candidate is kept when not even
    that one fits (what is over budget then lies between candidate times).  The kept segment's
    curve and bounds are the ones its last successful test computed (and :func:`fit_and_bound`
    would: the same formula, :func:`_curve_at`), so no second pass evaluates them.

    Parameters
    ----------
    y : ndarray, shape (S, C)
        Samples of the tracks laid end to end (rotations in one hemisphere along each track).
    fac : ndarray, shape (S, 1) or (S, C)
        Per-sample factors of the one-track error bound (see :mod:`animkit.anim.reduce`).
    time : ndarray, shape (S,)
    keys : ndarray of intp
        The samples that may become keys, sorted, each track's first and last among them.
    first, last : ndarray of intp, shape (K,)
        Positions in ``keys`` of the first and last sample of each track to reduce (always kept).
    tau : ndarray, shape (K,)
        Each track's budget.
    mode : int
        ROTATION, TRANSLATION, SCALE or WEIGHTS.
    keep : ndarray of bool, shape (S,)
        Set to the kept keys within each track's samples (cleared there first).
    approx : ndarray, shape (S, C)
        Receives the LINEAR curve through the kept keys at every sample of the tracks (slerp
        for rotations, as the file is played).
    err : ndarray, shape (S,)
        Receives each of those samples' one-track bound (``inf`` inside a rotation segment the
        long way round).
    """
    width = 1  # the most samples strictly inside a span: a track's
    for k in range(first.size):
        width = max(width, keys[last[k]] - keys[first[k]] - 1)
    # two spans' curves and bounds: the last span that fitted, and the one being tested
    curve, bound = np.empty((2 * width, y.shape[1])), np.empty(2 * width)
    for k in range(first.size):
        p, end = first[k], last[k]
        keep[keys[p]:keys[end] + 1] = False
        keep[keys[p]] = keep[keys[end]] = True
        while p < end:
            good, step = p + 1, 1  # the next candidate is always possible
            bad = end + 1
            held, trial = -1, 0  # the half of curve holding span (p, good) (-1: not tested), the next test's
            while good < end:  # doubling: the first step that does not fit
                c = min(good + step, end)
                if _segment_fits(y, fac, time, keys[p], keys[c], tau[k], mode, curve, bound, trial * width):
                    good = c
                    step *= 2
                    held, trial = trial, 1 - trial
                else:
                    bad = c
                    break
            while bad - good > 1:  # bisect between what fits and what does not
                c = (good + bad) // 2
                if _segment_fits(y, fac, time, keys[p], keys[c], tau[k], mode, curve, bound, trial * width):
                    good = c
                    held, trial = trial, 1 - trial
                else:
                    bad = c
            keep[keys[good]] = True
            _place_segment(y, fac, time, keys[p], keys[good], good == end, mode, curve, bound,
                           held * width if held >= 0 else -1, approx, err)
            p = good


# --- stages 2 and 3: a group's fitted curves, their bounds and where keys can still go -------------


@helper(_nrt=False)
def _kept_up_to(kept, i, prev_i, count):
    """How many kept samples are ``<= i``, given ``count`` of them ``<= prev_i``.

    Searched forward from ``count`` when ``i`` comes later (a run of samples in order walks
    ``kept`` once), by bisection otherwise.
    """
    if i < prev_i:
        return np.searchsorted(kept, i, side="right")
    while count < kept.size and kept[count] <= i:
        count += 1
    return count


@helper(_nrt=False)
def _segment(kept, count, i, last_of):
    """Positions in ``kept`` of the kept samples before and after sample ``i`` (``count`` of them ``<= i``).

    A sample on a kept key starts the segment after it, except a track's last sample, which
    ends the one before it.
    """
    p = max(count - 1 - (i == last_of[i]), 0)
    return kept[p], kept[p + 1]


@kernel
def segments(kept, sel, last_of, start, end):
    """The segment of each sample ``sel``: the kept samples before and after it (:func:`_segment`).

    Parameters
    ----------
    kept : ndarray of intp, shape (K,)
        The kept samples, ascending.
    sel : ndarray of intp, shape (N,)
    last_of : ndarray of intp, shape (S,)
        Each sample's track's last sample.
    start, end : ndarray of intp, shape (N,)
        Receive the segments.
    """
    count, prev_i = 0, -1
    for k in range(sel.size):
        i = sel[k]
        count = _kept_up_to(kept, i, prev_i, count)
        prev_i = i
        start[k], end[k] = _segment(kept, count, i, last_of)


@helper(_nrt=False)
def _room_at(keep, kept, count, i, first_of, last_of, prev_cand, next_cand):
    """``(lo, hi, lo_ok, hi_ok)`` of sample ``i`` (``count`` kept samples ``<= i``): see :func:`room`."""
    n = keep.size
    before = kept[max(count - (1 if keep[i] else 0) - 1, 0)]
    after = kept[min(count, kept.size - 1)]
    off = 0 if keep[i] else 1
    lo = prev_cand[max(i - 1, 0)] if keep[i] else prev_cand[i]
    hi = next_cand[min(i + 1, n - 1)] if keep[i] else next_cand[i]
    return (lo, hi, lo > before and lo >= first_of[i] and lo < i + off,
            hi < after and hi <= last_of[i] and hi > i - off)


@kernel
def fit_and_bound(y, fac, time, keep, kept, sel, first_of, last_of, prev_cand, next_cand, mode, linear, start, end,
                  approx, err, splittable, flat, rows):
    """One pass over the samples ``sel`` of a group: their segments, fitted curve, one-track bounds and room.

    Per sample ``i = sel[k]``: with ``linear``, its segment (:func:`_segment`) and the LINEAR
    curve through the kept samples there (rotations by the players' slerp, the rest by the
    lerp: :func:`_curve_at`, as :func:`greedy_linear_keys` fits them); otherwise its segment
    ``start[k], end[k]`` (:func:`segments`) and the curve ``approx[i]`` (a CUBICSPLINE fit) are
    given.  The curve's value is copied to ``rows[flat[i]]`` (the fitted pose; skipped where
    ``rows`` has no rows: :func:`scatter_tracks` writes every sample's faster), the bound
    (:func:`_sample_error`; ``inf`` inside a rotation segment that crosses hemispheres, which
    turns the long way round and must be split) into ``err[i]``, and whether a key can still
    go next to it (:func:`_room_at`) into ``splittable[i]``.

    Parameters
    ----------
    y : ndarray, shape (S, C)
    fac : ndarray, shape (S, 1) or (S, C)
    time : ndarray, shape (S,)
    keep : ndarray of bool, shape (S,)
    kept : ndarray of intp, shape (K,)
        ``flatnonzero(keep)``.
    sel : ndarray of intp, shape (N,)
        Any order (a run in order walks ``kept`` once).
    first_of, last_of : ndarray of intp, shape (S,)
        Each sample's track's first and last sample.
    prev_cand, next_cand : ndarray of intp, shape (S,)
        The candidate at or before (after) each sample.
    mode : int
    linear : bool
    start, end : ndarray of intp, shape (N,)
        Read when not ``linear`` (any size otherwise).
    approx : ndarray, shape (S, C)
        Read when not ``linear`` (any size otherwise).
    err : ndarray, shape (S,)
    splittable : ndarray of bool, shape (S,)
    flat : ndarray of intp, shape (S,)
        Each sample's row in ``rows``.
    rows : ndarray, shape (R, C)
        The fitted pose's ``(grid row, node)`` rows of this group's path (``R = 0``: none).
    """
    a_prev, b_prev = -1, -1
    half = two_over_sin = 0.0
    sign = 1.0
    count, prev_i = 0, -1
    scratch = np.empty((1, y.shape[1]))  # a LINEAR curve's value
    for k in range(sel.size):
        i = sel[k]
        count = _kept_up_to(kept, i, prev_i, count)
        prev_i = i
        if linear:
            a, b = _segment(kept, count, i, last_of)
            if mode == ROTATION and (a != a_prev or b != b_prev):  # once per segment
                half, two_over_sin, sign = _slerp_terms(y, a, b)
                a_prev, b_prev = a, b
            e = _curve_at(y, fac, time, a, b, time[b] - time[a], i, mode, half, two_over_sin, sign, scratch, 0)
            if rows.shape[0]:
                _copy_row(scratch, 0, rows, flat[i])
        else:
            a, b = start[k], end[k]
            e = _sample_error(y, fac, i, approx, i, mode)
            if rows.shape[0]:
                _copy_row(approx, i, rows, flat[i])
        err[i] = np.inf if _long_way(y, a, b, mode) else e
        _, _, lo_ok, hi_ok = _room_at(keep, kept, count, i, first_of, last_of, prev_cand, next_cand)
        splittable[i] = lo_ok or hi_ok


@helper(_nrt=False)
def _copy_row(src, i, dst, j):
    """``dst[j] = src[i]`` (rows of equal width)."""
    for c in range(src.shape[1]):
        dst[j, c] = src[i, c]


@kernel
def splittable_samples(keep, kept, first_of, last_of, prev_cand, next_cand, splittable):
    """Whether a key can still go next to each sample of a group (:func:`_room_at`), for all of them.

    Parameters
    ----------
    keep : ndarray of bool, shape (S,)
    kept : ndarray of intp, shape (K,)
        ``flatnonzero(keep)``.
    first_of, last_of : ndarray of intp, shape (S,)
        Each sample's track's first and last sample.
    prev_cand, next_cand : ndarray of intp, shape (S,)
        The candidate at or before (after) each sample.
    splittable : ndarray of bool, shape (S,)
        Receives it.
    """
    count = 0
    for i in range(keep.size):
        count = _kept_up_to(kept, i, i - 1, count)
        _, _, lo_ok, hi_ok = _room_at(keep, kept, count, i, first_of, last_of, prev_cand, next_cand)
        splittable[i] = lo_ok or hi_ok


@kernel
def worst_per_segment(kept, at, sev, last_of, best):
    """The violation with the largest ``sev`` in each segment (the first of equals), at its first kept sample.

    Parameters
    ----------
    kept : ndarray of intp, shape (K,)
        The kept samples, ascending.
    at : ndarray of intp, shape (V,)
        The samples of the violations, any order.
    sev : ndarray, shape (V,)
    last_of : ndarray of intp, shape (S,)
        Each sample's track's last sample.
    best : ndarray of intp, shape (S,)
        -1 on entry; receives, at each segment's first kept sample, the index into ``at`` of its
        worst violation (so ``best[best >= 0]`` lists them by segment).
    """
    for i in range(at.size):
        a, _ = _segment(kept, np.searchsorted(kept, at[i], side="right"), at[i], last_of)
        if best[a] < 0 or sev[i] > sev[best[a]]:
            best[a] = i


@kernel
def scatter_tracks(values, first, lo, counts, nodes, n_nodes, rows):
    """``rows[(lo[k] + s) · n_nodes + nodes[k]] = values[first[k] + s]`` for each sample ``s`` of each track ``k``.

    A group's fitted curve into the fitted pose, a block of tracks at a time, grid row by grid
    row: the pose's rows of one time lie together, where one track's rows are ``n_nodes`` apart
    (a page apart for a thousand nodes: every sample a cache and TLB miss, written track by
    track).  (Gathering the other way, ``take`` is as fast: reads miss more cheaply.)

    Parameters
    ----------
    values : ndarray, shape (S, C)
    first, lo, counts, nodes : ndarray of intp, shape (K,)
        Each track's first sample, first grid row, sample count and node.
    n_nodes : int
    rows : ndarray, shape (T * n_nodes, C)
    """
    block = 32
    for k0 in range(0, first.size, block):
        k1 = min(k0 + block, first.size)
        r0, r1 = lo[k0], lo[k0] + counts[k0]
        for k in range(k0 + 1, k1):
            r0, r1 = min(r0, lo[k]), max(r1, lo[k] + counts[k])
        for r in range(r0, r1):
            for k in range(k0, k1):
                s = r - lo[k]
                if 0 <= s < counts[k]:
                    for c in range(values.shape[1]):
                        rows[r * n_nodes + nodes[k], c] = values[first[k] + s, c]


@kernel
def room(keep, kept, at, first_of, last_of, prev_cand, next_cand, lo, hi, lo_ok, hi_ok):
    """The candidates nearest each sample ``at`` on either side, and whether each can be kept.

    A candidate can be kept when it lies strictly between the kept keys around ``at``, inside
    the sample's own track; for a sample on a kept key, the keys before and after it bound
    the search.

    Parameters
    ----------
    keep : ndarray of bool, shape (S,)
    kept : ndarray of intp, shape (K,)
        ``flatnonzero(keep)``.
    at : ndarray of intp, shape (N,)
    first_of, last_of : ndarray of intp, shape (S,)
        Each sample's track's first and last sample.
    prev_cand, next_cand : ndarray of intp, shape (S,)
        The candidate at or before (after) each sample.
    lo, hi : ndarray of intp, shape (N,)
        Receive the nearest candidates before and after.
    lo_ok, hi_ok : ndarray of bool, shape (N,)
        Receive whether each can be kept.
    """
    count, prev_i = 0, -1
    for k in range(at.size):
        i = at[k]
        count = _kept_up_to(kept, i, prev_i, count)
        prev_i = i
        lo[k], hi[k], lo_ok[k], hi_ok[k] = _room_at(keep, kept, count, i, first_of, last_of, prev_cand, next_cand)


@kernel
def group_samples(grid, lo, hi, first, nodes, cubic, key_times, key_start, stride, n_nodes, rows, flat, time, track_of,
                  node, first_of, last_of, cand):
    """Where each sample of a group of tracks lies: its grid row and time, track, node and whether it is a candidate.

    Track ``k``'s samples are ``first[k]`` on, one per grid row in ``[lo[k], hi[k])``.  A
    sample is a candidate key when its row is a key time of the grid (every ``stride``-th) and,
    unless the track is CUBICSPLINE (any such row), one of the track's own key times.

    Parameters
    ----------
    grid : ndarray, shape (T,)
    lo, hi, first, nodes : ndarray of intp, shape (K,)
    cubic : ndarray of bool, shape (K,)
    key_times : ndarray, shape (E,)
        The tracks' key times laid end to end, track ``k``'s at ``key_start[k]:key_start[k + 1]``.
    key_start : ndarray of intp, shape (K + 1,)
    stride, n_nodes : int
    rows, flat, track_of, node, first_of, last_of : ndarray of intp, shape (S,)
        Receive each sample's grid row, its (row, node) index into ``(T * n_nodes)`` arrays, its
        track, node, and its track's first and last sample.
    time : ndarray, shape (S,)
    cand : ndarray of bool, shape (S,)
    """
    for k in range(lo.size):
        end = first[k] + hi[k] - lo[k] - 1
        for i in range(first[k], end + 1):
            r = lo[k] + i - first[k]
            rows[i], flat[i], time[i] = r, r * n_nodes + nodes[k], grid[r]
            track_of[i], node[i], first_of[i], last_of[i] = k, nodes[k], first[k], end
            cand[i] = cubic[k] and r % stride == 0
        if cubic[k]:
            continue
        a = lo[k]  # the grid rows at the track's own key times: both ascending, walked together
        for e in range(key_start[k], key_start[k + 1]):
            while a < hi[k] and grid[a] < key_times[e]:
                a += 1
            if a < hi[k] and grid[a] == key_times[e] and a % stride == 0:
                cand[first[k] + a - lo[k]] = True


@kernel
def candidate_neighbours(cand, prev_cand, next_cand):
    """The candidate at or before (``prev_cand``, -1 for none) and after (``next_cand``, ``S`` for none) each sample.

    Parameters
    ----------
    cand : ndarray of bool, shape (S,)
    prev_cand, next_cand : ndarray of intp, shape (S,)
        Receive the candidates.
    """
    last = -1
    for i in range(cand.size):
        if cand[i]:
            last = i
        prev_cand[i] = last
    last = cand.size
    for i in range(cand.size - 1, -1, -1):
        if cand[i]:
            last = i
        next_cand[i] = last


# --- stage 1: per-node factors of the one-track bounds ---------------------------------------------


@helper(_nrt=False)
def _stretch_bound(world, t, n):
    """Upper bounds ``(σ_max, κ)`` of the largest singular value and the condition number of ``world[t, n, :3, :3]``.

    Gershgorin's discs of ``A = MᵀM`` bound its eigenvalues ``σ²``:
    ``σ_max² <= max_i Σ_j |A_ij|`` and ``σ_min² >= min_i (A_ii - Σ_{j≠i} |A_ij|)``, both exact
    for a rotation times a uniform scale (``A`` diagonal); ``κ = inf`` where the lower bound
    is not positive (a degenerate or strongly sheared matrix).
    """
    row_max, small2 = 0.0, np.inf
    for i in range(3):
        diag = off = 0.0
        for j in range(3):
            acc = 0.0
            for r in range(3):
                acc += world[t, n, r, i] * world[t, n, r, j]
            if j == i:
                diag = acc
            else:
                off += abs(acc)
        row_max = max(row_max, abs(diag) + off)
        small2 = min(small2, diag - off)
    big = np.sqrt(row_max)
    return big, big / np.sqrt(small2) if small2 > 0 else np.inf


@kernel
def node_factors(world, parent, order, own_reach, own_sigma, sigma, kappa_reach):
    """Stage 1: the per-(time, node) factors of the one-track bounds, from the reference's world matrices.

    ``own_sigma[t, n]`` and ``κ_n`` bound node ``n``'s largest stretch and condition number
    (:func:`_stretch_bound`); ``sigma[t, n]`` is its parent's stretch (1 for a root) and
    ``kappa_reach[t, n]`` its parent's condition (1 for a root) times ``r_n``, how far from the
    node its subtree's points reach: ``r_n = max(ρ_n, max_c |O_c - O_n| + r_c)`` over its
    children ``c`` (world origins ``O``), with its own reach ``ρ_n = own_sigma[t, n] · own_reach[n]``.

    Parameters
    ----------
    world : ndarray, shape (T, n, 4, 4)
    parent : ndarray of intp, shape (n,)
        -1 for roots.
    order : ndarray of intp, shape (n,)
        The nodes parents first (children are folded into their parents in reverse).
    own_reach : ndarray, shape (n,)
        How far from each node its own points reach in its frame (virtual points, skinned vertices).
    own_sigma, sigma, kappa_reach : ndarray, shape (T, n)
        Receive the factors.
    """
    n_nodes = world.shape[1]
    kappa, reach = np.empty(n_nodes), np.empty(n_nodes)
    for t in range(world.shape[0]):
        for n in range(n_nodes):
            own_sigma[t, n], kappa[n] = _stretch_bound(world, t, n)
            reach[n] = own_sigma[t, n] * own_reach[n]
        for k in range(order.size - 1, -1, -1):
            c = order[k]
            p = parent[c]
            if p < 0:
                continue
            sq = 0.0
            for i in range(3):
                d = world[t, c, i, 3] - world[t, p, i, 3]
                sq += d * d
            reach[p] = max(reach[p], np.sqrt(sq) + reach[c])
        for n in range(n_nodes):
            p = parent[n]
            sigma[t, n] = own_sigma[t, p] if p >= 0 else 1.0
            kappa_reach[t, n] = (kappa[p] if p >= 0 else 1.0) * reach[n]


# --- the vertex set: distances from the joints, and each joint's vertices ---------------------------


@kernel
def influence_distances(pos, joints, inverse_bind, out):
    """``out[v, k] = |inverse_bind[joints[v, k]] @ [pos[v], 1]|``: each vertex's distance from each of its joints.

    Parameters
    ----------
    pos : ndarray, shape (N, 3)
    joints : ndarray of intp, shape (N, K)
    inverse_bind : ndarray, shape (J, 4, 4)
    out : ndarray, shape (N, K)
    """
    for v in range(pos.shape[0]):
        for k in range(joints.shape[1]):
            j = joints[v, k]
            sq = 0.0
            for r in range(3):
                d = (inverse_bind[j, r, 0] * pos[v, 0] + inverse_bind[j, r, 1] * pos[v, 1]
                     + inverse_bind[j, r, 2] * pos[v, 2] + inverse_bind[j, r, 3])
                sq += d * d
            out[v, k] = np.sqrt(sq)


@kernel
def distinct_rows(bits, first, copies):
    """The rows of ``bits`` ``(N, W)`` that are the first of their bit-identical copies, by a hash table.

    Parameters
    ----------
    bits : ndarray of int64, shape (N, W)
        The rows' bits (float64 rows viewed as int64: copies are bit for bit the same).
    first, copies : ndarray of intp, shape (N,)
        Receive, for each distinct row in order of first appearance, its index and how many rows
        are copies of it (itself included).

    Returns
    -------
    int
        The number of distinct rows (the length of ``first`` and ``copies`` written).
    """
    n = bits.shape[0]
    size = 1
    while size < 2 * n:
        size *= 2
    mask = size - 1
    table = np.full(size, -1, np.intp)  # a distinct row's place in first, by hash (linear probing)
    m = 0
    for i in range(n):
        h = 0
        for c in range(bits.shape[1]):  # (wrapping) multiply-xorshift: a float32's zero low bits mixed in too
            h = (h ^ bits[i, c]) * 0x27D4EB2F165667C5
            h ^= h >> 29
        j = h & mask
        while True:
            r = table[j]
            if r < 0:
                table[j], first[m], copies[m] = m, i, 1
                m += 1
                break
            same = True
            for c in range(bits.shape[1]):
                if bits[first[r], c] != bits[i, c]:
                    same = False
                    break
            if same:
                copies[r] += 1
                break
            j = (j + 1) & mask
    return m


@kernel
def joint_lists(joints, weights, reach, n_joints):
    """The vertices weighted to each joint (ascending, each once) and the farthest of them.

    Parameters
    ----------
    joints : ndarray of intp, shape (N, K)
    weights, reach : ndarray, shape (N, K)
        Influences with weight 0 do not count.
    n_joints : int

    Returns
    -------
    joint_start : ndarray of intp, shape (J + 1,)
    joint_vertices : ndarray of intp, shape (M,)
        Joint ``j``'s vertices are ``joint_vertices[joint_start[j]:joint_start[j + 1]]``.
    joint_reach : ndarray, shape (J,)
        The largest ``reach`` of each joint's vertices (0 for none).
    """
    seen = np.full(n_joints, -1, np.intp)  # the last vertex counted for each joint
    count = np.zeros(n_joints + 1, np.intp)
    joint_reach = np.zeros(n_joints)
    for v in range(joints.shape[0]):
        for k in range(joints.shape[1]):
            j = joints[v, k]
            if weights[v, k] != 0.0:
                joint_reach[j] = max(joint_reach[j], reach[v, k])
                if seen[j] != v:
                    seen[j] = v
                    count[j + 1] += 1
    joint_start = np.cumsum(count)
    fill = joint_start[:-1].copy()
    joint_vertices = np.empty(joint_start[-1], np.intp)
    seen[:] = -1
    for v in range(joints.shape[0]):  # vertices in order: each joint's list comes out ascending
        for k in range(joints.shape[1]):
            j = joints[v, k]
            if weights[v, k] != 0.0 and seen[j] != v:
                seen[j] = v
                joint_vertices[fill[j]] = v
                fill[j] += 1
    return joint_start, joint_vertices, joint_reach


# --- stage 3: which track to blame ------------------------------------------------------------------


@kernel
def blame_culprits(rows, nodes, parent, node_tracks, bounds, splittable, track_start, track_row, track_count, culprit):
    """Per violation, the track with the largest one-track bound on the chain from its node to the root.

    Ties go to the lowest node index, then the lowest path slot; a violation whose largest
    bound is not finite (no track can take a key there, or a span the long way round) blames none.

    Parameters
    ----------
    rows, nodes : ndarray of intp, shape (V,)
        Grid row and node of each violation.
    parent : ndarray of intp, shape (n_nodes,)
        -1 for roots.
    node_tracks : ndarray of intp, shape (n_nodes, 4)
        The free tracks moving each node, one column per path slot, -1 for none.
    bounds : ndarray, shape (S,)
        One-track bound of every free track's samples, laid end to end.
    splittable : ndarray of bool, shape (S,)
        Whether a key can still go next to each sample (where not, its bound counts as -inf).
    track_start, track_row, track_count : ndarray of intp, shape (n_free,)
        Each free track's first sample in ``bounds``, its grid row and the track's sample count;
        outside those rows a track's bound is -inf.
    culprit : ndarray of intp, shape (V,)
        Receives the blamed track of each violation (-1 for none).
    """
    for i in range(rows.size):
        t, n = rows[i], nodes[i]
        best, best_node, best_slot, best_track = -np.inf, -1, -1, -1
        while n >= 0:
            for s in range(4):
                c = node_tracks[n, s]
                if c < 0:
                    continue
                at = t - track_row[c]  # the track's sample at row t
                e = track_start[c] + at
                b = bounds[e] if 0 <= at < track_count[c] and splittable[e] else -np.inf
                if best_track < 0 or b > best or (b == best and (n < best_node or n == best_node and s < best_slot)):
                    best, best_node, best_slot, best_track = b, n, s, c
            n = parent[n]
        culprit[i] = best_track if np.isfinite(best) else -1

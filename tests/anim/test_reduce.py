"""anim.reduce: the world-space bound holds when measured independently, in the written file too."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import animkit
from animkit.anim import edit
from animkit.anim.clip import Clip
from animkit.anim.reduce import (_influence_distances, _skinned, _vertex_error, _vertex_set, _vertex_tables, measure,
                                 reduce, skeleton_height, virtual_points)
from animkit.anim.reduce_kernels import (ROTATION, TRANSLATION, add_bounds, candidate_neighbours, chain_bounds,
                                         continuous_runs, distinct_rows, fit_and_bound, greedy_linear_keys,
                                         point_violations, skinned_vertex_errors, splittable_samples,
                                         vertex_violations, virtual_point_errors)
from animkit.anim.skinning import joint_matrices, skin_vertices
from animkit.spatial import quat
from animkit.errors import AnimationError, AnimkitWarning
from animkit.io.writer import write

DATA = Path(__file__).resolve().parents[1] / "data"


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnimkitWarning)
        return animkit.load(path)


@pytest.fixture(scope="module")
def man():
    return load(DATA / "CesiumMan/glTF/CesiumMan.gltf")


@pytest.fixture(scope="module")
def interp():
    return load(DATA / "InterpolationTest/glTF/InterpolationTest.gltf")


def keys(clip):
    return sum(t.times.size for t in clip.tracks)


def dense_errors(asset, original, reduced, distance, n=481):
    """Errors on a uniform grid of ``n`` times, skinned with animkit.anim.skinning (not the reducer's)."""
    t = np.linspace(original.start, original.end, n)
    w0, w1 = (asset.scene.world_matrices(c.sample_many(t)) for c in (original, reduced))
    pts = virtual_points(asset.scene, distance)
    p0, p1 = (w @ np.swapaxes(pts, -1, -2)[None] for w in (w0, w1))
    point = np.linalg.norm((p0 - p1)[..., :3, :], axis=-2).ravel()
    vert = []
    for node in np.flatnonzero(asset.scene.skin >= 0):
        skin = asset.skins[asset.scene.skin[node]]
        for prim in asset.meshes[asset.scene.mesh[node]].primitives:
            v0, v1 = (skin_vertices(prim.positions, None, prim.joints, prim.weights, joint_matrices(w, skin))[0]
                      for w in (w0[::4], w1[::4]))
            vert.append(np.linalg.norm(v0 - v1, axis=-1).ravel())
    return point, np.concatenate(vert) if vert else np.zeros(1)


@pytest.mark.parametrize("fit", ["linear", "cubic"])
def test_bound_holds_on_a_baked_character(man, tmp_path, fit):
    baked = edit.resample(man.clips[0], 30)
    h = skeleton_height(man.scene, baked, meshes=man.meshes, skins=man.skins)
    tol, d = 1e-4 * h, 0.017 * h
    small = reduce(baked, man.scene, tol, distance=d, fit=fit, meshes=man.meshes, skins=man.skins)
    assert keys(small) < 0.5 * keys(baked)
    assert small.start == baked.start and small.end == baked.end
    # written, re-loaded (float32 keys) and re-sampled densely by the clip sampler
    write(man, tmp_path / "small.glb", clips=[small])
    again = load(tmp_path / "small.glb")
    points, verts = dense_errors(again, baked, again.clips[0], d)
    assert points.max() <= tol and np.quantile(points, 0.99) <= tol / 2
    assert verts.max() <= tol and np.quantile(verts, 0.99) <= tol / 2
    m = measure(baked, again.clips[0], again.scene, distance=d, meshes=again.meshes, skins=again.skins)
    assert m["vertices_max"] == pytest.approx(max(m["vertices_max"], verts.max()), rel=0.5)
    for track in small.tracks:
        assert track.interpolation == ("CUBICSPLINE" if fit == "cubic" and track.times.size > 2 else
                                       track.interpolation)
        if track.path == "rotation":  # one hemisphere: consecutive keys never flip
            v = track.values[:, 1] if track.values.ndim == 3 else track.values
            assert np.all(np.einsum("ij,ij->i", v[:-1], v[1:]) >= 0)


def test_cubic_needs_fewer_keys():
    fox = load(DATA / "Fox/glTF/Fox.gltf")
    baked = edit.resample(fox.clips[0], 30)  # "Survey": slow, smooth motion
    h = skeleton_height(fox.scene, baked, meshes=fox.meshes, skins=fox.skins)
    args = dict(distance=0.017 * h, meshes=fox.meshes, skins=fox.skins)
    linear = reduce(baked, fox.scene, 1e-4 * h, **args)
    cubic = reduce(baked, fox.scene, 1e-4 * h, fit="cubic", **args)
    assert keys(cubic) <= 0.6 * keys(linear)
    m = measure(baked, cubic, fox.scene, **args)
    assert max(m["points_max"], m["vertices_max"]) <= 1e-4 * h


def test_a_cubic_fit_never_has_more_keys_than_its_source(interp):
    # InterpolationTest's CUBICSPLINE clips have 5 keys; a fit from the grid needs more (11-17).
    cubic_sources = [c for c in interp.clips if any(t.interpolation == "CUBICSPLINE" for t in c.tracks)]
    assert cubic_sources
    for clip in interp.clips:
        h = skeleton_height(interp.scene, clip, meshes=interp.meshes)
        small = reduce(clip, interp.scene, 1e-4 * h, fit="cubic", meshes=interp.meshes)
        assert keys(small) <= keys(clip)
        m = measure(clip, small, interp.scene, distance=0.017 * h)
        assert m["points_max"] <= 1e-4 * h


def test_step_exact_and_others(interp):
    for clip in interp.clips:
        h = skeleton_height(interp.scene, clip, meshes=interp.meshes)
        baked = edit.resample(clip, 30)
        small = reduce(baked, interp.scene, 1e-4 * h, meshes=interp.meshes)
        for a, b in zip(clip.tracks, small.tracks):
            assert (a.start, a.end) == (b.start, b.end)
            if a.interpolation == "STEP":
                assert b.interpolation == "STEP" and np.array_equal(a.times, b.times)
        t = np.linspace(clip.start, clip.end, 400)
        m = measure(baked, small, interp.scene, distance=0.017 * h)
        assert m["points_max"] <= 1e-4 * h
        assert np.isfinite(small.sample_many(t).rotation).all()


def test_vertex_error_is_linear_blend_skinning(man):
    """The reducer's blended joint-matrix differences equal skinning with them (skin_vertices)."""
    rng = np.random.default_rng(3)
    prim = man.meshes[0].primitives[0]
    skin = man.skins[0]
    delta = rng.normal(size=(3, skin.joints.size, 3, 4))
    mats = np.zeros((3, skin.joints.size, 4, 4))
    mats[..., :3, :] = delta
    mats[..., 3, 3] = 1.0
    expected = np.linalg.norm(skin_vertices(prim.positions, None, prim.joints, prim.weights, mats)[0], axis=-1)
    np.testing.assert_allclose(_vertex_error(delta, prim.positions, prim.joints, prim.weights), expected, rtol=1e-9)


def test_error_kernels_against_skinning_and_matrices(man):
    """The compiled stage-3 checks: skinned vertices against skin_vertices of both joint sets,
    virtual points against the matrix products, on random (non-rigid) world matrices."""
    rng = np.random.default_rng(5)
    prim, skin = man.meshes[0].primitives[0], man.skins[0]
    n = man.scene.n_nodes
    world, ref_world = (np.tile(np.eye(4), (3, n, 1, 1)) for _ in range(2))
    world[..., :3, :] += rng.normal(scale=0.1, size=(3, n, 3, 4))
    ref_world[..., :3, :] += rng.normal(scale=0.1, size=(3, n, 3, 4))
    world[2] = ref_world[2] + np.pad(rng.normal(scale=1e-6, size=(n, 3, 4)), ((0, 0), (0, 1), (0, 0)))  # all tiny
    skinned = _skinned(man.scene, man.meshes, man.skins)
    assert len(skinned) == 1 and skinned[0][1] is skin
    (vertices,) = _vertex_set(skinned + skinned)  # the primitive twice: the second copy's rows follow the first's
    reach = _influence_distances(vertices)
    v0, v1 = (skin_vertices(prim.positions, None, prim.joints, prim.weights, joint_matrices(w, skin))[0]
              for w in (world, ref_world))
    expected = np.tile(np.linalg.norm(v0 - v1, axis=-1), 2)
    tables = _vertex_tables([vertices], [reach])[0]
    for conclusive in (0.0, np.median(expected)):  # every error, then only those over a bound
        worst, t, v, err = skinned_vertex_errors(
            world, ref_world, np.arange(3), vertices.pos, vertices.joints, vertices.weights, reach,
            vertices.joint_nodes, vertices.inverse_bind, *tables, conclusive)
        listed = np.zeros(expected.shape, dtype=bool)
        listed[t, v] = True
        # listed: every error over conclusive (to rounding), nothing within it
        assert np.all(listed[expected > conclusive * (1 + 1e-9)])
        assert not listed[expected < conclusive * (1 - 1e-9)].any()
        assert np.all(np.diff(t * expected.shape[1] + v) > 0) and worst >= expected.max() * (1 - 1e-9)
        assert (not listed.any(axis=1)[2]) if conclusive else listed.all()  # the tiny time is within
        np.testing.assert_allclose(err, expected[t, v], rtol=1e-9, atol=1e-12)
        # some times only (world holds just those): the same listing at those times
        some = skinned_vertex_errors(world[[0, 2]], ref_world, np.array([0, 2]), vertices.pos, vertices.joints,
                                     vertices.weights, reach, vertices.joint_nodes, vertices.inverse_bind, *tables,
                                     conclusive)
        at = t != 1
        for got, want in zip(some[1:], (t[at], v[at], err[at])):
            np.testing.assert_array_equal(got, want)
    pts = virtual_points(man.scene, 0.05)
    out = np.empty((3, n, 4))
    virtual_point_errors(world, ref_world, np.arange(3), pts, out)
    expected = np.linalg.norm(np.einsum("tnij,npj->tnpi", world - ref_world, pts)[..., :3], axis=-1)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-15)
    out[:] = -1.0  # times not measured are left alone
    virtual_point_errors(world[[1]], ref_world, np.array([1]), pts, out)
    np.testing.assert_allclose(out[1], expected[1], rtol=1e-12, atol=1e-15)
    assert np.all(out[[0, 2]] == -1.0)


def test_chain_bounds_sum_each_nodes_ancestors(man):
    """add_bounds and chain_bounds against sums over each node's ancestors walked in Python; the points of
    the times not measured get their node's sum, the others are left alone."""
    rng = np.random.default_rng(3)
    scene = man.scene
    t_count, n = 4, scene.n_nodes
    rows, nodes = rng.integers(0, t_count, 60), rng.integers(0, n, 60)
    err = rng.uniform(0, 1e-3, 60)
    own = np.zeros((t_count, n))
    add_bounds(own, rows, nodes, err)
    expected_own = np.zeros((t_count, n))
    for r, m, e in zip(rows, nodes, err):
        expected_own[r, m] += e
    np.testing.assert_allclose(own, expected_own, rtol=1e-12)
    own[3, 0] = np.inf  # a span the long way round: never vouched for
    expected = np.zeros((t_count, n))
    for m in range(n):
        up = m
        while up >= 0:
            expected[:, m] += own[:, up]
            up = scene.parent[up]
    measured = np.empty(t_count, dtype=bool)
    threshold = float(expected[0].max())  # time 0 within it, time 3 not
    point_err = np.full((t_count, n, 4), -1.0)
    largest = chain_bounds(own, np.asarray(scene.parent, dtype=np.intp), np.concatenate(scene.levels).astype(np.intp),
                           threshold, measured, point_err)
    chain = own
    np.testing.assert_allclose(chain, expected, rtol=1e-12)
    assert measured.tolist() == [bool((chain[r] > threshold).any()) for r in range(t_count)] and measured[3]
    assert 0 < measured.sum() < t_count
    vouched = ~measured
    assert np.all(point_err[measured] == -1.0)
    np.testing.assert_array_equal(point_err[vouched], np.repeat(chain[vouched][:, :, None], 4, axis=2))
    assert largest == chain[vouched].max()


def test_bad_arguments(man):
    clip = man.clips[0]
    with pytest.raises(AnimationError):
        reduce(clip, man.scene, 0.0)
    with pytest.raises(AnimationError):
        reduce(clip, man.scene, 1e-4, fit="bezier")
    empty = Clip("e", [], clip.rest)
    assert reduce(empty, man.scene, 1e-4).tracks == []


def test_greedy_linear_keys_finds_the_kinks_and_respects_each_budget():
    """On piecewise-linear tracks the scan keeps exactly the kinks (and ends); on noisy ones every
    kept span stays within the track's budget, checked by interpolating it here, and the curve
    and bounds it gives are that interpolation and its distances."""
    rng = np.random.default_rng(11)
    n, kinks = 200, [0, 37, 90, 91, 150, 199]
    time = np.sort(rng.uniform(0, 10, n))
    time[0], time[-1] = 0.0, 10.0
    knots = rng.normal(size=(len(kinks), 3))
    line = np.stack([np.interp(time, time[kinks], knots[:, c]) for c in range(3)], axis=1)
    noisy = line + rng.normal(scale=1e-3, size=line.shape)
    y = np.concatenate([line, noisy])
    t2 = np.concatenate([time, time])
    fac = np.ones((2 * n, 1))
    keep = np.zeros(2 * n, dtype=bool)
    keys = np.arange(2 * n)
    tau = np.array([1e-9, 5e-3])
    approx, bound = np.full(y.shape, np.nan), np.full(2 * n, np.nan)
    greedy_linear_keys(y, fac, t2, keys, np.array([0, n]), np.array([n - 1, 2 * n - 1]), tau, TRANSLATION, keep,
                       approx, bound)
    assert np.flatnonzero(keep[:n]).tolist() == kinks
    kept = np.flatnonzero(keep[n:]) + n
    assert kept[0] == n and kept[-1] == 2 * n - 1 and kept.size < n // 4
    for a, b in zip(kept[:-1], kept[1:]):
        u = (t2[a:b + 1] - t2[a]) / (t2[b] - t2[a])
        curve = y[a] + u[:, None] * (y[b] - y[a])
        err = np.linalg.norm(y[a:b + 1] - curve, axis=1)
        assert err.max() <= tau[1] or b == a + 1
        np.testing.assert_allclose(approx[a:b + 1], curve, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(bound[a:b + 1], err, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(approx[:n], line, rtol=1e-12, atol=1e-12)  # the kinks' lines, every sample
    assert np.all(bound[:n] <= 1e-9)


def test_greedy_linear_keys_fits_what_fit_and_bound_does():
    """The curve, bounds and room the scan leaves for its kept keys are the bits fit_and_bound gives for
    them (stage 3 refits segments with it), and the slerp and angle they stand for: on rotations with
    candidates every other sample, ends and spans the long way round (100 degrees a sample) included."""
    rng = np.random.default_rng(5)
    counts = [201, 9, 25]
    y, time, cand, first = [], [], [], np.cumsum([0] + counts[:-1])
    for k, m in enumerate(counts):
        t = np.sort(rng.uniform(0, 1, m))
        if k == 1:  # about z, 100 degrees a sample: two samples apart is the long way round
            angle = np.radians(100.0) * np.arange(m)
            q = np.stack([np.zeros(m), np.zeros(m), np.sin(angle / 2), np.cos(angle / 2)], axis=1)
        else:  # a swing about a tilting axis, with a little noise
            axis = np.stack([np.ones(m), t, np.zeros(m)], axis=1)
            q = quat.from_axis_angle(axis / np.linalg.norm(axis, axis=1, keepdims=True), 1.5 * np.sin(3 * t))
            q = q + rng.normal(scale=1e-4, size=q.shape)
            q /= np.linalg.norm(q, axis=1, keepdims=True)
        y.append(q)
        time.append(t + 2.0 * k)
        c = np.arange(m) % 2 == 0
        c[-1] = True
        cand.append(c)
    y, time, cand = np.concatenate(y), np.concatenate(time), np.concatenate(cand)
    size = y.shape[0]
    last = first + np.array(counts) - 1
    fac = rng.uniform(0.5, 2.0, (size, 1))
    track = np.repeat(np.arange(len(counts)), counts)
    first_of, last_of = first[track], last[track]
    prev_cand, next_cand = np.empty(size, dtype=np.intp), np.empty(size, dtype=np.intp)
    candidate_neighbours(cand, prev_cand, next_cand)
    keys = np.flatnonzero(cand | np.isin(np.arange(size), first))
    keep, approx, bound = np.zeros(size, dtype=bool), np.full(y.shape, np.nan), np.full(size, np.nan)
    greedy_linear_keys(y, fac, time, keys, np.searchsorted(keys, first), np.searchsorted(keys, last),
                       np.array([2e-3, 2e-3, 5e-3]), ROTATION, keep, approx, bound)
    kept = np.flatnonzero(keep)
    room = np.empty(size, dtype=bool)
    splittable_samples(keep, kept, first_of, last_of, prev_cand, next_cand, room)
    rows, err, expected_room = np.full(y.shape, np.nan), np.full(size, np.nan), np.empty(size, dtype=bool)
    none = np.empty(0, dtype=np.intp)
    fit_and_bound(y, fac, time, keep, kept, np.arange(size), first_of, last_of, prev_cand, next_cand, ROTATION, True,
                  none, none, np.empty((0, 4)), err, expected_room, np.arange(size), rows)
    np.testing.assert_array_equal(approx, rows)
    np.testing.assert_array_equal(bound, err)
    np.testing.assert_array_equal(room, expected_room)
    assert kept.size > len(counts) * 2 and np.isinf(bound).any()  # some spans kept, some the long way round
    for a, b in zip(kept[:-1], kept[1:]):
        if track[a] != track[b]:
            continue
        inside = np.arange(a, b + (b == last_of[b]))
        if y[a] @ y[b] < 0 and b > a + 1:  # the long way round: never within a budget
            assert np.all(np.isinf(bound[inside]))
            continue
        expected = quat.slerp(y[a], y[b], (time[inside] - time[a]) / (time[b] - time[a]))
        np.testing.assert_allclose(approx[inside], expected, atol=1e-12)
        np.testing.assert_allclose(bound[inside], fac[inside, 0] * 2 * np.sin(quat.angle(y[inside], expected) / 2),
                                   rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("fit", ["linear", "cubic"])
def test_times_the_bounds_vouch_for_are_within_them(man, monkeypatch, fit):
    """Stage 3 composes no world matrices where the chains' one-track bounds sum within its
    conclusive limit: there, every true point error (all times measured) is within the sum it
    stands in for, and no skinned vertex is over the limit."""
    from animkit.anim import reduce as module

    checked = []
    measure_all = module._Reference.fitted_errors

    def checking(self, conclusive, groups):
        point_err, vertex_err = measure_all(self, conclusive, groups)
        fitted = self.fitted
        true_points, true_vertices = self.errors(fitted.at(np.arange(self.grid.size)), conclusive)
        vouched = np.setdiff1d(np.arange(self.grid.size), fitted.measured)
        assert np.all(true_points[vouched] <= point_err[vouched] * (1 + 1e-9) + 1e-9 * conclusive)  # to rounding
        assert np.all(point_err[vouched] <= conclusive)
        for verr, true in zip(vertex_err, true_vertices):
            assert not np.isin(true.time, vouched).any()
            assert true.worst <= verr.worst * (1 + 1e-9) + 1e-9 * conclusive
        checked.append(vouched.size)
        return point_err, vertex_err

    monkeypatch.setattr(module._Reference, "fitted_errors", checking)
    baked = edit.resample(man.clips[0], 30)
    h = skeleton_height(man.scene, baked, meshes=man.meshes, skins=man.skins)
    reduce(baked, man.scene, 1e-4 * h, distance=0.017 * h, fit=fit, meshes=man.meshes, skins=man.skins)
    assert checked and sum(checked) > 0  # some times were vouched for


def test_continuous_runs_gathers_each_run_into_one_hemisphere():
    """continuous_runs of gathered rows against quat.continuous of each run, taken with fancy indexing."""
    rng = np.random.default_rng(2)
    rows = rng.normal(size=(50, 4))
    index = rng.integers(0, 50, 30)
    first = np.array([0, 7, 8, 20])
    starts = np.isin(np.arange(30), first)
    out = np.full((30, 4), np.nan)
    continuous_runs(rows, index, starts, out)
    for a, b in zip(first, np.append(first[1:], 30)):
        np.testing.assert_array_equal(out[a:b], quat.continuous(rows[index[a:b]]))


def test_distinct_rows_against_unique():
    """distinct_rows (a hash table over the bits) finds what np.unique finds: each distinct row's
    first index, in order of first appearance, and its number of copies; float32-like rows
    (zero low mantissa bits) and a -0.0 that is not bit-identical to 0.0 included."""
    rng = np.random.default_rng(8)
    base = rng.normal(size=(40, 5)).astype(np.float32).astype(np.float64)
    rows = base[rng.integers(0, 40, 500)]
    rows[7, 2], rows[8] = -0.0, rows[7]
    rows[8, 2] = 0.0
    first, copies = np.empty(500, dtype=np.intp), np.empty(500, dtype=np.intp)
    m = distinct_rows(rows.view(np.int64), first, copies)
    _, idx, count = np.unique(rows.view(np.int64), axis=0, return_index=True, return_counts=True)
    order = np.argsort(idx)
    assert first[:m].tolist() == idx[order].tolist() and copies[:m].tolist() == count[order].tolist()


def test_violations_listed_once_per_time_and_node_in_order_of_their_worst():
    """point_violations + vertex_violations against the full list walked in Python: each
    (time, node) once with its largest error, ordered by where the first of its largest came."""
    rng = np.random.default_rng(13)
    t_count, n, limit = 6, 5, 0.5
    point_err = rng.uniform(0, 1, (t_count, n, 4))
    joints = rng.integers(0, 3, (10, 2))
    weights = rng.uniform(0, 1, (10, 2))
    weights[3, 1] = 0.0  # an influence that blames nobody
    joint_nodes = np.array([4, 1, 2])
    time = np.repeat(np.arange(t_count), 3)
    vertex = rng.integers(0, 10, time.size)
    error = np.round(rng.uniform(0, 1, time.size), 1)  # ties among the vertices' errors
    full = [(t, m, point_err[t, m].max()) for t in range(t_count) for m in range(n) if point_err[t, m].max() > limit]
    full += [(t, joint_nodes[joints[v, k]], e) for t, v, e in zip(time, vertex, error) if e > limit
             for k in range(2) if weights[v, k] > 0]
    best = {}
    for p, (t, m, e) in enumerate(full):
        if (t, m) not in best or e > best[t, m][0]:
            best[t, m] = (e, p)
    expected = sorted(((p, t, m, e) for (t, m), (e, p) in best.items()))
    slot = np.full(t_count * n, -1, dtype=np.intp)
    pos, out_t, out_n = (np.empty(t_count * n, dtype=np.intp) for _ in range(3))
    out_e = np.empty(t_count * n)
    m, p = point_violations(point_err, limit, slot, pos, out_t, out_n, out_e)
    m, p = vertex_violations(time, vertex, error, limit, joints, weights, joint_nodes, n, slot, pos, out_t, out_n,
                             out_e, m, p)
    order = np.argsort(pos[:m])
    assert p == len(full) and m == len(expected)
    assert [(int(a), int(b), float(c)) for a, b, c in zip(out_t[order], out_n[order], out_e[order])] == [
        (t, m_, e) for _, t, m_, e in expected]


def test_skin_tables_kept_per_scene_and_never_stale(monkeypatch):
    from animkit.anim import reduce as reduce_module

    man = load(DATA / "CesiumMan/glTF/CesiumMan.gltf")  # its own copy: its arrays are edited below
    baked = edit.resample(man.clips[0], 30)
    h = skeleton_height(man.scene, baked, meshes=man.meshes, skins=man.skins)
    args = dict(distance=0.017 * h, meshes=man.meshes, skins=man.skins)
    monkeypatch.setattr(reduce_module, "_skin_cache", {})

    def fresh():  # the oracle: every table computed anew
        reduce_module._skin_cache.clear()
        return reduce(baked, man.scene, 1e-4 * h, **args)

    def same(a, b):
        return all(np.array_equal(s.times, t.times) and np.array_equal(s.values, t.values)
                   for s, t in zip(a.tracks, b.tracks, strict=True))

    first = fresh()
    kept = reduce_module._skin_cache[id(man.scene)]
    assert same(reduce(baked, man.scene, 1e-4 * h, **args), first)
    assert reduce_module._skin_cache[id(man.scene)] is kept  # reused, not rebuilt
    # an edit in place of the vertices the tables came from: rebuilt, as a fresh reduction would be
    prim = next(p for m in man.meshes for p in m.primitives if p.joints is not None)
    prim.positions.flags.writeable = True  # (the loader freezes them; a caller's own meshes need not be)
    prim.positions[:] *= 4.0
    edited = reduce(baked, man.scene, 1e-4 * h, **args)
    assert reduce_module._skin_cache[id(man.scene)] is not kept
    assert same(edited, fresh())
    assert keys(edited) > keys(first)  # the vertices 4x farther from their joints need more keys
    # one inverse bind matrix one ulp off: rebuilt too (the tables are kept for the same bits only)
    rebuilt = reduce_module._skin_cache[id(man.scene)]
    ibm = man.skins[0].inverse_bind_matrices
    ibm.flags.writeable = True
    ibm[0, 0, 0] = np.nextafter(ibm[0, 0, 0], np.inf)
    reduce(baked, man.scene, 1e-4 * h, **args)
    assert reduce_module._skin_cache[id(man.scene)] is not rebuilt


def test_spare_buffers_reused_smallest_first_and_bounded(monkeypatch):
    from animkit.anim import reduce as reduce_module

    monkeypatch.setattr(reduce_module, "_spare", [])
    big, small = reduce_module._borrow((10, 100)), reduce_module._borrow((3, 7, 4))
    assert big.shape == (10, 100) and small.shape == (3, 7, 4)
    reduce_module._give_back(big)
    reduce_module._give_back(small)
    again = reduce_module._borrow((5, 4))  # fits both: the smaller one's memory
    assert np.shares_memory(again, small) and again.shape == (5, 4)
    assert np.shares_memory(reduce_module._borrow((2, 50)), big)
    assert not any(np.shares_memory(reduce_module._borrow((9,)), a) for a in (big, small))  # none left
    monkeypatch.setattr(reduce_module, "_SPARE_BYTES", 1000 * 8)
    for shape in ((900,), (500,), (400,)):
        reduce_module._give_back(np.empty(shape))
    assert [b.size for b in reduce_module._spare] == [900]  # within the bound, the largest kept


def test_greedy_scan_shared_among_threads_keeps_the_same_keys(man, monkeypatch):
    # Tracks are scanned in runs on the numba threads once a group has enough samples: the
    # keys and values must be the same bits as one thread's scan of every track.
    import numba

    import animkit.anim.reduce as reducer

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread: nothing is shared")
    clip = edit.resample(man.clips[0], 60)
    h = skeleton_height(man.scene, clip, meshes=man.meshes, skins=man.skins)
    results = []
    for share in (False, True):
        monkeypatch.setattr(reducer, "_PARALLEL_SAMPLES", 64 if share else 1 << 40)
        previous = numba.get_num_threads()
        numba.set_num_threads(2)
        try:
            results.append(reduce(clip, man.scene, 1e-4 * h, distance=0.017 * h, meshes=man.meshes, skins=man.skins))
        finally:
            numba.set_num_threads(previous)
    one, shared = results
    assert keys(shared) < keys(clip) // 2
    for a, b in zip(one.tracks, shared.tracks):
        assert (a.node, a.path) == (b.node, b.path)
        np.testing.assert_array_equal(a.times, b.times)
        np.testing.assert_array_equal(a.values, b.values)

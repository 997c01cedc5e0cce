"""Shading modes against the lighting formula evaluated in NumPy."""

from __future__ import annotations

import numpy as np
import pytest

from animkit.render import rasterize

W, H = 48, 40
TRI = np.array([[-0.9, -0.9, 0.0], [0.9, -0.7, 0.0], [-0.2, 0.9, 0.0]])
IDX = np.array([[0, 1, 2]])
NRM = np.array([[0.0, 0.0, 1.0], [0.8, 0.0, 0.6], [0.0, 0.6, 0.8]])
L = np.array([0.3, 0.5, 1.0])
BASE = np.array([0.9, 0.6, 0.3, 1.0])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _bary():
    # Identity mvp: window coordinates are linear in NDC; barycentrics per pixel centre.
    gx, gy = np.meshgrid(np.arange(W) + 0.5, (H - 1 - np.arange(H)) + 0.5)
    p = np.stack([(TRI[:, 0] + 1) * W / 2, (TRI[:, 1] + 1) * H / 2], 1)
    (x0, y0), (x1, y1), (x2, y2) = p
    det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    b1 = ((gx - x0) * (y2 - y0) - (gy - y0) * (x2 - x0)) / det
    b2 = ((x1 - x0) * (gy - y0) - (y1 - y0) * (gx - x0)) / det
    return np.stack([1 - b1 - b2, b1, b2], -1)


def _lit(n, ambient=0.2, diffuse=0.8, specular=0.0, shininess=32.0):
    n = _unit(n)
    ln = _unit(L)
    ndl = n @ ln
    h = _unit(ln + [0, 0, 1])
    spec = np.where(ndl > 0, specular * np.maximum(n @ h, 0) ** shininess, 0)
    return (ambient + diffuse * np.maximum(ndl, 0))[..., None] * BASE[:3] + spec[..., None]


def _check(f, expected_rgb):
    drawn = f.depth < 1
    assert drawn.sum() > 300
    got = f.color[drawn][:, :3].astype(int)
    assert np.abs(got - np.rint(np.clip(expected_rgb[drawn], 0, 1) * 255)).max() <= 1


def test_unlit_is_base_colour():
    f = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE)
    _check(f, np.broadcast_to(BASE[:3], (H, W, 3)))


def test_flat_uses_the_face_normal():
    rot = np.array([[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]])  # tilt the +Z face normal
    f = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE, shading="flat", light_dir=L,
                  normal_matrix=rot)
    _check(f, np.broadcast_to(_lit(rot @ [0, 0, 1.0]), (H, W, 3)))


def test_gouraud_interpolates_vertex_lighting():
    f = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE, normals=NRM, shading="gouraud",
                  light_dir=L, specular=0.3)
    per_vertex = _lit(NRM, specular=0.3)
    _check(f, _bary() @ per_vertex)


def test_lambert_normalizes_interpolated_normals_per_pixel():
    f = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE, normals=NRM, light_dir=L)
    _check(f, _lit(_bary() @ NRM))


def test_phong_adds_blinn_specular():
    f = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE, normals=NRM, light_dir=L,
                  shading="phong", specular=0.7, shininess=8.0)
    _check(f, _lit(_bary() @ NRM, specular=0.7, shininess=8.0))
    plain = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE, normals=NRM, light_dir=L)
    assert (f.color[..., 0].astype(int) - plain.color[..., 0]).max() > 20


@pytest.mark.parametrize("shading", ["gouraud", "lambert"])
def test_normal_matrix_rotates_normals(shading):
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    f = rasterize(TRI, IDX, np.eye(4), W, H, base_color=BASE, normals=NRM, light_dir=L,
                  shading=shading, normal_matrix=rot)
    n = NRM @ rot.T
    exp = _bary() @ _lit(n) if shading == "gouraud" else _lit(_bary() @ n)
    _check(f, exp)

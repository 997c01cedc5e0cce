"""Independent scene helpers for the rasterizer tests (plain NumPy, textbook formulas)."""

from __future__ import annotations

import numpy as np


def perspective(fovy, aspect, near, far):
    """OpenGL gluPerspective matrix (column vectors); far=None is an infinite far plane."""
    f = 1.0 / np.tan(fovy / 2)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    if far is None:
        m[2, 2] = -1.0
        m[2, 3] = -2.0 * near
    else:
        m[2, 2] = (far + near) / (near - far)
        m[2, 3] = 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """gluLookAt view matrix (column vectors)."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def pixel_rays(mvp, width, height):
    """World-space ray origin and direction through every pixel centre, top row first.

    Returns (origin (H, W, 3), direction (H, W, 3)) from unprojecting NDC z = -1 and z = 1
    (or 0.5 for infinite projections) through the inverse of ``mvp``.
    """
    inv = np.linalg.inv(mvp)
    px = np.arange(width) + 0.5
    gy = (height - 1 - np.arange(height)) + 0.5  # GL row of each image row
    X, Y = np.meshgrid(2 * px / width - 1, 2 * gy / height - 1)
    pts = []
    for zn in (-1.0, 0.5):
        ndc = np.stack([X, Y, np.full_like(X, zn), np.ones_like(X)], -1)
        p = ndc @ inv.T
        pts.append(p[..., :3] / p[..., 3:])
    return pts[0], pts[1] - pts[0]


def icosphere(subdivisions):
    """Unit icosphere, counter-clockwise faces seen from outside."""
    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        ue, inv = np.unique(e, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        mid = v[ue[:, 0]] + v[ue[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = inv.reshape(3, -1).T + len(v)
        v = np.concatenate([v, mid])
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        ab, bc, ca = m[:, 0], m[:, 1], m[:, 2]
        f = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                            np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
    return v, f


def window_shift(mvp, dx_px, dy_px, width, height):
    """``mvp`` followed by a window-space shift of (dx, dy) pixels.

    ``x_clip' = x_clip + (2 dx / W) w_clip`` moves ``x_ndc`` by ``2 dx / W``, i.e. dx pixels.
    """
    m = np.eye(4)
    m[0, 3] = 2 * dx_px / width
    m[1, 3] = 2 * dy_px / height
    return m @ mvp


def checker_texture(n=32):
    """Small RGBA test texture: checkerboard with colour ramps."""
    y, x = np.mgrid[0:n, 0:n]
    chk = ((x // 4 + y // 4) % 2).astype(float)
    t = np.stack([0.2 + 0.6 * chk, x / (n - 1), y / (n - 1), np.ones_like(chk)], -1)
    return np.clip(np.round(t * 255), 0, 255).astype(np.uint8)


def golden_scenes():
    """Small synthetic scenes in glref's .npz vocabulary (rendered once with llvmpipe)."""
    quad_pos = np.array([[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]], np.float32)
    quad = dict(
        positions=quad_pos, indices=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        uv=np.array([[0, 2], [2, 2], [2, 0], [0, 0]], np.float32), texture=checker_texture(),
        mvp=(perspective(np.radians(50), 96 / 64, 0.1, 20) @ look_at((0.3, 0.8, 1.6), (0, 0, -0.2))).astype(np.float32),
        width=96, height=64, filter="linear", wrap="repeat", shading="unlit", cull="none",
        clear=np.zeros(4, np.float32),
    )
    v, f = icosphere(3)
    sphere = dict(
        positions=v.astype(np.float32), normals=v.astype(np.float32), indices=f.astype(np.uint32),
        colors=np.c_[0.5 + 0.5 * v, np.ones(len(v))].astype(np.float32),
        mvp=(perspective(np.radians(45), 1.0, 0.1, 10) @ look_at((0.4, 0.5, 2.6), (0, 0, 0))).astype(np.float32),
        width=96, height=96, shading="lambert", cull="back", light_dir=np.array([0.4, 0.6, 1.0], np.float32),
        clear=np.zeros(4, np.float32),
    )
    g = np.array([[-4, 0, 3], [4, 0, 3], [4, 0, -30], [-4, 0, -30]], np.float32)
    ground = dict(
        positions=g, indices=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        colors=np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], np.float32),
        mvp=(perspective(np.radians(60), 80 / 60, 0.5, 25) @ look_at((0, 1, 0), (0, 0.5, -1))).astype(np.float32),
        width=80, height=60, shading="unlit", cull="none", clear=np.zeros(4, np.float32),
    )
    return {"quad": quad, "sphere": sphere, "ground": ground}

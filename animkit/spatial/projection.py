"""Projection matrices (frustum, glTF perspective, orthographic), the viewport transform and
depth-buffer precision.

Conventions (:mod:`animkit.conventions`): column vectors, ``clip = P @ [x_eye, y_eye, z_eye, 1]``;
matrices ``(..., 4, 4)`` float64 indexed ``P[row, col]`` (the DirectX row-vector form is the
transpose); eye space is right-handed with the camera looking down -Z, so a point in front of
the camera at distance ``d`` has ``z_eye = -d``.  ``near`` and ``far`` are positive distances.

Depth modes (``depth=``), the NDC depth ``z_ndc = z_clip / w_clip`` after the divide:

``"gl"``        near -> -1, far -> +1 (OpenGL, ``glFrustum`` / ``glOrtho``).
``"dx"``        near ->  0, far ->  1 (Direct3D, ``glClipControl(..., GL_ZERO_TO_ONE)``).
``"reversed"``  near ->  1, far ->  0 (reversed-Z; pair with a float depth buffer and a
                ``GREATER`` depth test).

``far=None`` or ``inf`` is an infinite far plane (the ``f -> inf`` limit of each matrix).
Every function broadcasts over its array arguments.
"""

from __future__ import annotations

import numpy as np

__all__ = ["frustum", "perspective", "orthographic", "viewport", "depth_resolution"]

# animkit.conventions.DEPTH_MODES, restated: spatial imports nothing else from animkit
_DEPTH_MODES = ("gl", "dx", "reversed")


def _check_depth(depth):
    if depth not in _DEPTH_MODES:
        raise ValueError(f"depth must be one of {_DEPTH_MODES}, got {depth!r}")


def _far(far, n):
    """Infinite mask of ``far`` (None -> inf) and a finite stand-in (``n + 1`` where infinite)
    that keeps the finite-branch formulas free of inf and of division by zero."""
    f = np.asarray(np.inf if far is None else far, dtype=np.float64)
    inf = np.isinf(f)
    return inf, np.where(inf, n + 1.0, f)


def _perspective_depth_row(n, far, depth):
    """Entries ``(P[2, 2], P[2, 3])`` of a perspective matrix whose last row is ``[0, 0, -1, 0]``.

    ``z_ndc = (A z_e + B) / -z_e``; each mode's pair puts ``z_e = -n`` and ``z_e = -f`` on its
    NDC range ends, and an infinite ``f`` uses the ``f -> inf`` limit directly rather than a
    huge finite ``f`` (exact zeros and no inf/inf).
    """
    _check_depth(depth)
    n = np.asarray(n, dtype=np.float64)
    inf, fs = _far(far, n)
    d = fs - n
    if depth == "gl":
        a = np.where(inf, -1.0, -(fs + n) / d)
        b = np.where(inf, -2.0 * n, -2.0 * fs * n / d)
    elif depth == "dx":
        a = np.where(inf, -1.0, -fs / d)
        b = np.where(inf, -n, -fs * n / d)
    else:
        a = np.where(inf, 0.0, n / d)
        b = np.where(inf, n, fs * n / d)
    return a, b


def _assemble(x_scale, x_off, y_scale, y_off, z_a, z_b, perspective):
    """Build ``(..., 4, 4)`` from the per-row scale and offset entries.  A perspective matrix
    keeps its x/y offsets in column 2 (they multiply z_eye, which the divide by
    ``w = -z_eye`` turns into a constant shift) and has the last row ``[0, 0, -1, 0]``; an
    affine one keeps them in column 3 with the last row ``[0, 0, 0, 1]``."""
    lead = np.broadcast_shapes(*(np.shape(v) for v in (x_scale, x_off, y_scale, y_off, z_a, z_b)))
    m = np.zeros(lead + (4, 4))
    off = 2 if perspective else 3
    m[..., 0, 0], m[..., 0, off] = x_scale, x_off
    m[..., 1, 1], m[..., 1, off] = y_scale, y_off
    m[..., 2, 2], m[..., 2, 3] = z_a, z_b
    m[..., 3, 2 if perspective else 3] = -1.0 if perspective else 1.0
    return m


def frustum(l, r, b, t, n, f, depth="gl"):
    """Perspective projection of the frustum with near-plane window ``[l, r] x [b, t]`` at
    distance ``n`` and far plane at ``f`` (OpenGL ``glFrustum``, column-vector form).

    For ``depth="gl"``::

        [[2n/(r-l),        0,  (r+l)/(r-l),            0],
         [       0, 2n/(t-b),  (t+b)/(t-b),            0],
         [       0,        0, -(f+n)/(f-n), -2fn/(f-n)],
         [       0,        0,           -1,            0]]

    and with ``f = inf`` the third row is ``[0, 0, -1, -2n]``.  ``"dx"`` uses
    ``-f/(f-n), -fn/(f-n)`` (infinite: ``-1, -n``), ``"reversed"`` uses ``n/(f-n), fn/(f-n)``
    (infinite: ``0, n``).

    Parameters
    ----------
    l, r, b, t : float or array_like
        Near-plane window edges in eye space.
    n : float or array_like
        Near distance, > 0.
    f : float, array_like or None
        Far distance, > n; None or inf for an infinite far plane.
    depth : {"gl", "dx", "reversed"}

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    l, r, b, t, n = (np.asarray(v, dtype=np.float64) for v in (l, r, b, t, n))
    za, zb = _perspective_depth_row(n, f, depth)
    return _assemble(2.0 * n / (r - l), (r + l) / (r - l), 2.0 * n / (t - b), (t + b) / (t - b),
                     za, zb, perspective=True)


def perspective(yfov, aspect, near, far=None, depth="gl"):
    """Perspective projection exactly as the glTF 2.0 camera section defines it.

    For ``depth="gl"`` (glTF's own form), with ``a = aspect`` and ``y = yfov``::

        finite:   [[1/(a tan(y/2)),          0,            0,              0],
                   [             0, 1/tan(y/2),            0,              0],
                   [             0,          0, (f+n)/(n-f),  2fn/(n-f)],
                   [             0,          0,           -1,              0]]
        infinite: third row [0, 0, -1, -2n]

    Other depth modes replace the third row as in :func:`frustum` (it is the symmetric frustum
    with ``t = n tan(y/2)``, ``r = a t``).

    Parameters
    ----------
    yfov : float or array_like
        Vertical field of view in radians, in (0, π).
    aspect : float or array_like
        Width / height of the viewport.
    near : float or array_like
        Near distance (glTF ``znear``), > 0.
    far : float, array_like or None, optional
        Far distance (glTF ``zfar``); None (glTF: absent) or inf for an infinite far plane.
    depth : {"gl", "dx", "reversed"}

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    yfov, aspect, near = (np.asarray(v, dtype=np.float64) for v in (yfov, aspect, near))
    tan_half = np.tan(0.5 * yfov)
    za, zb = _perspective_depth_row(near, far, depth)
    return _assemble(1.0 / (aspect * tan_half), 0.0, 1.0 / tan_half, 0.0, za, zb, perspective=True)


def orthographic(l, r, b, t, n, f, depth="gl"):
    """Orthographic projection of the box ``[l, r] x [b, t] x [-f, -n]`` (OpenGL ``glOrtho``).

    For ``depth="gl"``::

        [[2/(r-l),       0,        0, -(r+l)/(r-l)],
         [      0, 2/(t-b),        0, -(t+b)/(t-b)],
         [      0,       0, -2/(f-n), -(f+n)/(f-n)],
         [      0,       0,        0,            1]]

    ``"dx"`` uses ``-1/(f-n), -n/(f-n)`` in the third row, ``"reversed"`` ``1/(f-n), f/(f-n)``.
    glTF's orthographic camera is the symmetric case ``r = xmag``, ``t = ymag``.

    Parameters
    ----------
    l, r, b, t : float or array_like
        Box edges in eye space.
    n, f : float or array_like
        Near and far distances (may be negative or zero here, but must differ and be finite).
    depth : {"gl", "dx", "reversed"}

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Raises
    ------
    ValueError
        If ``f`` is None or infinite (an orthographic box needs a finite far plane).
    """
    _check_depth(depth)
    if f is None or np.any(np.isinf(f)):
        raise ValueError("orthographic projection needs a finite far plane")
    l, r, b, t, n, f = (np.asarray(v, dtype=np.float64) for v in (l, r, b, t, n, f))
    d = f - n
    if depth == "gl":
        za, zb = -2.0 / d, -(f + n) / d
    elif depth == "dx":
        za, zb = -1.0 / d, -n / d
    else:
        za, zb = 1.0 / d, f / d
    return _assemble(2.0 / (r - l), -(r + l) / (r - l), 2.0 / (t - b), -(t + b) / (t - b),
                     za, zb, perspective=False)


def viewport(x, y, w, h, near=0.0, far=1.0, depth="gl"):
    """Window (viewport) transform from NDC to window coordinates (``glViewport`` and
    ``glDepthRange``).

    ``x_w = x + w (x_ndc + 1)/2``, ``y_w = y + h (y_ndc + 1)/2`` (window origin at the lower
    left, pixel ``(i, j)`` covers ``[i, i+1] x [j, j+1]``, so NDC ±1 land on pixel corners and
    pixel centres are at half-integers).  Depth maps the mode's NDC range onto
    ``[near, far]`` like ``glClipControl``: ``"gl"`` ``z_w = near + (far - near)(z_ndc + 1)/2``;
    ``"dx"`` and ``"reversed"`` ``z_w = near + (far - near) z_ndc``.  Reversed-Z therefore stays
    reversed in the depth buffer (the near plane gets ``far``, usually 1, and distance tends to
    ``near``, usually 0), which is where a float buffer has its precision.

    Parameters
    ----------
    x, y : float or array_like
        Lower-left corner of the viewport in pixels.
    w, h : float or array_like
        Viewport size in pixels.
    near, far : float or array_like, optional
        Depth range (``glDepthRange``), default [0, 1].
    depth : {"gl", "dx", "reversed"}
        Depth mode of the projection whose NDC this viewport receives.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``[x_w, y_w, z_w, 1] = V @ [x_ndc, y_ndc, z_ndc, 1]``.
    """
    _check_depth(depth)
    x, y, w, h, near, far = (np.asarray(v, dtype=np.float64) for v in (x, y, w, h, near, far))
    if depth == "gl":
        za, zb = 0.5 * (far - near), 0.5 * (far + near)
    else:
        za, zb = far - near, near
    return _assemble(0.5 * w, x + 0.5 * w, 0.5 * h, y + 0.5 * h, za, zb, perspective=False)


def _window_depth(d, n, f, inf, depth):
    """Window depth in [0, 1] of eye distance ``d`` for a perspective projection (glDepthRange
    0..1) and ``|d z_w / d d|``: ``z_w = f (d - n) / ((f - n) d)`` for gl and dx
    (``1 - n/d`` for an infinite far), one minus that for reversed."""
    zw = np.where(inf, 1.0 - n / d, f * (d - n) / ((f - n) * d))
    slope = np.where(inf, n / (d * d), f * n / ((f - n) * d * d))
    if depth == "reversed":
        zw = np.where(inf, n / d, n * (f - d) / ((f - n) * d))
    return zw, slope


def depth_resolution(z_eye, near, far, bits, depth="gl", depth_buffer="z"):
    """Smallest eye-space depth difference a depth buffer resolves at eye distance ``z_eye``.

    This is the course's non-uniform z-buffer precision: the size in eye space of one
    representable step of the stored window depth ``z_w`` (glDepthRange [0, 1]) at ``z_eye``,
    ``Δd = Δz_w / |dz_w / dd|``.

    - Integer (unsigned normalized) buffers, ``bits < 32``: ``Δz_w = 1 / (2^bits - 1)``.  The
      z-buffer's slope is ``f n / ((f - n) d²)`` in every depth mode, so
      ``Δd = (f - n) d² / (f n (2^bits - 1))`` (``d² / (n (2^bits - 1))`` for infinite far):
      precision falls with the square of the distance.
    - ``bits == 32`` is a float32 buffer: ``Δz_w = np.spacing(float32(z_w))``.  Float spacing
      shrinks toward 0, so ``"gl"``/``"dx"`` (far depths crowd near 1) resolve no better than
      a 24-bit integer buffer far away, while ``"reversed"`` (far depths near 0) stays fine at
      every distance.  Only the storage precision is modelled, not float32 rounding inside
      the projection arithmetic.
    - ``depth_buffer="w"`` is a W-buffer storing the linear ``(d - n)/(f - n)``: integer
      buffers give the uniform ``(f - n) / (2^bits - 1)``, float32 its spacing times
      ``(f - n)``; ``depth`` does not apply and ``far`` must be finite.

    Parameters
    ----------
    z_eye : float or array_like
        Eye-space distance in front of the camera, a POSITIVE number in the same units as
        ``near`` and ``far`` (the point is at ``z = -z_eye`` in eye space), ``near <= z_eye <=
        far``.
    near : float or array_like
        Near distance, > 0.
    far : float, array_like or None
        Far distance; None or inf for an infinite far plane (z-buffer only).
    bits : int
        16 or 24 (any 1..31) for an integer buffer, 32 for float32.
    depth : {"gl", "dx", "reversed"}
        Depth mode of the projection (matters for float32 only).
    depth_buffer : {"z", "w"}

    Returns
    -------
    ndarray or float
        Positive eye-space distance, same units as ``z_eye``; broadcast shape of the inputs.
    """
    _check_depth(depth)
    if depth_buffer not in ("z", "w"):
        raise ValueError(f"depth_buffer must be 'z' or 'w', got {depth_buffer!r}")
    if not (isinstance(bits, (int, np.integer)) and 1 <= bits <= 32):
        raise ValueError(f"bits must be an integer in 1..32, got {bits!r}")
    d = np.asarray(z_eye, dtype=np.float64)
    n = np.asarray(near, dtype=np.float64)
    inf, fs = _far(far, n)
    if depth_buffer == "w":
        if np.any(inf):
            raise ValueError("a W-buffer needs a finite far plane")
        zw, slope = (d - n) / (fs - n), 1.0 / (fs - n)
    else:
        zw, slope = _window_depth(d, n, fs, inf, depth)
    if bits < 32:
        step = 1.0 / (2.0**bits - 1.0)
    else:
        step = np.spacing(np.abs(zw).astype(np.float32)).astype(np.float64)
    return (step / slope)[()]

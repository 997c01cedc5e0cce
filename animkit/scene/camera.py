"""glTF cameras and their projection matrices."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AnimkitError
from ..spatial import projection

__all__ = ["Camera"]


@dataclass(frozen=True)
class Camera:
    """A glTF camera (it looks down -Z of its node's frame, +Y up).

    Attributes
    ----------
    name : str
    type : str
        ``"perspective"`` or ``"orthographic"``.
    yfov : float or None
        Vertical field of view in radians (perspective).
    aspect_ratio : float or None
        Width / height (perspective; None means "use the viewport's").
    znear : float
    zfar : float or None
        None is an infinite far plane (perspective only; orthographic cameras always have one).
    xmag, ymag : float or None
        Half width and half height of the orthographic view volume.
    """

    name: str
    type: str
    yfov: float | None = None
    aspect_ratio: float | None = None
    znear: float = 0.1
    zfar: float | None = None
    xmag: float | None = None
    ymag: float | None = None

    def projection(self, aspect: float | None = None, depth: str = "gl") -> np.ndarray:
        """Projection matrix of the camera, as the glTF 2.0 spec defines it.

        Parameters
        ----------
        aspect : float, optional
            Viewport width / height.  Perspective: used instead of ``aspect_ratio`` when given
            (one of the two is needed).  Orthographic: when given, the width follows the
            viewport, ``xmag = ymag * aspect``; otherwise ``xmag`` is used.
        depth : {"gl", "dx", "reversed"}
            Clip-space depth range (see :mod:`animkit.conventions`).

        Returns
        -------
        ndarray, shape (4, 4)
            ``clip = P @ p_eye``.
        """
        if self.type == "perspective":
            a = aspect if aspect is not None else self.aspect_ratio
            if a is None:
                raise AnimkitError(f"camera {self.name!r} has no aspectRatio: pass aspect=")
            return projection.perspective(self.yfov, a, self.znear, self.zfar, depth=depth)
        xmag = self.ymag * aspect if aspect is not None else self.xmag
        return projection.orthographic(-xmag, xmag, -self.ymag, self.ymag, self.znear, self.zfar, depth=depth)

"""Errors and warnings of animkit.

Only :class:`AnimkitError` and its subclasses escape :func:`animkit.load`, whatever the input
bytes.  glTF problems are :class:`GltfError` with a stable ``code`` (the glTF-Validator's names
where one fits, e.g. ``ACCESSOR_ANIMATION_INPUT_NON_INCREASING``), the JSON ``pointer`` of the
offending field (``/animations/0/samplers/1/input``) and a message saying what was expected and
what was found.
"""

from __future__ import annotations

import math

__all__ = ["AnimkitError", "GltfError", "AnimkitWarning", "LoadWarning", "AnimationError", "RenderError", "ExportError",
           "finite_number"]


class AnimkitError(Exception):
    """Base class of every error animkit raises on purpose."""


class GltfError(AnimkitError):
    """A glTF document that cannot be loaded.

    Parameters
    ----------
    code : str
        Stable machine-readable code, e.g. ``"INVALID_INDEX"``.
    pointer : str
        JSON pointer (RFC 6901) of the offending field, ``""`` for the whole document.
    message : str
        What was expected and what was found.
    """

    def __init__(self, code: str, pointer: str, message: str):
        self.code = code
        self.pointer = pointer
        self.message = message
        where = pointer if pointer else "/"
        super().__init__(f"{code} at {where}: {message}")

    def __reduce__(self):  # keep the three fields through pickling (process pools)
        return (type(self), (self.code, self.pointer, self.message))


class AnimationError(AnimkitError, ValueError):
    """Invalid arguments to clips, samplers and players (a NaN time, an unknown rotation method).

    Also a ``ValueError``, which these arguments raised before.
    """


class RenderError(AnimkitError):
    """Invalid arguments to the rasterizer or the frame renderer."""


class ExportError(AnimkitError):
    """A frame sequence or animated image that cannot be written."""


def finite_number(value, what: str, error: type, unit: str = "") -> float:
    """``value`` as a finite float, or ``error`` with one clear sentence (the argument policy).

    Parameters
    ----------
    value : object
        What the caller passed.
    what : str
        Its name in the message, e.g. ``"fps"``.
    error : type
        The :class:`AnimkitError` subclass of the calling module.
    unit : str
        Said after "number", e.g. ``" of seconds"``.
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(f"{what} must be a number{unit}, got {value!r}") from None
    if not math.isfinite(number):
        raise error(f"{what} must be a finite number{unit}, got {value!r}")
    return number


class AnimkitWarning(UserWarning):
    """Something was repaired or ignored (non-unit quaternion keys, a missing image, ...).

    Warnings raised while loading are also collected on ``asset.warnings``.

    Parameters
    ----------
    message : str
    code : str, optional
        Stable machine-readable code of the repair, e.g. ``"ANIMATION_INPUT_REPEATED_TIMES"``.
    pointer : str, optional
        JSON pointer of the repaired field.
    """

    def __init__(self, message: str = "", code: str | None = None, pointer: str | None = None):
        super().__init__(message)
        self.code = code
        self.pointer = pointer


class LoadWarning(str):
    """One entry of ``asset.warnings``: the message, with the warning's ``code`` and ``pointer``.

    A ``str`` (the message as the warning printed it), so code that treats the list as text
    keeps working.
    """

    code: str | None
    pointer: str | None

    def __new__(cls, message: str, code: str | None = None, pointer: str | None = None):
        self = super().__new__(cls, message)
        self.code = code
        self.pointer = pointer
        return self

"""PNG encoding for exported frames: one filter for every row, then zlib.

A PNG sequence spends a large part of each frame in the encoder.  Pillow tries all five PNG
filters on every row and keeps the best (libpng's heuristic), then deflates at level 6: 5-7.3
ms for a 640x360 RGBA frame of the bundled clips here.  Rendered frames are mostly smooth runs
along a row, so the ``Sub`` filter alone (each byte minus the byte of the pixel to its left, one
NumPy subtraction) compresses them nearly as well as the adaptive choice, and level 3 keeps
most of level 6's compression: 1.5-2.2 ms a frame, for 1.3-1.9x the bytes (5-37 KiB).

The bytes depend on the pixels, the level and the zlib build only (no metadata chunks), so every
worker, a resume and a Dask run write the same file.  :mod:`animkit.export.animated` builds its
APNG chunks from the same pieces.

>>> from animkit.export.png import encode
>>> data = encode(rgba)   # (h, w, 4) uint8 -> PNG bytes                       # doctest: +SKIP
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from ..errors import ExportError

__all__ = ["SIGNATURE", "LEVEL", "chunk", "header", "image_data", "encode"]

#: The 8 bytes every PNG file starts with.
SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: zlib level of exported frames (see the module notes).
LEVEL = 3
_SUB = 1  # PNG filter type 1: each byte minus the same channel of the pixel to its left
_COLOUR_TYPES = {3: 2, 4: 6}  # channels -> PNG colour type (truecolour, truecolour with alpha)


def chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data and the CRC-32 of type and data (PNG spec 5.3)."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def header(width: int, height: int, colour_type: int, bit_depth: int = 8) -> bytes:
    """The data of an IHDR chunk (deflate, adaptive filtering method 0, no interlace)."""
    return struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0)


def _channels(image: np.ndarray) -> int:
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in _COLOUR_TYPES or 0 in image.shape:
        raise ExportError(f"a PNG image is (h, w, 3 or 4) uint8 here, got {image.shape} {image.dtype}")
    return image.shape[2]


def image_data(image: np.ndarray, level: int = LEVEL) -> bytes:
    """The zlib stream of an image's filtered rows: what its IDAT chunks hold.

    Parameters
    ----------
    image : numpy.ndarray, shape (h, w, c), uint8
        RGB (c = 3) or RGBA (c = 4), top row first.
    level : int
        zlib compression level, 0-9.

    Returns
    -------
    bytes
    """
    c = _channels(image)
    h, w = image.shape[:2]
    rows = np.ascontiguousarray(image).reshape(h, w * c)
    filtered = np.empty((h, w * c + 1), np.uint8)
    filtered[:, 0] = _SUB
    filtered[:, 1:c + 1] = rows[:, :c]
    np.subtract(rows[:, c:], rows[:, :-c], out=filtered[:, c + 1:])  # modulo 256, as the filter is defined
    return zlib.compress(filtered, level)


def encode(image: np.ndarray, level: int = LEVEL) -> bytes:
    """PNG file bytes of an RGB or RGBA image: :func:`image_data` (same arguments) in one IDAT
    chunk, after the signature and header, before the end chunk."""
    h, w = image.shape[:2]
    return (SIGNATURE + chunk(b"IHDR", header(w, h, _COLOUR_TYPES[_channels(image)]))
            + chunk(b"IDAT", image_data(image, level)) + chunk(b"IEND", b""))

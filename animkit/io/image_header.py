"""Format and size of PNG, JPEG and WebP images, read from their headers without decoding.

The loader charges an image's decoded size to the byte budget before anything is decoded, so
it reads the size itself, from the bytes that state it, instead of asking a decoder that may
apply limits of its own first:

PNG   the 8-byte signature, then the IHDR chunk: width and height, big-endian uint32.
JPEG  SOI, then the segments up to the first start-of-frame marker (SOF0..SOF15 but DHT
      0xC4, JPG 0xC8, DAC 0xCC): height and width, big-endian uint16.
WebP  ``RIFF....WEBP``, then the first chunk: ``VP8 `` (lossy: 14-bit width and height
      after the frame tag and start code), ``VP8L`` (lossless: 14-bit width-1 and height-1
      after the 0x2F signature) or ``VP8X`` (extended: 24-bit canvas width-1 and height-1).
"""

from __future__ import annotations

import struct

__all__ = ["image_header"]

_PNG = b"\x89PNG\r\n\x1a\n"
_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def image_header(data: bytes) -> tuple[str, int, int] | None:
    """``(format, width, height)`` of PNG/JPEG/WebP bytes (format ``"PNG"``, ``"JPEG"`` or
    ``"WEBP"``), or None when the header is not one of them or is cut short."""
    if data[:8] == _PNG:
        if len(data) >= 24 and data[12:16] == b"IHDR":
            w, h = struct.unpack_from(">II", data, 16)
            return "PNG", w, h
        return None
    if data[:2] == b"\xff\xd8":
        return _jpeg(data)
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return _webp(data)
    return None


def _jpeg(data: bytes) -> tuple[str, int, int] | None:
    pos, n = 2, len(data)
    while pos + 4 <= n:
        if data[pos] != 0xFF:
            return None
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in (0x01, 0xD8) or 0xD0 <= marker <= 0xD7:  # no length field
            pos += 2
            continue
        length = struct.unpack_from(">H", data, pos + 2)[0]
        if marker in _SOF:
            if pos + 9 > n:
                return None
            h, w = struct.unpack_from(">HH", data, pos + 5)
            return "JPEG", w, h
        if marker == 0xD9 or length < 2:
            return None
        pos += 2 + length
    return None


def _webp(data: bytes) -> tuple[str, int, int] | None:
    chunk = data[12:16]
    if chunk == b"VP8 " and len(data) >= 30 and data[23:26] == b"\x9d\x01\x2a":
        w, h = struct.unpack_from("<HH", data, 26)
        return "WEBP", w & 0x3FFF, h & 0x3FFF
    if chunk == b"VP8L" and len(data) >= 25 and data[20] == 0x2F:
        bits = int.from_bytes(data[21:25], "little")
        return "WEBP", (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1
    if chunk == b"VP8X" and len(data) >= 30:
        return "WEBP", int.from_bytes(data[24:27], "little") + 1, int.from_bytes(data[27:30], "little") + 1
    return None

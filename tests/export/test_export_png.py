"""The PNG encoder of exported frames: two decoders (Pillow, and the spec's Sub filter undone
by hand) give back every pixel; chunks carry valid CRCs; bad input is refused."""

import io
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from animkit.errors import ExportError
from animkit.export import png

SHAPES = [(1, 1, 4), (7, 5, 3), (36, 64, 4), (64, 36, 3)]


def _image(shape, seed):
    # Noise, flat runs and gradients: every filter difference, wrapping below 0 included.
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, shape, dtype=np.uint8)
    img[: shape[0] // 2] = np.arange(shape[1], dtype=np.uint8)[None, :, None] * 7
    return img


def _chunks(data):
    assert data[:8] == png.SIGNATURE
    at, out = 8, []
    while at < len(data):
        (n,) = struct.unpack_from(">I", data, at)
        kind, body = data[at + 4 : at + 8], data[at + 8 : at + 8 + n]
        (crc,) = struct.unpack_from(">I", data, at + 8 + n)
        assert crc == zlib.crc32(kind + body)
        out.append((kind, body))
        at += 12 + n
    return out


@pytest.mark.parametrize("shape", SHAPES)
def test_pillow_decodes_every_pixel(shape):
    img = _image(shape, sum(shape))
    with Image.open(io.BytesIO(png.encode(img))) as im:
        assert im.mode == ("RGBA" if shape[2] == 4 else "RGB")
        np.testing.assert_array_equal(np.asarray(im), img)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("level", [0, 3, 9])
def test_sub_filter_undone_by_hand_gives_the_image(shape, level):
    # PNG spec 9.2: Recon(x) = Filt(x) + Recon(a), a the same channel one pixel left (0 at
    # the row start), modulo 256: a cumulative sum along each row per channel.
    img = _image(shape, level)
    chunks = _chunks(png.encode(img, level))
    assert [k for k, _ in chunks] == [b"IHDR", b"IDAT", b"IEND"]
    w, h, depth, colour, comp, filt, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    assert (w, h, depth, colour, comp, filt, interlace) == (shape[1], shape[0], 8, 6 if shape[2] == 4 else 2, 0, 0, 0)
    raw = np.frombuffer(zlib.decompress(chunks[1][1]), np.uint8).reshape(h, 1 + w * shape[2])
    assert (raw[:, 0] == 1).all()  # every row's filter type is Sub
    rows = raw[:, 1:].reshape(h, w, shape[2]).astype(np.int64)
    np.testing.assert_array_equal(np.cumsum(rows, axis=1) % 256, img)


def test_image_data_is_the_idat_of_encode():
    img = _image((9, 11, 4), 3)
    assert dict(_chunks(png.encode(img)))[b"IDAT"] == png.image_data(img)


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 2), np.uint8),
                                 np.zeros((4, 4, 4), np.float32), np.zeros((0, 4, 4), np.uint8)])
def test_what_is_not_an_rgb_or_rgba_byte_image_is_refused(bad):
    with pytest.raises(ExportError, match="uint8"):
        png.encode(bad)

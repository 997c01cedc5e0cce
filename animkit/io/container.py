"""glTF containers: ``.gltf`` JSON, binary ``.glb``, ``data:`` URIs and safe file resolution.

Nothing here trusts the input.  The JSON is parsed with :func:`json.loads` rejecting the
``NaN``/``Infinity`` literals Python would otherwise accept; a GLB is recognised by its magic
(not its extension) and its header and chunk lengths are checked against the bytes present;
external URIs must be relative, and after percent-decoding and following symlinks
(:func:`os.path.realpath`) they must stay inside the asset's folder, and name a regular file
(a FIFO, a device or a directory is refused without ever blocking on it).  ``data:`` URIs are
decoded with strict base64 (or percent-decoded, with a warning, when they do not say
``;base64``).  Every read is charged to a :class:`Budget` before it happens.  Bytes after a
GLB's declared length are ignored with a warning.
"""

from __future__ import annotations

import base64
import binascii
import json
import os
import re
import stat
import struct
import urllib.parse

from ..errors import GltfError

__all__ = ["Budget", "Container", "read_container", "read_file", "read_uri", "BUFFER_MIME_TYPES", "IMAGE_MIME_TYPES"]

GLB_MAGIC = b"glTF"
GLB_HEADER = struct.Struct("<4sII")
GLB_CHUNK_HEADER = struct.Struct("<II")
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

BUFFER_MIME_TYPES = frozenset({"application/octet-stream", "application/gltf-buffer"})
IMAGE_MIME_TYPES = frozenset({"image/png", "image/jpeg", "image/webp"})  # WebP: EXT_texture_webp

_DATA_URI = re.compile(r"data:([^,;]*)((?:;[^,;]*)*),(.*)", re.DOTALL)


class Budget:
    """Bytes the loader may still read or allocate (``max_bytes`` of :func:`animkit.load`).

    Parameters
    ----------
    max_bytes : int
        Total budget for file contents, decoded buffers, accessor arrays and image pixels.
    """

    def __init__(self, max_bytes: int):
        self.max_bytes = int(max_bytes)
        self.used = 0

    def charge(self, nbytes: int, pointer: str, what: str) -> None:
        """Reserve ``nbytes`` or raise ``SIZE_LIMIT_EXCEEDED`` before anything is allocated."""
        if nbytes < 0 or self.used + nbytes > self.max_bytes:
            raise GltfError("SIZE_LIMIT_EXCEEDED", pointer,
                            f"{what} needs {nbytes} bytes, {self.max_bytes - self.used} of the "
                            f"max_bytes={self.max_bytes} budget are left")
        self.used += nbytes


class Container:
    """The parsed top level of a glTF file.

    Attributes
    ----------
    document : dict
        The JSON document.
    glb_bin : bytes-like or None
        The GLB ``BIN`` chunk, ``None`` for ``.gltf`` files and GLBs without one.
    base_dir : str
        Real path of the folder external URIs resolve against (resolved on first use: files
        without external URIs never need it).
    is_glb : bool
    """

    __slots__ = ("document", "glb_bin", "is_glb", "_base_dir", "_path")

    def __init__(self, document: dict, glb_bin: memoryview | None, base_dir: str | None, is_glb: bool, *,
                 path: str | None = None):
        self.document = document
        self.glb_bin = glb_bin
        self.is_glb = is_glb
        self._base_dir = base_dir
        self._path = path  # base_dir is the real folder of this file when not given

    @property
    def base_dir(self) -> str:
        if self._base_dir is None:
            self._base_dir = os.path.dirname(os.path.realpath(self._path))
        return self._base_dir

    def __repr__(self) -> str:
        return f"Container(is_glb={self.is_glb}, base_dir={self.base_dir!r})"


def _reject_constant(name):
    raise ValueError(f"non-standard JSON literal {name}")


def parse_json(data: bytes) -> dict:
    """Parse glTF JSON bytes into a dict (``INVALID_JSON``/``TYPE_MISMATCH`` on failure)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise GltfError("INVALID_JSON", "", f"expected UTF-8 text: {exc}") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        document = json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise GltfError("INVALID_JSON", "", "JSON nested too deeply") from None
    except ValueError as exc:
        raise GltfError("INVALID_JSON", "", str(exc)) from None
    if not isinstance(document, dict):
        raise GltfError("TYPE_MISMATCH", "", f"expected a JSON object at the top level, found {type(document).__name__}")
    return document


def _parse_glb(data: bytes, warn=None) -> tuple[dict, memoryview | None]:
    if len(data) < GLB_HEADER.size:
        raise GltfError("GLB_UNEXPECTED_END_OF_HEADER", "", f"GLB header needs 12 bytes, found {len(data)}")
    _, version, length = GLB_HEADER.unpack_from(data, 0)
    if version != 2:
        raise GltfError("GLB_UNSUPPORTED_VERSION", "", f"expected GLB version 2, found {version}")
    if length < len(data) and length >= GLB_HEADER.size and warn is not None:
        # viewers read the declared length and ignore padding a writer left after it
        warn(f"{len(data) - length} byte(s) after the GLB's declared length {length} ignored", "GLB_TRAILING_BYTES", "")
    elif length != len(data):
        raise GltfError("GLB_LENGTH_MISMATCH", "", f"header says {length} bytes, file has {len(data)}")
    chunks = []
    offset = GLB_HEADER.size
    while offset < length:
        if offset + GLB_CHUNK_HEADER.size > length:
            raise GltfError("GLB_UNEXPECTED_END_OF_CHUNK_HEADER", "",
                            f"chunk header at byte {offset} runs past the end ({length} bytes)")
        chunk_length, chunk_type = GLB_CHUNK_HEADER.unpack_from(data, offset)
        start = offset + GLB_CHUNK_HEADER.size
        if start + chunk_length > length:
            raise GltfError("GLB_CHUNK_TOO_BIG", "",
                            f"chunk at byte {offset} declares {chunk_length} bytes, only {length - start} remain")
        chunks.append((chunk_type, memoryview(data)[start:start + chunk_length]))  # no copy of the BIN chunk
        # Chunks start on 4-byte boundaries; a sloppy writer's unpadded length still parses.
        offset = start + chunk_length + (-chunk_length % 4)
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise GltfError("GLB_UNEXPECTED_FIRST_CHUNK", "", "expected the JSON chunk first")
    binary = chunks[1][1] if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN else None
    return parse_json(bytes(chunks[0][1])), binary


def read_file(path: str, budget: Budget, pointer: str, name: str) -> bytes:
    """The bytes of a regular file, its size charged to ``budget`` first.

    Opened without blocking (``O_NONBLOCK``) and checked with ``fstat`` before reading: a FIFO,
    a device such as ``/dev/zero``, a socket or a directory is refused (``FILE_NOT_REGULAR``)
    instead of read forever.

    Raises
    ------
    GltfError
        ``FILE_NOT_FOUND`` (at ``pointer``) when it cannot be opened or read, ``FILE_NOT_REGULAR``,
        ``SIZE_LIMIT_EXCEEDED``.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise GltfError("FILE_NOT_FOUND", pointer, f"cannot read {name!r}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise GltfError("FILE_NOT_REGULAR", pointer, f"{name!r} is not a regular file (a FIFO, device, socket or "
                                                         "directory); refused")
        budget.charge(info.st_size, pointer, f"file {name!r}")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            return fh.read(info.st_size)
    except OSError as exc:
        raise GltfError("FILE_NOT_FOUND", pointer, f"cannot read {name!r}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def read_container(path: str, budget: Budget, warn=None) -> Container:
    """Read a ``.gltf`` or ``.glb`` file (told apart by the GLB magic, not the extension).

    Parameters
    ----------
    path : str or os.PathLike
    budget : Budget
        Charged with the file size before the file is read.
    warn : callable, optional
        ``warn(message, code, pointer)`` for repaired input (bytes after a GLB's declared
        length); without it that is an error.

    Returns
    -------
    Container
    """
    path = os.fspath(path)
    data = read_file(path, budget, "", path)
    if data[:4] == GLB_MAGIC:
        document, binary = _parse_glb(data, warn)
        return Container(document, binary, None, True, path=path)
    looks_binary = path.lower().endswith(".glb") or b"\x00" in data[:16]
    if looks_binary and data.lstrip(b" \t\r\n\xef\xbb\xbf")[:1] != b"{":
        raise GltfError("GLB_INVALID_MAGIC", "", f"expected the GLB magic b'glTF' or JSON text, found {data[:4]!r}")
    return Container(parse_json(data), None, None, False, path=path)


def _decode_data_uri(uri: str, pointer: str, mime_types: frozenset, budget: Budget, warn=None) -> tuple[bytes, str]:
    match = _DATA_URI.fullmatch(uri)
    if match is None:
        raise GltfError("INVALID_URI", pointer, "expected a base64 data: URI")
    mime, params, payload = match.groups()
    if mime not in mime_types:
        raise GltfError("INVALID_URI", pointer, f"expected a data: URI of type {sorted(mime_types)}, found {mime!r}")
    if not params.endswith(";base64"):
        if warn is None:
            raise GltfError("INVALID_URI", pointer, "data: URIs must be base64-encoded (';base64,')")
        # RFC 2397's default encoding: the payload is the bytes themselves, percent-encoded
        warn("data: URI without ';base64' percent-decoded (RFC 2397)", "DATA_URI_NOT_BASE64", pointer)
        budget.charge(len(payload), pointer, "data: URI")
        return urllib.parse.unquote_to_bytes(payload), mime
    budget.charge(len(payload) * 3 // 4, pointer, "data: URI")
    try:
        return base64.b64decode(payload, validate=True), mime
    except (binascii.Error, ValueError) as exc:
        raise GltfError("INVALID_URI", pointer, f"invalid base64 in data: URI: {exc}") from None


def resolve_path(uri: str, base_dir: str, pointer: str) -> str:
    """Real path of a relative URI, refused (``INVALID_URI``) unless it stays in ``base_dir``."""
    if "\x00" in uri or "\\" in uri:
        raise GltfError("INVALID_URI", pointer, f"URI {uri!r} contains a NUL or backslash")
    parts = urllib.parse.urlsplit(uri)
    if parts.scheme or parts.netloc:
        raise GltfError("INVALID_URI", pointer, f"only relative URIs and data: URIs are allowed, found {uri!r}")
    relative = urllib.parse.unquote(parts.path, errors="strict")
    if not relative or relative.startswith("/") or os.path.isabs(relative) or "\x00" in relative:
        raise GltfError("INVALID_URI", pointer, f"URI {uri!r} is absolute or empty")
    target = os.path.realpath(os.path.join(base_dir, relative))
    if os.path.commonpath([target, base_dir]) != base_dir:
        raise GltfError("INVALID_URI", pointer,
                        f"URI {uri!r} resolves outside the asset's folder (refused for security)")
    return target


def read_uri(uri: str, base_dir: str, pointer: str, mime_types: frozenset, budget: Budget,
             warn=None) -> tuple[bytes, str | None]:
    """Bytes behind a buffer or image URI, and the data: URI's MIME type (``None`` for files).

    ``warn(message, code, pointer)`` is told of a data: URI without ``;base64`` (percent-decoded);
    without it, such a URI is an error.

    Raises
    ------
    GltfError
        ``INVALID_URI`` for a bad or unsafe URI, ``FILE_NOT_FOUND`` when the file cannot be read,
        ``FILE_NOT_REGULAR`` for a FIFO, device or directory, ``SIZE_LIMIT_EXCEEDED`` when it
        does not fit the budget.
    """
    if uri.startswith("data:"):
        return _decode_data_uri(uri, pointer, mime_types, budget, warn)
    try:
        target = resolve_path(uri, base_dir, pointer)
    except UnicodeDecodeError:
        raise GltfError("INVALID_URI", pointer, f"URI {uri!r} has invalid percent-encoding") from None
    return read_file(target, budget, pointer, uri), None

"""Typed, range-checked reads of glTF JSON fields.

The document is worked on as the plain ``dict`` that :func:`json.loads` returns, so every field
is checked here before use: wrong JSON types, values out of range, unknown enum values and
indices that point past the end of their array all become :class:`~animkit.errors.GltfError`
with the JSON pointer of the field.

Codes follow the glTF-Validator: ``TYPE_MISMATCH``, ``UNDEFINED_PROPERTY`` (a required field
is missing), ``VALUE_NOT_IN_RANGE``, ``VALUE_NOT_IN_LIST``, ``INVALID_INDEX``.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ..errors import GltfError

__all__ = [
    "MISSING",
    "child",
    "get_obj",
    "get_list",
    "get_int",
    "as_index",
    "get_index",
    "get_index_list",
    "get_indices",
    "get_number",
    "get_str",
    "get_bool",
    "get_number_list",
    "get_numbers",
    "get_enum",
]

_FLOAT_MAX = sys.float_info.max

#: Sentinel default meaning "this property is required".
MISSING = object()

_JSON_TYPE_NAMES = {dict: "object", list: "array", str: "string", bool: "boolean", int: "integer",
                    float: "number", type(None): "null"}


def child(pointer: str, key) -> str:
    """JSON pointer of ``key`` below ``pointer`` (RFC 6901 escaping of ``~`` and ``/``)."""
    key = str(key)
    if "~" in key or "/" in key:
        key = key.replace("~", "~0").replace("/", "~1")
    return f"{pointer}/{key}"


def _found(value) -> str:
    return _JSON_TYPE_NAMES.get(type(value), type(value).__name__)


def _raw(obj: dict, key: str, pointer: str, default):
    if key in obj:
        return obj[key]
    if default is MISSING:
        raise GltfError("UNDEFINED_PROPERTY", child(pointer, key), f"required property {key!r} is missing")
    return default


def get_obj(obj: dict, key: str, pointer: str, default=None):
    """An object-valued field: ``dict`` or ``default`` when absent."""
    if key not in obj and default is not MISSING:
        return default
    value = _raw(obj, key, pointer, default)
    if not isinstance(value, dict):
        raise GltfError("TYPE_MISMATCH", child(pointer, key), f"expected an object, found {_found(value)}")
    return value


def get_list(obj: dict, key: str, pointer: str, default=(), *, min_items: int = 0):
    """An array-valued field: ``list`` or ``list(default)`` when absent."""
    if key not in obj:
        if default is MISSING:
            _raw(obj, key, pointer, default)
        return list(default)
    value = obj[key]
    if not isinstance(value, list):
        raise GltfError("TYPE_MISMATCH", child(pointer, key), f"expected an array, found {_found(value)}")
    if len(value) < min_items:
        raise GltfError("EMPTY_ENTITY" if min_items == 1 else "ARRAY_LENGTH_NOT_IN_LIST",
                        child(pointer, key), f"expected at least {min_items} items, found {len(value)}")
    return value


def _as_int(value, pointer: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GltfError("TYPE_MISMATCH", pointer, f"expected an integer, found {_found(value)}")
    if isinstance(value, float):
        if not value.is_integer():
            raise GltfError("TYPE_MISMATCH", pointer, f"expected an integer, found {value!r}")
        value = int(value)
    return value


def get_int(obj: dict, key: str, pointer: str, default=MISSING, *, minimum=None, maximum=None):
    """An integer field (``1.0`` is accepted as ``1``), checked against ``[minimum, maximum]``."""
    if key not in obj:
        if default is not MISSING:
            return default
        _raw(obj, key, pointer, default)
    value = obj[key]
    if type(value) is int and (minimum is None or value >= minimum) and (maximum is None or value <= maximum):
        return value
    ptr = child(pointer, key)
    value = _as_int(value, ptr)
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise GltfError("VALUE_NOT_IN_RANGE", ptr,
                        f"expected an integer in [{minimum}, {maximum}], found {value}")
    return value


def as_index(value, pointer: str, count: int, what: str) -> int:
    """Check that ``value`` (found at ``pointer``) is an index into an array of ``count`` items."""
    value = _as_int(value, pointer)
    if not 0 <= value < count:
        raise GltfError("INVALID_INDEX", pointer, f"expected an index into {what} (0..{count - 1}), found {value}")
    return value


def get_index(obj: dict, key: str, pointer: str, count: int, what: str, default=None):
    """An index field into a top-level array of ``count`` items (``what`` names it for messages)."""
    if key not in obj:
        if default is not MISSING:
            return default
        _raw(obj, key, pointer, default)
    value = obj[key]
    if type(value) is int and 0 <= value < count:  # the common case, without building a pointer
        return value
    return as_index(value, child(pointer, key), count, what)


def get_index_list(obj: dict, key: str, pointer: str, count: int, what: str, default=(), *,
                   min_items: int = 0) -> list:
    """An array of indices into an array of ``count`` items, checked, as a list of int."""
    items = get_list(obj, key, pointer, default, min_items=min_items)
    if all(type(v) is int and 0 <= v < count for v in items):
        return items
    ptr = child(pointer, key)
    return [as_index(v, child(ptr, k), count, what) for k, v in enumerate(items)]


def get_indices(obj: dict, key: str, pointer: str, count: int, what: str, default=(), *, min_items: int = 0):
    """An array of indices into an array of ``count`` items, as an int64 array."""
    return np.array(get_index_list(obj, key, pointer, count, what, default, min_items=min_items), dtype=np.int64)


def get_number(obj: dict, key: str, pointer: str, default=MISSING, *, minimum=None, maximum=None,
               exclusive_minimum=None):
    """A finite number field checked against its range."""
    if key not in obj and default is not MISSING:
        return default
    ptr = child(pointer, key)
    value = _raw(obj, key, pointer, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GltfError("TYPE_MISMATCH", ptr, f"expected a number, found {_found(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise GltfError("VALUE_NOT_IN_RANGE", ptr, f"expected a finite number, found {value}")
    if ((minimum is not None and value < minimum) or (maximum is not None and value > maximum)
            or (exclusive_minimum is not None and value <= exclusive_minimum)):
        low = f"({exclusive_minimum}" if exclusive_minimum is not None else f"[{minimum}"
        raise GltfError("VALUE_NOT_IN_RANGE", ptr, f"expected a number in {low}, {maximum}], found {value}")
    return value


def get_str(obj: dict, key: str, pointer: str, default=MISSING):
    """A string field."""
    if key not in obj and default is not MISSING:
        return default
    value = _raw(obj, key, pointer, default)
    if not isinstance(value, str):
        raise GltfError("TYPE_MISMATCH", child(pointer, key), f"expected a string, found {_found(value)}")
    return value


def get_bool(obj: dict, key: str, pointer: str, default=MISSING):
    """A boolean field."""
    if key not in obj and default is not MISSING:
        return default
    value = _raw(obj, key, pointer, default)
    if not isinstance(value, bool):
        raise GltfError("TYPE_MISMATCH", child(pointer, key), f"expected a boolean, found {_found(value)}")
    return value


def get_number_list(obj: dict, key: str, pointer: str, length: int, default=MISSING, *, minimum=None,
                    maximum=None) -> list:
    """A fixed-length array of finite numbers, checked, as the JSON list itself (or ``default``)."""
    if key not in obj and default is not MISSING:
        return default
    value = _raw(obj, key, pointer, default)
    # The common case in one pass: numbers only (type(), so no bools), finite and in range
    # (NaN fails every comparison, infinities fail the +-float max bounds).
    if type(value) is list and len(value) == length:
        lo = -_FLOAT_MAX if minimum is None else minimum
        hi = _FLOAT_MAX if maximum is None else maximum
        for v in value:
            if (type(v) is not float and type(v) is not int) or not lo <= v <= hi:
                break
        else:
            return value
    # Plain Python checks: these arrays are short (3, 4 or 16 numbers) and numpy's per-call
    # overhead would dominate.  type() (not isinstance) keeps booleans out.
    if type(value) is not list or any(type(v) is not int and type(v) is not float for v in value):
        raise GltfError("TYPE_MISMATCH", child(pointer, key),
                        f"expected an array of {length} numbers, found {_found(value)}")
    if len(value) != length:
        raise GltfError("ARRAY_LENGTH_NOT_IN_LIST", child(pointer, key),
                        f"expected {length} numbers, found {len(value)}")
    for v in value:
        if not math.isfinite(v):
            raise GltfError("VALUE_NOT_IN_RANGE", child(pointer, key), "expected finite numbers")
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            raise GltfError("VALUE_NOT_IN_RANGE", child(pointer, key),
                            f"expected numbers in [{minimum}, {maximum}], found {value}")
    return value


def get_numbers(obj: dict, key: str, pointer: str, length: int, default=MISSING, *, minimum=None,
                maximum=None) -> np.ndarray:
    """A fixed-length array of finite numbers as a float64 array of shape ``(length,)``."""
    return np.array(get_number_list(obj, key, pointer, length, default, minimum=minimum, maximum=maximum),
                    dtype=np.float64)


def get_enum(obj: dict, key: str, pointer: str, allowed, default=MISSING):
    """A field whose value must be one of ``allowed`` (strings or integers)."""
    if key not in obj:
        if default is not MISSING:
            return default
        _raw(obj, key, pointer, default)
    value = obj[key]
    if (type(value) is str or type(value) is int) and value in allowed:
        return value
    raise GltfError("VALUE_NOT_IN_LIST", child(pointer, key), f"expected one of {sorted(allowed)}, found {value!r}")

"""What crosses between the grader and the student's process: plain data only, as JSON, never pickle.

The grader sends a student's function its inputs and gets back its result; both are encoded by
:func:`encode` and rebuilt by :func:`decode`, which makes nothing but

* ``None``, ``Ellipsis``, bools, ints, floats (NaN and infinities included), strings;
* lists, tuples and dicts with string keys, of the above;
* NumPy arrays and scalars of bool, integer and float dtypes (shape and dtype kept; their bytes, little-endian,
  in base64: encoded and decoded in time and memory proportional to their size);
* NumPy ``Generator`` objects (their bit generator's state), so a test can hand over a seeded rng.

So an object the student's code returns cannot carry behaviour into the grader (an ``__eq__``
that is always true, say): the grader gets fresh arrays and numbers built from the values.
Anything else is refused with :class:`WireError`, and so is a message longer than :data:`MAX_BYTES`.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
from typing import Any

import numpy as np

DTYPES = {
    "bool",
    "int8",
    "int16",
    "int32",
    "int64",
    "uint8",
    "uint16",
    "uint32",
    "uint64",
    "float16",
    "float32",
    "float64",
}
MAX_BYTES = 16 * 1024 * 1024
"""The largest message either side accepts: an answer is numbers, not a data set (the largest test's reply, an
array of 200,000 numbers, is 2 MB)."""
MAX_DEPTH = 20


MESSAGE_LIMIT = 300
"""Characters of a student's exception message passed on to the report (one line)."""
TEST_LIMIT = 1200
"""Characters of a failed test's message in the report: room for the expected and the got array of a 3 x 3 answer
side by side (a student's own exception message inside it is cut to :data:`MESSAGE_LIMIT` where it is raised)."""


def one_line(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` on one line, without control characters, at most ``limit`` characters."""
    flat = " ".join("".join(ch if ch.isprintable() else " " for ch in str(text)).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


class WireError(ValueError):
    """A value that is not plain data, or a message that is not a valid encoding of one."""


def encode(value: Any) -> str:
    """``value`` as one line of JSON (raises :class:`WireError` for anything but plain data)."""
    return json.dumps(_to_json(value, 0), allow_nan=False, separators=(",", ":"))


def decode(text: str | bytes) -> Any:
    """The value :func:`encode` encoded, built from plain types only."""
    if len(text) > MAX_BYTES:
        raise WireError(f"a message of {len(text)} bytes is larger than {MAX_BYTES}")
    try:
        raw = json.loads(text)
    except (ValueError, RecursionError) as err:
        raise WireError(f"not a valid message ({type(err).__name__})") from None
    return _from_json(raw, 0)


def _float(x: float) -> Any:
    return x if math.isfinite(x) else {"$float": repr(x)}


def _to_json(v: Any, depth: int) -> Any:
    if depth > MAX_DEPTH:
        raise WireError("the value is nested too deeply")
    if v is None or type(v) in (str, bool, int):
        return v
    if type(v) is float:
        return _float(v)
    if v is Ellipsis:
        return {"$ellipsis": True}
    if isinstance(v, np.generic):
        return {"$scalar": _array(np.asarray(v))}
    if isinstance(v, np.ndarray):
        return {"$array": _array(np.asarray(v))}
    if type(v) in (list, tuple):
        items = [_to_json(x, depth + 1) for x in v]
        return items if type(v) is list else {"$tuple": items}
    if type(v) is dict:
        if not all(type(k) is str for k in v):
            raise WireError("a dict with keys other than strings is not plain data")
        return {"$dict": {k: _to_json(x, depth + 1) for k, x in v.items()}}
    if type(v) is np.random.Generator:
        return {"$generator": v.bit_generator.state}
    raise WireError(f"a {type(v).__module__}.{type(v).__qualname__} is not plain data (numbers, arrays, strings)")


def _array(a: np.ndarray) -> dict:
    if a.dtype.name not in DTYPES:
        raise WireError(f"an array of dtype {a.dtype} is not plain data (bool, integer or float arrays only)")
    data = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes()
    return {"dtype": a.dtype.name, "shape": list(a.shape), "bytes": base64.b64encode(data).decode("ascii")}


def _from_json(v: Any, depth: int) -> Any:
    if depth > MAX_DEPTH:
        raise WireError("the message is nested too deeply")
    if v is None or type(v) in (str, bool, int, float):
        return v
    if type(v) is list:
        return [_from_json(x, depth + 1) for x in v]
    if type(v) is not dict or len(v) != 1:
        raise WireError("not a valid message (an unknown object)")
    ((tag, body),) = v.items()
    if tag == "$ellipsis" and body is True:
        return Ellipsis
    if tag == "$float" and body in ("nan", "inf", "-inf"):
        return float(body)
    if tag == "$tuple" and type(body) is list:
        return tuple(_from_json(x, depth + 1) for x in body)
    if tag == "$dict" and type(body) is dict:
        return {str(k): _from_json(x, depth + 1) for k, x in body.items()}
    if tag in ("$array", "$scalar") and type(body) is dict:
        a = _build_array(body)
        return a[()] if tag == "$scalar" else a
    if tag == "$generator" and type(body) is dict:
        return _build_generator(body)
    raise WireError(f"not a valid message (unknown tag {tag!r})")


def _build_array(body: dict) -> np.ndarray:
    dtype, shape, data = body.get("dtype"), body.get("shape"), body.get("bytes")
    if dtype not in DTYPES or type(shape) is not list or type(data) is not str or len(body) != 3:
        raise WireError("not a valid array")
    if len(shape) > 32 or not all(type(n) is int and n >= 0 for n in shape):
        raise WireError("not a valid array (its shape is not a list of sizes)")
    kind = np.dtype(dtype).newbyteorder("<")
    if 4 * ((math.prod(shape) * kind.itemsize + 2) // 3) != len(data):  # checked before anything is decoded
        raise WireError("not a valid array (its shape does not match its data)")
    try:
        raw = base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        raise WireError("not a valid array (its data are not base64)") from None
    values = np.frombuffer(raw, dtype=np.uint8) != 0 if dtype == "bool" else np.frombuffer(raw, dtype=kind)
    return values.astype(dtype).reshape(shape)


def _build_generator(state: dict) -> np.random.Generator:
    bit_generators = {"PCG64": np.random.PCG64, "PCG64DXSM": np.random.PCG64DXSM, "Philox": np.random.Philox}
    kind = bit_generators.get(state.get("bit_generator"))
    if kind is None:
        raise WireError(f"not a valid generator ({state.get('bit_generator')!r})")
    bit_generator = kind()
    try:
        bit_generator.state = state
    except (ValueError, TypeError, KeyError) as err:
        raise WireError(f"not a valid generator state ({err})") from None
    return np.random.Generator(bit_generator)

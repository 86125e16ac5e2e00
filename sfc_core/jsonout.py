"""JSON straight from numpy arrays, for run documents of millions of entries.

``write_json`` streams a document (dicts, lists, scalars and numpy arrays) to a binary
file: each big integer array is printed as a JSON number list by one compiled pass into a
byte buffer (``int_array_json``) and spliced in as a raw fragment (``msgspec.Raw``); the
rest goes through msgspec.  No Python list of a million ints is ever made.  What it writes
parses to the very values ``json.dumps`` gives for the same document with ``.tolist()``
arrays (tests/cli/test_json_output.py).
"""

from __future__ import annotations

from typing import IO, Any

import msgspec
import numba as nb
import numpy as np

# Below this many entries ``tolist`` and msgspec are as quick and load no machine code (a
# small run interprets its kernels: app.cli.startup).
RAW_FROM = 4096


_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), np.uint8)
_TENS = np.array([10**k for k in range(1, 20)], np.uint64)  # a digit count by comparison
NATIVE = (np.int8, np.int16, np.int32, np.int64)  # printed as they are; others as int64


@nb.njit(cache=True, error_model="numpy")
def _ints_into(flat, width, out, pairs, tens):
    """``flat`` as a JSON list into ``out`` (uint8, big enough); rows of ``width`` numbers as
    nested lists when ``width`` > 0.  Returns the bytes written.  Two digits per division,
    from the ``pairs`` table: the division is most of the cost."""
    pos = 0
    out[pos] = 91  # [
    pos += 1
    n = len(flat)
    col = 0
    hundred = np.uint64(100)
    for i in range(n):
        if i:
            out[pos] = 44  # ,
            pos += 1
        if width:
            if col == 0:
                out[pos] = 91
                pos += 1
            col += 1
        v = np.int64(flat[i])
        if v < 0:
            out[pos] = 45  # -
            pos += 1
            u = np.uint64(-v)
        else:
            u = np.uint64(v)
        digits = 1
        while digits < 20 and u >= tens[digits - 1]:
            digits += 1
        end = pos + digits
        while u >= hundred:
            q = u // hundred
            r = 2 * (u - q * hundred)
            end -= 2
            out[end] = pairs[r]
            out[end + 1] = pairs[r + 1]
            u = q
        if u >= 10:
            r = 2 * u
            out[pos] = pairs[r]
            out[pos + 1] = pairs[r + 1]
        else:
            out[pos] = np.uint8(48 + u)
        pos += digits
        if width and col == width:
            out[pos] = 93  # ] closes the row
            pos += 1
            col = 0
    out[pos] = 93
    return pos + 1


def _printable(a: Any) -> bool:
    return (isinstance(a, np.ndarray) and a.ndim in (1, 2) and a.dtype.kind in "iu"
            and a.dtype != np.uint64)


def int_array_json(a: np.ndarray) -> memoryview:
    """A 1D or 2D integer array as the JSON text of ``a.tolist()`` (a view of a fresh
    buffer: no copy of a hundred megabytes)."""
    a = np.asarray(a)
    if not _printable(a):
        raise TypeError(f"int_array_json: a 1D or 2D integer array, not {a.dtype} {a.shape}")
    if a.size == 0:
        return memoryview(msgspec.json.encode(a.tolist()))
    width = a.shape[1] if a.ndim == 2 else 0
    top = max(-int(a.min()), int(a.max()))
    per = len(str(top)) + 2  # digits, sign, comma
    native = a.dtype.type in NATIVE
    flat = np.ascontiguousarray(a, dtype=a.dtype if native else np.int64).reshape(-1)
    out = np.empty(len(flat) * per + 2 * len(flat) // max(width, 1) + 4, np.uint8)
    return memoryview(out[: _ints_into(flat, width, out, _PAIRS, _TENS)].data)


def _hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.size >= RAW_FROM and _printable(obj):
            return msgspec.Raw(int_array_json(obj))
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON: {type(obj).__name__}")


def encode(value: Any) -> bytes:
    """One value as compact JSON bytes, numpy arrays and scalars included."""
    return msgspec.json.encode(value, enc_hook=_hook)


def write_json(doc: Any, out: IO[bytes]) -> None:
    """``doc`` as compact JSON on ``out``, one key at a time so that the big arrays' text
    is never all held at once."""
    if isinstance(doc, dict):
        out.write(b"{")
        for i, (key, value) in enumerate(doc.items()):
            out.write(b"," * bool(i) + msgspec.json.encode(str(key)) + b":")
            write_json(value, out)
        out.write(b"}")
    elif isinstance(doc, list) and any(isinstance(v, dict) for v in doc):
        out.write(b"[")
        for i, value in enumerate(doc):
            out.write(b"," * bool(i))
            write_json(value, out)
        out.write(b"]")
    elif _printable(doc) and doc.size >= RAW_FROM:
        out.write(int_array_json(doc))  # straight from the buffer, not copied into another
    else:
        out.write(encode(doc))

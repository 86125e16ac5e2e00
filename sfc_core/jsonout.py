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

from .kernels.counts import INTERPRETED


# Below this many entries ``tolist`` and msgspec are as quick and load no machine code (a
# small run interprets its kernels: app.cli.startup).
RAW_FROM = 4096


_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), np.uint8)
_TENS = np.array([10**k for k in range(1, 20)], np.uint64)  # a digit count by comparison
NATIVE = (np.int8, np.int16, np.int32, np.int64)  # printed as they are; others as int64


@nb.njit(cache=True, error_model="numpy")
def _ints_into(flat, index, width, out, pairs, tens):
    """``flat`` as a JSON list into ``out`` (uint8, big enough), as rows of ``width``
    numbers (nested lists) when ``width`` > 0; with a non-empty ``index``, row ``index[r]``
    as row r (a gather, never materialised).  Returns the bytes written.  Two digits per
    division, from the ``pairs`` table: the division is most of the cost."""
    w = max(width, 1)
    gather = len(index) > 0
    rows = len(index) if gather else len(flat) // w
    hundred = np.uint64(100)
    pos = 0
    out[pos] = 91  # [
    pos += 1
    for r in range(rows):
        if r:
            out[pos] = 44  # ,
            pos += 1
        if width:
            out[pos] = 91
            pos += 1
        base = (np.int64(index[r]) if gather else np.int64(r)) * w
        for c in range(w):
            if c:
                out[pos] = 44
                pos += 1
            v = np.int64(flat[base + c])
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
                k = 2 * (u - q * hundred)
                end -= 2
                out[end] = pairs[k]
                out[end + 1] = pairs[k + 1]
                u = q
            if u >= 10:
                k = 2 * u
                out[pos] = pairs[k]
                out[pos + 1] = pairs[k + 1]
            else:
                out[pos] = np.uint8(48 + u)
            pos += digits
        if width:
            out[pos] = 93  # ]
            pos += 1
    out[pos] = 93
    return pos + 1


_NO_INDEX = np.empty(0, np.int32)


class Gather:
    """Rows ``table[index]`` for ``write_json`` to print without building them (the run
    document's ``cells_of_path``: two million rows at a million cells)."""

    def __init__(self, table: np.ndarray, index: np.ndarray) -> None:
        self.table = np.asarray(table)
        self.index = np.asarray(index)

    def tolist(self) -> list:
        return self.table[self.index].tolist()


class Scratch:
    """One output buffer reused from array to array: fresh memory is paid for in page
    faults (on this machine they cost more than printing the digits)."""

    def __init__(self) -> None:
        self.buf = np.empty(0, np.uint8)

    def take(self, size: int) -> np.ndarray:
        if len(self.buf) < size:
            self.buf = np.empty(max(size, 2 * len(self.buf)), np.uint8)
        return self.buf


def _printable(a: Any) -> bool:
    if isinstance(a, Gather):
        return _printable(a.table) and a.index.ndim == 1 and a.index.dtype.kind in "iu"
    return (isinstance(a, np.ndarray) and a.ndim in (1, 2) and a.dtype.kind in "iu"
            and a.dtype != np.uint64)


def _size(a: np.ndarray | Gather) -> int:
    if isinstance(a, Gather):
        return a.index.size * (a.table.shape[1] if a.table.ndim == 2 else 1)
    return a.size


def int_array_json(a: np.ndarray | Gather, scratch: Scratch | None = None) -> memoryview:
    """A 1D or 2D integer array (or the rows of a ``Gather``) as the JSON text of its
    ``tolist()``: a view of a buffer, ``scratch``'s when given (valid until its next use)."""
    if not isinstance(a, Gather):
        a = np.asarray(a)
    if not _printable(a):
        raise TypeError(f"int_array_json: a 1D or 2D integer array, not {a!r:.80}")
    table, index = (a.table, a.index) if isinstance(a, Gather) else (a, _NO_INDEX)
    if _size(a) == 0 or table.size == 0 or INTERPRETED:  # interpreted: msgspec's
        return memoryview(msgspec.json.encode(a.tolist()))
    width = table.shape[1] if table.ndim == 2 else 0
    top = max(-int(table.min()), int(table.max()))
    per = len(str(top)) + 2  # digits, sign, comma
    native = table.dtype.type in NATIVE
    flat = np.ascontiguousarray(table, dtype=table.dtype if native else np.int64).reshape(-1)
    if len(index):
        index = np.ascontiguousarray(index, dtype=np.int32 if index.dtype.itemsize <= 4
                                     else np.int64)
        if int(index.min()) < 0 or int(index.max()) >= len(table):
            raise IndexError("int_array_json: a Gather's index is outside its table")
    size = _size(a) * per + 2 * (len(index) if len(index) else len(flat) // max(width, 1)) + 4
    out = scratch.take(size) if scratch is not None else np.empty(size, np.uint8)
    return memoryview(out[: _ints_into(flat, index, width, out, _PAIRS, _TENS)].data)


def _hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray | Gather):
        if _size(obj) >= RAW_FROM and _printable(obj):
            return msgspec.Raw(bytes(int_array_json(obj)))
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON: {type(obj).__name__}")


def encode(value: Any) -> bytes:
    """One value as compact JSON bytes, numpy arrays and scalars included."""
    return msgspec.json.encode(value, enc_hook=_hook)


def write_json(doc: Any, out: IO[bytes], scratch: Scratch | None = None) -> None:
    """``doc`` as compact JSON on ``out``, one key at a time so that the big arrays' text
    is never all held at once, each printed into one reused buffer."""
    scratch = Scratch() if scratch is None else scratch
    if isinstance(doc, dict):
        out.write(b"{")
        for i, (key, value) in enumerate(doc.items()):
            out.write(b"," * bool(i) + msgspec.json.encode(str(key)) + b":")
            write_json(value, out, scratch)
        out.write(b"}")
    elif isinstance(doc, list) and any(isinstance(v, dict) for v in doc):
        out.write(b"[")
        for i, value in enumerate(doc):
            out.write(b"," * bool(i))
            write_json(value, out, scratch)
        out.write(b"]")
    elif _printable(doc) and _size(doc) >= RAW_FROM:
        out.write(int_array_json(doc, scratch))  # written before the buffer is reused
    else:
        out.write(encode(doc))

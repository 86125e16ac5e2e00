"""PNG encoders: the palette PNG of the cell texture and the truecolour PNG of a picture."""

from __future__ import annotations

import struct
import zlib

import numpy as np


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def encode_indexed_png(index: np.ndarray, palette: np.ndarray, level: int = 6,
                       alpha: bytes | None = None) -> bytes:
    """An 8-bit palette PNG of ``index`` (H, W) uint8, row 0 first.  Rows equal to the row
    above use the "Up" filter (all zeros), which makes upsampled images nearly free to
    compress.  Exact colours, no smearing, ~10x faster than a generic RGB encoder.
    ``alpha``: one opacity byte per palette entry (a tRNS chunk), for overlays."""
    h, w = index.shape
    raw = np.zeros((h, w + 1), np.uint8)
    same = np.zeros(h, bool)
    if h > 1:
        same[1:] = (index[1:] == index[:-1]).all(axis=1)
    raw[:, 0] = np.where(same, 2, 0)
    raw[~same, 1:] = index[~same]
    header = struct.pack(">IIBBBBB", w, h, 8, 3, 0, 0, 0)
    return b"".join([
        b"\x89PNG\r\n\x1a\n",
        _chunk(b"IHDR", header),
        _chunk(b"PLTE", np.ascontiguousarray(palette, np.uint8).tobytes()),
        _chunk(b"tRNS", alpha) if alpha is not None else b"",
        _chunk(b"IDAT", zlib.compress(raw.tobytes(), level)),
        _chunk(b"IEND", b""),
    ])


def encode_rgba_png(rgba: np.ndarray) -> bytes:
    """A truecolour (RGB or RGBA) PNG, for the canvas picture."""
    img = np.ascontiguousarray(rgba, np.uint8)
    h, w, c = img.shape
    raw = np.zeros((h, w * c + 1), np.uint8)
    raw[:, 1:] = img.reshape(h, w * c)
    colour_type = 6 if c == 4 else 2
    return b"".join([
        b"\x89PNG\r\n\x1a\n",
        _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)),
        _chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)),
        _chunk(b"IEND", b""),
    ])

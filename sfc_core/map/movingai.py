"""MovingAI ``.map`` files: the header (and the size it announces), the rows, and placing the
map on a curve's grid."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .files import read_text

MOVINGAI_BLOCKED = "@OTW"
MOVINGAI_FREE = ".GS"
MAX_MAP_BYTES = 32 << 20  # a MovingAI .map: 4096 x 4096 cells are 16.8 MB
MAX_MAP_CELLS = 4096 * 4096  # the largest map a header may announce


def _movingai_header(lines: Sequence[str]) -> tuple[int, int, int]:
    """(height, width, the 'map' line's number) of a MovingAI header; ValueError as
    ``parse_movingai`` words it."""
    header: dict[str, str] = {}
    for lineno, line in enumerate(lines, 1):
        words = line.split()
        if words == ["map"]:
            break
        if not words:
            continue
        if len(words) != 2 or words[0] not in ("type", "height", "width"):
            # what was found is not echoed: the file may be one that is not the user's
            raise ValueError(
                f"line {lineno}: expected a 'type', 'height', 'width' or 'map' line;"
                " not a MovingAI map header"
            )
        header[words[0]] = words[1]
    else:
        raise ValueError("no 'map' line: not a MovingAI map header")
    dims = {}
    for key in ("height", "width"):
        value = header.get(key)
        if value is None:
            raise ValueError(f"header: no '{key}' line")
        if not value.isdigit() or int(value) == 0:
            raise ValueError(f"header: {key} must be a positive integer")
        dims[key] = int(value)
    height, width = dims["height"], dims["width"]
    if height * width > MAX_MAP_CELLS:  # refused from the header, before any allocation
        raise ValueError(f"header: {width} x {height} cells is over the limit of "
                         f"{MAX_MAP_CELLS:,} (4096 x 4096)")
    return height, width, lineno


def movingai_size(text: str) -> tuple[int, int]:
    """(height, width) of a ``.map`` from its header alone, without reading its rows."""
    head = text[:1 << 16]
    lines = head.splitlines()
    if len(head) < len(text):
        lines = lines[:-1]  # the last line of the prefix may be cut short
    try:
        height, width, _ = _movingai_header(lines)
    except ValueError:  # a header longer than the prefix: read it all
        height, width, _ = _movingai_header(text.splitlines())
    return height, width


def parse_movingai(text: str) -> np.ndarray:
    """``(H, W)`` bool array (True = blocked) of a MovingAI ``.map``; row 0 is the file's top.

    The header is ``type``, ``height H``, ``width W`` lines, then ``map`` and H rows of W
    characters.  ``@ O T W`` are blocked, ``. G S`` free; errors name the 1-based row and
    column (row 1 = the first map row in the file) and the file line.
    """
    lines = text.splitlines()
    height, width, lineno = _movingai_header(lines)

    body = [line.rstrip() for line in lines[lineno:]]
    while body and not body[-1]:
        body.pop()
    if len(body) != height:
        raise ValueError(f"map: {len(body)} rows but the header says height {height}")
    for r, row in enumerate(body):
        if len(row) != width:
            raise ValueError(
                f"row {r + 1} (line {lineno + r + 1}): {len(row)} columns"
                f" but the header says width {width}"
            )
    chars = np.array([list(row) for row in body]).reshape(height, width)
    blocked = np.isin(chars, list(MOVINGAI_BLOCKED))
    bad = np.argwhere(~blocked & ~np.isin(chars, list(MOVINGAI_FREE)))
    if len(bad):
        r, c = (int(v) for v in bad[0])
        raise ValueError(
            f"row {r + 1}, column {c + 1} (line {lineno + r + 1}): invalid character;"
            f" use {' '.join(MOVINGAI_FREE)} (free) or {' '.join(MOVINGAI_BLOCKED)} (blocked)"
        )
    return blocked


def place_map(blocked_rows: np.ndarray, side: int) -> tuple[np.ndarray, list[str]]:
    """Put a parsed map (row 0 = top) on a side x side grid: ``([y, x] mask, warnings)``.

    The map's bottom-left corner goes on cell (0, 0), where the curve starts.  What the map
    does not cover is blocked (the agent knows nothing there, so it must not plan through it);
    what sticks out on the right or at the top is cropped.  Either is reported in a warning.
    """
    rows = np.asarray(blocked_rows, dtype=bool)
    height, width = rows.shape
    out = np.ones((side, side), dtype=bool)
    h, w = min(height, side), min(width, side)
    out[:h, :w] = rows[::-1][:h, :w]  # the file's last row is y = 0
    if (height, width) == (side, side):
        return out, []
    what = []
    if width < side:
        what.append(f"{side - width} column(s) on the right padded as blocked")
    if height < side:
        what.append(f"{side - height} row(s) at the top padded as blocked")
    if width > side:
        what.append(f"{width - side} column(s) on the right cropped")
    if height > side:
        what.append(f"{height - side} row(s) at the top cropped")
    return out, [
        f"map is {width} wide x {height} tall but the grid is {side} x {side}:"
        f" placed at the bottom-left, {', '.join(what)}"
    ]


def read_movingai(path: Path, *, field: str = "map") -> np.ndarray:
    """Parse a ``.map`` file; every failure is a ValueError naming ``field`` and the file."""
    text = read_text(path, field, MAX_MAP_BYTES)
    try:
        return parse_movingai(text)
    except ValueError as e:
        raise ValueError(f"{field}: {path.name}: {e}") from None

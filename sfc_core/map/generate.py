"""Seeded maze and room generators as an obstacle source (``"generate"`` in a scenario).

Each kind works on a lattice of square rooms ``corridor`` cells wide with walls one cell
thick between them; room (i, j) covers cells ``[i*u, i*u + corridor)`` with ``u = corridor +
1``, so cell (0, 0), where the curve starts, is always free.  What the lattice does not fill
on the right and at the top is wall.

- ``maze``: a perfect maze (a random depth-first spanning tree of the rooms): exactly one
  way between any two free cells;
- ``recursive_division``: the rooms split by walls, each with one door, down to corridors
  (also a perfect maze, with long straight walls);
- ``rooms``: the same division stopped at rooms about a quarter of the side, so the map is
  a floor of open rooms joined by doors.

Every kind keeps every free cell reachable from every other: walls are only ever added
between rooms that stay joined some other way (tests/core/test_generate.py checks it).
"""

from __future__ import annotations

import msgspec
import numpy as np

KINDS = ("maze", "rooms", "recursive_division")
MAX_CORRIDOR = 64


class GenerateSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """``{"kind": "maze" | "rooms" | "recursive_division", "seed": s, "corridor": w}``."""

    kind: str
    seed: int = 0
    corridor: int = 1


def check_generate(spec: GenerateSpec, side: int, field: str = "obstacles.generate") -> None:
    """ValueError naming the field when the kind, seed or corridor is unusable on ``side``."""
    if spec.kind not in KINDS:
        raise ValueError(f"{field}.kind: {spec.kind!r} must be one of {', '.join(KINDS)}")
    if not 1 <= spec.corridor <= MAX_CORRIDOR:
        raise ValueError(f"{field}.corridor: {spec.corridor} must be within 1..{MAX_CORRIDOR}")
    if not 0 <= spec.seed < 2 ** 63:
        raise ValueError(f"{field}.seed: {spec.seed} must be a whole number >= 0")
    if (side + 1) // (spec.corridor + 1) < 2:
        raise ValueError(f"{field}.corridor: {spec.corridor} leaves room for fewer than two "
                         f"corridors on a {side} x {side} grid; use a narrower one or a "
                         "higher iteration")


def _dfs_maze(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``(east, north)`` walls of a random depth-first spanning tree of an n x n lattice:
    ``east[j, i]`` walls room (i, j) off from (i + 1, j), ``north[j, i]`` from (i, j + 1)."""
    east = np.ones((n, n), dtype=bool)
    north = np.ones((n, n), dtype=bool)
    seen = np.zeros((n, n), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    while stack:
        i, j = stack[-1]
        options = [(di, dj) for di, dj in steps
                   if 0 <= i + di < n and 0 <= j + dj < n and not seen[j + dj, i + di]]
        if not options:
            stack.pop()
            continue
        di, dj = options[int(rng.integers(len(options)))]
        if di:
            east[j, min(i, i + di)] = False
        else:
            north[min(j, j + dj), i] = False
        seen[j + dj, i + di] = True
        stack.append((i + di, j + dj))
    return east, north


def _division(n: int, rng: np.random.Generator, room: int) -> tuple[np.ndarray, np.ndarray]:
    """Walls of recursive division: a chamber wider or taller than ``room`` rooms is cut by
    one wall across it with one door, and each half again."""
    east = np.zeros((n, n), dtype=bool)
    north = np.zeros((n, n), dtype=bool)
    todo = [(0, 0, n, n)]
    while todo:
        x0, y0, w, h = todo.pop()
        if w <= room and h <= room:
            continue
        horizontal = h > w or (h == w and bool(rng.integers(2)))
        if horizontal:
            k = int(rng.integers(1, h))  # the wall runs between rows y0+k-1 and y0+k
            door = x0 + int(rng.integers(w))
            north[y0 + k - 1, x0:x0 + w] = True
            north[y0 + k - 1, door] = False
            todo += [(x0, y0, w, k), (x0, y0 + k, w, h - k)]
        else:
            k = int(rng.integers(1, w))
            door = y0 + int(rng.integers(h))
            east[y0:y0 + h, x0 + k - 1] = True
            east[door, x0 + k - 1] = False
            todo += [(x0, y0, k, h), (x0 + k, y0, w - k, h)]
    return east, north


def generate_grid(kind: str, side: int, seed: int = 0, corridor: int = 1) -> np.ndarray:
    """``[y, x]`` bool grid (True = blocked) of a generated map on a side x side grid."""
    spec = GenerateSpec(kind, seed, corridor)
    check_generate(spec, side, "generate")
    u = corridor + 1
    n = (side + 1) // u  # rooms along each axis; room n-1 ends at n*u - 2 <= side - 1
    rng = np.random.default_rng(seed)
    if kind == "maze":
        east, north = _dfs_maze(n, rng)
    else:
        east, north = _division(n, rng, 1 if kind == "recursive_division" else max(2, n // 4))
    # the border: nothing leads out of the lattice
    east[:, -1] = True
    north[-1, :] = True
    grid = np.ones((side, side), dtype=bool)
    w = corridor
    for j in range(n):
        for i in range(n):
            x, y = i * u, j * u
            grid[y:y + w, x:x + w] = False
            if not east[j, i]:
                grid[y:y + w, x + w] = False
            if not north[j, i]:
                grid[y + w, x:x + w] = False
    # A wall corner with no wall touching it (inside an open room) is floor.
    for j in range(n - 1):
        for i in range(n - 1):
            if not (east[j, i] or east[j + 1, i] or north[j, i] or north[j, i + 1]):
                grid[j * u + w, i * u + w] = False
    return grid

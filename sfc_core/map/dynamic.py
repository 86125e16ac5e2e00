"""Obstacles that appear, vanish and move (issue 12): the scenario's ``dynamic`` entries and
the ``Schedule`` the planner's kernel reads.

A ``dynamic`` entry is one of three kinds::

    {"cells": [[x, y], ...], "indices": [...], "appear": t0, "vanish": t1 | null}
    {"mover": [[x, y], ...], "start": t0, "loop": true | false}
    {"random_movers": n, "seed": s, "from": t0}

A cells entry blocks its cells for ``t0 <= t < t1`` (a null or missing ``vanish``: from t0
on; a missing ``appear``: 0).  A mover blocks one cell a step along its list (4-neighbours
or repeats), from ``start`` (default 0); with ``loop`` the list repeats, without it the mover
stays on its last cell.  Random movers are ``n`` seeded random walkers over the static free
cells, from step ``from`` (default 0; ``seed`` default 0); they become ordinary movers whose
walks are generated here, with numpy, so a run is the same interpreted or compiled.

Movers are numbered in the order of the entries, a ``random_movers`` entry giving its ``n``
movers in turn.  The kernel simulates them, because they yield to agents (a mover waits a
step rather than step where an agent stands or is stepping); this module gives the
scheduled walks only.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NamedTuple

import msgspec
import numpy as np

__all__ = [
    "INFINITY", "MAX_RETRIES", "MAX_TIME", "MAX_WALK_CELLS", "MAX_WAIT_SIDES", "DynamicEntry",
    "Schedule", "check_entries", "check_timing", "compile_schedule", "empty_schedule",
    "entry_kind",
]

INFINITY = np.iinfo(np.int64).max  # a span's end when it never vanishes
MAX_TIME = 1 << 62  # times in a file stay below this, so t + a walk's length never overflows
MAX_WALK_CELLS = 1 << 25  # random walks' cells in all (128 MiB of int32) for the default horizon
# The timing settings, bounded by what a run can use (issue 25, item 4): each try of a
# detected cell routes the agent back to it and, once nothing else is left, waits ``retry``
# steps a try; ``patience`` steps are waited, a step at a time, before a blocked route cell.
# 10**9 retries took 3.2 GiB or ran for hours on a 16 x 16 map.  With these caps a run's
# steps are at most a fixed multiple of the map's (retries x cells, retry x side).
MAX_RETRIES = 16  # tries of a detected cell (default 3)
MAX_WAIT_SIDES = 64  # retry and patience, in grid sides (retry's default is 4 sides)


def check_timing(patience: int | None, retry: int | None, retries: int | None,
                 side: int) -> None:
    """ValueError naming ``patience``, ``retry`` or ``retries`` when past what a run on a
    grid of ``side`` can use (None: the default, always within)."""
    most = MAX_WAIT_SIDES * max(1, int(side))
    for name, value, cap, why in (
            ("patience", patience, most, f"{MAX_WAIT_SIDES} x the grid's side {side}"),
            ("retry", retry, most, f"{MAX_WAIT_SIDES} x the grid's side {side}"),
            ("retries", retries, MAX_RETRIES, "each try routes back to every cell still "
             "detected")):
        if value is not None and value > cap:
            raise ValueError(f"{name}: {value} is over the limit of {cap:,} ({why})")


class DynamicEntry(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One ``dynamic`` entry as written: which keys are present says its kind (``UNSET``
    keys are left out of a saved file, so an entry round-trips as it was written)."""

    cells: list[tuple[int, ...]] | msgspec.UnsetType = msgspec.UNSET  # (x, y) or (x, y, z)
    indices: list[int] | msgspec.UnsetType = msgspec.UNSET
    appear: int | msgspec.UnsetType = msgspec.UNSET
    vanish: int | None | msgspec.UnsetType = msgspec.UNSET
    mover: list[tuple[int, ...]] | msgspec.UnsetType = msgspec.UNSET
    start: int | msgspec.UnsetType = msgspec.UNSET
    loop: bool | msgspec.UnsetType = msgspec.UNSET
    random_movers: int | msgspec.UnsetType = msgspec.UNSET
    seed: int | msgspec.UnsetType = msgspec.UNSET
    from_: int | msgspec.UnsetType = msgspec.field(default=msgspec.UNSET, name="from")


# Each kind: the keys that make an entry of it, and the keys it may also have.
_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "cells": (("cells", "indices"), ("appear", "vanish")),
    "mover": (("mover",), ("start", "loop")),
    "random_movers": (("random_movers",), ("seed", "from")),
}
_ATTR = {"from": "from_"}


def _present(entry: DynamicEntry) -> list[str]:
    return [k for k in ("cells", "indices", "appear", "vanish", "mover", "start", "loop",
                        "random_movers", "seed", "from")
            if getattr(entry, _ATTR.get(k, k)) is not msgspec.UNSET]


def _get(entry: DynamicEntry, key: str, default: Any = None) -> Any:
    value = getattr(entry, _ATTR.get(key, key))
    return default if value is msgspec.UNSET else value


def entry_kind(entry: DynamicEntry, where: str = "dynamic[0]") -> str:
    """"cells", "mover" or "random_movers"; ValueError naming ``where`` for an entry that
    is none of them or mixes two."""
    keys = _present(entry)
    kinds = [k for k, (main, _) in _KINDS.items() if any(m in keys for m in main)]
    if not kinds:
        raise ValueError(f"{where}: not an obstacle entry; give 'cells' or 'indices' (with "
                         "'appear', 'vanish'), 'mover' (with 'start', 'loop') or "
                         "'random_movers' (with 'seed', 'from')")
    if len(kinds) > 1:
        a, b = (next(m for m in _KINDS[k][0] if m in keys) for k in kinds[:2])
        raise ValueError(f"{where}: '{a}' and '{b}' are two kinds of entry; give each its "
                         "own entry")
    kind = kinds[0]
    allowed = _KINDS[kind][0] + _KINDS[kind][1]
    for k in keys:
        if k not in allowed:
            noun = {"cells": "a cells", "mover": "a mover",
                    "random_movers": "a random_movers"}[kind]
            raise ValueError(f"{where}.{k}: not a key of {noun} entry (its keys are "
                             f"{', '.join(repr(a) for a in allowed)})")
    return kind


def as_entry(entry: DynamicEntry | Mapping[str, Any], where: str = "dynamic[0]") -> DynamicEntry:
    """A DynamicEntry from itself or from a plain dict (as the viewer builds one)."""
    if isinstance(entry, DynamicEntry):
        return entry
    try:
        return msgspec.convert(dict(entry), DynamicEntry)
    except (msgspec.ValidationError, TypeError) as e:
        msg = str(e)
        path = ""
        if " - at `$" in msg:
            msg, path = msg.split(" - at `$", 1)
            path = path.rstrip("`")
        msg = msg.replace("Object contains unknown field `", "unknown field '").replace("`", "'")
        raise ValueError(f"{where}{path}: {msg[:1].lower() + msg[1:]}") from None


class Schedule(NamedTuple):
    """The ground truth's changes with time, in the arrays the kernel reads."""

    # Cell v's blocked spans are span_from/until[span_ptr[v]:span_ptr[v + 1]], sorted and
    # disjoint; mover j's walk is walk_cells[walk_ptr[j]:walk_ptr[j + 1]].
    span_ptr: np.ndarray    # (n + 1,) int32
    span_from: np.ndarray   # (m,) int64: t0, blocked for t0 <= t < t1
    span_until: np.ndarray  # (m,) int64: t1, INFINITY for a null "vanish"
    walk_ptr: np.ndarray    # (M + 1,) int32
    walk_cells: np.ndarray  # (L,) int32 waypoint indices, consecutive ones 4-neighbours or equal
    walk_start: np.ndarray  # (M,) int64: the step the mover appears on its first cell
    walk_loop: np.ndarray   # (M,) bool: repeat the walk (last and first cells neighbours/equal)

    @property
    def movers(self) -> int:
        """M, the movers (random walkers included)."""
        return len(self.walk_start)

    @property
    def n(self) -> int:
        return len(self.span_ptr) - 1

    def spans_at(self, t: int) -> np.ndarray:
        """(n,) bool: the cells blocked by spans (not movers) at step ``t``.  A cell's spans
        are sorted and disjoint (overlapping or touching ones are merged)."""
        out = np.zeros(self.n, dtype=bool)
        active = (self.span_from <= t) & (t < self.span_until)
        if active.any():
            owner = np.repeat(np.arange(self.n, dtype=np.int32), np.diff(self.span_ptr))
            out[owner[active]] = True
        return out

    def walk(self, j: int) -> np.ndarray:
        """Mover j's scheduled waypoints (before any waits for agents)."""
        return self.walk_cells[self.walk_ptr[j]:self.walk_ptr[j + 1]]


def empty_schedule(n: int) -> Schedule:
    """No changes: every run on it is the static one."""
    return Schedule(
        np.zeros(n + 1, dtype=np.int32), np.zeros(0, dtype=np.int64),
        np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int32), np.zeros(0, dtype=np.int32),
        np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool))


# --------------------------------------------------------------------------- checking


def _time(value: int, where: str) -> int:
    if value < 0:
        raise ValueError(f"{where}: {value} is negative")
    if value >= MAX_TIME:
        raise ValueError(f"{where}: {value} is past the limit of {MAX_TIME - 1:,} steps")
    return int(value)


def _cell(c: Sequence[Any]) -> str:
    return "(" + ", ".join(str(v) for v in c) + ")"


def _xy_to_index(xy: Sequence[Sequence[int]], grid: np.ndarray, where: str) -> np.ndarray:
    """Waypoint indices of cells ``(x, y)`` on a ``[y, x]`` grid, ``(x, y, z)`` on a voxel
    ``[z, y, x]`` grid; ValueError naming the first of the other dimension or outside."""
    dim = grid.ndim
    for i, c in enumerate(xy):
        if len(c) != dim:
            raise ValueError(f"{where}[{i}]: {_cell(c)} has {len(c)} coordinates; the grid is "
                             f"{dim}D, so a cell is {'(x, y, z)' if dim == 3 else '(x, y)'}")
    try:
        arr = np.asarray(xy, dtype=np.int64).reshape(-1, dim)
    except OverflowError:  # past int64: compared as Python ints, and refused below
        arr = np.asarray(xy, dtype=object).reshape(-1, dim)
    shape = grid.shape[::-1]  # (width, height[, depth])
    bad = np.zeros(len(arr), dtype=bool)
    for a in range(dim):
        bad |= (arr[:, a] < 0) | (arr[:, a] >= shape[a])
    bad_at = np.flatnonzero(bad)
    if bad_at.size:
        i = int(bad_at[0])
        size = " x ".join(str(v) for v in shape)
        ranges = ", ".join(f"{n} 0..{m - 1}" for n, m in zip("xyz", shape))
        raise ValueError(f"{where}[{i}]: {_cell(arr[i])} is outside the {size} grid "
                         f"({ranges})")
    at = tuple(arr[:, a].astype(np.int64) for a in reversed(range(dim)))
    idx = grid[at].astype(np.int64)
    if (idx < 0).any():  # a lattice that is not a full rectangle
        i = int(np.flatnonzero(idx < 0)[0])
        raise ValueError(f"{where}[{i}]: {_cell(arr[i])} is not a cell of the curve")
    return idx


def _indices(values: Sequence[int] | np.ndarray, n: int, where: str) -> np.ndarray:
    try:
        idx = np.asarray(values, dtype=np.int64).reshape(-1)
    except OverflowError:
        idx = np.asarray(list(values), dtype=object)
    bad = np.flatnonzero((idx < 0) | (idx >= n))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{where}[{i}]: {idx[i]} is outside 0..{n - 1}")
    return idx.astype(np.int64)


def _check_walk(xy: list[tuple[int, ...]], idx: np.ndarray, static_blocked: np.ndarray,
                loop: bool, where: str) -> None:
    if len(xy) == 0:
        raise ValueError(f"{where}.mover: a mover needs at least one cell")
    pts = np.asarray(xy, dtype=np.int64)
    on_wall = np.flatnonzero(static_blocked[idx])
    if on_wall.size:
        i = int(on_wall[0])
        raise ValueError(f"{where}.mover[{i}]: {_cell(pts[i])} is a static obstacle")
    jump = np.flatnonzero(np.abs(np.diff(pts, axis=0)).sum(axis=1) > 1)
    if jump.size:
        i = int(jump[0]) + 1
        raise ValueError(f"{where}.mover[{i}]: {_cell(pts[i])} is not next to "
                         f"{_cell(pts[i - 1])}")
    if loop and np.abs(pts[-1] - pts[0]).sum() > 1:
        raise ValueError(f"{where}.loop: the last cell {_cell(pts[-1])} is not "
                         f"next to the first {_cell(pts[0])}, so the walk cannot "
                         "repeat")


def check_entries(entries: Iterable[DynamicEntry | Mapping[str, Any]], cells_to_index: np.ndarray,
                  static_blocked: np.ndarray, field: str = "dynamic") -> list[DynamicEntry]:
    """Every entry checked (ValueError naming ``dynamic[i].key``), as DynamicEntry structs.
    ``cells_to_index`` is the ``[y, x] -> waypoint`` grid; ``static_blocked`` the static mask."""
    grid = np.asarray(cells_to_index)
    n = len(static_blocked)
    free = int(n - np.count_nonzero(static_blocked))
    out: list[DynamicEntry] = []
    for i, raw in enumerate(entries):
        where = f"{field}[{i}]"
        e = as_entry(raw, where)
        kind = entry_kind(e, where)
        if kind == "cells":
            _xy_to_index(_get(e, "cells", []), grid, f"{where}.cells")
            _indices(_get(e, "indices", []), n, f"{where}.indices")
            t0 = _time(_get(e, "appear", 0), f"{where}.appear")
            t1 = _get(e, "vanish")
            if t1 is not None:
                _time(t1, f"{where}.vanish")
                if t1 <= t0:
                    raise ValueError(f"{where}.vanish: {t1} is not after appear {t0}")
        elif kind == "mover":
            xy = _get(e, "mover")
            idx = _xy_to_index(xy, grid, f"{where}.mover")
            _check_walk(xy, idx, np.asarray(static_blocked, dtype=bool), bool(_get(e, "loop")),
                        where)
            _time(_get(e, "start", 0), f"{where}.start")
        else:
            k = _get(e, "random_movers", 0)
            if k < 0:
                raise ValueError(f"{where}.random_movers: {k} is negative")
            if k > free:
                raise ValueError(f"{where}.random_movers: {k:,} walkers but only {free:,} free "
                                 f"cell{'s' * (free != 1)} (each starts on its own)")
            seed = _get(e, "seed", 0)
            if seed < 0:
                raise ValueError(f"{where}.seed: {seed} is negative")
            _time(_get(e, "from", 0), f"{where}.from")
        out.append(e)
    return out


# --------------------------------------------------------------------------- compiling


def _merged_spans(owner: np.ndarray, t0: np.ndarray, t1: np.ndarray, n: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR spans per cell, sorted, overlapping or touching ones merged (vectorised: a
    segmented running max of the ends, through their ranks so one cummax serves all cells)."""
    order = np.lexsort((t0, owner))
    owner, t0, t1 = owner[order], t0[order], t1[order]
    m = len(owner)
    if m:
        ends, rank = np.unique(t1, return_inverse=True)
        key = owner.astype(np.int64) * (len(ends) + 1) + rank
        run = np.maximum.accumulate(key)  # within a cell: its max rank so far (cells ascend)
        prev_end = ends[run[:-1] - owner[:-1].astype(np.int64) * (len(ends) + 1)]
        first = np.ones(m, dtype=bool)
        first[1:] = (owner[1:] != owner[:-1]) | (t0[1:] > prev_end)
        starts = np.flatnonzero(first)
        owner, t0, t1 = owner[starts], t0[starts], np.maximum.reduceat(t1, starts)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner, minlength=n), out=ptr[1:])
    return ptr.astype(np.int32), t0.astype(np.int64), t1.astype(np.int64)


def draws(grid: np.ndarray) -> int:
    """The random draw of a walker's step: 0..11 on a 2D grid (12 is a multiple of every
    degree 1..4), 0..59 on voxels (60, of every degree 1..6), so the choice is uniform."""
    return 12 if grid.ndim == 2 else 60


def _step_table(grid: np.ndarray, static_blocked: np.ndarray) -> np.ndarray:
    """(n, R) int32, R = ``draws(grid)``: a walker on v drawing r in 0..R-1 goes to its
    (r mod deg)-th free neighbour (4 in 2D, 6 on voxels); with none free it stays on v."""
    n = len(static_blocked)
    dim = grid.ndim
    # In the grid's own axes, (dy, dx) or (dz, dy, dx): y + 1, y - 1, x + 1, x - 1 (the
    # order seeded 2D walks were always drawn in), then z + 1, z - 1.
    steps = [(1, 0), (-1, 0), (0, 1), (0, -1)] if dim == 2 else [
        (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0)]
    nbr = np.full((n, len(steps)), -1, dtype=np.int64)
    at = np.nonzero(grid >= 0)  # grid's own axes: (y, x) or (z, y, x)
    v = grid[at].astype(np.int64)
    for d, delta in enumerate(steps):
        to = [a + o for a, o in zip(at, delta)]
        ok = np.ones(len(v), dtype=bool)
        for a, size in zip(to, grid.shape):
            ok &= (a >= 0) & (a < size)
        u = np.full(len(v), -1, dtype=np.int64)
        u[ok] = grid[tuple(a[ok] for a in to)]
        u[(u >= 0) & static_blocked[np.maximum(u, 0)]] = -1
        nbr[v, d] = u
    nbr = np.take_along_axis(nbr, np.argsort(nbr < 0, axis=1, kind="stable"), axis=1)
    deg = np.maximum((nbr >= 0).sum(axis=1), 1)
    big_r = draws(grid)
    pick = nbr[:, None, :].repeat(big_r, axis=1)  # (n, R, 4 or 6)
    r = np.arange(big_r)[None, :] % deg[:, None]  # (n, R)
    table = np.take_along_axis(pick, r[:, :, None], axis=2)[:, :, 0]
    own = np.arange(n, dtype=np.int64)[:, None]
    return np.where(table >= 0, table, own).astype(np.int32)


def _random_walks(entries: list[tuple[int, int]], grid: np.ndarray, static_blocked: np.ndarray,
                  horizon: int) -> np.ndarray:
    """(W, horizon + 1) int32: the walks of every (count, seed) entry's walkers, in turn.
    Each walker starts on its own free cell; one Python loop over the steps, numpy over the
    walkers (each entry draws from its own seeded generator, so a seed means one walk
    whatever the other entries)."""
    free = np.flatnonzero(~static_blocked)
    gens = [np.random.default_rng(seed) for _, seed in entries]
    firsts = [g.choice(free, size=k, replace=False).astype(np.int32)
              for g, (k, _) in zip(gens, entries)]
    w = sum(k for k, _ in entries)
    out = np.empty((horizon + 1, w), dtype=np.int32)
    out[0] = np.concatenate(firsts) if firsts else []
    if horizon == 0 or w == 0:
        return out.T.copy()
    # Positions are kept times R (the table's values too), so a step is one add and one
    # take: a third fewer numpy calls in the one loop that cannot be vectorised.
    big_r = draws(grid)
    table = (_step_table(grid, static_blocked) * big_r).ravel()
    out[0] *= big_r
    block = max(1, min(horizon, (1 << 22) // w))
    idx = np.empty(w, dtype=np.int32)
    for t0 in range(0, horizon, block):
        steps = min(block, horizon - t0)
        r = np.concatenate([g.integers(0, big_r, size=(steps, k), dtype=np.int32)
                            for g, (k, _) in zip(gens, entries)], axis=1)
        for s in range(steps):
            np.add(out[t0 + s], r[s], out=idx)
            np.take(table, idx, out=out[t0 + s + 1])
    out //= big_r
    return out.T.copy()


def compile_schedule(entries: Iterable[DynamicEntry | Mapping[str, Any]] | None,
                     cells_to_index: np.ndarray, static_blocked: np.ndarray, side: int, n: int,
                     horizon: int | None = None) -> Schedule:
    """The Schedule of a scenario's ``dynamic`` entries (checked first: ValueError naming
    ``dynamic[i].key``).  ``cells_to_index`` is the ``[y, x] -> waypoint`` grid of the
    ``side x side`` lattice, ``static_blocked`` the (n,) static mask.  Random walkers walk
    ``horizon`` steps (default 4 n, cut so that all their walks hold at most
    ``MAX_WALK_CELLS`` cells), then stay."""
    static_blocked = np.asarray(static_blocked, dtype=bool)
    grid = np.asarray(cells_to_index)
    assert grid.shape == (side,) * grid.ndim and len(static_blocked) == n
    checked = check_entries(entries or [], grid, static_blocked)
    if not checked:
        return empty_schedule(n)
    randoms = [(_get(e, "random_movers", 0), _get(e, "seed", 0)) for e in checked
               if entry_kind(e) == "random_movers"]
    total = sum(k for k, _ in randoms)
    if horizon is None:  # the cut keeps W x (horizon + 1) within MAX_WALK_CELLS
        horizon = max(1, min(4 * n, MAX_WALK_CELLS // max(total, 1) - 1))
    rw = _random_walks(randoms, grid, static_blocked, int(horizon)) if total else None
    done = 0
    owners, froms, untils = [], [], []
    walks: list[np.ndarray] = []
    starts: list[int] = []
    loops: list[bool] = []
    for e in checked:
        kind = entry_kind(e)
        if kind == "cells":
            v = np.concatenate([_xy_to_index(_get(e, "cells", []), grid, "cells"),
                                _indices(_get(e, "indices", []), n, "indices")])
            v = np.unique(v)
            t1 = _get(e, "vanish")
            owners.append(v)
            froms.append(np.full(len(v), _get(e, "appear", 0), dtype=np.int64))
            untils.append(np.full(len(v), INFINITY if t1 is None else t1, dtype=np.int64))
        elif kind == "mover":
            walks.append(_xy_to_index(_get(e, "mover"), grid, "mover").astype(np.int32))
            starts.append(_get(e, "start", 0))
            loops.append(bool(_get(e, "loop", False)))
        elif _get(e, "random_movers", 0):
            assert rw is not None
            k = _get(e, "random_movers", 0)
            walks.extend(rw[done:done + k])
            starts.extend([_get(e, "from", 0)] * k)
            loops.extend([False] * k)
            done += k
    lengths = np.array([len(w) for w in walks], dtype=np.int64)
    walk_ptr = np.zeros(len(walks) + 1, dtype=np.int64)
    np.cumsum(lengths, out=walk_ptr[1:])
    if walk_ptr[-1] >= 1 << 31:
        raise ValueError(f"dynamic: {walk_ptr[-1]:,} mover cells in all, over the limit of "
                         f"{(1 << 31) - 1:,}")
    owner = np.concatenate(owners) if owners else np.zeros(0, dtype=np.int64)
    t0 = np.concatenate(froms) if froms else np.zeros(0, dtype=np.int64)
    t1 = np.concatenate(untils) if untils else np.zeros(0, dtype=np.int64)
    span_ptr, span_from, span_until = _merged_spans(owner, t0, t1, n)
    return Schedule(
        span_ptr, span_from, span_until, walk_ptr.astype(np.int32),
        np.concatenate(walks).astype(np.int32) if walks else np.zeros(0, dtype=np.int32),
        np.asarray(starts, dtype=np.int64), np.asarray(loops, dtype=bool))

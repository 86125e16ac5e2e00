"""The schedule of obstacles that appear, vanish and move (issue 12): spans read against a
naive reading of the entries, movers' walks, seeded random walks, the empty schedule, and
every bad entry one message naming its field."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfc_core.curves import curve_cells
from sfc_core.grid import index_grid
from sfc_core.map.dynamic import (
    INFINITY,
    MAX_WALK_CELLS,
    DynamicEntry,
    compile_schedule,
    empty_schedule,
)
from sfc_core.scenario import ScenarioError, parse_scenario

ITER = 3
CELLS = curve_cells("hilbert", ITER)
GRID = index_grid(CELLS)
N = len(CELLS)
SIDE = GRID.shape[0]
NONE = np.zeros(N, dtype=bool)


def compile_(entries, blocked=NONE, horizon=None):
    return compile_schedule(entries, GRID, blocked, SIDE, N, horizon)


def neighbours_or_equal(walk: np.ndarray, cells: np.ndarray = CELLS) -> bool:
    step = np.abs(np.diff(cells[walk], axis=0)).sum(axis=1)
    return bool((step <= 1).all())


# --------------------------------------------------------------------------- spans

span_entry = st.fixed_dictionaries(
    {"cells": st.lists(st.tuples(st.integers(0, SIDE - 1), st.integers(0, SIDE - 1)),
                       max_size=6),
     "appear": st.integers(0, 30)},
    optional={"vanish": st.one_of(st.none(), st.integers(1, 20))},
).map(lambda e: e | {"vanish": e["appear"] + e["vanish"]} if e.get("vanish") else e)


def naive_blocked(entries: list[dict], t: int) -> np.ndarray:
    """Each entry read on its own: its cells are blocked for appear <= t < vanish."""
    out = np.zeros(N, dtype=bool)
    for e in entries:
        t1 = e.get("vanish")
        if e.get("appear", 0) <= t and (t1 is None or t < t1):
            for x, y in e["cells"]:
                out[GRID[y, x]] = True
    return out


@settings(max_examples=300, deadline=None)
@given(st.lists(span_entry, max_size=8), st.integers(0, 60))
def test_spans_at_is_the_naive_reading(entries: list[dict], t: int) -> None:
    s = compile_(entries)
    np.testing.assert_array_equal(s.spans_at(t), naive_blocked(entries, t))
    # Per cell the spans are sorted and disjoint, not touching (touching ones were merged).
    for v in range(N):
        a, b = s.span_ptr[v], s.span_ptr[v + 1]
        lo, hi = s.span_from[a:b], s.span_until[a:b]
        assert (lo < hi).all() and (hi[:-1] < lo[1:]).all()


def test_spans_of_one_cell_merge_and_a_null_vanish_is_forever() -> None:
    s = compile_([{"cells": [[1, 1]], "appear": 3, "vanish": 7},
                  {"cells": [[1, 1]], "appear": 7, "vanish": 9},
                  {"cells": [[1, 1]], "appear": 20, "vanish": 25},
                  {"indices": [10], "appear": 5, "vanish": None},
                  {"cells": [[0, 0]], "vanish": 4},  # appear defaults to 0
                  {"cells": [[2, 2]], "appear": 0, "vanish": 10},  # holds the next two
                  {"cells": [[2, 2]], "appear": 2, "vanish": 3},
                  {"cells": [[2, 2]], "appear": 5, "vanish": 6}])
    v = GRID[1, 1]
    a, b = s.span_ptr[v], s.span_ptr[v + 1]
    assert s.span_from[a:b].tolist() == [3, 20] and s.span_until[a:b].tolist() == [9, 25]
    a = s.span_ptr[10]
    assert s.span_from[a] == 5 and s.span_until[a] == INFINITY
    assert s.spans_at(0)[GRID[0, 0]] and not s.spans_at(4)[GRID[0, 0]]
    assert s.spans_at(10**12)[10] and not s.spans_at(4)[10]
    v = GRID[2, 2]
    a, b = s.span_ptr[v], s.span_ptr[v + 1]
    assert s.span_from[a:b].tolist() == [0] and s.span_until[a:b].tolist() == [10]
    assert s.movers == 0 and s.span_ptr.dtype == np.int32 and s.span_from.dtype == np.int64


def test_the_empty_schedule() -> None:
    s = empty_schedule(N)
    assert s.movers == 0 and len(s.span_ptr) == N + 1 and not s.span_ptr.any()
    assert not s.spans_at(0).any() and s.spans_at(0).shape == (N,)
    assert s.walk_ptr.tolist() == [0] and s.walk_cells.size == 0
    for got in (compile_([]), compile_(None)):
        assert all(np.array_equal(x, y) and x.dtype == y.dtype for x, y in zip(got, s))


# --------------------------------------------------------------------------- movers


def test_a_mover_walks_its_cells_in_order() -> None:
    path = [[0, 0], [1, 0], [1, 0], [1, 1], [0, 1]]
    s = compile_([{"cells": [[5, 5]]}, {"mover": path, "start": 4, "loop": True},
                  {"mover": [[3, 3]]}])
    assert s.movers == 2
    assert s.walk(0).tolist() == [GRID[y, x] for x, y in path]
    assert s.walk(1).tolist() == [GRID[3, 3]]
    assert s.walk_start.tolist() == [4, 0] and s.walk_loop.tolist() == [True, False]
    assert s.walk_ptr.dtype == np.int32 and s.walk_cells.dtype == np.int32


def test_random_walks_step_to_free_neighbours_or_stay() -> None:
    rng = np.random.default_rng(5)
    blocked = rng.random(N) < 0.3
    s = compile_([{"random_movers": 6, "seed": 11, "from": 7}], blocked, horizon=200)
    assert s.movers == 6 and s.walk_start.tolist() == [7] * 6 and not s.walk_loop.any()
    firsts = [int(s.walk(j)[0]) for j in range(6)]
    assert len(set(firsts)) == 6  # each walker starts on its own cell
    for j in range(6):
        w = s.walk(j)
        assert len(w) == 201 and not blocked[w].any() and neighbours_or_equal(w)
        assert len(set(w.tolist())) > 1 or not _has_free_neighbour(int(w[0]), blocked)


def _has_free_neighbour(v: int, blocked: np.ndarray) -> bool:
    x, y = CELLS[v]
    return any(0 <= x + dx < SIDE and 0 <= y + dy < SIDE and not blocked[GRID[y + dy, x + dx]]
               for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0)))


def test_a_walker_with_no_free_neighbour_stays_and_others_move() -> None:
    blocked = np.ones(N, dtype=bool)
    blocked[[GRID[0, 0], GRID[5, 5], GRID[5, 6]]] = False  # (0, 0) alone; (5, 5)-(6, 5) a pair
    s = compile_([{"random_movers": 3, "seed": 0}], blocked, horizon=50)
    for j in range(3):
        w = s.walk(j).tolist()
        if w[0] == GRID[0, 0]:
            assert set(w) == {GRID[0, 0]}
        else:  # on a pair, a walker has one free neighbour: it moves every step
            assert all(a != b for a, b in zip(w, w[1:]))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32), st.integers(1, 8))
def test_seeds_reproduce_and_differ(seed: int, count: int) -> None:
    entry = {"random_movers": count, "seed": seed}
    a, b = compile_([entry], horizon=64), compile_([entry], horizon=64)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    c = compile_([entry | {"seed": seed + 1}], horizon=64)
    assert not np.array_equal(a.walk_cells, c.walk_cells)
    # One entry's walks do not depend on the entries around it.
    d = compile_([{"random_movers": 3, "seed": 99}, entry], horizon=64)
    assert np.array_equal(d.walk_cells[d.walk_ptr[3]:], a.walk_cells)


def test_random_movers_are_numbered_where_their_entry_is() -> None:
    s = compile_([{"mover": [[0, 0]]}, {"random_movers": 2, "seed": 1, "from": 3},
                  {"mover": [[7, 7]], "start": 9}], horizon=10)
    assert s.movers == 4 and s.walk_start.tolist() == [0, 3, 3, 9]
    assert s.walk(0).tolist() == [GRID[0, 0]] and s.walk(3).tolist() == [GRID[7, 7]]
    assert len(s.walk(1)) == len(s.walk(2)) == 11


def test_the_default_horizon_is_4n_and_is_cut_for_many_walkers() -> None:
    s = compile_([{"random_movers": 2}])
    assert len(s.walk(0)) == 4 * N + 1
    cells = curve_cells("hilbert", 10)
    n = len(cells)
    big = compile_schedule([{"random_movers": 100, "seed": 2}], index_grid(cells),
                           np.zeros(n, dtype=bool), 1024, n)
    assert big.walk_cells.size <= MAX_WALK_CELLS and len(big.walk(0)) > 1000
    assert neighbours_or_equal(big.walk(99), cells)


def test_plain_dicts_and_structs_compile_alike() -> None:
    entry = {"mover": [[0, 0], [0, 1]], "start": 2}
    a = compile_([entry])
    b = compile_([DynamicEntry(mover=[(0, 0), (0, 1)], start=2)])
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


# --------------------------------------------------------------------------- bad entries

BAD = [
    ({"mover": [[3, 3], [3, 2], [3, 3], [3, 4], [3, 3], [3, 5]]},
     "dynamic[0].mover[5]: (3, 5) is not next to (3, 3)"),
    ({"cells": [[1, 1]], "appear": -1}, "dynamic[0].appear: -1 is negative"),
    ({"cells": [[1, 1]], "appear": 5, "vanish": 3}, "dynamic[0].vanish: 3 is not after appear 5"),
    ({"cells": [[1, 1]], "appear": 5, "vanish": 5}, "dynamic[0].vanish: 5 is not after appear 5"),
    ({"cells": [[1, 1], [8, 2]]},
     "dynamic[0].cells[1]: (8, 2) is outside the 8 x 8 grid (x 0..7, y 0..7)"),
    ({"indices": [3, 64]}, "dynamic[0].indices[1]: 64 is outside 0..63"),
    ({"mover": [[0, 0], [-1, 0]]}, "dynamic[0].mover[1]: (-1, 0) is outside the 8 x 8 grid"),
    ({"mover": []}, "dynamic[0].mover: a mover needs at least one cell"),
    ({"mover": [[0, 0], [1, 0], [2, 0]], "loop": True},
     "dynamic[0].loop: the last cell (2, 0) is not next to the first (0, 0)"),
    ({"mover": [[4, 4]], "start": -2}, "dynamic[0].start: -2 is negative"),
    ({"mover": [[4, 4]], "appear": 3}, "dynamic[0].appear: not a key of a mover entry"),
    ({"cells": [[1, 1]], "mover": [[4, 4]]},
     "dynamic[0]: 'cells' and 'mover' are two kinds of entry"),
    ({"appear": 3}, "dynamic[0]: not an obstacle entry; give 'cells' or 'indices'"),
    ({}, "dynamic[0]: not an obstacle entry"),
    ({"cells": [[1, 1]], "colour": "red"}, "dynamic[0]: unknown field 'colour'"),
    ({"random_movers": -1}, "dynamic[0].random_movers: -1 is negative"),
    ({"random_movers": 65}, "dynamic[0].random_movers: 65 walkers but only 64 free cells"),
    ({"random_movers": 2, "seed": -3}, "dynamic[0].seed: -3 is negative"),
    ({"random_movers": 2, "from": -3}, "dynamic[0].from: -3 is negative"),
    ({"cells": [[1, 1]], "appear": 2**62}, "dynamic[0].appear: 4611686018427387904 is past"),
]


@pytest.mark.parametrize("entry, message", BAD, ids=[m for _, m in BAD])
def test_bad_entries_name_the_field(entry: dict, message: str) -> None:
    with pytest.raises(ValueError) as e:
        compile_([entry])
    assert str(e.value).startswith(message)
    with pytest.raises(ScenarioError) as e:  # the same message from a file, second entry
        parse_scenario(json.dumps({"iteration": ITER, "dynamic": [{"cells": [[0, 1]]}, entry]}))
    assert str(e.value).startswith(message.replace("dynamic[0]", "dynamic[1]"))


def test_a_mover_may_not_walk_through_a_static_obstacle() -> None:
    with pytest.raises(ScenarioError, match=r"^dynamic\[0\]\.mover\[1\]: \(1, 0\) is a static "
                                            "obstacle$"):
        parse_scenario(json.dumps({"iteration": ITER, "obstacles": {"cells": [[1, 0]]},
                                   "dynamic": [{"mover": [[0, 0], [1, 0]]}]}))

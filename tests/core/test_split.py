"""The split of one curve among K agents: segments that partition 0..n-1 in order, equal
index ranges or equal free cells, the min-max rebalance when starts are given, and starts
that are free, distinct and where the issue puts them."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import claim
from hypothesis import given, settings
from hypothesis import strategies as st

from sfc_core.curves import CURVES
from sfc_core.grid import graph_for, index_grid
from sfc_core.planner.split import SPLITS, segment_costs, split_curve


def random_blocked(n: int, fraction: float, seed: int, keep: int = 0) -> np.ndarray:
    b = np.random.default_rng(seed).random(n) < fraction
    b[keep] = False
    return b


def assert_partition(segments: np.ndarray, n: int, k: int) -> None:
    assert segments.shape == (k, 2) and segments.dtype == np.int32
    assert segments[0, 0] == 0 and segments[-1, 1] == n - 1
    assert (segments[:, 0] <= segments[:, 1]).all()  # none empty
    assert (segments[1:, 0] == segments[:-1, 1] + 1).all()  # in order, no gap, no overlap


def free_counts(blocked: np.ndarray, segments: np.ndarray) -> np.ndarray:
    return np.array([int((~blocked[a:b + 1]).sum()) for a, b in segments])


@pytest.mark.parametrize("k", [1, 2, 3, 4, 7, 8])
def test_equal_cuts_equal_index_ranges(k: int) -> None:
    g = graph_for("hilbert", 4)
    blocked = random_blocked(g.n, 0.3, 5)
    seg = split_curve(g, blocked, k, "equal").segments
    assert_partition(seg, g.n, k)
    sizes = seg[:, 1] - seg[:, 0] + 1
    assert sizes.max() - sizes.min() <= 1 and sizes.sum() == g.n
    if 256 % k == 0:
        assert (sizes == 256 // k).all()


# docs/guide/cli.md, "Several agents": the equal index cut is kept when each of its segments
# holds the equal share of free cells to within 1 % (at least one cell); otherwise segment i
# begins at the free cell of rank floor(i * total / K).  Stated here, not read from the code.
ALLOWANCE = 0.01


def balanced_by_definition(blocked: np.ndarray, equal: np.ndarray, k: int) -> list | None:
    """The free-cell counts the definition above gives, or None when it keeps ``equal``."""
    total = int((~blocked).sum())
    share = total / k
    if np.abs(free_counts(blocked, equal) - share).max() <= max(1.0, ALLOWANCE * share):
        return None
    return [(i + 1) * total // k - i * total // k for i in range(k)]


def test_balanced_gives_equal_free_cells_on_random_maps() -> None:
    kept = near = maps = 0  # maps where the equal cut is kept; where it is off by 1-3 %
    for seed in range(300):
        maps += 1
        g = graph_for("hilbert", 4 + seed % 3)
        k = 2 + seed % 7
        blocked = random_blocked(g.n, 0.05 * (seed % 8), seed)
        seg = split_curve(g, blocked, k).segments
        assert_partition(seg, g.n, k)
        equal = split_curve(g, blocked, k, "equal").segments  # test_equal_cuts_... above
        want = balanced_by_definition(blocked, equal, k)
        if want is None:
            kept += 1
            assert seg.tolist() == equal.tolist(), seed
            continue
        share = (~blocked).sum() / k
        near += bool(np.abs(free_counts(blocked, equal) - share).max() <= 0.03 * share)
        assert free_counts(blocked, seg).tolist() == want, seed
        assert not blocked[seg[1:, 0]].any(), seed  # each later segment begins on a free cell
    # both branches are exercised, and a looser allowance (3 %) would fail some maps
    assert kept >= 30 and near >= 30, (kept, near)
    claim(maps)


def test_k1_is_the_whole_curve_from_the_scenario_start() -> None:
    g = graph_for("hilbert", 3)
    blocked = random_blocked(g.n, 0.2, 3, keep=17)
    for split in SPLITS:
        s = split_curve(g, blocked, 1, split, start=17)
        assert s.segments.tolist() == [[0, 63]] and s.starts.tolist() == [17]


def test_default_starts_first_free_waypoint_and_agent0_at_the_start() -> None:
    g = graph_for("hilbert", 3)
    blocked = np.zeros(g.n, bool)
    blocked[[16, 17, 32]] = True
    s = split_curve(g, blocked, 4, "equal", start=5)
    assert s.segments.tolist() == [[0, 15], [16, 31], [32, 47], [48, 63]]
    assert s.starts.tolist() == [5, 18, 33, 48]
    # the scenario's start outside segment 0: agent 0 takes its segment's first free cell
    s = split_curve(g, blocked, 4, "equal", start=40)
    assert s.starts.tolist() == [0, 18, 33, 48]


def test_a_segment_without_free_cells_starts_at_the_nearest_free_unused_waypoint() -> None:
    g = graph_for("hilbert", 2)  # 16 cells, 4 agents of 4 cells each
    blocked = np.zeros(16, bool)
    blocked[4:8] = True  # segment 1, [4, 7], is all blocked
    # 3 and 8 are one index away; the lower wins
    assert split_curve(g, blocked, 4, "equal").starts.tolist() == [0, 3, 8, 12]
    blocked[3] = True  # now 8 is nearest; agent 2 takes the next free one of its own
    assert split_curve(g, blocked, 4, "equal").starts.tolist() == [0, 8, 9, 12]


def test_starts_are_checked() -> None:
    g = graph_for("hilbert", 2)
    blocked = np.zeros(16, bool)
    blocked[5] = True
    cases = {
        "agents: 17 must be within 1..16": dict(k=17),
        "agents: 16 agents but only 15 free cells": dict(k=16),
        "starts: 3 starts for 2 agents": dict(k=2, starts=[0, 1, 2]),
        "starts[1]: 16 is outside 0..15": dict(k=2, starts=[0, 16]),
        "starts[1]: waypoint 5 is blocked": dict(k=2, starts=[0, 5]),
        "starts[2]: waypoint 3 is agent 0's start too": dict(k=3, starts=[3, 4, 3]),
        "split: 'fair' must be one of balanced, equal": dict(k=2, split="fair"),
    }
    for message, kw in cases.items():
        with pytest.raises(ValueError) as info:
            split_curve(g, blocked, **kw)
        assert str(info.value) == message


def corner_case(k: int = 4) -> tuple:
    """Every agent starts in the lower-left corner of an iteration-5 Hilbert grid."""
    g = graph_for("hilbert", 5)
    blocked = random_blocked(g.n, 0.1, 11)
    grid = index_grid(g.cells)
    corner = [int(grid[y, x]) for x, y in [(0, 0), (1, 0), (0, 1), (1, 1), (2, 0), (0, 2),
                                           (2, 1), (1, 2)][:k]]
    blocked[corner] = False
    return g, blocked, corner


@pytest.mark.parametrize("k", [2, 4, 8])
def test_min_max_cost_beats_equal_and_the_free_cut_with_starts_in_one_corner(k: int) -> None:
    g, blocked, corner = corner_case(k)
    balanced = split_curve(g, blocked, k, starts=corner)
    assert_partition(balanced.segments, g.n, k)
    assert balanced.starts.tolist() == corner
    cost = segment_costs(g, blocked, balanced.segments, corner)
    equal = segment_costs(g, blocked, split_curve(g, blocked, k, "equal").segments, corner)
    free_cut = segment_costs(g, blocked, split_curve(g, blocked, k).segments, corner)
    assert cost.max() <= equal.max()
    # the far agents walk a long way, so the search must shorten their segments
    assert cost.max() < free_cut.max()
    assert cost.max() - cost.min() < free_cut.max() - free_cut.min()


def test_costs_count_travel_and_free_cells() -> None:
    # hilbert iteration 2, rows top to bottom:  5 6 9 10 / 4 7 8 11 / 3 2 13 12 / 0 1 14 15
    g = graph_for("hilbert", 2)
    blocked = np.zeros(16, bool)
    blocked[[8, 9]] = True
    seg = np.array([[0, 7], [8, 15]], np.int32)
    costs = segment_costs(g, blocked, seg, [1, 0])
    # agent 0: one hop from 1 to 0, then 8 free cells; agent 1: from 0 round the blocked
    # pair to 10 (0 1 14 15 12 11 10: 6 hops), then its 6 free cells 10..15
    assert costs.tolist() == [1 + 8, 6 + 6]
    whole = np.array([[0, 15]], np.int32)
    assert segment_costs(g, blocked, whole, [3]).tolist() == [1 + 14]  # 3 sits on 0


@settings(max_examples=200, deadline=None)
@given(curve=st.sampled_from(sorted(c for c in CURVES if CURVES[c].side(2) <= 9)),
       fraction=st.floats(0, 0.6), seed=st.integers(0, 2**31 - 1), k=st.integers(1, 12),
       split=st.sampled_from(SPLITS), n_starts=st.integers(0, 12), data=st.data())
def test_split_properties(curve, fraction, seed, k, split, n_starts, data) -> None:
    g = graph_for(curve, 2 if CURVES[curve].side(3) > 9 else 3)
    blocked = random_blocked(g.n, fraction, seed)
    free = np.flatnonzero(~blocked)
    k = min(k, len(free))
    start = int(data.draw(st.sampled_from(free.tolist())))
    n_starts = min(n_starts, k)
    given_starts = data.draw(st.lists(st.sampled_from(free.tolist()), min_size=n_starts,
                                      max_size=n_starts, unique=True))
    s = split_curve(g, blocked, k, split, start=start, starts=given_starts or None)
    assert_partition(s.segments, g.n, k)
    assert s.starts.shape == (k,) and len(set(s.starts.tolist())) == k  # distinct
    assert not blocked[s.starts].any()
    assert s.starts[:n_starts].tolist() == given_starts
    if split == "balanced" and not given_starts:
        equal = split_curve(g, blocked, k, "equal", start=start).segments
        want = balanced_by_definition(blocked, equal, k)
        if want is None:
            assert s.segments.tolist() == equal.tolist()
        else:
            assert free_counts(blocked, s.segments).tolist() == want
    if split == "balanced" and n_starts == k:  # never worse than the free-cell cut
        base = split_curve(g, blocked, k, start=start).segments
        assert (segment_costs(g, blocked, s.segments, given_starts).max()
                <= segment_costs(g, blocked, base, given_starts).max())
    for i in range(n_starts, k):
        a, b = s.segments[i]
        taken = set(s.starts[:i].tolist()) | set(given_starts)
        unused = np.array([v for v in free.tolist() if v not in taken])
        own = unused[(unused >= a) & (unused <= b)]
        if i == 0 and not given_starts and a <= start <= b:
            assert s.starts[0] == start
        elif len(own):  # the first of its cells in the largest free area it touches
            area = [g.reachable_count(int(v), blocked) for v in own]  # igraph, the oracle
            assert s.starts[i] == own[int(np.argmax(area))]
        else:  # the nearest by index, the lower of two as near
            gap = np.maximum(a - unused, 0) + np.maximum(unused - b, 0)
            assert s.starts[i] == unused[np.argmin(gap)]


def test_a_default_start_avoids_a_sealed_pocket():
    g = graph_for("hilbert", 3)
    blocked = np.zeros(g.n, bool)
    # waypoint 32 at (4, 4) walled in by 33, 35 and 53 (31 below is blocked too)
    blocked[[31, 33, 35, 53]] = True
    s = split_curve(g, blocked, 2, "equal")
    assert s.segments.tolist() == [[0, 31], [32, 63]]
    assert s.starts[1] != 32 and s.starts[1] == 34  # the first in the large area
    assert g.reachable_count(32, blocked) == 1


def test_balanced_keeps_the_equal_cut_when_it_is_balanced_within_one_percent():
    big = graph_for("hilbert", 8)
    rng = np.random.default_rng(4)
    uniform = rng.random(big.n) < 0.1  # a quarter's free cells vary by ~50 of ~14,700
    assert (split_curve(big, uniform, 4).segments.tolist()
            == split_curve(big, uniform, 4, "equal").segments.tolist()
            == [[0, 16383], [16384, 32767], [32768, 49151], [49152, 65535]])
    g = graph_for("hilbert", 6)
    skewed = np.zeros(g.n, bool)
    skewed[:1500] = rng.random(1500) < 0.6  # the first quarter mostly blocked
    seg = split_curve(g, skewed, 4).segments
    counts = free_counts(skewed, seg)
    assert seg[0, 1] > 1023 and counts.max() - counts.min() <= 1

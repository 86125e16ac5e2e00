"""The region-by-region handover (the paper's Remark under "Non-Uniform Coverage") as a
resumable stepper: Lemma 1, the A -> B -> C records, chunk-size independence, edits while
paused and lazy sensing of C."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from helpers import STATIC, claim

from sfc_core.metrics import compute_metrics
from sfc_core.mosaic import Region, build_mosaic
from sfc_core.planner import EventKind, HandoverPlanner, plan_handover
from sfc_core.scenario import load_scenario

QUADS = [(0, 0, .5, .5), (0, .5, .5, 1), (.5, .5, 1, 1), (.5, 0, 1, .5)]
CURVES = ["hilbert", "moore", "zorder"]


def random_quadtree(rng: np.random.Generator, shuffle: bool = False):
    """A random quadtree tiling (depth <= 2) with random curves and iterations; the regions
    in tree order, or shuffled, so consecutive regions need not share a border."""
    regions = []

    def split(x0, y0, size, depth):
        if depth < 2 and rng.random() < 0.45:
            h = size / 2
            for dx, dy in ((0, 0), (0, h), (h, h), (h, 0)):
                split(x0 + dx, y0 + dy, h, depth + 1)
        else:
            k = int(rng.integers(1, 4 - depth // 2))
            regions.append(Region((x0, y0, x0 + size, y0 + size), k, str(rng.choice(CURVES))))

    split(0.0, 0.0, 1.0, 0)
    if len(regions) == 1:  # a mosaic needs borders to cross
        regions = [Region(q, int(rng.integers(1, 4)), str(rng.choice(CURVES))) for q in QUADS]
    if shuffle:
        regions = [regions[i] for i in rng.permutation(len(regions))]
    return build_mosaic(regions)


def random_case(seed: int):
    rng = np.random.default_rng(seed)
    m = random_quadtree(rng, shuffle=seed % 3 == 2)
    blocked = rng.random(m.graph.n) < rng.uniform(0, 0.4)
    start = int(rng.integers(0, m.graph.n))
    blocked[start] = False
    return m, blocked, start, ("paper", "nearest", "ba-star")[seed % 3]


def positions(run) -> np.ndarray:
    """pos[k]: where the agent stands after the first k events."""
    pos = [run.start]
    for kind, cell in zip(run.log.kind.tolist(), run.log.cell.tolist()):
        pos.append(cell if kind <= EventKind.VISIT else pos[-1])
    return np.array(pos)


def log_arrays(run):
    lg = run.log
    return lg.kind.copy(), lg.cell.copy(), lg.source.copy(), lg.target.copy()


def assert_same_log(p, q) -> None:
    for x, y in zip(log_arrays(p), log_arrays(q)):
        np.testing.assert_array_equal(x, y)
    assert p.handovers == q.handovers


# --------------------------------------------------------------------------- Lemma 1


@pytest.mark.parametrize("seed", range(24))
def test_lemma1_and_the_event_log_on_random_mosaics(seed):
    m, blocked, start, strategy = random_case(seed)
    run = HandoverPlanner(m, blocked, start, strategy)
    run.run_to_end()
    g = m.graph
    assert run.finished
    assert np.array_equal(run.visited, g.reachable(start, blocked))
    path = run.path
    assert path[0] == start and not blocked[path].any()
    assert all(b in g.neighbours(a) for a, b in zip(path[:-1], path[1:]))
    kind = run.log.kind
    assert (kind == EventKind.FINISH).sum() == 1 and kind[-1] == EventKind.FINISH
    # Every event's source is where the agent stood; a DETECT is sensed from a neighbour.
    pos = positions(run)
    np.testing.assert_array_equal(run.log.source, pos[:-1])
    for e in run.log.cell[kind == EventKind.DETECT].tolist():
        assert blocked[e]
    for c, s in run.detections.tolist():
        assert c in g.neighbours(s)
    # Nothing is sensed twice: a C found blocked on the way in is known to its region.
    det = run.detections[:, 0]
    assert len(det) == len(set(det.tolist()))
    np.testing.assert_array_equal(run.detected, np.isin(np.arange(g.n), det))
    np.testing.assert_array_equal(run.visit_count, np.bincount(path, minlength=g.n))
    assert run.moves == len(path) - 1 and run.current == path[-1]
    assert len(run.frontier) == 0 and run.target is None and run.route == []


def python_parents(self, source: int) -> tuple[np.ndarray, np.ndarray]:
    """The plain-Python search the crossing used before it moved to numba: breadth first
    from ``source`` through V (visited cells), neighbours in ascending index order, the
    first cell to reach a neighbour its parent; every call searches afresh."""
    g = self.graph
    dist = np.full(g.n, -1, np.int64)
    parent = np.full(g.n, -1, np.int64)
    dist[source] = 0
    queue = deque([source])
    while queue:
        u = queue.popleft()
        for w in sorted(int(v) for v in g.neighbours(u)):
            if self.visit_count[w] == 0 or dist[w] >= 0:
                continue
            dist[w] = dist[u] + 1
            parent[w] = u
            queue.append(w)
    return dist, parent


def test_the_crossing_search_gives_the_python_searchs_event_logs_on_400_random_mosaics(
        monkeypatch):
    """docs/performance.md: the search for B through V runs in numba (``bfs_visited``, its
    result kept while V does not grow) with the same event logs as the plain-Python search
    it replaced, on 400 random mosaics."""
    runs = crossings = 0
    for seed in range(400):
        m, blocked, start, strategy = random_case(seed)
        fast = plan_handover(m, blocked, start, strategy)
        with monkeypatch.context() as patched:
            patched.setattr(HandoverPlanner, "_parents_from", python_parents)
            slow = plan_handover(m, blocked, start, strategy)
        assert_same_log(fast, slow)
        runs += 1
        crossings += len(fast.handovers)
    assert crossings > 2 * runs  # the crossings, where the search is used, were many
    claim(runs)


def test_the_paper_remark_on_the_static_mosaic():
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    m = sc.mosaic
    run = plan_handover(m, sc.blocked_mask(), 0)
    # The README's figures for the handover crossing.
    assert run.moves == 421 and run.visited.sum() == 287
    first = run.handovers[0]
    # A ends region 0; B is a visited cell of region 0 on its border with region 1; C is
    # the cell of region 1 next to B, and the agent moves from B onto C.
    assert m.region[first.a] == 0 and m.region[first.b] == 0 and m.region[first.c] == 1
    assert first.c in m.graph.neighbours(first.b)
    path = run.path.tolist()
    i = path.index(first.c)
    assert path[i - 1] == first.b
    # Region 0 is finished before the agent leaves it: its cells come first in the path.
    assert set(m.region[run.path[:i]].tolist()) == {0}


@pytest.mark.parametrize("seed", range(10))
def test_handover_is_complete_on_random_quadrant_mosaics(seed):
    rng = np.random.default_rng(100 + seed)
    m = build_mosaic([Region(q, int(k)) for q, k in zip(QUADS, rng.integers(1, 5, size=4))])
    blocked = rng.random(m.graph.n) < rng.uniform(0, 0.45)
    blocked[0] = False
    run = plan_handover(m, blocked, 0)
    assert np.array_equal(run.visited, m.graph.reachable(0, blocked))
    assert not blocked[run.path].any()
    assert all(b in m.graph.neighbours(a) for a, b in zip(run.path[:-1], run.path[1:]))
    assert not (run.detected & ~blocked).any()


# --------------------------------------------------------------------------- handover records


@pytest.mark.parametrize("seed", range(24))
def test_handover_records_match_the_log(seed):
    m, blocked, start, strategy = random_case(seed)
    run = plan_handover(m, blocked, start, strategy)
    pos = positions(run)
    lg, g = run.log, m.graph
    entered = [int(m.region[start])]
    for h in run.handovers:
        assert 0 <= h.t_a <= h.t_b < h.t_c <= len(lg)
        assert pos[h.t_a] == h.a and pos[h.t_b] == h.b
        v = h.t_c - 1
        assert lg.kind[v] == EventKind.VISIT and lg.cell[v] == h.c and lg.source[v] == h.b
        assert v == h.t_b  # C is sensed from B and entered at once
        assert m.region[h.c] == h.region and m.region[h.b] in entered
        assert h.c in g.neighbours(h.b)
        # Between A and B only the walk over visited cells and the senses of blocked C's.
        between = lg.kind[h.t_a:h.t_b]
        assert set(between.tolist()) <= {EventKind.MOVE, EventKind.DETECT}
        assert (run.visit_count[lg.cell[h.t_a:h.t_b][between == EventKind.MOVE]] > 0).all()
        # The region entered had no visited cell before C.
        assert not (m.region[pos[:h.t_c]] == h.region).any()
        entered.append(h.region)
    assert len(set(entered)) == len(entered)


def test_the_fallback_and_skipped_regions_are_exercised():
    """The random cases above include crossings whose B lies outside the region just
    covered, and regions no visited cell borders (covered by the sweep-up)."""
    fallback = skipped = 0
    for seed in range(24):
        m, blocked, start, strategy = random_case(seed)
        run = plan_handover(m, blocked, start, strategy)
        prev = int(m.region[start])
        for h in run.handovers:
            fallback += m.region[h.b] != prev
            prev = h.region
        covered = {int(m.region[start])} | {h.region for h in run.handovers}
        skipped += len(set(range(int(m.region[start]), len(m.regions))) - covered)
    assert fallback and skipped


# --------------------------------------------------------------------------- the stepper


@pytest.mark.parametrize("seed", range(8))
def test_the_log_does_not_depend_on_the_chunk_sizes(seed):
    m, blocked, start, strategy = random_case(seed)
    whole = HandoverPlanner(m, blocked, start, strategy)
    whole.run_to_end()
    ones = HandoverPlanner(m, blocked, start, strategy)
    while not ones.finished:
        ev = ones.step()
        assert ev is not None and ev.index == len(ones.log) - 1
    assert ones.step() is None and ones.advance(5) == 0
    rng = np.random.default_rng(seed)
    chunks = HandoverPlanner(m, blocked, start, strategy)
    while not chunks.finished:
        want = int(rng.integers(1, 40))
        before = len(chunks.log)
        got = chunks.advance(want)
        assert got == len(chunks.log) - before
        assert got == want or chunks.finished
    assert chunks.advance(0) == 0
    assert_same_log(whole, ones)
    assert_same_log(whole, chunks)


@pytest.mark.parametrize("seed", range(8))
def test_state_between_steps(seed):
    m, blocked, start, strategy = random_case(seed)
    run = HandoverPlanner(m, blocked, start, strategy)
    g = m.graph
    src = np.repeat(np.arange(g.n), np.diff(g.nbr_ptr))
    rng = np.random.default_rng(seed)
    while not run.finished:
        run.advance(int(rng.integers(1, 25)))
        v = run.visited
        front = np.zeros(g.n, bool)
        front[g.nbr_idx[v[src]]] = True
        np.testing.assert_array_equal(run.frontier, np.flatnonzero(front & ~v & ~run.detected))
        assert run.current == run.path[-1] and run.moves == len(run.path) - 1
        np.testing.assert_array_equal(run.visit_count, np.bincount(run.path, minlength=g.n))
        if run.target is not None:
            r = run.route
            assert r[0] == run.current and r[-1] == run.target
            assert run.target in run.frontier
            assert all(b in g.neighbours(a) for a, b in zip(r[:-1], r[1:]))
            assert (run.visit_count[r[:-1]] > 0).all()
        else:
            assert run.route == []
    assert run.graph is g and run.start == start and run.strategy == strategy


def unsensed(run) -> np.ndarray:
    return np.flatnonzero(~run.visited & ~run.detected)


@pytest.mark.parametrize("seed", range(8))
def test_an_edit_while_paused_replays_exactly(seed):
    m, blocked, start, strategy = random_case(seed)
    rng = np.random.default_rng(1000 + seed)
    total = len(plan_handover(m, blocked, start, strategy).log)
    t = int(rng.integers(0, total))
    first = HandoverPlanner(m, blocked, start, strategy)
    while len(first.log) < t:
        first.advance(int(rng.integers(1, 30)) if len(first.log) + 30 < t else 1)
    assert len(first.log) == t
    edited = blocked.copy()
    for cell in rng.choice(unsensed(first), size=min(5, len(unsensed(first))), replace=False):
        edited[cell] = not edited[cell]
    first.set_blocked(edited)
    first.run_to_end()
    again = HandoverPlanner(m, blocked, start, strategy)
    assert again.advance(t) == t
    again.set_blocked(edited)
    again.run_to_end()
    assert_same_log(first, again)
    assert np.array_equal(first.blocked, edited)
    # Only unsensed cells changed, so the run covers the edited map's reachable set.
    assert np.array_equal(first.visited, m.graph.reachable(start, edited))
    assert not edited[first.path].any()


def find_run(want):
    for seed in range(60):
        m, blocked, start, strategy = random_case(seed)
        run = plan_handover(m, blocked, start, strategy)
        for h in run.handovers:
            if want(run, h):
                return m, blocked, start, strategy, run, h
    raise AssertionError("no random case has such a handover")


def test_c_is_sensed_only_when_the_agent_stands_on_b():
    m, blocked, start, strategy, run, h = find_run(
        lambda run, h: h.t_b > h.t_a and run.log.kind[h.t_b - 1] == EventKind.MOVE)
    p = HandoverPlanner(m, blocked, start, strategy)
    p.advance(h.t_b - 1)
    assert p.target == h.c and p.route[-2:] == [h.b, h.c]  # on its way to B, C not sensed
    p.advance(1)
    assert p.current == h.b and p.target == h.c
    edited = blocked.copy()
    edited[h.c] = True
    p.set_blocked(edited)
    ev = p.step()
    assert (ev.kind, ev.cell, ev.source) == (EventKind.DETECT, h.c, h.b)
    p.run_to_end()
    assert np.array_equal(p.visited, m.graph.reachable(start, edited))
    assert not edited[p.path].any()
    assert h.c not in [x.c for x in p.handovers if x.region == h.region]


def test_a_c_sensed_blocked_can_be_freed_before_it_is_sensed():
    def detects_a_c_first(run, h):
        k = run.log.kind[h.t_a:h.t_b]
        return (k == EventKind.DETECT).any()

    m, blocked, start, strategy, run, h = find_run(detects_a_c_first)
    i = h.t_a + int(np.flatnonzero(run.log.kind[h.t_a:h.t_b] == EventKind.DETECT)[0])
    c, b = int(run.log.cell[i]), int(run.log.source[i])
    p = HandoverPlanner(m, blocked, start, strategy)
    p.advance(i)
    edited = blocked.copy()
    edited[c] = False
    p.set_blocked(edited)
    ev = p.step()
    assert (ev.kind, ev.cell, ev.source) == (EventKind.VISIT, c, b)
    assert (p.handovers[-1].b, p.handovers[-1].c) == (b, c)
    assert p.handovers[-1].t_c == i + 1
    p.run_to_end()
    assert np.array_equal(p.visited, m.graph.reachable(start, edited))


def test_an_edit_reaches_the_region_in_progress():
    m, blocked, start, strategy, run, h = find_run(lambda run, h: True)
    # Block, while paused right after entering C, an unsensed cell of the region entered.
    p = HandoverPlanner(m, blocked, start, strategy)
    p.advance(h.t_c)
    lo, hi = m.offsets[h.region], m.offsets[h.region + 1]
    cells = [v for v in unsensed(p) if lo <= v < hi and not blocked[v]]
    edited = blocked.copy()
    edited[cells] = True
    p.set_blocked(edited)
    p.run_to_end()
    assert not p.visited[cells].any()
    assert np.array_equal(p.visited, m.graph.reachable(start, edited))


# --------------------------------------------------------------------------- one-call API


def test_plan_handover_is_the_stepper_run_to_the_end():
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    blocked = sc.blocked_mask()
    run = plan_handover(sc.mosaic, blocked, 0)
    p = HandoverPlanner(sc.mosaic, blocked, 0)
    while p.advance(7):
        pass
    assert isinstance(run, HandoverPlanner) and run.finished
    assert_same_log(run, p)
    for name in ("path", "first_visits", "detections", "visited", "detected", "visit_count"):
        np.testing.assert_array_equal(getattr(run, name), getattr(p, name))
    assert (run.moves, run.current) == (p.moves, p.current)
    assert [(x.region, x.a, x.b, x.c) for x in run.handovers] == \
        [(x.region, x.a, x.b, x.c) for x in p.handovers]
    metrics = compute_metrics(run)
    assert metrics.coverage == 100.0 and metrics.moves == 421 and metrics.unique == 287
    assert metrics.detected == len(run.detections)


def test_a_mosaic_without_obstacles_needs_no_sweep_up():
    m = build_mosaic([Region(q, k) for q, k in zip(QUADS, (2, 1, 2, 1))])
    run = plan_handover(m, np.zeros(m.graph.n, bool), 0)
    assert run.visited.all() and len(run.handovers) == 3
    # After the last handover the agent never leaves the last region: the sweep-up has
    # nothing to do and emits only the FINISH.
    last = run.handovers[-1]
    assert (m.region[positions(run)[last.t_c:]] == 3).all()
    assert run.log.kind[-1] == EventKind.FINISH and run.log.cell[-1] == run.current


@pytest.mark.parametrize("args,message", [
    (dict(start=-1), r"start: -1 is outside 0\.\.75"),
    (dict(start=76), r"start: 76 is outside 0\.\.75"),
    (dict(start=5, block=[5]), r"start: waypoint 5 is blocked"),
    (dict(shape=75), r"blocked: expected 76 cells, got shape \(75,\)"),
    (dict(strategy="snake"), r"strategy: 'snake' is not one of"),
])
def test_bad_inputs_name_the_field(args, message):
    m = build_mosaic([Region(q, k) for q, k in zip(QUADS, (3, 1, 1, 1))])
    assert m.graph.n == 76
    blocked = np.zeros(args.get("shape", 76), bool)
    blocked[args.get("block", [])] = True
    with pytest.raises(ValueError, match=message):
        HandoverPlanner(m, blocked, args.get("start", 0), args.get("strategy", "paper"))


def test_set_blocked_checks_the_shape():
    m = build_mosaic([Region(q, k) for q, k in zip(QUADS, (3, 1, 1, 1))])
    p = HandoverPlanner(m, np.zeros(76, bool))
    with pytest.raises(ValueError, match=r"blocked: expected 76 cells"):
        p.set_blocked(np.zeros(81, bool))


def test_a_is_where_the_regions_coverage_ended_after_a_failed_pass():
    # Region 3's cells left of x = 0.625 are blocked: from region 2 the first pass tries the
    # shared border, finds every C blocked, and the second pass finds a way in elsewhere.
    regions = [Region((0, 0, .5, .5), 2), Region((.5, 0, 1, .5), 2),
               Region((0, .5, .5, 1), 2), Region((.5, .5, 1, 1), 2)]
    m = build_mosaic(regions)
    blocked = np.zeros(m.graph.n, bool)
    region3 = np.arange(m.offsets[3], m.offsets[4])
    blocked[region3[m.graph.centres[region3, 0] < .625]] = True
    run = plan_handover(m, blocked)
    h = run.handovers[-1]
    assert h.region == 3
    log = run.log
    # the crossing's events (walks to B and senses of C) all pursue cells of region 3 ...
    assert (m.region[log.target[h.t_a:h.t_c]] == 3).all()
    assert (log.kind[h.t_a:h.t_c] == EventKind.DETECT).any()  # the failed pass
    # ... and the event before it is region 2's coverage, which ended on a
    assert m.region[log.target[h.t_a - 1]] != 3
    assert positions(run)[h.t_a] == h.a


def test_regions_before_the_starts_are_covered_in_turn_not_by_the_sweep_up():
    m = build_mosaic([Region((0, 0, .5, .5), 2), Region((0, .5, .5, 1), 2),
                      Region((.5, .5, 1, 1), 2), Region((.5, 0, 1, .5), 2)])
    start = int(m.offsets[2]) + 5
    run = plan_handover(m, np.zeros(m.graph.n, bool), start)
    assert [h.region for h in run.handovers] == [3, 0, 1]
    # each region's first visits come in one block, in that order: nothing left to sweep up
    owner = m.region[run.first_visits]
    blocks = [int(owner[0])] + [int(r) for p, r in zip(owner, owner[1:]) if r != p]
    assert blocks == [2, 3, 0, 1]
    assert run.log.kind[-1] == EventKind.FINISH and run.visited.all()
    assert run.sweep_from == len(run.log) - 1  # the sweep-up had nothing left but FINISH


def test_the_sweep_up_covers_the_region_the_order_skipped():
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    m = sc.mosaic
    run = plan_handover(m, sc.blocked_mask(), 0)
    assert [h.region for h in run.handovers] == [1, 3]  # region 2 has no way in from 1
    t = run.sweep_from
    assert t is not None and t > run.handovers[-1].t_c
    visits = run.log.kind == EventKind.VISIT
    first_in_2 = np.flatnonzero(visits & (m.region[run.log.cell] == 2))
    assert first_in_2.size and first_in_2.min() >= t

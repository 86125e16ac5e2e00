"""Obstacles that appear, vanish and move (issue 12), on the shared team planner: safety against
the schedule over thousands of random schedules, movers that yield, termination, coverage of
what is eventually free, and the static case unchanged."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from helpers import claim

from sfc_core.grid import graph_for, index_grid
from sfc_core.kernels.codes import EventKind
from sfc_core.planner import plan
from sfc_core.kernels.agents import WHEEL, AgentStatus
from sfc_core.planner.agents import MultiAgentPlanner

NEVER = np.iinfo(np.int64).max


def schedule(n: int, spans: list[tuple[int, int, int]],
             walks: list[tuple[list[int], int, bool]]) -> SimpleNamespace:
    """A schedule in the planner's arrays from (cell, from, until) spans and (walk, start,
    loop) movers (what sfc_core.map.dynamic compiles a scenario's entries to)."""
    spans = sorted(spans)
    ptr = np.zeros(n + 1, np.int32)
    np.add.at(ptr, np.array([c + 1 for c, _, _ in spans], int), 1)
    lengths = [len(w) for w, _, _ in walks]
    return SimpleNamespace(
        span_ptr=np.cumsum(ptr).astype(np.int32),
        span_from=np.array([a for _, a, _ in spans], np.int64),
        span_until=np.array([b for _, _, b in spans], np.int64),
        walk_ptr=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32),
        walk_cells=np.array([c for w, _, _ in walks for c in w], np.int32),
        walk_start=np.array([s for _, s, _ in walks], np.int64),
        walk_loop=np.array([lp for _, _, lp in walks], np.bool_))


def random_schedule(rng, graph, blocked):
    n = graph.n
    spans = []
    for c in rng.choice(n, int(rng.integers(0, n // 4 + 1)), replace=False):
        a = int(rng.integers(0, 60))
        b = NEVER if rng.random() < 0.3 else a + int(rng.integers(1, 60))
        spans.append((int(c), a, b))
    walks = []
    free = np.flatnonzero(~blocked)
    for _ in range(int(rng.integers(0, 5))):
        w = [int(rng.choice(free))]
        for _ in range(int(rng.integers(1, 40))):
            nbrs = [int(v) for v in graph.neighbours(w[-1]) if not blocked[v]] + [w[-1]]
            w.append(int(rng.choice(nbrs)))
        loop = bool(rng.random() < 0.5) and (w[0] == w[-1] or w[0] in graph.neighbours(w[-1]))
        walks.append((w, int(rng.integers(0, 30)), loop))
    return schedule(n, spans, walks), spans, walks


def span_blocked(spans, cell: int, t: int) -> bool:
    return any(c == cell and a <= t < b for c, a, b in spans)


def check_safety(graph, blocked, spans, walks, m: MultiAgentPlanner) -> None:
    pos, movers = m.positions, m.mover_positions
    t_len, k = pos.shape
    for t in range(t_len):
        on = set(movers[t][movers[t] >= 0].tolist())
        for i in range(k):
            c = int(pos[t, i])
            if m.failed_at[i] >= 0 and t > m.failed_at[i]:
                continue
            assert not blocked[c]
            assert c not in on, f"agent {i} and a mover on {c} at step {t}"
            if t and pos[t - 1, i] != c:  # it entered c at t: c was free when sensed, at t-1
                assert not span_blocked(spans, c, t - 1), f"agent {i} entered blocked {c} at {t}"
    for j, (walk, start, loop) in enumerate(walks):
        place = -1
        for t in range(t_len):
            cell = int(movers[t, j])
            if t < start:
                assert cell == -1
                continue
            if cell == -1:  # not yet on (it yields to an agent on its first cell)
                assert place == -1 and walk[0] in pos[t].tolist()
                continue
            nxt = 0 if place == -1 else place + 1 if place + 1 < len(walk) else 0 if loop else place
            if place >= 0 and cell == walk[place] and (nxt == place or walk[nxt] != cell):
                # it waited (or stays at its end): only ever for an agent on its next cell
                assert nxt == place or walk[nxt] in pos[t].tolist(), \
                    f"mover {j} waited at step {t - 1} with no agent on {walk[nxt]}"
                continue
            assert cell == walk[nxt], f"mover {j} left its walk at step {t}"
            place = nxt


def check_standoff_finishes(graph, blocked, walks, m: MultiAgentPlanner) -> int:
    """An agent finished at the step it gave a target up can never move again: each of its
    neighbours is a static obstacle or holds, for good, a mover that waits on the agent
    (``movers_stuck``) or whose walk ended there.  Returns how many such finishes it saw."""
    log = m.log
    time, agent, kind, cell = (np.asarray(log.time), np.asarray(log.agent),
                               np.asarray(log.kind), np.asarray(log.cell))
    stuck = set(m.movers_stuck().tolist())
    last = m.mover_positions[-1]
    ended = {int(last[j]) for j, (w, _, loop) in enumerate(walks)
             if not loop and last[j] == w[-1]}
    seen = 0
    for e in np.flatnonzero(kind == EventKind.FINISH):
        i, t = int(agent[e]), int(time[e])
        if not ((agent == i) & (time == t) & (kind == EventKind.REROUTE) & (cell == -1)).any():
            continue  # finished with nothing left to choose
        c = int(m.positions[-1, i])
        for u in graph.neighbours(c):
            assert blocked[u] or int(u) in stuck or int(u) in ended, \
                f"agent {i} finished at {t} on {c}, but {u} could open"
        seen += 1
    return seen


def test_an_empty_schedule_is_the_static_run():
    rng = np.random.default_rng(3)
    for _ in range(40):
        graph = graph_for("hilbert", int(rng.integers(2, 5)))
        blocked = rng.random(graph.n) < 0.25
        free = np.flatnonzero(~blocked)
        start = int(free[0])
        static = plan(graph, blocked, start)
        m = MultiAgentPlanner(graph, blocked, [start], [(0, graph.n - 1)],
                              schedule=schedule(graph.n, [], []))
        m.run_to_end()
        assert not m.dynamic
        assert np.array_equal(m.positions[:, 0], static.path)
        assert all(np.array_equal(a, b) for a, b in zip(
            m.agent_events(0), (static.log.kind, static.log.cell, static.log.source,
                                static.log.target)))


def eventually_free_by_hand(graph, blocked, spans, walks, m: MultiAgentPlanner) -> np.ndarray:
    """(n,) bool, from the test's own spans and walks: free from the schedule's last change
    on (no static obstacle, no span that never vanishes, not on a looping mover's walk nor a
    stopping mover's last cell, nor a cell a mover waits on for good, ``stuck_by_stepping``),
    minus the cells reported never free when sensed (in O at the end, no static obstacle),
    and reachable from a start through such cells (igraph)."""
    free = ~blocked.copy()
    for c, _, b in spans:
        if b == NEVER:
            free[c] = False
    for walk, _, loop in walks:
        free[walk if loop else walk[-1:]] = False
    for c in stuck_by_stepping(m, walks):
        if c >= 0:
            free[c] = False
    free &= ~(m.detected & ~blocked)  # reported, never hidden
    out = np.zeros(graph.n, bool)
    for s in m.starts:
        if free[s]:
            out |= graph.reachable(int(s), ~free)
    return out


def check_reports(blocked, spans, m: MultiAgentPlanner, retries: int) -> dict[int, int]:
    """Each detection is of a cell blocked at that step (a static obstacle, a span, a mover
    or another agent on it): reported, never made up.  Returns, for each cell reported never
    free when sensed (in O at the end, no static obstacle), how often it was tried: sensed
    blocked, or given up for want of a route."""
    log = m.log
    time, kind, cell, target = (np.asarray(log.time), np.asarray(log.kind),
                                np.asarray(log.cell), np.asarray(log.target))
    movers, pos = m.mover_positions, m.positions
    for e in np.flatnonzero(kind == EventKind.DETECT):
        t, c = int(time[e]), int(cell[e])
        assert (blocked[c] or span_blocked(spans, c, t) or c in movers[t].tolist()
                or c in pos[t].tolist()), f"{c} detected at {t}, but it was free"
    gave_up = (kind == EventKind.REROUTE) & (cell == -1)
    return {int(c): int(((kind == EventKind.DETECT) & (cell == c)).sum()
                        + (gave_up & (target == c)).sum())
            for c in np.flatnonzero(m.detected & ~blocked)}


def test_two_thousand_random_schedules_keep_safety_termination_and_completeness():
    """Safety (never on a cell blocked then, never where a mover stands), termination, sound
    standoff finishes and detections, and completeness as docs/guide/cli.md ("A changing
    map") defines it: every eventually free cell reachable from a start without crossing a
    cell reported as never free when sensed is visited, and each reported cell was tried
    the whole budget (retries + 1 times), blocked each time -- except in a run that ended in
    a standoff (an agent that can never move again; the cells behind the mover it waits for
    stay unvisited), and those are counted."""
    rng = np.random.default_rng(12)
    runs = standoffs = standoff_runs = short = 0
    while runs < 2000:
        graph = graph_for("hilbert", int(rng.integers(2, 5)))
        blocked = rng.random(graph.n) < rng.choice([0.0, 0.1, 0.25])
        k = int(rng.integers(1, 4))
        free = np.flatnonzero(~blocked)
        if len(free) < k + 1:
            continue
        sched, spans, walks = random_schedule(rng, graph, blocked)
        starts = rng.choice(free, k, replace=False).tolist()
        cuts = np.linspace(0, graph.n, k + 1).astype(int)
        patience, retry, retries = (int(rng.integers(0, 4)), int(rng.integers(1, 30)),
                                    int(rng.integers(0, 4)))
        m = MultiAgentPlanner(graph, blocked, starts, np.stack([cuts[:-1], cuts[1:] - 1], 1),
                              schedule=sched, patience=patience, retry=retry, retries=retries)
        m.run_to_end(max_steps=200 * graph.n)  # the retry budget bounds every run
        assert m.finished, "the run did not terminate"
        check_safety(graph, blocked, spans, walks, m)
        tries = check_reports(blocked, spans, m, retries)
        seen = check_standoff_finishes(graph, blocked, walks, m)
        standoffs += seen
        standoff_runs += bool(seen)
        missed = np.flatnonzero(eventually_free_by_hand(graph, blocked, spans, walks, m)
                                & ~m.visited)
        if seen:
            short += bool(len(missed))
        else:
            assert not len(missed), f"run {runs}: eventually free cells {missed} not visited"
            assert all(n == retries + 1 for n in tries.values()), \
                f"run {runs}: a cell reported never free was not tried {retries} + 1 times"
        runs += 1
    # docs/performance.md: "The 2,000 random schedules also check each such finish against
    # movers_stuck: 65 of them"; docs/guide/cli.md: of those, 2 leave cells unvisited.
    assert (standoffs, short) == (65, 2), (standoffs, standoff_runs, short)
    claim(runs)


def test_far_movers_are_stepped_lazily_yet_exactly():
    """On a larger map most movers are far from every agent and are not stepped (only looked
    at when they could first come near): their recorded walks, waits and the agents' safety
    still hold to the schedule, for long walks that leave and come back, looping or not, and
    for movers that start or are next looked at more than the timing wheel's span ahead."""
    rng = np.random.default_rng(5)
    for it in (6, 7):
        graph = graph_for("hilbert", it)
        blocked = rng.random(graph.n) < 0.1
        free = np.flatnonzero(~blocked)
        walks = []
        for _ in range(12):
            w = [int(rng.choice(free))]
            for _ in range(int(rng.integers(200, 3000))):
                nbrs = [int(v) for v in graph.neighbours(w[-1]) if not blocked[v]] + [w[-1]]
                w.append(int(rng.choice(nbrs)))
            loop = w[0] == w[-1] or w[0] in graph.neighbours(w[-1])
            walks.append((w, int(rng.integers(0, 3 * WHEEL)), loop))
        for k in (1, 3):
            starts = rng.choice(free, k, replace=False).tolist()
            cuts = np.linspace(0, graph.n, k + 1).astype(int)
            m = MultiAgentPlanner(graph, blocked, starts,
                                  np.stack([cuts[:-1], cuts[1:] - 1], 1),
                                  schedule=schedule(graph.n, [], walks))
            m.run_to_end(max_steps=200 * graph.n)
            assert m.finished
            check_safety(graph, blocked, [], walks, m)
            assert np.array_equal(m.mover_positions[-1], m.movers_at(m.time))


def test_a_door_that_opens_lets_the_agent_through():
    graph = graph_for("hilbert", 4)
    grid = index_grid(graph.cells)
    blocked = np.zeros(graph.n, bool)
    blocked[grid[8, :]] = True
    door = [int(grid[8, 7]), int(grid[8, 8])]
    blocked[door] = False
    m = MultiAgentPlanner(graph, blocked, [0], [(0, graph.n - 1)],
                          schedule=schedule(graph.n, [(d, 0, 40) for d in door], []))
    m.run_to_end()
    assert m.visited[~blocked].all(), "the far side of the door was not covered"
    assert m.detected_at[door].min() < 40  # it met the closed door first
    kinds = m.log.kind
    assert (kinds == EventKind.RETRY).sum() >= 2 and not m.detected[door].any()


def test_a_mover_in_a_corridor_makes_the_agent_wait_then_reroute():
    graph = graph_for("hilbert", 3)
    grid = index_grid(graph.cells)
    # a mover parks on the cell the agent's route back must cross, from step 0 on
    path = plan(graph, np.zeros(graph.n, bool), 0).path
    park = int(path[5])
    m = MultiAgentPlanner(graph, np.zeros(graph.n, bool), [0], [(0, graph.n - 1)],
                          schedule=schedule(graph.n, [], [([park], 0, False)]), patience=2)
    m.run_to_end()
    check_safety(graph, np.zeros(graph.n, bool), [], [([park], 0, False)], m)
    assert not m.visited[park] and m.visited.sum() == graph.n - 1
    assert park in m.detected_at.nonzero()[0] or m.detected[park]
    assert grid.shape == (8, 8)


def test_an_idle_agent_steps_aside_for_a_mover():
    """The agent covers 0..14 of the 4 x 4 grid by step 14 and waits on 14 for its retries of
    15 (shut until 200).  A mover walks 13 -> 14 -> 1 -> 2 from step 20.  Movers always yield,
    so without the rule the mover would wait at 13 for ever.  With it: the mover waits one
    step (21), the agent steps aside to 1 as the mover takes 14 (22); the mover waits on 1
    (23), the agent steps on to 0 and the mover takes 1 (24), then 2 (25)."""
    graph = graph_for("hilbert", 2)
    free = np.zeros(graph.n, bool)
    walk = ([13, 14, 1, 2], 20, False)
    m = MultiAgentPlanner(graph, free, [0], [(0, graph.n - 1)],
                          schedule=schedule(graph.n, [(15, 0, 200)], [walk]), retry=50)
    m.run_to_end()
    check_safety(graph, free, [(15, 0, 200)], [walk], m)
    assert m.mover_positions[20:26, 0].tolist() == [13, 13, 14, 14, 1, 2]
    assert m.positions[20:26, 0].tolist() == [14, 14, 1, 1, 0, 0]


def stuck_by_stepping(m: MultiAgentPlanner, walks) -> list[int]:
    """The standoffs step by step: each mover walks on from its place at the end, agents
    standing still, until its next cell is an agent's (it stops there for good), its walk
    ends, or a lap is done."""
    standing = {int(c) for i, c in enumerate(m.current) if m.status[i] != AgentStatus.FAILED}
    waits = np.bincount(m.mover_waits[:, 1], minlength=len(walks))
    out = []
    for j, (walk, start, loop) in enumerate(walks):
        a = m.time - start + 1 - int(waits[j])  # advances made: its place is a - 1
        place = -1 if a <= 0 else (a - 1) % len(walk) if loop else min(a - 1, len(walk) - 1)
        if place < 0:
            if walk[0] in standing:
                out.append(-1)
                continue
            place = 0
        got = -1
        for _ in range(len(walk)):
            nxt = (place + 1) % len(walk) if loop else place + 1
            if nxt >= len(walk):
                break
            if walk[nxt] in standing and walk[nxt] != walk[place]:
                got = walk[place]
                break
            place = nxt
        out.append(got)
    return out


def test_standoffs_are_those_a_step_by_step_walk_finds():
    rng = np.random.default_rng(21)
    for _ in range(300):
        graph = graph_for("hilbert", int(rng.integers(2, 4)))
        blocked = rng.random(graph.n) < 0.1
        free = np.flatnonzero(~blocked)
        k = int(rng.integers(1, 3))
        if len(free) < k + 1:
            continue
        sched, _, walks = random_schedule(rng, graph, blocked)
        starts = rng.choice(free, k, replace=False).tolist()
        cuts = np.linspace(0, graph.n, k + 1).astype(int)
        m = MultiAgentPlanner(graph, blocked, starts, np.stack([cuts[:-1], cuts[1:] - 1], 1),
                              schedule=sched, retry=int(rng.integers(1, 20)))
        m.run_to_end(max_steps=200 * graph.n)
        assert m.movers_stuck().tolist() == stuck_by_stepping(m, walks)

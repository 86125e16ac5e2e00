"""Several agents (issue 11): K = 1 is the single-agent run, and over thousands of random maps
the team keeps Lemma 1 for the union, never collides, never swaps, moves only between
neighbours, never enters a blocked cell and always terminates."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import claim

from sfc_core.grid import graph_for
from sfc_core.planner import plan
from sfc_core.planner.agents import AgentStatus, MultiAgentPlanner, plan_agents


def random_cut(rng, n: int, k: int) -> np.ndarray:
    cuts = np.sort(rng.choice(np.arange(1, n), k - 1, replace=False))
    return np.stack([np.concatenate([[0], cuts]), np.concatenate([cuts - 1, [n - 1]])], 1)


def living_mask(m: MultiAgentPlanner) -> np.ndarray:
    """(T, K): the agent is on the map at that step (a failed one leaves at its step)."""
    steps = np.arange(len(m.positions))[:, None]
    failed = m.failed_at
    return (failed[None, :] < 0) | (steps < failed[None, :])


def check_team(graph, blocked: np.ndarray, m: MultiAgentPlanner) -> None:
    """Every property of issue 11's model, read off the run."""
    assert m.finished
    pos = m.positions.astype(np.int64)
    t_len, k = pos.shape
    on_map = living_mask(m)
    # never two agents on one cell at one step
    tagged = np.where(on_map, pos, -1 - np.arange(k)[None, :])
    srt = np.sort(tagged, axis=1)
    assert not np.any(srt[:, 1:] == srt[:, :-1]), "two agents on one cell"
    # moves are waits or steps between 4-neighbours, never onto a blocked cell
    cells = graph.cells.astype(np.int64)
    step = np.abs(cells[pos[1:]] - cells[pos[:-1]]).sum(axis=2)
    assert np.all((step == 0) | (step == 1)), "a move between cells that are not neighbours"
    assert not np.any(blocked[pos]), "an agent entered a blocked cell"
    # never two agents swapping cells in one step
    for i in range(k):
        for j in range(i + 1, k):
            swap = ((pos[1:, i] == pos[:-1, j]) & (pos[1:, j] == pos[:-1, i])
                    & (pos[1:, i] != pos[:-1, i]) & on_map[1:, i] & on_map[1:, j])
            assert not swap.any(), f"agents {i} and {j} swapped cells"
    # what they know is true, and Lemma 1 holds for the union of the living
    visited = m.visited
    assert not np.any(visited & blocked)
    assert not np.any(m.detected & ~blocked)
    reach = np.zeros(graph.n, bool)
    for i in np.flatnonzero(m.failed_at < 0):
        reach |= graph.reachable_mask(int(m.starts[i]), blocked)
    assert np.array_equal(visited & reach, reach), "a reachable free cell was never visited"
    # each agent's record agrees with the positions
    for i in range(k):
        path = m.path(i)
        moved = pos[1:, i] != pos[:-1, i]
        assert np.array_equal(path, np.concatenate([[pos[0, i]], pos[1:, i][moved]]))
        assert m.moves[i] == moved.sum()
    assert np.all(m.status != AgentStatus.ACTIVE)


def random_team(rng, iteration: int, k: int, fraction: float):
    graph = graph_for("hilbert", iteration)
    blocked = rng.random(graph.n) < fraction
    free = np.flatnonzero(~blocked)
    if len(free) < k:
        return None
    starts = rng.choice(free, k, replace=False).tolist()
    return graph, blocked, starts, random_cut(rng, graph.n, k)


def test_one_agent_is_the_single_agent_run():
    rng = np.random.default_rng(11)
    trial = 0
    while trial < 60:
        it = int(rng.integers(1, 6))
        graph = graph_for("hilbert", it)
        blocked = rng.random(graph.n) < rng.choice([0.0, 0.1, 0.3, 0.5])
        free = np.flatnonzero(~blocked)
        if not len(free):
            continue
        start = int(rng.choice(free))
        single = plan(graph, blocked, start)
        team = plan_agents(graph, blocked, [start], [(0, graph.n - 1)])
        assert team.time == single.moves, trial
        assert np.array_equal(team.positions[:, 0], single.path)
        for mine, theirs in zip(team.agent_events(0), (single.log.kind, single.log.cell,
                                                       single.log.source, single.log.target)):
            assert np.array_equal(mine, theirs), trial
        assert np.array_equal(team.visited, single.visited)
        assert np.array_equal(team.detected, single.detected)
        assert team.waits[0] == 0 and team.finished_at[0] == single.moves
        trial += 1
    claim(trial)


def test_two_thousand_random_teams_keep_every_property():
    rng = np.random.default_rng(2026)
    runs = 0
    while runs < 2000:
        made = random_team(rng, int(rng.integers(2, 6)), int(rng.integers(2, 9)),
                           float(rng.choice([0.0, 0.1, 0.2, 0.3, 0.45])))
        if made is None:
            continue
        graph, blocked, starts, segments = made
        m = MultiAgentPlanner(graph, blocked, starts, segments)
        m.run_to_end(max_steps=8 * graph.n * len(starts))  # a deadlock would stop here unfinished
        check_team(graph, blocked, m)
        runs += 1
    claim(runs)


def test_failures_keep_coverage_complete_while_one_agent_lives():
    rng = np.random.default_rng(7)
    runs = 0
    while runs < 400:
        k = int(rng.integers(2, 9))
        made = random_team(rng, int(rng.integers(2, 6)), k, float(rng.choice([0.0, 0.1, 0.3])))
        if made is None:
            continue
        graph, blocked, starts, segments = made
        dead = rng.choice(k, int(rng.integers(1, k)), replace=False)  # one at least lives
        failures = {int(a): int(rng.integers(0, 40)) for a in dead}
        m = MultiAgentPlanner(graph, blocked, starts, segments, failures)
        m.run_to_end(max_steps=8 * graph.n * k)
        check_team(graph, blocked, m)
        for a, t in failures.items():
            if m.failed_at[a] >= 0:
                assert m.failed_at[a] == t
                assert np.all(m.positions[t:, a] == m.positions[t, a])
            else:  # it finished before its failure step
                assert 0 <= m.finished_at[a] <= t
        runs += 1
    claim(runs)


def test_a_stopped_agent_leaves_its_segment_to_the_others():
    graph = graph_for("hilbert", 5)
    blocked = np.zeros(graph.n, bool)
    quarter = graph.n // 4
    segments = [(i * quarter, (i + 1) * quarter - 1) for i in range(4)]
    m = MultiAgentPlanner(graph, blocked, [s for s, _ in segments], segments)
    m.advance(10)
    m.fail(2)
    m.run_to_end()
    assert m.failed_at[2] == 10 and m.status[2] == AgentStatus.FAILED
    assert m.visited.all()
    others = np.zeros(graph.n, bool)
    for i in (0, 1, 3):
        others[m.first_visits(i)] = True
    lo, hi = segments[2]
    assert others[lo:hi + 1].sum() == (hi - lo + 1) - len(m.first_visits(2))
    assert m.steals > 0


def test_every_agent_failing_ends_the_run():
    graph = graph_for("hilbert", 3)
    m = plan_agents(graph, np.zeros(graph.n, bool), [0, 40],
                    [(0, 31), (32, 63)], failures={0: 3, 1: 5})
    assert m.finished and m.time == 5
    assert list(m.failed_at) == [3, 5]


def test_four_agents_on_the_empty_map_need_about_a_quarter_of_the_time():
    graph = graph_for("hilbert", 6)
    q = graph.n // 4
    segments = [(i * q, (i + 1) * q - 1) for i in range(4)]
    m = plan_agents(graph, np.zeros(graph.n, bool), [s for s, _ in segments], segments)
    # each sweeps its quarter along the curve: a quarter of the moves, no waits
    assert m.time == q - 1
    assert m.waits.sum() == 0 and m.moves.sum() == graph.n - 4


@pytest.mark.parametrize("starts, segments, field", [
    ([0, 0], [(0, 7), (8, 15)], "starts"),
    ([0, 5], [(0, 7), (9, 15)], "segments"),
    ([0, 5], [(0, 7)], "segments"),
    ([0, 99], [(0, 7), (8, 15)], "start"),
])
def test_bad_inputs_name_their_field(starts, segments, field):
    graph = graph_for("hilbert", 2)
    with pytest.raises(ValueError, match=f"^{field}"):
        MultiAgentPlanner(graph, np.zeros(graph.n, bool), starts, segments)


def test_a_start_on_a_blocked_cell_is_refused():
    graph = graph_for("hilbert", 2)
    blocked = np.zeros(graph.n, bool)
    blocked[5] = True
    with pytest.raises(ValueError, match="^start: waypoint 5 is blocked"):
        MultiAgentPlanner(graph, blocked, [0, 5], [(0, 7), (8, 15)])


def test_golden_two_agents_at_iteration_3_worked_by_hand():
    """The empty 8 x 8 Hilbert grid (iteration 3), agent 0 on [0, 47] from 0, agent 1 on
    [48, 63] from 48.  The grid, y up:

        7  63 62 49 48 47 44 43 42
        6  60 61 50 51 46 45 40 41
        5  59 56 55 52 33 34 39 38
        4  58 57 54 53 32 35 36 37
        3   5  6  9 10 31 28 27 26
        2   4  7  8 11 30 29 24 25
        1   3  2 13 12 17 18 23 22
        0   0  1 14 15 16 19 20 21

    - t = 1..15: each follows the curve, agent 0 to 15 and agent 1 to 63.
    - t = 16: agent 1's segment is done.  It steals from agent 0, whose rest is 16..47 and
      whose p is 16: the midpoint is (16 + 47) // 2 = 31, so agent 1 takes 32..47.  Its least
      reachable cell there is 32, next to 53, six steps away.  A team's routes are A*'s (the
      Manhattan distance to p, less one): every cell on the way has f = g + h = 6, and among
      equal f it expands the cell found last, neighbours being found in ascending index
      order: from 63, 62 (not 60); from 62, 61 (not 49); then 56, 57, 54 and 53, next to 32.
      It walks 62 61 56 57 54 53
      (t = 16..21) and visits 32 at t = 22, then 33..44 at t = 23..34.
    - t = 16..31: agent 0 visits 16..31; at t = 31 its segment 0..31 is done.
    - t = 32: agent 0 steals from agent 1 (at 41, p = 42, rest 42..47, midpoint 44): it takes
      45..47.  From 31, A* finds 28 and 32 at f = 3 and expands 32, found last; then 35 and
      34, next to 45: it walks 32 35 34 (t = 32..34)
      and visits 45 at t = 35, then 46 at t = 36.
    - t = 35: agent 1 (44 done) steals from agent 0 (p = 45, rest 45..47, midpoint 46): 47,
      next to it, visited at once.
    - t = 36: agent 1 has nothing: 46 is agent 0's p; it waits.  After it every cell is
      visited and both are finished at 36.
    Makespan 36; moves 36 + 35 = 71 = 62 first visits + 9 revisits (the two detours); one
    agent alone needs 63 moves, a speed-up of 1.75."""
    graph = graph_for("hilbert", 3)
    m = plan_agents(graph, np.zeros(64, bool), [0, 48], [(0, 47), (48, 63)])
    assert m.positions[:, 0].tolist() == [*range(32), 32, 35, 34, 45, 46]
    assert m.positions[:, 1].tolist() == [*range(48, 64), 62, 61, 56, 57, 54, 53,
                                          *range(32, 45), 47, 47]
    assert m.time == 36 and list(m.finished_at) == [36, 36]
    assert list(m.moves) == [36, 35] and list(m.waits) == [0, 1]
    assert m.steals == 3 and m.exchanges == 0
    assert m.visited.all()

"""One agent on a map with a clock runs its own loop (``kernels.clock.advance_clock``, issue 26
and 27); the team loop (``kernels.agents.advance_team``) is its oracle: on thousands of random
schedules, 2D and voxels, run to the end in one call or in random slices, both loops must
leave the very same events, positions, movers' waits and state."""

from __future__ import annotations

import numpy as np
from helpers import claim
from test_dynamic_planner import NEVER, schedule

from sfc_core.grid import graph_for
from sfc_core.kernels.agents import Col
from sfc_core.planner.agents import MultiAgentPlanner

CURVES = ("hilbert", "moore", "peano", "hilbert3d", "gilbert3d", "boustrophedon3d")


def random_schedule(rng, graph, blocked):
    """``test_dynamic_planner.random_schedule``'s kind of schedule (spans, up to four movers
    on random walks of static free cells, some looping), drawn faster: the oracle runs on
    many of them."""
    n = graph.n
    cells = rng.choice(n, int(rng.integers(0, n // 4 + 1)), replace=False).tolist()
    starts = rng.integers(0, 60, len(cells)).tolist()
    spans = [(c, a, NEVER if rng.random() < 0.3 else a + int(rng.integers(1, 60)))
             for c, a in zip(cells, starts, strict=True)]
    ptr, idx = graph.nbr_ptr.tolist(), graph.nbr_idx.tolist()
    free = np.flatnonzero(~blocked)
    walks = []
    for _ in range(int(rng.integers(0, 5))):
        w = [int(rng.choice(free))]
        for r in rng.random(int(rng.integers(1, 40))).tolist():
            here = w[-1]
            nbrs = [v for v in idx[ptr[here]:ptr[here + 1]] if not blocked[v]]
            w.append(nbrs[int(r * (len(nbrs) + 1))] if int(r * (len(nbrs) + 1)) < len(nbrs)
                     else here)
        loop = bool(rng.random() < 0.5) and (w[0] == w[-1] or
                                            w[0] in idx[ptr[w[-1]]:ptr[w[-1] + 1]])
        walks.append((w, int(rng.integers(0, 30)), loop))
    return schedule(n, spans, walks)


def run(graph, blocked, start, sched, timing, clock_loop: bool, slices) -> MultiAgentPlanner:
    patience, retry, retries = timing
    m = MultiAgentPlanner(graph, blocked, [start], [(0, graph.n - 1)], schedule=sched,
                          patience=patience, retry=retry, retries=retries)
    m.clock_loop = clock_loop
    budget = 200 * graph.n  # the retry budget bounds every run
    for size in [*slices, *[512] * (budget // 512 + 1)]:
        # (slices of 512 steps: the buffers a call reserves grow with the steps asked for)
        if m.finished or budget <= 0:
            break
        budget -= m.advance(min(size, budget))
    return m


def state(m: MultiAgentPlanner) -> dict:
    """Everything a run leaves that a caller can read (the loops' scratch columns aside)."""
    team = m._team.copy()
    team[:, [Col.NEXT, Col.VERDICT]] = 0
    return {"log": m.log.buffers()[: len(m.log)].copy(), "positions": m.positions.copy(),
            "mover_waits": m.mover_waits.copy(), "team": team, "state": m._state.copy(),
            "visits": m.visit_count.copy(), "detected": m.detected,
            "detected_at": m.detected_at, "movers": m.mover_positions.copy(),
            "routes": m.routes}


def test_the_clock_loop_makes_the_team_loops_runs_on_random_schedules() -> None:
    rng = np.random.default_rng(27)
    runs = sliced = 0
    kinds = {"wait": 0, "reroute": 0, "retry": 0}
    while runs < 2000:
        curve = str(rng.choice(CURVES))
        graph = graph_for(curve, int(rng.integers(1, 4)) if curve.endswith("3d") or
                          curve == "peano" else int(rng.integers(2, 5)))
        blocked = rng.random(graph.n) < rng.choice([0.0, 0.1, 0.25])
        free = np.flatnonzero(~blocked)
        if len(free) < 2:
            continue
        sched = random_schedule(rng, graph, blocked)
        start = int(rng.choice(free))
        timing = (int(rng.integers(0, 4)), int(rng.integers(1, 30)), int(rng.integers(0, 4)))
        slices = rng.integers(1, 40, 8).tolist() if rng.random() < 0.3 else []
        sliced += bool(slices)
        new = run(graph, blocked, start, sched, timing, True, slices)
        old = run(graph, blocked, start, sched, timing, False, [])
        assert new.finished and old.finished
        a, b = state(new), state(old)
        for key in a:
            same = a[key] == b[key] if key == "routes" else np.array_equal(a[key], b[key])
            assert same, f"run {runs} ({curve}, start {start}, {timing}): {key} differ"
        kind = old.log.kind
        kinds["wait"] += int((kind == 4).any())
        kinds["reroute"] += int((kind == 5).any())
        kinds["retry"] += int((kind == 6).any())
        runs += 1
    # the schedules exercise every path of the clocked loop, many times over
    assert min(kinds.values()) > 100 and sliced > 300, (kinds, sliced)
    claim(runs)

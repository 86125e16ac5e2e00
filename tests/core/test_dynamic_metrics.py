"""The changing map's metrics (issue 12): which cells count as eventually free, and what
``compute_dynamic_metrics`` reads off a finished run."""

from __future__ import annotations

import json

import numpy as np

from sfc_core.kernels.codes import STANDOFF, EventKind
from sfc_core.metrics import DynamicMetrics, eventually_free, never_free_when_sensed
from sfc_core.planner.events import narrate
from sfc_core.run import run_scenario
from sfc_core.scenario import parse_scenario


def scenario(dynamic: list, **extra):
    return parse_scenario(json.dumps({"name": "t", "curve": "hilbert", "iteration": 3,
                                      "dynamic": dynamic, **extra}))


def at(scn, x: int, y: int) -> int:
    cells = scn.cells()
    return int(np.flatnonzero((cells[:, 0] == x) & (cells[:, 1] == y))[0])


def test_what_is_eventually_free() -> None:
    """On 8 x 8: a span that vanishes counts, one that never does not; a looping mover's walk
    is left out, a stopped mover only its last cell; and the cell walled in by cells blocked
    for ever is left out too, although it is free."""
    dyn = [{"cells": [[3, 3]], "appear": 2, "vanish": 9},           # opens: counts
           {"cells": [[0, 6], [1, 7]], "appear": 5},                # walls (0, 7) in for ever
           {"mover": [[5, 0], [5, 1], [5, 2]], "loop": False},      # stops on (5, 2)
           {"mover": [[7, 4], [7, 5], [6, 5], [6, 4]], "loop": True}]
    scn = scenario(dyn, obstacles={"cells": [[2, 2]]})
    graph_cells = scn.cells()
    from sfc_core.grid import graph_for

    graph = graph_for("hilbert", 3)
    assert (graph.cells == graph_cells).all()
    free = eventually_free(graph, scn.blocked_mask(), scn.schedule(), [0])
    out = {(2, 2), (0, 6), (1, 7), (0, 7), (5, 2), (7, 4), (7, 5), (6, 5), (6, 4)}
    want = np.ones(64, bool)
    want[[at(scn, x, y) for x, y in out]] = False
    assert (free == want).all()
    assert free[at(scn, 3, 3)] and free[at(scn, 5, 0)] and free[at(scn, 5, 1)]


def test_the_metrics_of_a_finished_run() -> None:
    scn = scenario([{"cells": [[3, 3]], "appear": 0, "vanish": None},
                    {"mover": [[5, 0], [5, 1], [5, 2], [5, 3]], "start": 4}], retry=5)
    run = run_scenario(scn)
    m, p = run.metrics, run.planner
    assert isinstance(m, DynamicMetrics)
    assert m.waits == int(p.waits.sum()) and m.reroutes == int(p.reroutes.sum())
    assert m.retried == p.retried
    nf = never_free_when_sensed(p)
    assert m.never_free_when_sensed == len(nf) and at(scn, 3, 3) in nf.tolist()
    assert not p.blocked[nf].any() and p.detected[nf].all()
    assert m.eventually_free == 64 - 2  # the wall for ever and the mover's last cell
    assert m.coverage_of_eventually_free == 100.0
    assert m.makespan == p.time and m.speedup == 1.0  # one agent: its own makespan


def test_a_standoff_is_no_eventually_free_cell() -> None:
    """The agent in the corner, walled by an obstacle on one side; a mover comes to its other
    side and wants the agent's cell.  It yields for good, the agent cannot get past it: the
    mover's cell is never free again, though its schedule says it walks on, and so neither is
    anything behind it.  The claim is about the ground truth as it happened."""
    scn = scenario([{"mover": [[1, 0], [0, 0], [1, 0], [2, 0]], "loop": False}],
                   obstacles={"cells": [[0, 1]]}, retry=5, start=0)
    assert at(scn, 0, 0) == 0
    run = run_scenario(scn)
    m, p = run.metrics, run.planner
    assert p.finished and p.visited.sum() == 1
    assert p.movers_stuck().tolist() == [at(scn, 1, 0)]
    assert p.mover_positions[-1].tolist() == [at(scn, 1, 0)]
    assert m.eventually_free == 1 and m.coverage_of_eventually_free == 100.0
    assert m.standoffs == 1
    # without the standoff the same mover's cell counts: it walks off and stops at (2, 0)
    free = eventually_free(p.graph, scn.blocked_mask(), scn.schedule(), [0])
    assert free[at(scn, 1, 0)] and not free[at(scn, 2, 0)]


def test_an_agent_that_can_never_move_again_is_finished_at_once() -> None:
    """The agent steps into the dead end (1, 0) (static obstacles on (2, 0) and (1, 1)); a
    mover takes the exit (0, 0) behind it.  If the mover wants the agent's cell, or its walk
    ends on the exit, it stays for good, so the agent can never move again: it is finished at
    its first re-route that fails, instead of giving every cell left up in turn for ever.  A
    mover that walks on lets it out."""
    def run(walk):
        scn = scenario([{"mover": walk, "loop": False}], obstacles={"cells": [[2, 0], [1, 1]]},
                       retry=8, start=0)
        return scn, run_scenario(scn)

    for walk in ([[0, 1], [0, 0], [1, 0]], [[0, 1], [0, 0]]):  # wants (1, 0); ends on (0, 0)
        scn, r = run(walk)
        p, log = r.planner, r.planner.log
        kinds, times, cells = np.asarray(log.kind), np.asarray(log.time), np.asarray(log.cell)
        gave_up = np.flatnonzero((kinds == EventKind.REROUTE) & (cells == -1))
        (finish,) = np.flatnonzero(kinds == EventKind.FINISH)
        assert len(gave_up) == 1 and times[finish] == times[gave_up[0]] == p.time - 1
        assert np.asarray(log.target)[finish] == STANDOFF
        assert "never move again" in narrate(EventKind.FINISH, int(cells[finish]), 0, STANDOFF)
        assert p.finished and p.positions[-1].tolist() == [at(scn, 1, 0)]
        assert p.visited.sum() == 2 and p.mover_positions[-1].tolist() == [at(scn, 0, 0)]
        assert p.time < 8 + 3 * 8  # long before the tries of the cells left run out
    _, free = run([[0, 1], [0, 0], [0, 1], [0, 2], [0, 3]])  # it walks off, stops on (0, 3)
    assert free.metrics.eventually_free == 64 - 2 - 1 and free.metrics.standoffs == 0
    assert free.metrics.coverage_of_eventually_free == 100.0

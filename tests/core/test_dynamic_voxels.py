"""Obstacles that appear, vanish and move on voxels (issue 26): the same rules and the same
completeness as on a 2D changing map (tests/core/test_dynamic_planner.py, whose checks these
are), with 6 neighbours: spans, movers and seeded random movers from a scenario, and
thousands of random schedules on the three 3D curves."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import ROOT, claim
from test_dynamic_planner import (check_reports, check_safety, check_standoff_finishes,
                                  eventually_free_by_hand, random_schedule)

from sfc_core.grid import graph_for, index_grid
from sfc_core.map.dynamic import compile_schedule
from sfc_core.planner.agents import MultiAgentPlanner
from sfc_core.scenario import ScenarioError, parse_scenario

CURVES_3D = ("hilbert3d", "gilbert3d", "boustrophedon3d")


def test_two_thousand_random_schedules_on_voxels_keep_every_property() -> None:
    """As the 2D test: never on a voxel blocked then nor where a mover stands, movers keep
    their walks but for waits on an agent, every detection real, termination, and every
    eventually free voxel reachable from a start (6 neighbours) visited, each reported voxel
    tried retries + 1 times, except behind a standoff (counted)."""
    rng = np.random.default_rng(26)
    runs = standoff_runs = short = 0
    while runs < 2000:
        curve = str(rng.choice(CURVES_3D))
        graph = graph_for(curve, int(rng.choice([1, 2, 2, 3])))
        blocked = rng.random(graph.n) < rng.choice([0.0, 0.1, 0.25])
        k = int(rng.integers(1, 4))
        free = np.flatnonzero(~blocked)
        if len(free) < k + 1:
            continue
        sched, spans, walks = random_schedule(rng, graph, blocked)
        for walk, _, _ in walks:  # face neighbours or repeats: 6 neighbours, not 4
            xyz = graph.cells[walk]
            assert (np.abs(np.diff(xyz, axis=0)).sum(axis=1) <= 1).all()
        starts = rng.choice(free, k, replace=False).tolist()
        cuts = np.linspace(0, graph.n, k + 1).astype(int)
        patience, retry, retries = (int(rng.integers(0, 4)), int(rng.integers(1, 30)),
                                    int(rng.integers(0, 4)))
        m = MultiAgentPlanner(graph, blocked, starts, np.stack([cuts[:-1], cuts[1:] - 1], 1),
                              schedule=sched, patience=patience, retry=retry, retries=retries)
        m.run_to_end(max_steps=200 * graph.n)
        assert m.finished, "the run did not terminate"
        pos = m.positions
        steps = np.abs(np.diff(graph.cells[pos].astype(int), axis=0)).sum(axis=-1)
        assert (steps <= 1).all(), "an agent moved other than to a face neighbour"
        check_safety(graph, blocked, spans, walks, m)
        tries = check_reports(blocked, spans, m, retries)
        seen = check_standoff_finishes(graph, blocked, walks, m)
        standoff_runs += bool(seen)
        missed = np.flatnonzero(eventually_free_by_hand(graph, blocked, spans, walks, m)
                                & ~m.visited)
        if seen:
            short += bool(len(missed))
        else:
            assert not len(missed), f"run {runs}: eventually free voxels {missed} not visited"
            assert all(n == retries + 1 for n in tries.values()), \
                f"run {runs}: a voxel reported never free was not tried {retries} + 1 times"
        runs += 1
    assert short <= standoff_runs < runs // 10, (standoff_runs, short)
    claim(runs)


def voxel_scenario(dynamic: list, **more) -> dict:
    return {"name": "t", "curve": "hilbert3d", "iteration": 2, "start": 0,
            "obstacles": {"cells": [[1, 1, 1]]}, "dynamic": dynamic, **more}


def test_entries_name_voxels_and_are_checked_by_name() -> None:
    sc = parse_scenario(json.dumps(voxel_scenario([
        {"cells": [[2, 2, 2]], "appear": 3, "vanish": 9},
        {"mover": [[0, 3, 0], [0, 3, 1], [0, 3, 2], [0, 3, 1]], "loop": True},
        {"random_movers": 2, "seed": 5}])))
    s = sc.schedule()
    grid = index_grid(sc.cells())
    assert s.spans_at(5)[grid[2, 2, 2]] and not s.spans_at(9)[grid[2, 2, 2]]
    assert s.walk(0).tolist() == [grid[0, 3, 0], grid[1, 3, 0], grid[2, 3, 0], grid[1, 3, 0]]
    for j in (1, 2):  # random walkers step between face neighbours of free voxels
        xyz = sc.cells()[s.walk(j)]
        assert (np.abs(np.diff(xyz, axis=0)).sum(axis=1) <= 1).all()
        assert not sc.blocked_mask()[s.walk(j)].any()
    again = compile_schedule(sc.spec.dynamic, grid, sc.blocked_mask(), 4, 64)
    assert np.array_equal(again.walk_cells, s.walk_cells)  # seeded: the same walks

    def error(dynamic) -> str:
        with pytest.raises(ScenarioError) as e:
            parse_scenario(json.dumps(voxel_scenario(dynamic)))
        return str(e.value)

    assert error([{"cells": [[1, 2]]}]) == (
        "dynamic[0].cells[0]: (1, 2) has 2 coordinates; the grid is 3D, so a cell is "
        "(x, y, z)")
    assert error([{"mover": [[0, 0, 4]]}]) == (
        "dynamic[0].mover[0]: (0, 0, 4) is outside the 4 x 4 x 4 grid (x 0..3, y 0..3, "
        "z 0..3)")
    assert error([{"mover": [[0, 0, 0], [0, 0, 2]]}]) == (
        "dynamic[0].mover[1]: (0, 0, 2) is not next to (0, 0, 0)")
    assert error([{"mover": [[1, 1, 1]]}]) == (
        "dynamic[0].mover[0]: (1, 1, 1) is a static obstacle")
    with pytest.raises(ScenarioError, match=r"^dynamic\[0\]\.cells\[0\]: \(1, 2, 3\) has 3 "
                       r"coordinates; the grid is 2D, so a cell is \(x, y\)$"):
        parse_scenario(json.dumps({"iteration": 3, "dynamic": [{"cells": [[1, 2, 3]]}]}))


def test_the_warehouse_with_forklifts_meets_its_expect() -> None:
    from sfc_core.case import evaluate
    from sfc_core.scenario import load_scenario

    sc = load_scenario(ROOT / "static_scenarios" / "warehouse_forklifts_3d.json")
    assert sc.schedule().movers == 2
    result = evaluate(sc)
    assert result.passed and len(result.outcomes) >= 8, result.failures

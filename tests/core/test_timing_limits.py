"""``patience``, ``retry`` and ``retries`` are bounded by what a run can use (issue 25, item
4): ``"retries": 1000000000`` on crossing_movers.json or door.json gave a 3.19 GiB
MemoryError in process and ran over 12 minutes on the CLI (with three agents: a hang); a huge
``retry`` or ``patience`` hung as well.  Past the caps the scenario is refused naming the
field; at them, a run ends, each detected cell tried no more than ``retries`` times."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import STATIC

from sfc_core.grid import graph_for, index_grid
from sfc_core.kernels.codes import EventKind
from sfc_core.map.dynamic import MAX_RETRIES, MAX_WAIT_SIDES
from sfc_core.planner.agents import MultiAgentPlanner
from sfc_core.run import run_scenario
from sfc_core.scenario import ScenarioError, parse_scenario


def _spec(name: str, **over) -> dict:
    return json.loads((STATIC / f"{name}.json").read_text()) | over


@pytest.mark.parametrize("name", ["crossing_movers", "door"])
@pytest.mark.parametrize("field, value, limit", [
    ("retries", 10**9, f"{MAX_RETRIES}"),
    ("retries", MAX_RETRIES + 1, f"{MAX_RETRIES}"),
    ("retry", 2**31 - 1, f"{MAX_WAIT_SIDES * 16:,}"),
    ("patience", MAX_WAIT_SIDES * 16 + 1, f"{MAX_WAIT_SIDES * 16:,}"),
])
def test_a_setting_past_what_a_run_can_use_is_refused_naming_it(name, field, value,
                                                               limit) -> None:
    with pytest.raises(ScenarioError) as e:
        parse_scenario(json.dumps(_spec(name, **{field: value})))
    assert str(e.value).startswith(f"{field}: {value} is over the limit of {limit} ")


@pytest.mark.parametrize("name", ["crossing_movers", "door"])
@pytest.mark.parametrize("agents", [1, 3])
@pytest.mark.parametrize("field, value", [("retries", MAX_RETRIES),
                                          ("retry", MAX_WAIT_SIDES * 16),
                                          ("patience", MAX_WAIT_SIDES * 16)])
def test_a_run_at_the_limit_ends_and_tries_no_cell_more_than_retries_times(
        name, agents, field, value) -> None:
    sc = parse_scenario(json.dumps(_spec(name, agents=agents, **{field: value})))
    planner = run_scenario(sc).planner
    assert planner.finished
    kinds = np.asarray(planner.log.kind)
    cells = np.asarray(planner.log.target)[kinds == EventKind.RETRY]
    if len(cells):
        assert np.bincount(cells).max() <= sc.retries


def test_the_planner_refuses_them_too() -> None:
    graph = graph_for("hilbert", 4)
    blocked = np.zeros(graph.n, bool)
    from sfc_core.map.dynamic import compile_schedule

    sched = compile_schedule([{"indices": [7], "appear": 5, "vanish": 9}],
                             index_grid(graph.cells), blocked, 16, graph.n)
    with pytest.raises(ValueError, match=r"^retries: 1000000000 is over the limit of 16"):
        MultiAgentPlanner(graph, blocked, [0], [(0, graph.n - 1)], schedule=sched,
                          retries=10**9)

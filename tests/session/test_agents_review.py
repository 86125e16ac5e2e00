"""Defects a demanding user hit with several agents in the viewer (issue 11), each checked
against the planner's own records."""

from __future__ import annotations

import json

import pytest

from app.session import Controller, UserError
from sfc_core.planner import plan


@pytest.fixture
def ctl():
    c = Controller(autosave=False)
    c.load_static("example1")
    return c


def test_the_last_moving_agent_cannot_be_stopped(ctl):
    """Stopping every agent 'finished' the run at 12 % coverage."""
    ctl.set_agents(2)
    ctl.step(2)
    ctl.stop_agent(0)
    with pytest.raises(UserError, match=r"^stop agent: agent 1 is the last one moving"):
        ctl.stop_agent(1)
    assert ctl.run.stopped == [(2, 0)]
    assert ctl.run_to_end() == "finished"
    assert ctl.snapshot().metrics["coverage"] == 100.0


def test_compare_k_against_k_prime_exports_both_teams_alike(ctl):
    """B's part of the run JSON had no team metrics (agents, makespan, ...) nor stops, and
    neither part had the speed-up."""
    ctl.set_agents(3)
    ctl.set_compare(None, None, agents=2)
    ctl.step(2)
    ctl.comparison.run_b.stop_agent(1)  # B's stop, recorded as A's are
    ctl.run_to_end()
    d = json.loads(ctl.run_json())
    run = ctl.run
    one = plan(run.layout.graph, run.init_mask, int(run.starts[0]), "paper").moves
    for part, k, team in ((d, 3, run), (d["compare"], 2, ctl.comparison.run_b)):
        m = part["metrics"]
        p = team.planner
        assert m["agents"] == k and len(part["agents"]) == k
        assert m["makespan"] == p.time
        assert m["total_moves"] == int(p.moves.sum()) and m["waits"] == int(p.waits.sum())
        assert m["speedup"] == pytest.approx(
            plan(team.layout.graph, team.init_mask, int(team.starts[0]), "paper").moves
            / p.time)
    assert d["compare"]["stops"] == [[2, 1]] and d["stops"] == []
    assert d["metrics"]["speedup"] == pytest.approx(one / ctl.run.planner.time)


def test_compare_b_starts_from_the_scenarios_starts(ctl):
    """B's agents started where the split put them, A's where the scenario said."""
    doc = {"name": "t", "curve": "hilbert", "iteration": 3, "start": 0, "agents": 3,
           "starts": [[7, 0], [0, 7]]}
    ctl.load_upload("t.json", json.dumps(doc).encode())
    ctl.set_compare(None, None, agents=2)
    a, b = ctl.run, ctl.comparison.run_b
    assert b.starts.tolist() == a.starts.tolist()[:2] == a.given_starts

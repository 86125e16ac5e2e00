"""Several agents in the viewer's session (issue 11): the Agents control, the shared clock
(one step = one tick of every agent), Stop agent while paused, compare K against K', and
the messages bad input gets.  Every state is checked against the planner's own records."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.session import Controller, Mode, UserError
from app.session.agents import AgentsRun
from app.session.timeline import Run
from sfc_core.planner import AgentStatus


@pytest.fixture
def ctl():
    c = Controller(autosave=False)
    c.load_static("example1")
    return c


def _single_moves() -> int:
    c = Controller(autosave=False)
    c.load_static("example1")
    c.run_to_end()
    return c.snapshot().metrics["moves"]


def test_four_agents_scrub_every_step_matches_the_planner(ctl):
    ctl.set_agents(4)
    snap = ctl.snapshot()
    assert snap.k == 4 and len(snap.agents) == 4 and snap.t == 0
    assert ctl.run_to_end() == "finished"
    run = ctl.run
    assert isinstance(run, AgentsRun)
    p = run.planner
    positions = p.positions
    total = ctl.snapshot().clock_total
    assert total == p.time == len(positions) - 1
    for t in list(range(total + 1)) + list(range(total, -1, -3)):  # forth, then back
        ctl.scrub(t) if t != ctl.snapshot().clock else None
        s = ctl.snapshot()
        assert s.t == t
        assert [a.current for a in s.agents] == positions[t].tolist()
        # V at t is every cell an agent stood on up to t; nothing else
        seen = np.zeros(len(s.cells), bool)
        seen[positions[: t + 1].ravel()] = True
        assert np.array_equal(s.visit_count > 0, seen)
        # no two agents on one cell at one step
        assert len(set(positions[t].tolist())) == 4
    ctl.scrub(total)
    final = ctl.snapshot()
    assert [a.moves for a in final.agents] == p.moves.tolist()
    assert [a.waits for a in final.agents] == p.waits.tolist()
    assert [a.finished_at for a in final.agents] == p.finished_at.tolist()
    assert sum(a.visited for a in final.agents) == int(p.visited.sum())
    assert final.metrics["coverage"] == 100.0
    assert final.metrics["moves"] == int(p.moves.sum())
    # K agents finish in fewer clock steps than one agent needs moves
    assert total < _single_moves()


def test_one_agent_is_the_classic_run(ctl):
    ctl.run_to_end()
    before = ctl.snapshot()
    ctl.set_agents(3)
    assert isinstance(ctl.run, AgentsRun)
    ctl.set_agents(1)
    assert type(ctl.run) is Run
    ctl.run_to_end()
    after = ctl.snapshot()
    assert after.agents == () and after.k == 1
    assert np.array_equal(after.path, before.path)
    assert after.metrics.as_dict() | {"seconds": 0} == before.metrics.as_dict() | {"seconds": 0}


def test_stop_agent_while_paused(ctl):
    ctl.set_agents(4)
    ctl.step(3)
    ctl.stop_agent(1)
    s = ctl.snapshot()
    assert s.agents[1].status == "failed" and s.agents[1].failed_at == 3
    assert s.mode == Mode.PAUSED
    ctl.run_to_end()
    p = ctl.run.planner
    assert int(p.status[1]) == AgentStatus.FAILED and int(p.failed_at[1]) == 3
    # it never moves again, and the living cover everything reachable
    assert (p.positions[3:, 1] == p.positions[3, 1]).all()
    assert ctl.snapshot().metrics["coverage"] == 100.0
    d = json.loads(ctl.run_json())
    assert d["stops"] == [[3, 1]] and len(d["agents"]) == 4
    assert d["agents"][1]["failed_at"] == 3
    assert d["agents"][0]["positions"] == p.positions[:, 0].tolist()
    assert d["metrics"]["agents"] == 4 and d["metrics"]["makespan"] == p.time


def test_stop_agent_after_scrubbing_back_replays_the_planner(ctl):
    ctl.set_agents(3)
    ctl.run_to_end()
    old = ctl.run.planner.positions.copy()
    ctl.scrub(5)
    ctl.stop_agent(2)
    s = ctl.snapshot()
    assert s.total == 5 and s.t == 5  # the steps after the cursor are dropped
    assert s.agents[2].status == "failed"
    ctl.run_to_end()
    new = ctl.run.planner.positions
    assert np.array_equal(new[:6], old[:6])
    assert (new[5:, 2] == new[5, 2]).all()
    # scrubbing back before the stop shows the agent alive, then stopped again
    ctl.scrub(4)
    assert ctl.snapshot().agents[2].status == "active"
    ctl.scrub(6)
    assert ctl.snapshot().agents[2].status == "failed"


def test_bad_input_gets_one_message_naming_the_action(ctl):
    with pytest.raises(UserError, match=r"^stop agent: run A has one agent"):
        ctl.stop_agent(0)
    for bad, msg in ((0, r"^agents: 0 is outside 1\.\.16"), (17, r"^agents: 17 is outside"),
                     ("x", r"^agents")):
        with pytest.raises(UserError, match=msg):
            ctl.set_agents(bad)
    with pytest.raises(UserError, match=r"^split: 'x' is not one of balanced, equal"):
        ctl.set_split("x")
    ctl.set_strategy("nearest")
    with pytest.raises(UserError, match=r"^agents: several agents follow the paper's rule"):
        ctl.set_agents(4)
    assert ctl.agents == 1 and type(ctl.run) is Run  # the user's run is untouched
    ctl.set_strategy("paper")
    ctl.set_agents(4)
    with pytest.raises(UserError, match=r"^strategy: 4 agents follow the paper's rule"):
        ctl.set_strategy("nearest")
    with pytest.raises(UserError, match=r"^stop agent: agent 9 is not one of 0\.\.3"):
        ctl.stop_agent(9)
    ctl.play()
    with pytest.raises(UserError, match=r"^stop agent: pause first"):
        ctl.stop_agent(1)
    ctl.pause()
    ctl.stop_agent(1)
    with pytest.raises(UserError, match=r"^stop agent: agent 1 was already stopped at step"):
        ctl.stop_agent(1)
    ctl.run_to_end()
    with pytest.raises(UserError, match=r"^stop agent: agent 0 already finished at step"):
        ctl.stop_agent(0)


def test_compare_k_against_k_prime_on_the_shared_clock(ctl):
    ctl.set_compare(None, None, agents=4)
    a, b = ctl.run, ctl.comparison.run_b
    assert isinstance(a, AgentsRun) and a.k == 1  # A steps the clock too
    assert isinstance(b, AgentsRun) and b.k == 4
    ctl.run_to_end()
    s = ctl.snapshot()
    assert s.compare.k == 4 and len(s.compare.agents) == 4 and not s.compare.follows_agents
    # one agent on the clock is the classic run: its path and moves
    assert s.metrics["moves"] == _single_moves()
    assert s.clock_total == max(a.total, b.total) == a.total > b.total
    t = b.total + 1  # past B's end: B stays on its last step, A goes on
    ctl.scrub(t)
    s = ctl.snapshot()
    assert s.compare.t == b.total and s.t == t
    assert [x.current for x in s.compare.agents] == b.planner.positions[-1].tolist()
    assert s.agents[0].current == int(a.planner.positions[t, 0])
    ctl.set_compare(None, None)  # off: A is the classic run again
    assert type(ctl.run) is Run and ctl.snapshot().compare is None
    with pytest.raises(UserError, match=r"^compare: agents: 17 is outside"):
        ctl.set_compare(None, None, agents=17)

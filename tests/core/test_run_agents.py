"""A scenario run by K agents: the run document's ``agents`` entries, the team metrics, and
one agent without failures staying today's single-agent run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import STATIC

from sfc_core.grid import graph_for
from sfc_core.metrics import TeamMetrics, overlap_count
from sfc_core.run import RunResult, TeamResult, run_agents, run_scenario
from sfc_core.scenario import load_scenario, parse_scenario


def scenario(**extra):
    base = {"name": "t", "iteration": 4, "obstacles": {"random": {"fraction": 0.15, "seed": 4}}}
    return parse_scenario(json.dumps(base | extra))


def is_step(graph, a: int, b: int) -> bool:
    return a == b or b in graph.neighbours(a)


def check_team_document(doc: dict, graph, k: int) -> None:
    m = doc["metrics"]
    assert m["agents"] == k == len(doc["agents"])
    makespan = m["makespan"]
    pos = np.array([a["positions"] for a in doc["agents"]]).T  # (makespan + 1, K)
    assert pos.shape == (makespan + 1, k)
    for a in doc["agents"]:
        p = a["positions"]
        assert p[0] == a["start"]
        assert all(is_step(graph, u, v) for u, v in zip(p, p[1:]))  # a 4-neighbour move or a wait
        assert a["segment"][0] <= a["segment"][1]
        assert a["first_visits"][0] == a["start"]
        assert len(a["detected"]) == len(a["detected_from"])
    on_map = np.ones(pos.shape, bool)  # a failed agent is taken off the map after it fails
    for i, a in enumerate(doc["agents"]):
        if a["failed_at"] is not None:
            on_map[a["failed_at"] + 1:, i] = False
    for t in range(makespan + 1):
        here = pos[t][on_map[t]]
        assert len(set(here.tolist())) == len(here)  # never two agents on one cell
    moves = int((pos[1:] != pos[:-1]).sum())
    assert m["total_moves"] == moves == sum(a["moves"] for a in doc["agents"]) == m["moves"]
    assert m["waits"] == sum(a["waits"] for a in doc["agents"])
    cells = [set(p) for p in pos.T.tolist()]
    assert m["overlap"] == sum(1 for v in range(graph.n) if sum(v in c for c in cells) > 1)
    firsts = [v for a in doc["agents"] for v in a["first_visits"]]
    assert len(firsts) == len(set(firsts)) == m["unique"]  # each cell first visited once
    segs = [a["segment"] for a in doc["agents"]]
    assert segs[0][0] == 0 and segs[-1][1] == graph.n - 1
    assert all(b[0] == a[1] + 1 for a, b in zip(segs, segs[1:]))


@pytest.mark.parametrize("k,split", [(2, "balanced"), (4, "balanced"), (4, "equal"),
                                     (8, "balanced")])
def test_k_agents_cover_everything_and_the_document_holds_together(k: int, split: str) -> None:
    sc = scenario(agents=k, split=split)
    result = run_scenario(sc)
    assert isinstance(result, TeamResult) and isinstance(result.metrics, TeamMetrics)
    doc = result.to_json_dict()
    graph = graph_for("hilbert", 4)
    check_team_document(doc, graph, k)
    m = doc["metrics"]
    assert m["coverage"] == 100.0 and m["unique"] == m["reachable"]
    single = run_scenario(scenario())  # one agent, agent 0's start (the scenario's, 0)
    assert doc["agents"][0]["start"] == 0
    assert m["speedup"] == pytest.approx(single.metrics.moves / m["makespan"])
    assert doc["split"] == split
    # agent 0 keeps today's keys: its own path, visits, detections and events
    assert doc["path"] == result.planner.path(0).tolist()
    assert doc["first_visits"] == doc["agents"][0]["first_visits"]
    assert doc["detected"] == doc["agents"][0]["detected"]
    assert doc["cells_of_path"] == [doc["cells"][v] for v in doc["path"]]
    assert len(doc["events"]["kind"]) == len(result.planner.agent_events(0)[0])


def test_one_agent_without_failures_is_todays_run() -> None:
    sc = load_scenario(STATIC / "example1.json")
    result = run_scenario(sc)
    assert isinstance(result, RunResult) and "agents" not in result.to_json_dict()
    assert set(result.metrics.as_dict()) == {
        "moves", "unique", "revisits", "reachable", "coverage", "blocked", "detected",
        "undetected", "length", "turns", "seconds", "sealed_area"}
    assert result.metrics.moves == 56
    # the same run through the multi-agent planner (K = 1, a failure after the end)
    team = run_agents(sc, 1, failures={0: 10_000}).to_json_dict()
    today = result.to_json_dict()
    for key in ("path", "first_visits", "detected", "detected_from", "events", "start"):
        assert team[key] == today[key], key
    assert team["metrics"]["makespan"] == team["metrics"]["moves"] == 56
    assert team["metrics"]["speedup"] == 1.0 and team["metrics"]["overlap"] == 0


def test_one_agent_starts_at_starts_0() -> None:
    sc = scenario(starts=[[3, 3]])
    result = run_scenario(sc)
    assert isinstance(result, RunResult) and result.planner.start == sc.starts[0] != 0


def test_a_failed_agent_stops_and_the_living_finish_its_work() -> None:
    sc = scenario(agents=4)
    result = run_scenario(sc, failures={1: 5, 3: 0})
    doc = result.to_json_dict()
    check_team_document(doc, graph_for("hilbert", 4), 4)
    a1, a3 = doc["agents"][1], doc["agents"][3]
    assert a1["failed_at"] == 5 and a1["finished_at"] is None
    assert a3["failed_at"] == 0 and a3["moves"] == 0
    assert len(set(a1["positions"][5:])) == 1  # it stays where it stopped
    assert doc["metrics"]["coverage"] == 100.0


def test_given_starts_are_the_agents_starts() -> None:
    sc = scenario(agents=3, starts=[[0, 0], [1, 0]])
    doc = run_scenario(sc).to_json_dict()
    assert [a["start"] for a in doc["agents"]][:2] == sc.starts
    check_team_document(doc, graph_for("hilbert", 4), 3)


def test_bad_run_values_name_the_field() -> None:
    sc = scenario(agents=2, starts=[0, 5])
    with pytest.raises(ValueError, match=r"^agents: 1 agent but the scenario gives 2 starts$"):
        run_agents(sc, 1)
    with pytest.raises(ValueError, match=r"^fail: agent 2 is outside 0..1$"):
        run_agents(sc, failures={2: 3})
    with pytest.raises(ValueError, match=r"^strategy: several agents run the paper's rule"):
        run_scenario(sc, strategy="nearest")


def test_overlap_counts_cells_of_more_than_one_agent() -> None:
    pos = np.array([[0, 3], [1, 3], [2, 1], [2, 0]])
    assert overlap_count(pos, 4) == 2  # cells 0 and 1


def test_summary_has_a_line_per_agent() -> None:
    text = run_scenario(scenario(agents=3), failures={2: 4}).summary()
    lines = text.splitlines()
    assert "3 agents (balanced split)" in lines[0] and "makespan" in lines[1]
    agent_lines = [ln for ln in lines if ln.startswith("  agent ")]
    assert len(agent_lines) == 3 and "failed at step 4" in agent_lines[2]
    assert all("segment" in ln and "moves" in ln for ln in agent_lines)

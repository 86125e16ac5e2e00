"""A scenario's ``agents``, ``starts`` and ``split`` in the viewer (issue 11): a load (the
static list, an upload, the autosave) sets the Agents and Split controls and the agents'
starts; saving writes them back; bad values get one message naming the field and leave the
user's map, controls and run as they were."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.session import Controller, UserError
from app.session.agents import AgentsRun
from app.session.timeline import Run
from sfc_core.curves import curve_cells
from sfc_core.grid import index_grid
from sfc_core.planner.split import split_curve
from sfc_core.scenario import parse_scenario

GRID = index_grid(curve_cells("hilbert", 3))  # GRID[y, x] is the waypoint of cell (x, y)
TEAM = {"name": "team", "description": "three agents", "curve": "hilbert", "iteration": 3,
        "start": 0, "agents": 3, "split": "equal", "starts": [[7, 0], [0, 7]],
        "obstacles": {"indices": [22, 23, 24, 25]}}


def _wp(x: int, y: int) -> int:
    return int(GRID[y, x])


def _upload(ctl: Controller, doc: dict, name: str = "team.json") -> str:
    return ctl.load_upload(name, json.dumps(doc).encode())


@pytest.fixture
def ctl():
    c = Controller(autosave=False)
    c.load_static("example1")
    return c


def _expected_starts(ctl: Controller) -> list[int]:
    """The split's own placing of the agents past the given starts, from the core."""
    run = ctl.run
    plan = split_curve(run.layout.graph, run.init_mask, 3, "equal", start=run.start,
                       starts=[_wp(7, 0), _wp(0, 7)])
    return plan.starts.tolist()


def test_an_upload_sets_the_controls_and_the_given_starts(ctl):
    note = _upload(ctl, TEAM)
    assert "Agents 1 -> 3" in note and "split balanced -> equal" in note
    assert ctl.agents == 3 and ctl.split == "equal"
    run = ctl.run
    assert isinstance(run, AgentsRun) and run.k == 3
    snap = ctl.snapshot()
    starts = [a.start for a in snap.agents]
    # agents 0 and 1 where the file puts them, agent 2 where the split does
    assert starts[:2] == [_wp(7, 0), _wp(0, 7)]
    assert starts == _expected_starts(ctl) == run.planner.current.tolist()
    assert snap.start == _wp(7, 0)  # the start marker is agent 0's start
    assert ctl.run_to_end() == "finished"
    assert ctl.snapshot().metrics["coverage"] == 100.0
    assert run.planner.positions[0].tolist() == starts


def test_save_writes_them_and_they_load_back_the_same_run(ctl):
    _upload(ctl, TEAM)
    ctl.run_to_end()
    before = ctl.run.planner.positions.copy()
    doc = json.loads(ctl.scenario_json())
    assert doc["agents"] == 3 and doc["split"] == "equal"
    assert doc["starts"] == [[7, 0], [0, 7]]
    sc = parse_scenario(json.dumps(doc))
    assert sc.starts == [_wp(7, 0), _wp(0, 7)] and sc.agents == 3
    # the run JSON's scenario carries them too
    assert json.loads(ctl.run_json())["scenario"]["starts"] == [[7, 0], [0, 7]]

    other = Controller(autosave=False)
    other.load_upload("again.json", json.dumps(doc).encode())
    other.run_to_end()
    assert np.array_equal(other.run.planner.positions, before)


def test_one_agent_saves_as_before(ctl):
    doc = json.loads(ctl.scenario_json())
    assert not {"agents", "split", "starts"} & set(doc)


def test_the_static_list_reads_them(tmp_path: Path):
    (tmp_path / "team.json").write_text(json.dumps(TEAM))
    (tmp_path / "example1.json").write_text(json.dumps(
        {"name": "one", "curve": "hilbert", "iteration": 3, "start": 0}))
    c = Controller(autosave=False, static_dir=tmp_path)
    c.load_static("team")
    assert c.agents == 3 and c.split == "equal"
    assert [a.start for a in c.snapshot().agents][:2] == [_wp(7, 0), _wp(0, 7)]
    # a file that names no agents is a one-agent scenario: the classic run again
    note = c.load_static("example1")
    assert "Agents 3 -> 1" in note
    assert c.agents == 1 and type(c.run) is Run and c.run.start == 0


def test_the_autosave_restores_them(tmp_path: Path):
    path = tmp_path / "last.json"
    a = Controller(autosave_path=path)
    _upload(a, TEAM)
    a.paint_rect(3, 3, 4, 4, True)  # an edit, so the session has a state of its own
    a.flush_autosave()
    a.close()
    assert json.loads(path.read_text())["starts"] == [[7, 0], [0, 7]]
    b = Controller(autosave_path=path)
    assert b.agents == 3 and b.split == "equal"
    assert isinstance(b.run, AgentsRun)
    assert [x.start for x in b.snapshot().agents][:2] == [_wp(7, 0), _wp(0, 7)]
    assert np.array_equal(b.run.init_mask, a.run.init_mask)
    b.close()


BAD = [
    ({"agents": 20}, r"^upload team\.json: agents: 20 agents; the viewer runs 1\.\.16"),
    ({"agents": 0}, r"^upload team\.json: agents: 0 must be within 1\.\.64"),
    ({"split": "halves"}, r"^upload team\.json: split: 'halves' must be one of"),
    ({"starts": [[7, 0], [0, 7], [1, 1], [2, 2]]}, r"^upload team\.json: starts: 4 starts for 3"),
    ({"starts": [[7, 0], [2, 2]], "obstacles": {"cells": [[2, 2]]}},
     r"^upload team\.json: starts\[1\]: cell \[2, 2\] \(waypoint \d+\) is blocked"),
    ({"starts": [[7, 0], 63]}, r"^upload team\.json: starts\[1\]: waypoint 63 is agent 0's start"),
    ({"starts": [[9, 0]]}, r"^upload team\.json: starts\[0\]: cell \[9, 0\] is outside"),
]


@pytest.mark.parametrize("change, message", BAD)
def test_bad_values_name_the_field_and_keep_the_users_work(ctl, change, message):
    ctl.set_agents(4)
    ctl.toggle_cell(5, 5)
    ctl.step(3)
    before = (ctl.agents, ctl.split, ctl.run, ctl.snapshot().t, ctl.history_labels)
    mask = ctl.run.head.copy()
    with pytest.raises(UserError, match=message):
        _upload(ctl, TEAM | change)
    assert (ctl.agents, ctl.split, ctl.run, ctl.snapshot().t, ctl.history_labels) == before
    assert np.array_equal(ctl.run.head, mask)


def test_a_team_scenario_needs_the_papers_rule(ctl):
    ctl.set_strategy("nearest")
    with pytest.raises(UserError, match=r"^upload team\.json: agents: several agents follow "
                                        r"the paper's rule only"):
        _upload(ctl, TEAM)
    assert ctl.agents == 1 and ctl.strategy == "nearest"


def test_loads_and_undo_keep_the_run_to_the_agents_control(ctl):
    """A load or an Undo made the classic one-agent run while Agents said 4."""
    ctl.set_agents(4)
    ctl.toggle_cell(5, 5)
    ctl.undo()
    assert isinstance(ctl.run, AgentsRun) and ctl.run.k == 4
    _upload(ctl, TEAM)
    ctl.undo()  # back to example1's map; the controls stay as the load left them
    assert ctl.agents == 3 and isinstance(ctl.run, AgentsRun) and ctl.run.k == 3


def test_the_starts_stay_free_and_follow_the_map(ctl):
    _upload(ctl, TEAM)
    ctl.paint_rect(0, 6, 1, 7, True)  # over agent 1's start (0, 7)
    assert not ctl.run.head[_wp(0, 7)]
    assert [a.start for a in ctl.snapshot().agents][:2] == [_wp(7, 0), _wp(0, 7)]
    with pytest.raises(UserError, match=r"^toggle: cell \(0, 7\) is agent 1's start"):
        ctl.toggle_cell(0, 7)
    # another iteration: the starts keep their places by area, and come back
    ctl.set_iteration(4)
    g4 = index_grid(curve_cells("hilbert", 4))
    s4 = [a.start for a in ctl.snapshot().agents]
    assert s4[0] in g4[0:2, 14:16].ravel() and s4[1] in g4[14:16, 0:2].ravel()
    ctl.set_iteration(3)
    assert [a.start for a in ctl.snapshot().agents][:2] == [_wp(7, 0), _wp(0, 7)]
    # moving the start moves agent 0's
    ctl.set_start(3, 0)
    assert [a.start for a in ctl.snapshot().agents][:2] == [_wp(3, 0), _wp(0, 7)]
    assert json.loads(ctl.scenario_json())["starts"] == [[3, 0], [0, 7]]


def test_changing_agents_or_split_mid_run_says_what_became_of_the_run(ctl):
    assert ctl.set_agents(2) == ""  # nothing had run: nothing to say
    ctl.step(5)
    note = ctl.set_agents(4)
    assert note.startswith("agents 2 -> 4: the run paused at step 5 of 5 was dropped; "
                           "4 agents start afresh at step 0")
    assert ctl.snapshot().t == 0 and ctl.run.k == 4
    ctl.play()
    ctl.tick(0.2)
    t = ctl.snapshot().t
    note = ctl.set_split("equal")
    assert note.startswith(f"split balanced -> equal: the run playing at step {t} of ")
    assert ctl.snapshot().mode.value == "ready"
    ctl.run_to_end()
    assert "the run finished at step" in ctl.set_agents(1)
    assert ctl.set_split("balanced") == ""  # one agent: the split changes no run

"""``sfc-viewer run`` with several agents: --agents, --split, --fail, the JSON's ``agents``
entries, and every bad value one line naming its field, exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT
from helpers import run_cli as cli

from sfc_core.grid import graph_for

EXAMPLE1 = str(ROOT / "static_scenarios" / "example1.json")


def test_run_json_with_one_agent_is_unchanged() -> None:
    plain = cli("run", EXAMPLE1, "--json")
    one = cli("run", EXAMPLE1, "--json", "--agents", "1")
    assert plain.returncode == one.returncode == 0
    a, b = json.loads(plain.stdout), json.loads(one.stdout)
    for doc in (a, b):
        doc["metrics"].pop("seconds")
    assert a == b and "agents" not in a and a["metrics"]["moves"] == 56


def test_run_json_with_four_agents() -> None:
    out = cli("run", EXAMPLE1, "--json", "--agents", "4")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    m = doc["metrics"]
    assert m["agents"] == 4 and m["coverage"] == 100.0
    assert {"makespan", "total_moves", "overlap", "waits", "speedup"} <= set(m)
    graph = graph_for("hilbert", 3)
    for a in doc["agents"]:
        assert {"start", "positions", "first_visits", "detected", "detected_from",
                "finished_at", "failed_at", "segment"} <= set(a)
        p = a["positions"]
        assert len(p) == m["makespan"] + 1
        assert all(u == v or v in graph.neighbours(u) for u, v in zip(p, p[1:]))
    pos = np.array([a["positions"] for a in doc["agents"]])
    assert all(len(set(col)) == 4 for col in pos.T.tolist())  # no two agents on one cell


def test_split_and_fail_flags() -> None:
    out = cli("run", EXAMPLE1, "--json", "--agents", "4", "--split", "equal", "--fail", "1@6",
              "--fail", "2@0")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert [a["segment"] for a in doc["agents"]] == [[0, 15], [16, 31], [32, 47], [48, 63]]
    assert [a["failed_at"] for a in doc["agents"]] == [None, 6, 0, None]
    assert doc["metrics"]["coverage"] == 100.0 and doc["split"] == "equal"


def test_summary_has_a_line_per_agent() -> None:
    out = cli("run", EXAMPLE1, "--agents", "3")
    assert out.returncode == 0
    assert sum(ln.startswith("  agent ") for ln in out.stdout.splitlines()) == 3
    assert "speed-up" in out.stdout


@pytest.mark.parametrize("args, field", [
    (["--fail", "1@x"], "--fail: '1@x' must be AGENT@STEP"),
    (["--fail", "1"], "--fail: '1' must be AGENT@STEP"),
    (["--fail=-1@3"], "--fail: '-1@3' must be AGENT@STEP"),
    (["--fail", "2@-4"], "--fail: '2@-4' must be AGENT@STEP"),
    (["--fail", "4@3"], "--fail: agent 4 is outside 0..3 (4 agents)"),
    (["--fail", "1@3", "--fail", "1@5"], "--fail: agent 1 is given twice"),
    (["--agents", "0"], "--agents: 0 must be within 1..64"),
    (["--agents", "65"], "--agents: 65 must be within 1..64"),
    (["--strategy", "nearest"], "--strategy: several agents"),
])
def test_bad_flags_give_one_line_naming_the_flag(args: list[str], field: str) -> None:
    argv = ["run", EXAMPLE1, *args]
    if "--agents" not in args:
        argv += ["--agents", "4"]
    out = cli(*argv)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith(f"sfc-viewer: error: {field}") and out.stderr.count("\n") == 1


BAD = [
    ({"agents": 0}, "agents: 0 must be within 1..64"),
    ({"agents": 2, "starts": [0, 1, 2]}, "starts: 3 starts for 2 agents"),
    ({"agents": 3, "starts": [0, 1, [9, 9]]}, "starts[2]: cell [9, 9] is outside the 8 x 8 grid"),
    ({"agents": 3, "starts": [0, 1, 5]}, "starts[2]: waypoint 5 is blocked"),
    ({"agents": 3, "starts": [0, 1, 0]}, "starts[2]: waypoint 0 is agent 0's start too"),
    ({"agents": 40, "obstacles": {"indices": list(range(1, 31))}}, "agents: 40 agents but only 34"),
    ({"agents": 2, "split": "fair"}, "split: 'fair' must be one of balanced, equal"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_scenario_values_give_one_line_naming_the_field(tmp_path: Path, extra: dict,
                                                             message: str) -> None:
    scn = {"iteration": 3, "obstacles": {"indices": [5]}} | extra
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(scn))
    out = cli("run", str(path))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith(f"sfc-viewer: error: {message}")
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_a_mosaic_refuses_several_agents() -> None:
    mosaic = str(ROOT / "static_scenarios" / "nonuniform_mosaic.json")
    out = cli("run", mosaic, "--agents", "2")
    assert out.returncode == 2
    assert out.stderr.startswith("sfc-viewer: error: --agents: several agents run on one "
                                 "curve only")
    out = cli("run", mosaic, "--fail", "0@3")
    assert out.returncode == 2 and out.stderr.startswith("sfc-viewer: error: --fail: a mosaic")


def test_figure_of_several_agents(tmp_path: Path) -> None:
    scn = tmp_path / "k4.json"
    scn.write_text(json.dumps({"iteration": 3, "agents": 4, "obstacles": {"indices": [5]}}))
    out = tmp_path / "k4.svg"
    ran = cli("figure", str(scn), "-o", str(out))
    assert ran.returncode == 0, ran.stderr
    svg = out.read_text()
    assert all(f"agent {i}" in svg for i in range(4)) and "4 agents: makespan" in svg

"""``sfc-viewer run`` on a map that changes with time (issue 12): the run document's
``positions``, ``detected_at`` and ``movers``, the new metrics, and safety read off the JSON
alone (no agent on a blocked cell at any step); a static scenario's run stays today's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import STATIC
from helpers import run_cli as cli

from sfc_core.run import run_blocked
from sfc_core.scenario import load_scenario

NEW_KEYS = {"positions", "detected_at", "movers", "never_free_when_sensed"}
NEW_METRICS = {"reroutes", "retried", "never_free_when_sensed", "eventually_free",
               "coverage_of_eventually_free"}


def run_json(path: Path | str, *extra: str) -> dict:
    out = cli("run", str(path), "--json", *extra)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def without_seconds(doc: dict) -> dict:
    return dict(doc, metrics={k: v for k, v in doc["metrics"].items() if k != "seconds"})


def write(tmp_path: Path, spec: dict, name: str = "s.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(spec))
    return path


def index_of(doc: dict) -> dict[tuple[int, int], int]:
    return {(x, y): i for i, (x, y) in enumerate(doc["cells"])}


def squeeze(cells: list[int]) -> list[int]:
    """A walk with its waits (repeats of the cell before) taken out."""
    return [c for i, c in enumerate(cells) if i == 0 or c != cells[i - 1]]


def assert_safe(doc: dict, spans: dict[int, tuple[int, float]] | None = None) -> None:
    """No agent stands on a mover's cell, or on a cell inside one of its ``spans``
    (cell -> [t0, t1)), at any step; no two agents share a cell."""
    movers = doc["movers"]
    tracks = [a["positions"] for a in doc["agents"]]
    assert all(len(t) == len(movers) for t in tracks)
    for t, on in enumerate(movers):
        here = [track[t] for track in tracks]
        assert len(set(here)) == len(here), f"two agents share a cell at {t}"
        assert not set(here) & set(on), f"an agent on a mover's cell at {t}"
        for cell, (t0, t1) in (spans or {}).items():
            assert not (t0 <= t < t1 and cell in here), f"an agent on {cell} at {t}"


@pytest.mark.parametrize("name, agents", [("example1", ()), ("sparse_100", ()),
                                          ("sparse_100", ("--agents", "3")),
                                          ("tight_space", ("--agents", "2"))])
def test_a_static_scenario_keeps_todays_document(name: str, agents: tuple[str, ...]) -> None:
    doc = run_json(STATIC / f"{name}.json", *agents)
    assert not NEW_KEYS & set(doc) and not NEW_METRICS & set(doc["metrics"])
    for a in doc.get("agents", []):
        assert "detected_at" not in a and "reroutes" not in a
    if not agents:  # the classic single-agent plan, key for key
        scn = load_scenario(STATIC / f"{name}.json")
        classic = run_blocked(scn.curve, scn.iteration, scn.blocked_mask(), scn.start, scn.name)
        assert without_seconds(doc) == without_seconds(json.loads(json.dumps(
            classic.to_json_dict())))
        assert "changing map" not in cli("run", str(STATIC / f"{name}.json")).stdout


def test_a_change_that_never_comes_leaves_an_open_map_alone(tmp_path: Path) -> None:
    """On a map with no static obstacle, a span that appears after the run is over changes
    nothing the agent does: the path, the visits and the events are the static run's.  (With
    static obstacles the runs part: on a changing map a detection is retried, since the agent
    cannot tell a wall from a mover, see the next test.)"""
    spec = {"name": "open", "curve": "hilbert", "iteration": 4}
    static = run_json(write(tmp_path, spec, "static.json"))
    late = run_json(write(tmp_path, spec | {"dynamic": [{"indices": [7], "appear": 10**9}]}))
    for key in ("path", "first_visits", "detected", "detected_from", "events"):
        assert late[key] == static[key], key
    assert late["metrics"]["moves"] == static["metrics"]["moves"] == 255
    assert late["metrics"]["waits"] == late["metrics"]["reroutes"] == 0
    assert squeeze(late["positions"]) == late["path"] == list(range(256))


def test_static_obstacles_are_retried_on_a_changing_map(tmp_path: Path) -> None:
    spec = json.loads((STATIC / "sparse_100.json").read_text())
    static = run_json(write(tmp_path, spec, "static.json"))
    late = run_json(write(tmp_path, spec | {"dynamic": [{"indices": [7], "appear": 10**9}]}))
    assert late["metrics"]["retried"] > 0
    assert set(late["first_visits"]) == set(static["first_visits"])
    assert late["metrics"]["coverage_of_eventually_free"] == 100.0
    assert late["never_free_when_sensed"] == []  # every cell it kept in O is a static one


def test_the_door_is_entered_only_once_open() -> None:
    doc = run_json(STATIC / "door.json")
    at = index_of(doc)
    door = [at[4, 4], at[5, 4]]
    assert_safe(doc, {c: (0, 40) for c in door})
    positions = doc["positions"]
    assert positions == doc["agents"][0]["positions"]
    assert len(positions) == doc["metrics"]["makespan"] + 1
    assert squeeze(positions) == doc["path"]  # every step is a move or a wait
    assert min(positions.index(c) for c in door) >= 40
    # detected_at runs along detected: the door sensed shut before 40, the wall any time
    assert len(doc["detected_at"]) == len(doc["detected"]) > 0
    assert doc["detected_at"] == sorted(doc["detected_at"])
    for cell, t in zip(doc["detected"], doc["detected_at"]):
        assert cell in doc["initial_blocked"] or (cell in door and t < 40)
    assert any(c in door for c in doc["detected"])  # it did reach the door while shut
    m = doc["metrics"]
    assert m["coverage_of_eventually_free"] == 100.0 and m["coverage"] == 100.0
    assert m["eventually_free"] == 256 - 14  # the door counts: it opens
    assert m["never_free_when_sensed"] == 0 and doc["never_free_when_sensed"] == []
    assert m["retried"] > 0 and m["waits"] == doc["agents"][0]["waits"]
    assert doc["movers"] == [[] for _ in positions]


@pytest.mark.parametrize("agents", [(), ("--agents", "2"), ("--agents", "3")])
def test_crossing_movers_are_never_stepped_on(agents: tuple[str, ...]) -> None:
    doc = run_json(STATIC / "crossing_movers.json", *agents)
    assert_safe(doc)
    scn = load_scenario(STATIC / "crossing_movers.json")
    schedule = scn.schedule()
    movers = np.array(doc["movers"])
    assert movers.shape == (doc["metrics"]["makespan"] + 1, 2)
    for j in range(2):  # each mover's walk is its scheduled loop with waits inserted
        walk = schedule.walk(j).tolist()
        walked = squeeze(movers[:, j].tolist())
        assert walked == (walk * (len(walked) // len(walk) + 1))[: len(walked)]
    for a in doc["agents"]:
        assert len(a["detected_at"]) == len(a["detected"])
        assert a["positions"][0] == a["start"]
    m = doc["metrics"]
    assert m["waits"] == sum(a["waits"] for a in doc["agents"]) > 0
    assert m["reroutes"] == sum(a["reroutes"] for a in doc["agents"])
    # the movers' loops are left out of the eventually free cells; the rest is covered
    loops = set(schedule.walk(0).tolist()) | set(schedule.walk(1).tolist())
    assert m["eventually_free"] == 256 - 12 - len(loops)
    assert m["coverage_of_eventually_free"] == 100.0


def test_the_summary_names_the_changing_maps_figures() -> None:
    out = cli("run", str(STATIC / "door.json"))
    assert out.returncode == 0
    line = next(x for x in out.stdout.splitlines() if x.startswith("  changing map:"))
    doc = run_json(STATIC / "door.json")
    m = doc["metrics"]
    assert f"waits {m['waits']}, reroutes {m['reroutes']}, retried {m['retried']}" in line
    assert f"of {m['eventually_free']} eventually free cells" in line


def test_a_cell_never_free_is_reported_and_left_out(tmp_path: Path) -> None:
    """A wall that appears at 0 and never vanishes, sealing the top-right corner cell (15,
    15) off: the wall is sensed blocked each time (never free when sensed, listed), the corner
    behind it is no eventually free cell, and every other one is visited."""
    wall = [[14, 15], [15, 14]]
    spec = {"name": "sealed", "curve": "hilbert", "iteration": 4, "retry": 10,
            "dynamic": [{"cells": wall, "appear": 0, "vanish": None}]}
    doc = run_json(write(tmp_path, spec))
    at = index_of(doc)
    wall_idx = sorted(at[tuple(c)] for c in wall)
    assert sorted(doc["never_free_when_sensed"]) == wall_idx
    m = doc["metrics"]
    assert m["never_free_when_sensed"] == 2
    assert m["eventually_free"] == 256 - 3 and m["coverage_of_eventually_free"] == 100.0
    assert at[15, 15] not in doc["path"]
    assert m["coverage"] < 100.0  # against the static map, the corner counts and is missed
    assert m["retried"] >= 2  # each wall cell tried again before it was given up
    assert_safe(doc, {c: (0, 10**18) for c in wall_idx})


def test_random_movers_appear_at_their_from_step(tmp_path: Path) -> None:
    spec = {"name": "walkers", "curve": "hilbert", "iteration": 4,
            "obstacles": {"random": {"fraction": 0.1, "seed": 3}},
            "dynamic": [{"random_movers": 6, "seed": 2, "from": 5}]}
    doc = run_json(write(tmp_path, spec), "--agents", "2")
    movers = np.array(doc["movers"])
    assert movers.shape[1] == 6
    assert (movers[:5] == -1).all() and (movers[5:] >= 0).all()
    blocked = set(doc["initial_blocked"])
    assert not blocked & set(movers[5:].ravel().tolist())  # walkers keep to free cells
    assert_safe(doc)
    again = run_json(write(tmp_path, spec, "again.json"), "--agents", "2")
    assert again["movers"] == doc["movers"]  # seeded: the same run twice


def test_a_changing_map_runs_the_papers_rule_only() -> None:
    out = cli("run", str(STATIC / "door.json"), "--strategy", "nearest")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith("sfc-viewer: error: --strategy: a changing map")

"""The CLI on 3D scenarios: ``run`` (summary and --json), ``sweep`` over 3D curves, and the
commands that are 2D only refusing by name."""

from __future__ import annotations

import csv
import json

import numpy as np
from helpers import ROOT, STATIC
from helpers import run_cli as cli

from sfc_core.scenario import load_scenario

WAREHOUSE = STATIC / "warehouse_3d.json"
FLOORS = STATIC / "two_floors_3d.json"
EXAMPLE1 = STATIC / "example1.json"


def test_run_json_on_a_3d_scenario_has_voxel_rows_and_dim_3() -> None:
    out = cli("run", str(WAREHOUSE), "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    sc = load_scenario(WAREHOUSE)
    assert doc["dim"] == 3 and doc["side"] == 16 and doc["curve"] == "hilbert3d"
    assert np.array_equal(doc["cells"], sc.cells())
    assert all(len(c) == 3 for c in doc["cells_of_path"])
    assert doc["initial_blocked"] == np.flatnonzero(sc.blocked_mask()).tolist()
    # one voxel a move, through faces: consecutive path cells differ by 1 in one coordinate
    steps = np.abs(np.diff(np.asarray(doc["cells_of_path"]), axis=0)).sum(axis=1)
    assert (steps == 1).all()
    m = doc["metrics"]
    assert m["coverage"] == 100.0 and m["blocked"] == int(sc.blocked_mask().sum()) > 300


def test_a_2d_document_has_no_dim_key() -> None:
    doc = json.loads(cli("run", str(EXAMPLE1), "--json").stdout)
    assert "dim" not in doc
    assert list(doc)[:4] == ["name", "curve", "iteration", "side"]


def test_run_summary_speaks_voxels() -> None:
    out = cli("run", str(FLOORS))
    assert out.returncode == 0 and out.stderr == ""
    first, *rest = out.stdout.splitlines()
    assert first == "Two floors (3D): hilbert3d iteration 4, 4096 voxels, start 0, paper"
    assert "(unit cube)" in out.stdout and "coverage 100.0%" in out.stdout
    assert "reachable free voxels" in out.stdout and "distinct voxels" in out.stdout
    assert "cells" not in out.stdout  # voxels throughout


def test_a_team_on_a_3d_scenario_covers_the_voxels(tmp_path) -> None:
    out = cli("run", str(WAREHOUSE), "--agents", "3", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    sc = load_scenario(WAREHOUSE)
    assert doc["dim"] == 3 and len(doc["agents"]) == 3 and doc["metrics"]["agents"] == 3
    assert doc["metrics"]["coverage"] == 100.0
    assert doc["metrics"]["blocked"] == int(sc.blocked_mask().sum())
    # every agent's moves go through faces, one voxel a step (or it waits)
    cells = np.asarray(doc["cells"])
    for agent in doc["agents"]:
        pos = np.asarray(agent["positions"], np.int64)
        step = np.abs(cells[pos[1:]] - cells[pos[:-1]]).sum(axis=1)
        assert ((step == 0) | (step == 1)).all()
    summary = cli("run", str(WAREHOUSE), "--agents", "2")
    assert summary.returncode == 0 and "2 agents" in summary.stdout
    assert "(unit cube, all agents)" in summary.stdout and "cells" not in summary.stdout
    out = cli("run", str(WAREHOUSE), "--agents", "2", "--fail", "0@5", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["metrics"]["coverage"] == 100.0  # agent 1 does the rest
    out = cli("sweep", "--curve", "hilbert,hilbert3d", "--agents", "1,2", "--iteration", "2",
              "--runs", "1", "-o", str(tmp_path / "t.csv"))
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader((tmp_path / "t.csv").open()))
    assert {(r["curve"], r["agents"]) for r in rows} >= {("hilbert3d", "2"), ("hilbert", "2")}
    assert all(r["error"] == "" for r in rows)


def test_overriding_onto_a_curve_of_the_other_dimension_names_the_field() -> None:
    out = cli("run", str(WAREHOUSE), "--curve", "hilbert")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == ("sfc-viewer: error: obstacles.shapes[0]: a box is 3D; curve "
                          "'hilbert' is 2D (use rect, circle or polygon)\n")
    out = cli("run", str(FLOORS), "--curve", "hilbert")
    assert out.stderr == ("sfc-viewer: error: obstacles.floors: floors stack maps as the "
                          "layers of a 3D curve; curve 'hilbert' is 2D (use \"map\")\n")
    out = cli("run", str(WAREHOUSE), "--curve", "boustrophedon3d", "--iteration", "8")
    assert out.returncode == 2 and "iteration: 8 is outside 1..7" in out.stderr


def test_refine_refuses_3d_by_name() -> None:
    # (figure draws voxels since issue 26: tests/cli/test_figures_voxels.py)
    out = cli("refine", str(FLOORS))
    assert out.returncode == 2
    assert out.stderr.startswith("sfc-viewer: error: curve: 'hilbert3d' is 3D; refine")


def read_rows(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_sweep_over_3d_curves_is_paired(tmp_path) -> None:
    out = tmp_path / "s.csv"
    done = cli("sweep", "--curve", "hilbert3d,boustrophedon3d,hilbert", "--strategy",
               "paper,ba-star", "--iteration", "3", "--blocked", "0,0.2", "--clustering",
               "0.5", "--runs", "2", "--workers", "1", "-o", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    rows = read_rows(out)
    assert len(rows) == 3 * 2 * 2 * 2 and not any(r["error"] for r in rows)
    by = {(r["curve"], r["strategy"], r["blocked_fraction"], r["run"]): r for r in rows}
    for r in rows:
        assert r["cells"] == ("512" if r["curve"].endswith("3d") else "64")
        assert float(r["coverage"]) == 100.0
        twin = by[("boustrophedon3d" if r["curve"] == "hilbert3d" else r["curve"], r["strategy"],
                   r["blocked_fraction"], r["run"])]
        assert r["blocked"] == twin["blocked"]  # the same voxel map: the same blocked count
    assert {by[("hilbert3d", "paper", "0.2", "0")]["blocked"]} == {str(round(0.2 * 512))}


def test_sweep_refuses_a_3d_iteration_past_its_limit(tmp_path) -> None:
    done = cli("sweep", "--curve", "hilbert3d", "--iteration", "8", "--runs", "1",
               "-o", str(tmp_path / "x.csv"))
    assert done.returncode == 2 and not (tmp_path / "x.csv").exists()
    assert done.stderr == ("sfc-viewer: error: --iteration: 8 is outside 1..7 for curve "
                           "'hilbert3d'\n")


def test_the_static_3d_scenarios_are_what_they_say() -> None:
    w = load_scenario(WAREHOUSE)
    cells, mask = w.cells(), w.blocked_mask()
    assert w.curve == "hilbert3d" and len(cells) == 4096 and not mask[w.start]
    rack = (cells[:, 1] == 4) & (cells[:, 0] >= 2) & (cells[:, 0] <= 13) & (cells[:, 2] <= 9)
    assert mask[rack].all() and rack.sum() == 12 * 10
    beam = (cells[:, 1] == 10) & (cells[:, 2] == 14)
    assert mask[beam].all()
    f = load_scenario(FLOORS)
    fc, fm = f.cells(), f.blocked_mask()
    assert fm[fc[:, 2] == 0].sum() == fm[fc[:, 2] == 1].sum() > 40
    assert not fm[fc[:, 2] >= 2].any()
    assert ROOT in FLOORS.parents

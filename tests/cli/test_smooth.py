"""``sfc-viewer smooth`` and ``figure --trajectory`` as a user sees them."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from helpers import ROOT, run_cli

EXAMPLE1 = str(ROOT / "static_scenarios" / "example1.json")
KEYS = {"max_curvature", "min_clearance_detected", "min_clearance_truth", "coverage_loss",
        "length", "grid_length", "time"}


def test_json_has_samples_certificate_and_fallbacks():
    out = run_cli("smooth", EXAMPLE1, "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert KEYS <= set(doc["certificate"])
    samples = np.array(doc["samples"])
    assert samples.shape[1] == 5
    assert doc["certificate"]["length"] == pytest.approx(samples[-1, 4])
    assert doc["certificate"]["grid_length"] == 56.0
    assert [f["kind"] for f in doc["fallbacks"]] == ["pivot", "pivot"]
    assert doc["certificate"]["max_curvature"] == pytest.approx(2.0)


def test_cell_size_scales_lengths_to_metres(tmp_path):
    one = json.loads(run_cli("smooth", EXAMPLE1, "--json").stdout)
    two = json.loads(run_cli("smooth", EXAMPLE1, "--json", "--cell-size", "2").stdout)
    assert two["certificate"]["length"] == pytest.approx(2 * one["certificate"]["length"])
    assert two["certificate"]["max_curvature"] == pytest.approx(1.0)
    assert np.allclose(np.array(two["samples"])[:, :2], 2 * np.array(one["samples"])[:, :2])


def test_csv_holds_the_samples(tmp_path):
    out = tmp_path / "traj.csv"
    ran = run_cli("smooth", EXAMPLE1, "--method", "dubins", "--turning-radius", "1",
                  "--reverse", "-o", str(out))
    assert ran.returncode == 0, ran.stderr
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["x", "y", "heading", "curvature", "s", "gear"]
    assert {r["gear"] for r in rows} == {"1", "-1"}  # Reeds-Shepp backs up somewhere
    assert "dubins" in ran.stdout and "violations" in ran.stdout


def test_several_agents_get_one_entry_each(tmp_path):
    sc = tmp_path / "team.json"
    doc = json.loads(open(EXAMPLE1).read())
    doc["agents"] = 2
    sc.write_text(json.dumps(doc))
    ran = run_cli("smooth", str(sc), "--json")
    assert ran.returncode == 0, ran.stderr
    agents = json.loads(ran.stdout)["agents"]
    assert len(agents) == 2 and all(KEYS <= set(a["certificate"]) for a in agents)
    out = tmp_path / "t.csv"
    assert run_cli("smooth", str(sc), "-o", str(out)).returncode == 0
    rows = list(csv.DictReader(out.open()))
    assert rows[0]["agent"] == "0" and rows[-1]["agent"] == "1"


@pytest.mark.parametrize("argv,option", [
    (["--robot-radius", "-0.1"], "--robot-radius"),
    (["--turning-radius", "-1"], "--turning-radius"),
    (["--turning-radius", "0.8"], "--turning-radius"),
    (["--method", "dubins", "--turning-radius", "0.4"], "--turning-radius"),
    (["--robot-radius", "0.5"], "--robot-radius"),
    (["--speed", "0"], "--speed"),
    (["--turning-radius", "nan"], "--turning-radius"),
    (["--reverse"], "--reverse"),
])
def test_bad_values_exit_2_with_one_line(argv, option):
    ran = run_cli("smooth", EXAMPLE1, *argv)
    assert ran.returncode == 2
    assert ran.stderr.count("\n") == 1 and option in ran.stderr and "Traceback" not in ran.stderr


def test_a_wide_robot_passes_where_no_corridor_is_needed(tmp_path):
    sc = tmp_path / "open.json"
    sc.write_text(json.dumps({"name": "open", "curve": "hilbert", "iteration": 2,
                              "start": 0, "obstacles": {"indices": []}}))
    ran = run_cli("smooth", str(sc), "--robot-radius", "0.5", "--json")
    assert ran.returncode == 0, ran.stderr


def test_figure_draws_the_trajectory(tmp_path):
    pytest.importorskip("matplotlib")
    plain, traj = tmp_path / "plain.svg", tmp_path / "traj.svg"
    assert run_cli("figure", EXAMPLE1, "-o", str(plain)).returncode == 0
    ran = run_cli("figure", EXAMPLE1, "--trajectory", "-o", str(traj))
    assert ran.returncode == 0, ran.stderr
    text = traj.read_text()
    assert "arc trajectory" in text and "fallback (pivot)" in text
    assert "arc trajectory" not in plain.read_text()
    assert run_cli("figure", EXAMPLE1, "--trajectory", "dubins", "-o", str(traj)).returncode == 0
    assert "violation" in traj.read_text()


def test_smooth_on_voxels_writes_3d_samples_and_refuses_the_ground_methods(tmp_path):
    """Issue 26: a drone's trajectory.  --json has "dim": 3 and the columns x, y, z, tangent,
    curvature, s; --cell-size scales z too; -o writes those columns; the ground robot's
    methods and a car's fallback are refused in one line that says what to use."""
    floors = str(ROOT / "static_scenarios" / "two_floors_3d.json")
    out = tmp_path / "drone.csv"
    ran = run_cli("smooth", floors, "--json", "-o", str(out))
    assert ran.returncode == 0, ran.stderr
    doc = json.loads(ran.stdout)
    assert doc["dim"] == 3 and doc["columns"] == ["x", "y", "z", "tx", "ty", "tz",
                                                  "curvature", "s"]
    samples = np.array(doc["samples"])
    assert samples.shape[1] == 8 and np.ptp(samples[:, 2]) > 1  # it changes floor
    cert = doc["certificate"]
    assert KEYS <= set(cert) and cert["violations"] == [] and cert["coverage_loss"] == 0
    assert cert["max_curvature"] == pytest.approx(2.0) and cert["length"] < cert["grid_length"]
    assert cert["length"] == pytest.approx(samples[-1, 7])
    assert doc["fallbacks"] and {"x", "y", "z"} <= set(doc["fallbacks"][0])
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["x", "y", "z", "tx", "ty", "tz", "curvature", "s", "gear"]
    assert len(rows) == len(samples) + 1
    two = json.loads(run_cli("smooth", floors, "--json", "--cell-size", "2").stdout)
    assert np.allclose(np.array(two["samples"])[:, :3], 2 * samples[:, :3])
    for flag, line in ((("--method", "dubins"), "--method: dubins is a ground robot's"),
                       (("--fallback", "three_point"), "--fallback: three_point is a car's")):
        bad = run_cli("smooth", floors, *flag)
        assert bad.returncode == 2 and bad.stderr.startswith("sfc-viewer: error: " + line)
        assert bad.stderr.count("\n") == 1

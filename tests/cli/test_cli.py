"""The headless CLI as a user sees it: its stdout, stderr and exit code.  Most tests run
``main`` in this process (a process start adds nothing to what they check); the ones marked
``subprocess`` run the program itself, through its entry points."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from helpers import ROOT
from helpers import run_cli as cli

EXAMPLE1 = ROOT / "static_scenarios" / "example1.json"


def program(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *argv], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=False)


def entry_point() -> str:
    """The ``sfc-viewer`` script's code, from pyproject.toml's [project.scripts]."""
    tomllib = pytest.importorskip("tomllib")
    target = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, func = target["sfc-viewer"].split(":")
    return f"import sys; from {module} import {func}; sys.exit({func}())"


@pytest.mark.subprocess
def test_the_program_runs_through_both_entry_points():
    for argv in (["-c", entry_point()], ["-m", "app.cli"]):
        out = program(*argv, "run", str(EXAMPLE1), "--json")
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout)["metrics"]["moves"] == 56
        bad = program(*argv, "run", str(ROOT / "nope.json"))
        assert bad.returncode == 2 and "nope.json" in bad.stderr
        assert "Traceback" not in bad.stderr and bad.stderr.count("\n") == 1
        usage = program(*argv, "run")  # argparse's refusal: its own exit code 2
        assert usage.returncode == 2 and "scenario" in usage.stderr
    helped = program("-c", entry_point(), "--help")
    assert helped.returncode == 0 and "sfc-viewer" in helped.stdout


def test_run_json_on_example1():
    out = cli("run", str(EXAMPLE1), "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert len(result["cells"]) == 64 and result["cells"][0] == [0, 0]
    assert result["cells"][63] == [7, 0]
    assert result["path"][0] == 0 and len(result["path"]) == 57
    assert result["first_visits"][22:26] == [29, 28, 27, 26]
    assert result["detected"] == [22, 23, 24, 25, 49, 50, 55, 56, 59]
    m = result["metrics"]
    assert set(m) >= {"moves", "unique", "revisits", "reachable", "coverage", "blocked",
                      "detected", "undetected", "length", "turns", "seconds"}
    assert (m["moves"], m["unique"], m["revisits"], m["reachable"]) == (56, 51, 6, 51)
    assert (m["blocked"], m["detected"], m["undetected"], m["coverage"]) == (13, 9, 4, 100.0)
    assert m["length"] == pytest.approx(56 / 8)


def test_run_prints_a_human_summary():
    out = cli("run", str(EXAMPLE1))
    assert out.returncode == 0
    assert "moves 56" in out.stdout and "coverage 100.0%" in out.stdout


def test_overrides_rebuild_the_map_at_the_new_iteration():
    out = cli("run", str(ROOT / "static_scenarios" / "tight_space.json"), "--iteration", "4",
              "--json")
    assert out.returncode == 0, out.stderr
    assert len(json.loads(out.stdout)["cells"]) == 256
    out = cli("run", str(EXAMPLE1), "--curve", "peano", "--json")
    assert out.returncode == 0, out.stderr
    assert len(json.loads(out.stdout)["cells"]) == 9**3


@pytest.mark.parametrize("args,field", [
    (("--iteration", "11"), "iteration"),
    (("--start", "64"), "start"),
    (("--start", "22"), "start"),  # a blocked start
])
def test_bad_overrides_exit_2_naming_the_field(args, field):
    out = cli("run", str(EXAMPLE1), *args)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and out.stderr.count("\n") == 1
    assert field in out.stderr


def test_bad_scenario_file_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"iteration": 3, "obstacles": {"indices": [1, 2, 3, 70]}}')
    out = cli("run", str(bad))
    assert out.returncode == 2
    assert "obstacles.indices[3]: 70 is outside 0..63" in out.stderr
    assert "Traceback" not in out.stderr and out.stderr.count("\n") == 1
    missing = cli("run", str(tmp_path / "nope.json"))
    assert missing.returncode == 2 and "nope.json" in missing.stderr
    assert "Traceback" not in missing.stderr


def test_bench_prints_a_json_table():
    out = cli("bench", "--iterations", "3,4", "--fractions", "0,0.3", "--repeat", "1")
    assert out.returncode == 0, out.stderr
    table = json.loads(out.stdout)
    rows = table["rows"]
    assert [(r["iteration"], r["blocked_fraction"]) for r in rows] == [
        (3, 0.0), (3, 0.3), (4, 0.0), (4, 0.3)]
    assert rows[0]["moves"] == 63 and rows[2]["cells"] == 256
    assert all(r["plan_seconds"] > 0 for r in rows)
    bad = cli("bench", "--iterations", "12")
    assert bad.returncode == 2 and "--iterations" in bad.stderr


def test_iteration_shows_both_forms_of_eq1():
    out = cli("iteration", "--side", str(5 * 2**0.5), "--radius", "1")
    assert out.returncode == 0, out.stderr
    assert "least iteration: 3" in out.stdout
    assert "as printed: 2; too coarse" in out.stdout
    bad = cli("iteration", "--side", "10", "--radius", "-1")
    assert bad.returncode == 2 and "--radius" in bad.stderr and "Traceback" not in bad.stderr


def test_a_padded_map_is_reported(tmp_path):
    (tmp_path / "small.map").write_text(
        "type octile\nheight 3\nwidth 5\nmap\n.....\n.@@..\n.....\n")
    (tmp_path / "s.json").write_text('{"iteration": 3, "obstacles": {"map": "small.map"}}')
    out = cli("run", str(tmp_path / "s.json"), "--json")
    assert out.returncode == 0, out.stderr
    assert "warning: obstacles.map: map is 5 wide x 3 tall but the grid is 8 x 8" in out.stderr
    assert "padded as blocked" in out.stderr
    assert json.loads(out.stdout)["metrics"]["reachable"] == 15 - 2


def test_run_a_mosaic_with_the_handover_crossing_lists_its_handovers():
    r = cli("run", "static_scenarios/nonuniform_mosaic.json", "--crossing", "handover")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "moves 421, distinct cells 287" in r.stdout
    into = [line.split(":")[0].strip() for line in lines if line.strip().startswith("into")]
    assert into == ["into region 1", "into region 3"]  # region 2 is left to the sweep-up
    assert any(line.strip().startswith("the sweep-up from event") for line in lines)
    j = cli("run", "static_scenarios/nonuniform_mosaic.json", "--crossing", "handover", "--json")
    doc = json.loads(j.stdout)
    hs = doc["handovers"]
    assert [h["region"] for h in hs] == [1, 3]
    assert doc["sweep_from"] > hs[-1]["t_c"]
    for h in hs:
        assert h["t_a"] <= h["t_b"] < h["t_c"]
        assert doc["path"].count(h["c"]) >= 1

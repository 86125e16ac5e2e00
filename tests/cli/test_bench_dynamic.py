"""benchmarks/bench_dynamic.py on a tiny setting: the script's table and planning row, not
its timings (speed is the benchmark's to report, never a test's to assert)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT

from sfc_core.metrics import DynamicMetrics
from sfc_core.run import run_scenario


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_dynamic",
                                                  ROOT / "benchmarks" / "bench_dynamic.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_dynamic_main_on_a_tiny_setting(bench, tmp_path: Path, capsys) -> None:
    out = tmp_path / "dynamic.json"
    assert bench.main(["--iteration", "4", "--seeds", "3", "--movers", "0,4", "--repeat", "1",
                       "--plan-iteration", "4", "--plan-movers", "5", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    rows = result["table"]
    assert [r["movers"] for r in rows] == [0, 4] and {r["seeds"] for r in rows} == {3}
    still, moving = rows
    assert still["waits"] == still["reroutes"] == still["retried"] == 0
    assert still["coverage_of_eventually_free"] == 100.0  # Lemma 1 on the static map

    # A row is the mean and sd over its seeds of what run_scenario gives on each.
    ms = [run_scenario(bench.scenario(4, 0.1, 4, seed)).metrics for seed in (1, 2, 3)]
    assert all(isinstance(m, DynamicMetrics) for m in ms)
    for key in ("waits", "reroutes", "revisits", "coverage_of_eventually_free", "makespan"):
        values = [getattr(m, key) for m in ms]
        assert moving[key] == pytest.approx(np.mean(values)), key
        assert moving[key + "_sd"] == pytest.approx(np.std(values)), key
    assert moving["coverage_of_eventually_free_min"] == min(
        m.coverage_of_eventually_free for m in ms)

    plan = result["planning"]
    assert (plan["iteration"], plan["movers"], plan["fraction"], plan["bar"]) == (4, 5, 0.1, 3.0)
    assert plan["static_seconds"] > 0 and plan["team_seconds"] > 0 and plan["movers_seconds"] > 0
    assert plan["changing_no_movers_seconds"] > 0
    # the map changes, but never within the run: the same cells covered, detections retried
    late = run_scenario(bench.scenario(4, 0.1, 0, 1, late=True)).metrics
    assert isinstance(late, DynamicMetrics) and late.coverage_of_eventually_free == 100.0
    assert (plan["changing_no_movers_moves"], plan["changing_no_movers_retried"]) == (
        late.moves, late.retried) and late.retried > 0
    # the ratio is printed to 3 decimals: half a unit of the last one, or 1 %
    assert plan["ratio"] == pytest.approx(plan["movers_seconds"] / plan["static_seconds"],
                                          rel=1e-2, abs=5e-4)
    assert plan["met"] == (plan["movers_seconds"] <= 3 * plan["static_seconds"])

    printed = capsys.readouterr().out
    assert "| movers | coverage of eventually free (%) |" in printed
    assert printed.count("\n| 4 | ") == 2  # the table's row of 4 movers, the planning row
    assert "ratio (bar <= 3)" in printed


def test_the_bench_scenarios_draw_obstacles_and_walkers_from_the_seed(bench) -> None:
    a, b = bench.scenario(4, 0.1, 6, 7), bench.scenario(4, 0.1, 6, 7)
    assert (a.blocked_mask() == b.blocked_mask()).all() and a.blocked_mask().sum() == 26
    assert a.schedule().movers == 6
    assert (a.schedule().walk_cells == b.schedule().walk_cells).all()
    assert not bench.scenario(4, 0.1, 0, 7).dynamic

"""benchmarks/bench_agents.py on a tiny setting: the script's table, bars and planning rows,
not its timings (speed is the benchmark's to report, never a test's to assert)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT

from sfc_core.run import run_agents


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_agents",
                                                  ROOT / "benchmarks" / "bench_agents.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_agents_main_on_a_tiny_setting(bench, tmp_path: Path, capsys) -> None:
    out = tmp_path / "agents.json"
    assert bench.main(["--iteration", "3", "--seeds", "2", "--plan-iteration", "3",
                       "--plan-fractions", "0.3", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    rows = result["table"]
    keys = {"fraction", "agents", "split", "maps", "makespan", "total_moves", "overlap",
            "waits", "speedup", "speedup_min", "coverage_min", "walled_in_maps",
            "speedup_open_maps"}
    assert all(set(r) == keys for r in rows)
    assert sorted((r["fraction"], r["agents"], r["split"]) for r in rows) == sorted(
        (f, k, s) for f in (0.0, 0.1, 0.3) for k in (1, 2, 4, 8) for s in ("balanced", "equal"))
    assert {r["maps"] for r in rows if r["fraction"] == 0} == {1}
    assert {r["maps"] for r in rows if r["fraction"] > 0} == {2}
    for r in rows:
        assert r["coverage_min"] == 100.0  # Lemma 1 for the union, on every map
        if r["agents"] == 1:  # the team planner's K = 1 is the single agent's run
            assert r["speedup"] == r["speedup_min"] == 1.0
            assert r["overlap"] == r["waits"] == r["walled_in_maps"] == 0

    # A row is the mean over its seeded maps of what run_agents gives on each.
    row = next(r for r in rows if (r["fraction"], r["agents"], r["split"]) == (0.1, 4, "equal"))
    ms = [run_agents(bench.scenario(3, 0.1, seed), 4, "equal").metrics for seed in (1, 2)]
    assert row["makespan"] == np.mean([m.makespan for m in ms])
    assert row["speedup"] == pytest.approx(np.mean([m.speedup for m in ms]))

    assert [(b["agents"], b["fraction"], b["split"], b["bar"]) for b in result["bars"]] == [
        (4, 0.1, "balanced", 3.2), (4, 0.1, "equal", 3.2),
        (8, 0.0, "balanced", 6.0), (8, 0.0, "equal", 6.0)]
    plan = result["planning"]
    assert [(p["fraction"], p["agents"], p["split"]) for p in plan] == [
        (0.3, 8, "balanced"), (0.3, 8, "equal")]
    assert all(p["bar"] == 3.0 and p["single_seconds"] > 0 and p["team_k1_seconds"] > 0
               for p in plan)

    printed = capsys.readouterr().out
    assert "| obstacles | K | makespan | total moves | overlap |" in printed
    assert printed.count("\n| 10% | 4 | ") == 1

"""The agents axis of a sweep: one row per map, curve, strategy, K and split; the team
columns; the limits and names of bad values; and ``plot`` against K."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from helpers import run_cli as cli

from sfc_core.experiments.sweep import COLUMNS, SweepSpec, run_sweep, summarise


def spec(**kw) -> SweepSpec:
    base = dict(curves=("hilbert",), strategies=("paper",), iterations=(4,), blocked=(0.0, 0.1),
                runs=2, agents=(1, 2, 4), splits=("balanced", "equal"))
    return SweepSpec(**(base | kw))


def test_agents_axis_rows_and_team_columns() -> None:
    rows = run_sweep(spec(), workers=1)
    assert not any(r["error"] for r in rows)
    keys = sorted({(r["agents"], r["split"]) for r in rows})
    assert keys == [(1, ""), (2, "balanced"), (2, "equal"), (4, "balanced"), (4, "equal")]
    assert len(rows) == 2 * 2 * 5
    for r in rows:
        assert set(COLUMNS) - {"error"} <= set(r) | {"error"}
        assert r["coverage"] == 100.0
        one = next(o for o in rows if o["agents"] == 1 and o["map_seed"] == r["map_seed"])
        assert r["speedup"] == pytest.approx(one["moves"] / r["makespan"])
        if r["agents"] == 1:
            assert (r["makespan"], r["total_moves"], r["overlap"], r["waits"]) == (
                r["moves"], r["moves"], 0, 0)
        else:
            assert r["total_moves"] == r["moves"] and r["makespan"] < one["moves"]
    groups = summarise(rows)
    assert len(groups) == 2 * 5 and all(g["runs"] == 2 for g in groups)
    assert all("speedup" in g and "makespan" in g for g in groups)


def test_other_strategies_run_one_agent_only() -> None:
    s = spec(strategies=("paper", "nearest"), agents=(1, 4), splits=("balanced",))
    assert s.combos() == [("paper", 1, ""), ("paper", 4, "balanced"), ("nearest", 1, "")]
    with pytest.raises(ValueError, match="^agents: several agents run the paper's rule only"):
        spec(strategies=("nearest",)).validate()


@pytest.mark.parametrize("kw, message", [
    (dict(agents=(0,)), "agents: 0 is outside 1..64"),
    (dict(agents=(65,)), "agents: 65 is outside 1..64"),
    (dict(splits=("fair",)), "split: 'fair' is not one of balanced, equal"),
    (dict(agents=()), "sweep: every option needs at least one value"),
])
def test_bad_agent_values_name_the_field(kw: dict, message: str) -> None:
    with pytest.raises(ValueError) as info:
        spec(**kw).validate()
    assert str(info.value) == message


def test_sweep_cli_agents_axis_and_plot_against_k(tmp_path: Path) -> None:
    out = tmp_path / "k.csv"
    ran = cli("sweep", "--curve", "hilbert", "--iteration", "3", "--blocked", "0,0.1",
              "--runs", "2", "--agents", "1,2,4", "--split", "balanced,equal", "-o", str(out),
              "--workers", "1", "--quiet")
    assert ran.returncode == 0, ran.stderr
    assert "20 of 20 runs" in ran.stderr
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["agents"] for r in rows} == {"1", "2", "4"}
    png = tmp_path / "k.png"
    plotted = cli("plot", str(out), "-o", str(png))
    assert plotted.returncode == 0, plotted.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    # the density plot still works on the one-agent rows
    assert cli("plot", str(out), "-o", str(tmp_path / "d.svg"), "--x", "fraction").returncode == 0


def test_plot_against_k_needs_an_agents_axis(tmp_path: Path) -> None:
    out = tmp_path / "one.csv"
    assert cli("sweep", "--curve", "hilbert", "--iteration", "2", "--blocked", "0", "--runs",
               "1", "-o", str(out), "--workers", "1", "--quiet").returncode == 0
    ran = cli("plot", str(out), "-o", str(tmp_path / "x.png"), "--x", "agents")
    assert ran.returncode == 2
    assert ran.stderr.startswith("sfc-viewer: error: --x: agents needs a sweep over several")


@pytest.mark.parametrize("args, message", [
    (["--agents", "0"], "--agents: 0 is outside 1..64"),
    (["--agents", "2.5"], "--agents: 2.5 is not a whole number"),
    (["--split", "fair"], "--split: 'fair' is not one of balanced, equal"),
    (["--agents", "2", "--strategy", "nearest"], "--agents: several agents run the paper's"),
])
def test_sweep_cli_bad_agent_values(tmp_path: Path, args: list[str], message: str) -> None:
    ran = cli("sweep", *args, "-o", str(tmp_path / "x.csv"), "--quiet")
    assert ran.returncode == 2 and ran.stderr.startswith(f"sfc-viewer: error: {message}")
    assert ran.stderr.count("\n") == 1

"""Sweeps on generated maps (``--map-kind``): each run's map is the seeded maze itself,
every reachable cell is covered, and a map kind a curve cannot take is refused by name."""

from __future__ import annotations

import csv

import pytest
from helpers import run_cli as cli

from sfc_core.experiments.sweep import SweepSpec, run_sweep
from sfc_core.map.generate import generate_grid


@pytest.mark.parametrize("kind", ["maze", "rooms", "recursive_division"])
def test_rows_run_on_the_seeded_generated_map(kind):
    spec = SweepSpec(curves=("hilbert", "boustrophedon"), strategies=("paper",),
                     iterations=(4,), blocked=(0.0,), runs=3, map_kind=kind)
    rows = run_sweep(spec, workers=1)
    assert len(rows) == 6 and not any(r["error"] for r in rows)
    for r in rows:
        walls = int(generate_grid(kind, 16, r["map_seed"] % (1 << 62)).sum())
        assert r["blocked"] == walls
        assert r["coverage"] == 100.0  # every free cell of a maze is reachable: all covered
        assert r["reachable"] == 256 - walls
    assert len({r["map_seed"] for r in rows}) == 3  # a new maze per run


def test_the_cli_option_and_its_errors(tmp_path):
    out = tmp_path / "m.csv"
    r = cli("sweep", "--map-kind", "maze", "--iteration", "3", "--runs", "2", "--curve",
            "hilbert", "--workers", "1", "--quiet", "-o", str(out))
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 and {row["blocked_fraction"] for row in rows} == {"0.0"}
    r = cli("sweep", "--map-kind", "maze", "--curve", "hilbert3d", "--iteration", "3",
            "-o", str(tmp_path / "x.csv"))
    assert r.returncode == 2 and "--map-kind: a maze is a 2D map" in r.stderr
    r = cli("sweep", "--map-kind", "maze", "--iteration", "1", "-o", str(tmp_path / "y.csv"))
    assert r.returncode == 2 and "--map-kind: a maze needs iteration 2" in r.stderr

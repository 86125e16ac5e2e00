"""``sfc-viewer bench --floor``: the planner and one compiled BFS over the same grid, timed in
the same run (issue 27).  What is checked is what the figures stand on: the floor reaches
exactly the free cells connected to the start, the planner row is the real run's, the ratio
is the one of the two seconds printed; never how fast either is."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import run_cli as cli

from sfc_core.experiments.floor import floor_bfs, random_blocked
from sfc_core.grid import graph_for
from sfc_core.kernels.bfs import reach
from sfc_core.kernels.arrays import Adjacency
from sfc_core.run import plan_reserved


def test_the_floor_reaches_each_free_cell_connected_to_the_start_once():
    for curve, k, frac in (("hilbert", 5, 0.0), ("hilbert", 5, 0.3), ("peano", 3, 0.4),
                           ("zorder", 4, 0.45)):
        g = graph_for(curve, k)
        blocked = random_blocked(g.n, frac, seed=3)
        seen = np.zeros(g.n, np.uint8)
        queue = np.empty(g.n, np.int32)
        got = floor_bfs(g.nbr_ptr, g.nbr_idx, blocked, 0, seen, queue)
        truth = np.zeros(g.n, np.bool_)
        assert got == reach(Adjacency.of(g.nbr_ptr, g.nbr_idx), blocked, 0, truth)
        assert np.array_equal(seen.astype(bool), truth)
        assert len(set(queue[:got].tolist())) == got  # each reached once


def test_bench_floor_prints_both_and_the_ratio():
    out = cli("bench", "--floor", "--iterations", "4", "--fractions", "0,0.3",
              "--strategy", "paper,ba-star", "--repeat", "1")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["rows"]
    assert [(r["strategy"], r["blocked_fraction"]) for r in rows] == [
        ("paper", 0.0), ("paper", 0.3), ("ba-star", 0.0), ("ba-star", 0.3)]
    g = graph_for("hilbert", 4)
    for r in rows:
        blocked = random_blocked(g.n, r["blocked_fraction"])
        run = plan_reserved(g, blocked, 0, r["strategy"])
        assert r["moves"] == run.moves and r["events"] == len(run.log)
        assert r["reached"] == int(run.visited.sum())  # Lemma 1: V is the floor's set
        assert r["ratio"] == pytest.approx(r["planner_seconds"] / r["floor_seconds"], rel=2e-3)
        assert r["cpu_ratio"] == pytest.approx(
            r["planner_cpu_seconds"] / max(r["floor_cpu_seconds"], 1e-9), rel=2e-3)
    assert rows[0]["reached"] == 256 and rows[1]["reached"] < 256
    lines = out.stderr.splitlines()
    assert len(lines) == 5 and "ratio" in lines[0] and "load average" in lines[-1]
    bad = cli("bench", "--floor", "--strategy", "paper,fastest")
    assert bad.returncode == 2 and "--strategy" in bad.stderr and "Traceback" not in bad.stderr


def test_bench_floor_takes_several_curves_each_at_its_nearest_size():
    # --iterations are a side-2 curve's: peano (side 3^i) runs at the i whose side is
    # nearest 2^k (2^3 = 8 -> 3^2 = 9), and the bars' keys are set only at 2^10's size
    out = cli("bench", "--floor", "--curve", "zorder,peano", "--iterations", "3",
              "--fractions", "0.3", "--strategy", "nearest", "--repeat", "1")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["rows"]
    assert [(r["curve"], r["iteration"], r["side"], r["cells"]) for r in rows] == [
        ("zorder", 3, 8, 64), ("peano", 2, 9, 81)]
    for r in rows:
        g = graph_for(r["curve"], r["iteration"])
        run = plan_reserved(g, random_blocked(g.n, 0.3), 0, "nearest")
        assert r["moves"] == run.moves and r["reached"] == int(run.visited.sum())
        assert r["bar"] is None and r["within_bar"] is None
    assert [ln.split(",")[0] for ln in out.stderr.splitlines()[:2]] == ["zorder 3", "peano 2"]
    every = cli("bench", "--floor", "--curve", "2d", "--iterations", "1", "--fractions", "0",
                "--repeat", "1")
    assert every.returncode == 0, every.stderr
    assert [r["curve"] for r in json.loads(every.stdout)["rows"]] == [
        "hilbert", "moore", "peano", "zorder", "boustrophedon", "gilbert"]
    for bad_args, field in ((("--curve", "hilbert,lissajous"), "--curve"),
                            (("--curve", "peano", "--iterations", "12"), "--iterations")):
        bad = cli("bench", "--floor", *bad_args)
        assert bad.returncode == 2 and field in bad.stderr and "Traceback" not in bad.stderr


def test_the_bar_is_set_at_its_size_for_every_curve(monkeypatch):
    from sfc_core.experiments import floor
    assert [floor.curve_iteration(c, 10) for c in ("hilbert", "peano", "gilbert")] == [10, 6, 10]
    assert [floor.curve_iteration("peano", k) for k in (1, 4, 6, 8)] == [1, 3, 4, 5]
    monkeypatch.setattr(floor, "BAR_SIDE", 2**3)  # the bars' size made small: hilbert 3, peano 2
    rows = floor.run_floor(["hilbert", "peano"], ["paper"], [2, 3], [0.0, 0.1, 0.3],
                           repeat=1)["rows"]
    got = [(r["curve"], r["iteration"], r["blocked_fraction"], r["bar"]) for r in rows]
    assert got == [(c, i, f, b if i == at else None) for c, at, ii in (("hilbert", 3, (2, 3)),
                                                                        ("peano", 2, (1, 2)))
                   for i in ii for f, b in ((0.0, 3.0), (0.1, None), (0.3, 6.0))]
    for r in rows:
        assert r["within_bar"] == (None if r["bar"] is None else r["cpu_ratio"] <= r["bar"])

"""Paired sweeps: same rows however they are computed, errors reported per row, and the CLI's
refusals."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import ROOT, run_cli

import sfc_core.experiments.sweep as sweep
from sfc_core.curves import curve_cells
from sfc_core.experiments.sweep import SweepSpec, run_sweep, summarise, tasks

SPEC = SweepSpec(curves=("hilbert", "moore", "zorder", "peano"), strategies=("paper", "ba-star"),
                 iterations=(3,), blocked=(0.0, 0.2, 0.35), clusterings=(0.0, 0.5), runs=3,
                 seed=4)


def stable(rows):
    """Rows without the wall time, which no two runs share."""
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def test_every_curve_and_strategy_runs_on_the_same_cells():
    task = tasks(SPEC)[7]
    masks = sweep._shared_masks(task)
    cellsets = {c: {tuple(xy) for xy in curve_cells(c, sweep._iteration_for(c, 3))[m].tolist()}
                for c, m in masks.items()}
    assert cellsets["hilbert"] == cellsets["moore"] == cellsets["zorder"]
    assert len(cellsets["hilbert"]) == round(0.2 * 64)
    # every curve's own start stays free, so each map is the same for all of them
    for m in masks.values():
        assert not m[0]
    assert len(cellsets["peano"]) == round(0.2 * 81)  # its own 9 x 9 lattice


def test_rows_identical_on_one_and_two_workers():
    one = run_sweep(SPEC, workers=1)
    two = run_sweep(SPEC, workers=2)
    assert len(one) == len(tasks(SPEC)) * 4 * 2
    assert stable(one) == stable(two)
    assert not any(r["error"] for r in one)
    assert all(r["coverage"] == 100.0 for r in one)  # Lemma 1, on every rule


@pytest.mark.subprocess  # a scheduler and two worker processes
def test_rows_identical_on_a_local_dask_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        rows = run_sweep(SPEC, scheduler=cluster.scheduler_address)
    assert stable(rows) == stable(run_sweep(SPEC, workers=1))


def test_a_failing_map_is_an_error_row_and_the_sweep_goes_on(monkeypatch):
    real = sweep._run_one

    def flaky(curve, strategy, iteration, blocked):
        if curve == "zorder" and blocked.sum() == round(0.35 * 64):
            raise MemoryError("simulated")
        return real(curve, strategy, iteration, blocked)

    monkeypatch.setattr(sweep, "_run_one", flaky)
    rows = run_sweep(SPEC, workers=1)
    bad = [r for r in rows if r["error"]]
    assert bad and all(r["curve"] == "zorder" and r["blocked_fraction"] == 0.35 for r in bad)
    assert "MemoryError: simulated" in bad[0]["error"]
    assert len(rows) == len(tasks(SPEC)) * 8


def test_a_crashing_worker_process_is_reported_and_the_sweep_goes_on(monkeypatch):
    real = sweep._run_one

    def crash(curve, strategy, iteration, blocked):
        if blocked.sum() == round(0.35 * 64):
            os._exit(3)  # a hard crash of the worker process, as a segfault would be
        return real(curve, strategy, iteration, blocked)

    monkeypatch.setattr(sweep, "_run_one", crash)  # fork: the workers inherit the patch
    spec = SweepSpec(curves=("hilbert",), strategies=("paper",), iterations=(3,),
                     blocked=(0.1, 0.35, 0.2), runs=1, seed=1)
    rows = run_sweep(spec, workers=2)
    assert [r["blocked_fraction"] for r in rows] == [0.1, 0.35, 0.2]
    assert [bool(r["error"]) for r in rows] == [False, True, False]
    assert "crashed" in rows[1]["error"]


def test_summary_gives_mean_sd_and_a_95_interval():
    rows = [{"curve": "h", "strategy": "p", "iteration": 3, "blocked_fraction": 0.1,
             "clustering": 0.0, "moves": v, "error": ""} for v in (10, 12, 14)]
    rows.append(dict(rows[0], moves=None, error="boom"))
    (group,) = summarise(rows, metrics=["moves"])
    assert group["runs"] == 3 and group["errors"] == 1
    assert group["moves"]["mean"] == 12 and group["moves"]["sd"] == 2
    lo, hi = group["moves"]["ci95"]
    assert hi - 12 == pytest.approx(4.303 * 2 / np.sqrt(3))


def cli(*args):
    return run_cli("sweep", *args)


def test_cli_writes_csv_and_summary_and_refuses_to_overwrite(tmp_path):
    out = tmp_path / "r.csv"
    args = ["--curve", "hilbert,boustrophedon", "--strategy", "paper,nearest", "--iteration",
            "3", "--blocked", "0:0.3:0.1", "--runs", "2", "--workers", "1", "--quiet"]
    done = cli(*args, "-o", str(out))
    assert done.returncode == 0, done.stderr
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 * 2 * 2 * 2
    assert {r["blocked_fraction"] for r in rows} == {"0.0", "0.1", "0.2", "0.3"}
    summary = json.loads((tmp_path / "r.summary.json").read_text())
    assert summary["complete"] and len(summary["groups"]) == 4 * 2 * 2
    again = cli(*args, "-o", str(out))
    assert again.returncode == 2 and "--force" in again.stderr
    assert cli(*args, "-o", str(out), "--force").returncode == 0


@pytest.mark.parametrize("args,option", [
    (["--curve", "hilbert,snake"], "--curve"),
    (["--strategy", "greedy"], "--strategy"),
    (["--blocked", "0:1.2:0.4"], "--blocked"),
    (["--blocked", "a:b"], "--blocked"),
    (["--clustering", "1"], "--clustering"),
    (["--iteration", "11"], "--iteration"),
    (["--runs", "0"], "--runs"),
])
def test_cli_bad_input_names_the_option(tmp_path, args, option):
    done = cli(*args, "-o", str(tmp_path / "x.csv"), "--quiet")
    assert done.returncode == 2
    assert option in done.stderr and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1


@pytest.mark.subprocess
def test_ctrl_c_stops_cleanly_and_keeps_the_rows(tmp_path):
    """A terminal's Ctrl-C reaches the sweep and its workers together: exit 130, nothing of
    the process group left, whole rows only and a summary that counts them.  (That a worker
    holding a long map is terminated, not left to finish it, is
    test_sweep_workers_stop_at_once_when_the_sweep_stops; here maps of 64 cells come fast,
    and far more of them than can finish before the signal.)"""
    import signal
    import time

    out = tmp_path / "r.csv"
    runs, densities = 2000, 41
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "sweep", "--curve", "hilbert", "--strategy", "paper",
         "--iteration", "3", "--blocked", "0:0.4:0.01", "--runs", str(runs), "--workers", "2",
         "--quiet", "-o", str(out)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
        # as from a terminal: a suite started in the background (`make test &`, a CI runner)
        # has SIGINT ignored, and a child inherits that and never sees the Ctrl-C
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not out.exists() or out.stat().st_size < 5000):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    _, err = proc.communicate(timeout=30)
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)  # nothing of the sweep's process group is left
    assert proc.returncode == 130
    assert "Traceback" not in err and "interrupted" in err
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert 0 < len(rows) < densities * runs
    assert all(r["moves"] for r in rows)  # only whole rows were written
    summary = json.loads((tmp_path / "r.summary.json").read_text())
    assert summary["complete"] is False and summary["rows"] == len(rows)

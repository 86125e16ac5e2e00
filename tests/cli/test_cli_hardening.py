"""The CLI under hostile input and failing disks (issue 17): every case is one line on stderr
naming the file or option, exit 2 for bad input or 1 for an I/O failure, no traceback, and no
partial file that looks complete.  Each test is a reproducer that failed before its fix."""

from __future__ import annotations

import csv
import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import ROOT, run_cli

from app.cli import main

EXAMPLE1 = ROOT / "static_scenarios" / "example1.json"


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """As a user runs it, for the cases where a regression would hang or exhaust the test
    process itself: the timeout turns a hang into a failure, never a stuck suite."""
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def one_line(err: str, *needles: str) -> None:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and err.startswith("sfc-viewer: error: "), err
    for n in needles:
        assert n in err, (n, err)


def run_main(capsys, *argv: str) -> tuple[int, str, str]:
    """In process: fast, and lets a test put a fault (a full disk) under the CLI."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- non-regular files


@pytest.mark.subprocess
@pytest.mark.parametrize("what", ["device", "fifo", "directory"])
def test_run_refuses_what_is_not_a_regular_file_at_once(tmp_path, what):
    if what == "device":
        path = "/dev/zero"  # read to the end, it never ends: MemoryError before the guard
    elif what == "fifo":
        path = str(tmp_path / "pipe")
        os.mkfifo(path)  # no writer: opening it for reading used to block forever
    else:
        path = str(tmp_path)
    done = cli("run", path, timeout=60)
    assert done.returncode == 2
    one_line(done.stderr, "scenario:", path, "not a regular file")


def test_a_fifo_as_the_map_or_given_to_refine_returns_at_once(tmp_path, capsys):
    os.mkfifo(tmp_path / "m.map")
    scenario = tmp_path / "s.json"
    scenario.write_text(json.dumps({"iteration": 3, "obstacles": {"map": "m.map"}}))
    for argv in (["run", str(scenario)], ["refine", str(scenario)],
                 ["refine", str(tmp_path / "m.map")]):
        code, _, err = run_main(capsys, *argv)
        assert code == 2
        one_line(err, "a FIFO")


# --------------------------------------------------------------------------- bench, iteration


def test_bench_runs_the_peano_curve(capsys):
    code, out, err = run_main(capsys, "bench", "--curve", "peano", "--iterations", "2,3",
                              "--fractions", "0,0.3", "--repeat", "1")
    assert code == 0, err
    rows = json.loads(out)["rows"]
    assert [(r["curve"], r["cells"]) for r in rows] == [("peano", 81)] * 2 + [("peano", 729)] * 2


def test_bench_refuses_an_iteration_past_the_curves_limit_before_building_it(capsys):
    # 3^(2*10) cells would be 3.5e9: refused from the number, naming the curve's maximum.
    code, _, err = run_main(capsys, "bench", "--curve", "peano", "--iterations", "10")
    assert code == 2
    one_line(err, "--iterations", "1..6", "peano")


@pytest.mark.parametrize("curve", ["hilbert", "peano"])
@pytest.mark.parametrize("side,radius", [("1e300", "1e-300"), ("1e308", "5e-324"),
                                         ("1", "1.7e308")])
def test_iteration_of_extreme_sizes_answers(capsys, curve, side, radius):
    from sfc_core.sensing import half_diagonal

    code, out, err = run_main(capsys, "iteration", "--side", side, "--radius", radius,
                              "--curve", curve)
    assert code == 0 and err == ""
    k = int(out.split("least iteration: ")[1].split()[0])
    base = 3 if curve == "peano" else 2
    assert half_diagonal(float(side), k, base) <= float(radius)
    if k > 0:  # the least: one coarser is too coarse
        assert half_diagonal(float(side), k - 1, base) > float(radius)
    if k > 10:
        assert "supports iterations up to" in out


# --------------------------------------------------------------------------- figure, plot



def _sweep_csv(path: Path) -> Path:
    from sfc_core.experiments.sweep import COLUMNS, SweepSpec, run_sweep

    rows = run_sweep(SweepSpec(curves=("hilbert",), strategies=("paper",), iterations=(2,),
                               blocked=(0.0, 0.2), runs=2), workers=1)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return path


def _figure_args(kind: str, tmp_path: Path, out: str) -> list[str]:
    if kind == "figure":
        return ["figure", str(EXAMPLE1), "-o", out]
    return ["plot", str(_sweep_csv(tmp_path / "r.csv")), "-o", out]


@pytest.mark.parametrize("kind", ["figure", "plot"])
def test_figure_and_plot_under_a_file_or_into_a_directory_are_bad_input(tmp_path, capsys,
                                                                        kind):
    pytest.importorskip("matplotlib")
    (tmp_path / "plain").write_text("x")
    (tmp_path / "dir.png").mkdir()
    for out in (tmp_path / "plain" / "f.png", tmp_path / "dir.png",
                tmp_path / "missing" / "f.png"):
        code, _, err = run_main(capsys, *_figure_args(kind, tmp_path, str(out)))
        assert code == 2, err
        one_line(err, "-o", str(out.parent if "missing" in str(out) else out))


@pytest.mark.parametrize("kind", ["figure", "plot"])
@pytest.mark.parametrize("code_", [errno.EROFS, errno.ENOSPC])
def test_figure_and_plot_on_a_failing_disk_exit_1_and_leave_no_half_file(tmp_path, capsys,
                                                                         monkeypatch, kind,
                                                                         code_):
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    def failing(self, fname, **kw):  # half a file, then the disk gives out
        Path(fname).write_bytes(b"\x89PNG\r\n\x1a\n half")
        raise OSError(code_, os.strerror(code_))

    args = _figure_args(kind, tmp_path, str(tmp_path / "f.png"))
    old = tmp_path / "f.png"
    old.write_bytes(b"the previous figure")
    monkeypatch.setattr(Figure, "savefig", failing)
    code, _, err = run_main(capsys, *args)
    assert code == 1
    one_line(err, "-o", str(old), os.strerror(code_))
    assert old.read_bytes() == b"the previous figure"  # kept whole, not half replaced
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_figure_into_a_folder_that_refuses_files_exits_1_before_the_run(tmp_path):
    # /proc takes no new files, even from root (unlike a chmod 0o500 folder).
    done = run_cli("figure", str(EXAMPLE1), "-o", "/proc/f.svg")
    assert done.returncode == 1
    one_line(done.stderr, "-o", "/proc")


# --------------------------------------------------------------------------- sweep

SMALL = ["sweep", "--curve", "hilbert,moore", "--strategy", "paper", "--iteration", "3",
         "--blocked", "0:0.3:0.1", "--runs", "3", "--workers", "1", "--quiet"]


@pytest.mark.subprocess
@pytest.mark.parametrize("args,needles", [
    (["--blocked", "0:0.5:1e-12"], ["--blocked", "1,000"]),
    (["--iteration", "1:1e12:1"], ["--iteration", "1,000"]),
    (["--runs", "1000000000"], ["--runs", "100,000"]),
    (["--blocked", "0:0.9:0.001", "--clustering", "0:0.9:0.01", "--runs", "10"],
     ["sweep:", "100,000"]),
    (["--curve", "peano", "--iteration", "1000000000000"], ["--iteration", "1..10"]),
])
def test_sweep_sizes_that_grow_without_bound_are_refused_at_once(tmp_path, args, needles):
    # A subprocess with a timeout: before the caps these ran out of memory after minutes.
    done = cli("sweep", *args, "-o", str(tmp_path / "r.csv"), "--quiet", timeout=60)
    assert done.returncode == 2
    one_line(done.stderr, *needles)
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.parametrize("args,needles", [
    (["--iteration", "5.5"], ["--iteration", "5.5", "whole number"]),
    (["--iteration", "nan"], ["--iteration", "whole number"]),
    (["--blocked", "0:inf:1"], ["--blocked"]),
    (["--workers", "100000"], ["--workers", "1..64"]),
    (["--workers", "0"], ["--workers"]),
    (["--scheduler", "not a url"], ["--scheduler", "tcp://HOST:PORT"]),
])
def test_sweep_options_past_their_limits_are_refused_naming_the_option(tmp_path, capsys,
                                                                       args, needles):
    code, _, err = run_main(capsys, "sweep", *args, "-o", str(tmp_path / "r.csv"), "--quiet")
    assert code == 2
    one_line(err, *needles)
    assert not (tmp_path / "r.csv").exists()


def test_sweep_output_is_checked_before_the_first_run(tmp_path, capsys, monkeypatch):
    import sfc_core.experiments.sweep as sweep

    def no_run(*a, **k):
        raise AssertionError("a run started before -o was checked")

    monkeypatch.setattr(sweep, "run_task", no_run)
    (tmp_path / "plain").write_text("x")
    (tmp_path / "dir.csv").mkdir()
    for out, code_ in [(tmp_path / "dir.csv", 2), (tmp_path / "missing" / "r.csv", 2),
                       (tmp_path / "plain" / "r.csv", 2), (Path("/dev/full"), 2)]:
        code, _, err = run_main(capsys, *SMALL, "-o", str(out))
        assert code == code_, err
        one_line(err, "-o")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_sweep_into_a_folder_that_takes_no_files_exits_1(capsys):
    code, _, err = run_main(capsys, *SMALL, "-o", "/proc/r.csv")
    assert code == 1
    one_line(err, "-o", "/proc")


def test_sweep_on_a_disk_that_fills_mid_run_keeps_whole_rows_and_a_true_summary(
        tmp_path, capsys, monkeypatch):
    import app.cli.sweep as sweep_cli

    real, calls = sweep_cli._write_all, []

    def filling(fd, data):  # the header and 4 maps go in; the 5th is half written
        calls.append(len(data))
        if len(calls) == 6:
            os.write(fd, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd, data)

    monkeypatch.setattr(sweep_cli, "_write_all", filling)
    out = tmp_path / "r.csv"
    (tmp_path / "r.summary.json").write_text('{"complete": true}')  # from an older sweep
    code, _, err = run_main(capsys, *SMALL, "-o", str(out), "--force")
    assert code == 1
    one_line(err, "-o", str(out), "No space left on device", "8 of 24 runs kept")
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert out.read_bytes().endswith(b"\r\n")  # ends on a whole row
    assert len(rows) == 4 * 2 and all(r["moves"] and not r["error"] for r in rows)
    summary = json.loads((tmp_path / "r.summary.json").read_text())
    assert summary["complete"] is False and summary["rows"] == len(rows)
    assert sum(g["runs"] for g in summary["groups"]) == len(rows)


def _slow_task(task):
    """Map 0 at once, every other map in a minute (module level: workers unpickle it)."""
    import time

    if task.index > 0:
        time.sleep(60)
    return [{"index": task.index}]


def test_sweep_workers_stop_at_once_when_the_sweep_stops(monkeypatch):
    """Ctrl-C or a full disk closes the row source: no worker may go on computing (the
    workers are forked, so they run this module's slow run_task)."""
    import multiprocessing

    import sfc_core.experiments.sweep as sweep

    monkeypatch.setattr(sweep, "run_task", _slow_task)
    spec = sweep.SweepSpec(curves=("hilbert",), strategies=("paper",), iterations=(2,),
                           blocked=(0.0,), runs=6)
    source = sweep.run_local(sweep.tasks(spec), workers=2)
    assert next(source) == [{"index": 0}]
    assert len(multiprocessing.active_children()) == 2
    source.close()
    assert multiprocessing.active_children() == []


def test_sweep_starts_no_more_workers_than_maps(monkeypatch):
    import sfc_core.experiments.sweep as sweep

    started = []
    real = sweep.ProcessPoolExecutor

    def counting(max_workers, **kw):
        started.append(max_workers)
        return real(max_workers=max_workers, **kw)

    monkeypatch.setattr(sweep, "ProcessPoolExecutor", counting)
    spec = sweep.SweepSpec(curves=("hilbert",), strategies=("paper",), iterations=(2,),
                           blocked=(0.0,), runs=2)
    assert len(sweep.run_sweep(spec, workers=16)) == 2
    assert started == [2]


def test_a_shape_with_extreme_numbers_is_one_line_and_no_numpy_warning(tmp_path):
    import warnings

    s = tmp_path / "s.json"
    s.write_text(json.dumps({"iteration": 4, "obstacles": {"shapes": [
        {"type": "rect", "rect": [-1.1e307, 0.2, 0.8, 0.3]}]}}))
    with warnings.catch_warnings(record=True) as caught:  # in process, a warning is caught
        warnings.simplefilter("always")                  # here rather than printed
        done = run_cli("run", str(s))
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], caught
    assert done.returncode == 2 and "RuntimeWarning" not in done.stderr
    one_line(done.stderr, "obstacles.shapes[0].rect", "1e+06")

"""Issue 25 at the command line: hostile inputs and failing outputs give one line, never a
traceback, a hang or gigabytes."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from core.test_hostile_files import alias_bomb
from helpers import ROOT, run_cli


def cli(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    """As a user runs it: a regression that hangs or eats memory fails, never stalls."""
    if "stdout" not in kw:
        kw["capture_output"] = True
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, text=True,
                          timeout=timeout, **kw)


def one_line(err: str, *needles: str) -> None:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and err.startswith("sfc-viewer: error: "), err
    for n in needles:
        assert n in err, (n, err)


def test_run_on_a_yaml_alias_bomb_is_one_line_at_once(tmp_path) -> None:
    """It took 55 s and 2.7 GB, then a traceback."""
    (tmp_path / "laughs.yaml").write_text(alias_bomb(8))
    r = run_cli("run", str(tmp_path / "laughs.yaml"))
    assert r.returncode == 2
    one_line(r.stderr, "laughs.yaml: not valid YAML (line 3): an alias")
    assert len(r.stderr) < 200


# --------------------------------------------------------------------------- item 5: readers


@pytest.mark.parametrize("what", ["device", "fifo", "directory", "sparse"])
def test_plot_reads_its_csv_with_the_projects_reader(tmp_path, what) -> None:
    """``plot /dev/zero`` ended in a MemoryError after 13 s and 3.7 GB, ``plot FIFO`` hung,
    a 1 GB sparse CSV took 2.2 GB."""
    pytest.importorskip("matplotlib")
    if what == "device":
        path, needle = "/dev/zero", "is a device, not a regular file"
    elif what == "fifo":
        path, needle = str(tmp_path / "pipe.csv"), "is a FIFO, not a regular file"
        os.mkfifo(path)
    elif what == "directory":
        path, needle = str(tmp_path), "is a directory, not a regular file"
    else:
        path, needle = str(tmp_path / "sparse.csv"), "over the 16 MB limit"
        with open(path, "wb") as f:
            f.truncate(1 << 30)
    r = run_cli("plot", path, "-o", str(tmp_path / "out.png"))
    assert r.returncode == 2
    one_line(r.stderr, "results: ", needle)


# Every place the program reads a file, and why it may: the project's reader
# (sfc_core/map/files.py) is the one for any file a user names; the others read the
# program's own files.
READS = {
    "sfc_core/map/files.py": "the project's reader itself (os.open, non-blocking, capped)",
    "app/cli/endtoend.py": "bench --end-to-end: /proc/self/status and the child's own output",
    "sfc_core/experiments/bench.py": "/proc/cpuinfo",
    "sfc_core/diskcache.py": "the cache's own entries, written by it",
    "app/gui/record_button.py": "the recording the viewer itself just wrote",
    "app/gui/cases_gallery.py": "static_scenarios/ (the repository's own cases)",
}
READ_CALL = re.compile(r"(?<![\w.])open\(|\.read_text\(|\.read_bytes\(|np\.load\(|"
                       r"json\.load\(|loadtxt\(|fromfile\(")


def test_every_read_of_a_file_goes_through_the_projects_reader() -> None:
    """Lists each ``open(`` (and read_text, read_bytes, np.load, ...) in app/ and
    sfc_core/: one outside READS is a file read around the reader's checks."""
    found = {}
    for tree in ("app", "sfc_core"):
        for py in sorted((ROOT / tree).rglob("*.py")):
            rel = py.relative_to(ROOT).as_posix()
            for n, line in enumerate(py.read_text().splitlines(), 1):
                code = line.split("#")[0]
                if READ_CALL.search(code) and "os.open(" not in code \
                        and "Image.open(io.BytesIO" not in code \
                        and not re.search(r"open\(\w+, \"w", code) \
                        and not re.search(r"fdopen\(fd, \"wb\"\)|open\(path, \"wb\"\)|"
                                          r"open\(tmp, \"w\"|open\(out, \"wb\"\)", code):
                    found.setdefault(rel, []).append(f"{n}: {line.strip()}")
    stray = {f: lines for f, lines in found.items() if f not in READS}
    assert stray == {}, stray


# --------------------------------------------------------------------------- item 6: one line


@pytest.mark.subprocess
@pytest.mark.parametrize("doc", ['{"a":' * 1500 + "1" + "}" * 1500, "[" * 1500 + "]" * 1500])
def test_run_on_a_json_nested_1500_deep_is_one_line(tmp_path, doc) -> None:
    """A RecursionError traceback from the start-up peek (app/cli/startup.py)."""
    (tmp_path / "deep.json").write_text(doc)
    done = cli("run", str(tmp_path / "deep.json"), timeout=120)
    assert done.returncode == 2
    one_line(done.stderr, "scenario: ")


EXAMPLE1 = str(ROOT / "static_scenarios" / "example1.json")


@pytest.mark.subprocess
@pytest.mark.parametrize("argv", [
    ["run", EXAMPLE1, "--json"], ["run", EXAMPLE1], ["smooth", EXAMPLE1, "--json"],
    ["refine", EXAMPLE1, "--json"], ["iteration", "--side", "64", "--radius", "3", "--json"],
])
def test_a_full_standard_output_is_one_line_and_exit_1(argv) -> None:
    with open("/dev/full", "w") as full:
        done = cli(*argv, stdout=full, stderr=subprocess.PIPE)
    assert done.returncode == 1
    one_line(done.stderr, "cannot write to standard output: No space left on device")


@pytest.mark.parametrize("argv, needle", [
    (["run", EXAMPLE1, "--fail", "0@9223372036854775808"],
     "--fail: step 9223372036854775808 is past any run"),
    (["run", EXAMPLE1, "--agents", "2", "--fail", "1@" + "9" * 400],
     "--fail: step 9999999999999999999999999999999999999999 is past any run"),
    (["smooth", EXAMPLE1, "--method", "dubins", "--turning-radius", "1e6"],
     "--turning-radius: at R = 1e+06 the trajectory is about"),
    (["smooth", EXAMPLE1, "--method", "dubins", "--turning-radius", "1e4"],
     "over the limit of 6,000,000; a smaller turning radius"),
])
def test_numbers_past_what_a_command_can_use_are_one_line(argv, needle) -> None:
    """An OverflowError; a RuntimeError at R = 1e6 and a MemoryError at 3.6 GB at 1e4."""
    r = run_cli(*argv)
    assert r.returncode == 2
    one_line(r.stderr, needle)
    assert len(r.stderr) < 300


@pytest.mark.parametrize("method", ["arc", "dubins", "spline"])
def test_a_trajectory_over_the_sample_cap_is_refused_before_it_is_built(method) -> None:
    """Iteration 10 with 10 % clutter: dubins raised a MemoryError after 10 s and 2.9 GB,
    spline ran 4.5 minutes.  A boustrophedon of 400,000 cells is refused at once."""
    import numpy as np

    from sfc_core.trajectory import MAX_SAMPLES, smooth

    side = 632
    ys, xs = np.divmod(np.arange(side * side), side)
    xs = np.where(ys % 2 == 0, xs, side - 1 - xs)
    centres = np.stack([xs, ys], axis=1) + 0.5
    with pytest.raises(ValueError) as e:
        smooth(centres, method=method)
    assert str(e.value).startswith("samples: the path is about 399,423 cells long")
    assert f"over the limit of {MAX_SAMPLES:,}" in str(e.value)


@pytest.mark.parametrize("where", ["file", "missing"])
def test_bench_end_to_end_into_a_folder_it_cannot_write_is_one_line(tmp_path, where) -> None:
    out = tmp_path / "plain"
    if where == "file":
        out.write_text("x")
    else:
        out = tmp_path / "missing" / "deeper"
    r = run_cli("bench", "--end-to-end", "--out-dir", str(out))
    assert r.returncode == 1
    one_line(r.stderr, f"--out-dir: cannot write in {out}: ")


# --------------------------------------------------------------------------- item 9: small


def test_sweep_exits_1_when_its_summary_cannot_be_written(tmp_path, monkeypatch) -> None:
    """It exited 0 (issue 25, item 9).  The disk fills after the last row."""
    import app.cli.sweep as sweep
    from app.outputs import OutputError

    real = sweep.write_atomic

    def full(path, write, *a, **kw):
        if str(path).endswith(".summary.json"):
            raise OutputError(f"-o: cannot write {path}: No space left on device")
        return real(path, write, *a, **kw)

    monkeypatch.setattr(sweep, "write_atomic", full)
    out = tmp_path / "r.csv"
    r = run_cli("sweep", "--iteration", "2", "--blocked", "0", "--runs", "1", "--workers",
                "1", "--quiet", "-o", str(out))
    assert r.returncode == 1, r.stderr
    assert "could not be written: No space left on device)" in r.stderr
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("sfc-viewer: error: -o: cannot "
                                                        "write the summary")
    assert out.read_text().count("\n") == 3  # the header and both runs: kept


@pytest.mark.parametrize("option, value", [("--speed", "1e-320"), ("--cell-size", "1e308"),
                                           ("--turn-rate", "1e-320")])
def test_smooth_numbers_that_overflow_are_refused_not_warned_about(option, value) -> None:
    """numpy printed RuntimeWarnings (overflow in divide / multiply)."""
    r = run_cli("smooth", EXAMPLE1, option, value, "--json")
    assert r.returncode == 2
    one_line(r.stderr, f"{option}: ", "must be within 1e-09..1e+09")


@pytest.mark.parametrize("option, value", [("--speed", "1e-9"), ("--cell-size", "1e9")])
def test_smooth_at_the_ends_of_the_range_prints_no_warning(option, value) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = run_cli("smooth", EXAMPLE1, option, value, "--json")
    assert r.returncode == 0 and r.stderr == "", r.stderr

"""Fill numba's on-disk cache in one process before the suite's workers start.

Why: on a clean clone the cache is empty, and every process that needs a kernel compiles it:
the four xdist workers and each CLI test's child at once.  One process compiling them costs
about 27 s of CPU (the fuzz child of one scenario: 22 s user cold, 4 s warm), and on two
cores the copies compiled side by side were a large part of a clean CI's time.  Run by
``make test`` in two parts side by side (``main``); a warm cache makes it a few seconds.

Each command below is one the suite runs, so its kernels are compiled with the argument
types the suite uses (numba caches one entry per signature).
"""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "static_scenarios"


def commands(out: Path) -> list[list[str]]:
    flat = [p for p in sorted(STATIC.glob("*.json"))]
    two_d = str(STATIC / "example1.json")
    runs = [["run", str(p), "--json"] for p in flat]
    for strategy in ("nearest", "ba-star"):
        runs.append(["run", two_d, "--json", "--strategy", strategy])
        runs.append(["run", str(STATIC / "two_floors_3d.json"), "--json", "--strategy", strategy])
    runs += [
        ["run", two_d, "--json", "--agents", "3"],
        ["run", two_d, "--json", "--agents", "2", "--split", "equal", "--fail", "1@3"],
        ["run", str(STATIC / "two_floors_3d.json"), "--json", "--agents", "2"],
        ["run", str(STATIC / "nonuniform_mosaic.json"), "--json", "--crossing", "handover"],
        ["smooth", two_d, "--json"],
        ["smooth", str(STATIC / "two_floors_3d.json"), "--json"],
        ["bench", "--floor", "--iterations", "3", "--repeat", "1", "--out-dir", str(out)],
        ["figure", two_d, "-o", str(out / "f.svg")],
    ]
    return runs


def viewer(tmp: Path) -> None:
    """The viewer's own kernels (its timeline's metrics, read-only maps): a few scenarios run
    to their end by a Controller, as the session and browser tests do."""
    from app.session import Controller

    c = Controller(autosave_path=tmp / "autosave.json")
    try:
        for name in ("example1", "door", "two_floors_3d"):
            c.load_static(name)
            c.run_to_end()
        c.load_static("example1")
        c.set_agents(2)
        c.run_to_end()
    finally:
        c.close()


def _run(cli, argv: list[str], failed: list[str]) -> None:
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            cli(argv)
    except SystemExit as e:
        if e.code not in (0, None):
            failed.append(f"{' '.join(argv)}: exit {e.code}")


def main(argv: list[str]) -> int:
    """No argument: everything, in this process.  ``team DONE``: only the team loop (the
    longest compile, 35 s), then touch DONE.  ``rest DONE``: the other kernels, and what
    needs the team loop only once DONE exists (so that it loads the team loop from the
    cache, not compiles it a second time): the two run side by side on two cores."""
    import tempfile
    import time

    from app.cli import main as cli

    from sfc_core.warm import warm_kernels

    part = argv[0] if argv else "all"
    done = Path(argv[1]) if len(argv) > 1 else None
    if part in ("all", "team"):
        try:
            warm_kernels()
        finally:  # (failed or not: the other part must not wait for it)
            if done is not None:
                done.touch()
        if part == "team":
            return 0
    failed: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        argvs = commands(Path(tmp))
        later = [a for a in argvs if "--agents" in a]
        for a in argvs:
            if "--agents" not in a:
                _run(cli, a, failed)
        deadline = time.monotonic() + 600
        while done is not None and not done.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        viewer(Path(tmp))
        for a in later:
            _run(cli, a, failed)
    # a warm-up that fails is not a test: the suite itself will show the failure
    for line in failed:
        print(f"warm_numba: {line}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

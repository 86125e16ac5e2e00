"""A fast start for ``sfc-viewer run`` on a small map, and the benchmark that measures it.

Loading the cached machine code of the planner's numba kernels costs a few hundred ms on the
first call, far more than the whole plan of a small map takes in plain Python.  numba runs
the very same kernel functions as Python when ``NUMBA_DISABLE_JIT`` is set before it is
imported, so for a map of at most ``SMALL_MAP_CELLS`` cells ``run`` sets it first: one
planner, two execution modes, the same run document (tests/cli/test_startup.py checks that on
every static scenario and on random maps).  Only ``run`` chooses; the sweep's workers, the
viewer and every in-process caller of ``main(argv)`` keep the compiled kernels.

The cell count is read from the scenario's JSON with the standard library alone, before
anything imports numba; whatever the peek cannot tell keeps the compiled kernels, and the
real load reports what is wrong with the file.
"""

from __future__ import annotations

import json
import os
import stat
import statistics
import subprocess
import sys
import time
from pathlib import Path

# Measured (2-core Xeon, see docs/performance.md): interpreted, a run on 4,096 cells with
# 30 % random obstacles still starts and finishes sooner than loading the machine code does
# (0.52 s against 0.66 s wall, 0.86 s against 1.03 s for `nearest`), and on 16,384 cells
# it is slower (1.17 s against 0.92 s).
SMALL_MAP_CELLS = 4096
PEEK_BYTES = 1 << 20  # a bigger scenario file holds a big map: not worth reading twice

# ScenarioSpec's and RegionSpec's defaults (sfc_core.scenario imports numba, so they cannot
# be read from there here); tests/cli/test_startup.py holds them equal.
DEFAULT_CURVE = "hilbert"
DEFAULT_ITERATION = 3

JIT_SWITCH = "NUMBA_DISABLE_JIT"


def _cells(curve: object, iteration: object) -> int:
    """The cells of one curve's grid; TypeError when the values are not a valid pair."""
    from sfc_core.curves import CURVES  # numpy, not numba; not needed by --help

    if not isinstance(curve, str) or curve not in CURVES or type(iteration) is not int:
        raise TypeError
    c = CURVES[curve]
    if not c.min_iteration <= iteration <= c.max_iteration:
        raise TypeError
    return c.side(iteration) ** c.dim  # voxels on a 3D curve


def scenario_cells(path: str | os.PathLike[str], curve: str | None = None,
                   iteration: int | None = None) -> int | None:
    """How many cells ``run`` will plan on for this file and these overrides, or None when a
    cheap look cannot tell (not a regular file, too big, not JSON, odd values)."""
    try:
        # As the project's reader does (sfc_core.map.files, whose import would load numpy
        # before the mode is set): opened non-blocking, checked on the open file, capped.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        try:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode) or info.st_size > PEEK_BYTES:
                return None  # a FIFO or a device is not read here: the load refuses it
            data = os.read(fd, PEEK_BYTES + 1)
        finally:
            os.close(fd)
        if len(data) > PEEK_BYTES:
            return None
        doc = json.loads(data)
    except (OSError, ValueError, TypeError, RecursionError):  # nested 1,500 deep: the load's
        return None
    if not isinstance(doc, dict):
        return None
    try:
        regions = doc.get("regions")
        if regions is not None:
            if curve is not None or iteration is not None:
                return None
            return sum(_cells(r.get("curve", DEFAULT_CURVE), r.get("iteration"))
                       for r in regions)
        return _cells(curve if curve is not None else doc.get("curve", DEFAULT_CURVE),
                      iteration if iteration is not None
                      else doc.get("iteration", DEFAULT_ITERATION))
    except (AttributeError, TypeError):
        return None


def interprets_kernels(command: str | None, scenario: str | None = None,
                       curve: str | None = None, iteration: int | None = None) -> bool:
    """Whether this command line should run the kernels as Python: ``run`` on a small map."""
    if command != "run" or scenario is None:
        return False
    cells = scenario_cells(scenario, curve, iteration)
    return cells is not None and cells <= SMALL_MAP_CELLS


def choose_kernels(command: str | None, scenario: str | None = None,
                   curve: str | None = None, iteration: int | None = None) -> None:
    """Set the kernels' execution mode for this process, before numba is imported.  A user's
    own NUMBA_DISABLE_JIT wins, and once numba is loaded the mode cannot change."""
    if JIT_SWITCH in os.environ or "numba" in sys.modules:
        return
    if interprets_kernels(command, scenario, curve, iteration):
        os.environ[JIT_SWITCH] = "1"


# --------------------------------------------------------------------------- the benchmark

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE1 = ROOT / "static_scenarios" / "example1.json"
# What the installed `sfc-viewer` script runs, importing this tree (cwd first on sys.path)
# rather than wherever an editable install points.
ENTRY = "import sys; from app.cli import main; sys.exit(main())"
BASELINE = "import numpy, numba"


def _wall(argv: list[str]) -> float:
    env = {k: v for k, v in os.environ.items() if k != JIT_SWITCH}
    t0 = time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, check=False,
                          stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed: {done.stderr.strip()}")
    return seconds


def bench_startup(repeat: int = 7, scenario: Path = EXAMPLE1) -> dict:
    """Wall times of ``sfc-viewer run SCENARIO``, ``python -c "import numpy, numba"`` and
    ``sfc-viewer --help``, interleaved so that the machine's load falls on all three alike;
    medians of ``repeat`` rounds after one warm-up round (which fills numba's cache)."""
    commands = {
        "run": [sys.executable, "-c", ENTRY, "run", str(scenario)],
        "import_numpy_numba": [sys.executable, "-c", BASELINE],
        "help": [sys.executable, "-c", ENTRY, "--help"],
    }
    for argv in commands.values():
        _wall(argv)
    load_before = os.getloadavg()[0]
    samples: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(repeat):
        for name, argv in commands.items():
            samples[name].append(_wall(argv))
    median = {name: statistics.median(s) for name, s in samples.items()}
    return {
        "scenario": str(scenario.relative_to(ROOT) if scenario.is_relative_to(ROOT) else scenario),
        "repeat": repeat,
        "median_seconds": {k: round(v, 4) for k, v in median.items()},
        "samples": {k: [round(v, 4) for v in s] for k, s in samples.items()},
        "ratio": round(median["run"] / median["import_numpy_numba"], 3),
        "ratio_bar": 1.5,
        "help_bar_seconds": 0.3,
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }

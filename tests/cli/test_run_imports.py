"""``sfc-viewer run`` takes its coverage ground truth from the numba BFS: the process never
imports igraph (whose Graph took seconds to build at a million cells) nor matplotlib (which
igraph pulls in), with or without ``--json``, on a curve, a mosaic and a team."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from helpers import ROOT

PROBE = ("import json, sys; from app.cli import main; code = main(); "
         "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
         "('igraph', 'matplotlib', 'scipy'))), file=sys.stderr); sys.exit(code)")


@pytest.mark.subprocess
@pytest.mark.parametrize("argv", [
    ("static_scenarios/example1.json",),
    ("static_scenarios/example1.json", "--iteration", "7", "--json"),
    ("static_scenarios/nonuniform_mosaic.json", "--json"),
    ("static_scenarios/example1.json", "--iteration", "7", "--agents", "3", "--json"),
    ("static_scenarios/door.json", "--json"),
])
def test_run_imports_neither_igraph_nor_matplotlib(argv) -> None:
    done = subprocess.run([sys.executable, "-c", PROBE, "run", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    loaded = json.loads(done.stderr.strip().splitlines()[-1])
    assert not [m for m in loaded if m.split(".")[0] in ("igraph", "matplotlib")], loaded
    # numba's BLAS probe is skipped (app.cli.commands.skip_blas_probe): no scipy.linalg
    assert "scipy.linalg" not in loaded, loaded

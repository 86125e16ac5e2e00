"""Issue 25 at the command line: hostile inputs and failing outputs give one line, never a
traceback, a hang or gigabytes."""

from __future__ import annotations

import subprocess
import sys

from core.test_hostile_files import alias_bomb
from helpers import ROOT, run_cli


def cli(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    """As a user runs it: a regression that hangs or eats memory fails, never stalls."""
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, **kw)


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

"""No viewer input compiles a kernel inside the controller's lock (issue 25's soak: with a
cold numba cache at load 12-17, the first multi-agent scenario compiled the team loop under
the lock for over two minutes, and every tab's upload waited on it for its notice).

In a fresh process (kernels already loaded by earlier tests in this one would hide it):
the viewer is built and its warm-up awaited, then every numba compile (or load from the
disk cache) is recorded while the scenarios that need the later kernels are loaded.
Without build_app's warm-up thread, crossing_movers compiled advance_team and
mark_visited, and the area split _free_areas, under the lock."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.subprocess

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = textwrap.dedent("""
    import json, sys, threading
    from numba.core import dispatcher, sigutils

    late = []
    compile_ = dispatcher.Dispatcher.compile

    def spy(self, sig):
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) not in self.overloads:  # a compile, or a load from the disk cache
            late.append(self.py_func.__module__ + "." + self.py_func.__name__)
        return compile_(self, sig)

    from app.viewer import build_app

    app = build_app("127.0.0.1", 0, None, sys.argv[1])
    try:
        assert app.kernels_warm.wait(900), "the warm-up never ended"
        dispatcher.Dispatcher.compile = spy
        c = app.controller
        for name in ("crossing_movers", "door", "example1"):
            c.load_static(name)
            c.step(30)
    finally:
        app.stop()
    print(json.dumps(sorted(set(late))))
""")


def test_later_kernels_are_compiled_at_start_not_under_the_lock(tmp_path) -> None:
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "last.json")],
                         cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert out.returncode == 0, out.stderr[-2000:]
    late = json.loads(out.stdout.strip().splitlines()[-1])
    assert late == [], f"compiled under the controller's lock: {late}"

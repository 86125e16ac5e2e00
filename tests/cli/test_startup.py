"""The fast start of ``sfc-viewer run`` (app/cli/startup.py): a small map runs the planner's
kernels as Python, and that must change nothing but the time.  The interpreted side is one
worker process started with NUMBA_DISABLE_JIT=1 (numba reads it once, at import); the
compiled side is this process, which holds numba's compiled kernels."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

import numba
import pytest
from helpers import ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.cli import main
from app.cli.startup import (
    DEFAULT_CURVE,
    DEFAULT_ITERATION,
    JIT_SWITCH,
    SMALL_MAP_CELLS,
    choose_kernels,
    interprets_kernels,
    scenario_cells,
)
from sfc_core.curves import CURVES

EXAMPLE1 = ROOT / "static_scenarios" / "example1.json"
STATIC = sorted((ROOT / "static_scenarios").glob("*.json"))

# Reads argv lists (JSON, one a line) and answers each with what `main(argv)` printed.
WORKER = """
import json, sys
from contextlib import redirect_stdout
from io import StringIO
import numba
from app.cli import main
print(json.dumps({"interpreted": bool(numba.config.DISABLE_JIT)}), flush=True)
for line in sys.stdin:
    out = StringIO()
    with redirect_stdout(out):
        code = main(json.loads(line))
    print(json.dumps({"code": code, "stdout": out.getvalue()}), flush=True)
"""


class Interpreted:
    """The worker process: ``run(argv)`` gives main's exit code and stdout there."""

    def __init__(self) -> None:
        env = dict(os.environ, **{JIT_SWITCH: "1"})
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER], cwd=ROOT, env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.interpreted = json.loads(self.proc.stdout.readline())["interpreted"]

    def run(self, argv: list[str]) -> tuple[int, str]:
        self.proc.stdin.write(json.dumps(argv) + "\n")
        self.proc.stdin.flush()
        answer = json.loads(self.proc.stdout.readline())
        return answer["code"], answer["stdout"]

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


@pytest.fixture(scope="module")
def interpreted():
    worker = Interpreted()
    yield worker
    worker.close()


def compiled(argv: list[str]) -> tuple[int, str]:
    out = StringIO()
    with redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue()


def without_time(stdout: str) -> dict:
    """The run document less the planner's wall time, the one field that may differ."""
    doc = json.loads(stdout)
    del doc["metrics"]["seconds"]
    return doc


def same_document(interpreted: Interpreted, argv: list[str]) -> dict:
    code_i, out_i = interpreted.run(argv)
    code_c, out_c = compiled(argv)
    assert code_i == code_c == 0
    doc = without_time(out_c)
    assert without_time(out_i) == doc
    return doc


def test_the_two_modes_really_differ(interpreted):
    assert interpreted.interpreted
    assert not numba.config.DISABLE_JIT, "run the suite without NUMBA_DISABLE_JIT"


@pytest.mark.parametrize("path", STATIC, ids=[p.stem for p in STATIC])
@pytest.mark.parametrize("strategy", ["paper", "nearest", "ba-star"])
def test_every_static_scenario_gives_the_same_run_document(interpreted, path, strategy):
    assert scenario_cells(path) <= SMALL_MAP_CELLS  # each takes the interpreted start
    argv = ["run", str(path), "--json", "--strategy", strategy]
    if "dynamic" in json.loads(path.read_text()) and strategy != "paper":
        code, out = interpreted.run(argv)  # a changing map runs the paper's rule only
        assert code == 2 and out == ""
        return
    doc = same_document(interpreted, argv)
    if path == EXAMPLE1 and strategy == "paper":
        assert doc["metrics"]["moves"] == 56  # the golden result, in both modes


def test_a_mosaic_crossed_by_handovers_gives_the_same_run_document(interpreted):
    doc = same_document(interpreted, ["run", str(ROOT / "static_scenarios" /
                                              "nonuniform_mosaic.json"),
                                      "--crossing", "handover", "--json"])
    assert [h["region"] for h in doc["handovers"]] == [1, 3]


@pytest.mark.parametrize("split", ["balanced", "equal"])
def test_a_team_of_agents_gives_the_same_run_document(interpreted, split):
    # numpy arithmetic in interpreted mode keeps int32 where numba widens to int64: an A*
    # key built from an int32 distance overflowed there once, and only there
    doc = same_document(interpreted, ["run", str(ROOT / "static_scenarios" / "sparse_300.json"),
                                      "--agents", "4", "--split", split, "--fail", "2@40",
                                      "--json"])
    assert len(doc["agents"]) == 4 and doc["agents"][2]["failed_at"] == 40


SMALL_CURVES = [name for name, c in CURVES.items() if c.side(c.min_iteration) ** 2 <= 256]


@st.composite
def small_maps(draw):
    curve = draw(st.sampled_from(SMALL_CURVES))
    c = CURVES[curve]
    top = max(k for k in range(c.min_iteration, c.max_iteration + 1)
              if c.side(k) ** 2 <= SMALL_MAP_CELLS)
    iteration = draw(st.integers(c.min_iteration, min(top, c.min_iteration + 4)))
    n = c.side(iteration) ** 2
    start = draw(st.integers(0, n - 1))
    blocked = draw(st.sets(st.integers(0, n - 1), max_size=n // 2)) - {start}
    clutter = draw(st.one_of(st.none(), st.floats(0, 0.45)))
    obstacles: dict = {"indices": sorted(blocked)}
    if clutter is not None:
        obstacles["random"] = {"fraction": clutter, "seed": draw(st.integers(0, 2**16))}
    scenario = {"curve": curve, "iteration": iteration, "start": start, "obstacles": obstacles}
    strategy = draw(st.sampled_from(["paper", "nearest", "ba-star"]))
    return scenario, strategy


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=small_maps())
def test_random_small_maps_give_the_same_run_document(interpreted, case):
    scenario, strategy = case
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.json"
        path.write_text(json.dumps(scenario))
        argv = ["run", str(path), "--json", "--strategy", strategy]
        code_i, out_i = interpreted.run(argv)
        code_c, out_c = compiled(argv)
    assert code_i == code_c
    if code_c == 0:  # clutter may block the start: then both refuse it alike (exit 2)
        assert without_time(out_i) == without_time(out_c)


# --------------------------------------------------------------------------- the choice


def test_the_peeks_defaults_are_the_scenario_files_defaults():
    from sfc_core.scenario import RegionSpec, ScenarioSpec

    assert (ScenarioSpec().curve, ScenarioSpec().iteration) == (DEFAULT_CURVE,
                                                                DEFAULT_ITERATION)
    assert RegionSpec(rect=(0, 0, 1, 1), iteration=1).curve == DEFAULT_CURVE


def test_the_peek_counts_the_cells_the_run_will_plan_on(tmp_path):
    assert scenario_cells(EXAMPLE1) == 64
    assert scenario_cells(EXAMPLE1, iteration=4) == 256
    assert scenario_cells(EXAMPLE1, curve="peano") == 729
    assert scenario_cells(ROOT / "static_scenarios" / "nonuniform_mosaic.json") == \
        256 + 16 + 4 + 64
    (tmp_path / "defaults.json").write_text("{}")
    assert scenario_cells(tmp_path / "defaults.json") == 64


def test_the_peek_gives_up_on_what_it_cannot_read_cheaply(tmp_path):
    os.mkfifo(tmp_path / "fifo")  # opening it would block: it is never opened
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "odd.json").write_text('{"iteration": "3"}')
    (tmp_path / "big.json").write_text('{"iteration": 3, "pad": "' + "x" * (1 << 20) + '"}')
    (tmp_path / "regions.json").write_text('{"regions": [{"rect": [0, 0, 1, 1]}]}')
    for path in ["/dev/zero", tmp_path, tmp_path / "fifo", tmp_path / "missing.json",
                 tmp_path / "bad.json", tmp_path / "list.json", tmp_path / "odd.json",
                 tmp_path / "big.json", tmp_path / "regions.json"]:
        assert scenario_cells(path) is None, path
    assert scenario_cells(EXAMPLE1, iteration=11) is None  # past hilbert's limit
    mosaic = ROOT / "static_scenarios" / "nonuniform_mosaic.json"
    assert scenario_cells(mosaic, iteration=3) is None  # the load decides what that means


def test_only_run_on_a_small_map_interprets_the_kernels():
    assert interprets_kernels("run", str(EXAMPLE1))
    assert interprets_kernels("run", str(EXAMPLE1), iteration=6)  # 4,096 cells
    assert not interprets_kernels("run", str(EXAMPLE1), iteration=7)
    assert not interprets_kernels("run", "/dev/zero")
    for command in (None, "serve", "sweep", "refine", "figure", "bench"):
        assert not interprets_kernels(command, str(EXAMPLE1))


def test_a_process_that_holds_numba_keeps_its_mode(monkeypatch):
    monkeypatch.delenv(JIT_SWITCH, raising=False)
    assert "numba" in sys.modules
    choose_kernels("run", str(EXAMPLE1))
    assert JIT_SWITCH not in os.environ


def _mode_of(*argv: str) -> tuple[int, bool]:
    """The exit code and whether the kernels ran interpreted, for the program's own command
    line (main() reading sys.argv, as the sfc-viewer script calls it)."""
    code = ("import sys; from app.cli import main; code = main(); import numba; "
            "print(bool(numba.config.DISABLE_JIT), file=sys.stderr); sys.exit(code)")
    env = {k: v for k, v in os.environ.items() if k != JIT_SWITCH}
    done = subprocess.run([sys.executable, "-c", code, *argv], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    return done.returncode, done.stderr.splitlines()[-1] == "True"


@pytest.mark.subprocess
def test_the_program_interprets_a_small_run_and_compiles_a_big_one(tmp_path):
    assert _mode_of("run", str(EXAMPLE1)) == (0, True)
    assert _mode_of("run", str(EXAMPLE1), "--iteration", "7") == (0, False)
    out = tmp_path / "r.csv"
    assert _mode_of("sweep", "--iteration", "2", "--blocked", "0", "--runs", "1",
                    "--workers", "1", "--quiet", "-o", str(out)) == (0, False)


def _imports_of(*argv: str) -> set[str]:
    """The top-level packages the program has imported once its command is done."""
    code = ("import sys; from app.cli import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})), file=sys.stderr)")
    done = subprocess.run([sys.executable, "-c", code, *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=False)
    return set(done.stderr.splitlines()[-1].split())


@pytest.mark.subprocess
def test_help_and_a_small_run_import_only_what_they_need():
    helped = _imports_of("--help")
    assert not helped & {"numpy", "numba", "msgspec", "matplotlib", "viser", "igraph"}
    ran = _imports_of("run", str(EXAMPLE1))
    assert {"numpy", "numba"} <= ran
    assert not ran & {"matplotlib", "viser", "igraph", "rich"}

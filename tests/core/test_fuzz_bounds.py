"""Fuzz at the bounds (issue 25): every numeric field of every static scenario, and the
settings a scenario may add (agents, patience, retry, retries, random clutter, a changing
cell), set in turn to 0, its largest value, one past it, 2^31 - 1, 2^31, 2^63, NaN and infinity.
Each is loaded as ``sfc-viewer run`` loads it and, when it loads, run to the end: the only
exception allowed is the one-line ScenarioError, and no run takes over 30 s of CPU or the
process over 2 GB (CPU seconds, not the wall clock: at the load of a busy CI the wall clock
counts the other processes' time, and a 32 s iteration-7 voxel run at load 20 failed this).
One child process per scenario, so a hang or a blow-up is that scenario's failure, and the
memory is the child's own.  The children are forked from one process that has imported the
planner and loaded its kernels from numba's cache (``FORKER``): a fresh interpreter per
scenario spent about 2 s of its 5 s of CPU on that (the peak memory a child reads then
includes what it shares with that process, about 0.3 GB)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from helpers import ROOT

STATIC = sorted(p.stem for p in (ROOT / "static_scenarios").glob("*.json"))
RUN_S, PEAK_BYTES = 30.0, 2 << 30

CHILD = r"""
import json, math, sys, time, traceback, warnings
from pathlib import Path
import numpy as np
from sfc_core.curves import CURVES
from sfc_core.map.dynamic import MAX_RETRIES, MAX_TIME, MAX_WAIT_SIDES
from sfc_core.run import run_scenario
from sfc_core.scenario import ScenarioError, parse_scenario

path = Path(sys.argv[1])
doc = json.loads(path.read_text())
curve = CURVES.get(doc.get("curve", "hilbert"), CURVES["hilbert"])
k = doc.get("iteration", 3) if isinstance(doc.get("iteration"), int) else 3
side = curve.side(min(max(k, curve.min_iteration), curve.max_iteration))
n = side ** curve.dim
TOP = {"iteration": curve.max_iteration, "start": n - 1, "agents": 64,
       "patience": MAX_WAIT_SIDES * side, "retry": MAX_WAIT_SIDES * side,
       "retries": MAX_RETRIES, "fraction": 1, "clustering": 1, "count": n, "seed": 2**63 - 1,
       "appear": MAX_TIME, "vanish": MAX_TIME, "indices": n - 1, "radius": 1e6, "rect": 1,
       "center": 1, "points": 1, "min": 1, "max": 1, "height": 1}

def leaves(x, at=()):
    # each numeric leaf's path; in a list, its first two items only; never "expect"
    if isinstance(x, bool):
        return
    if isinstance(x, (int, float)):
        yield at
    elif isinstance(x, dict):
        for key, v in x.items():
            if key != "expect":
                yield from leaves(v, at + (key,))
    elif isinstance(x, list):
        for i, v in enumerate(x[:2]):
            yield from leaves(v, at + (i,))

def put(d, at, value):
    for key in at[:-1]:
        d = d[key]
    d[at[-1]] = value

def top(at):
    names = [a for a in at if isinstance(a, str)]
    return TOP.get(names[-1], n - 1) if names else n - 1

extra = [("agents",), ("patience",), ("retry",), ("retries",)]
base = json.loads(json.dumps(doc))
if "regions" not in base and curve.dim == 2:
    base.setdefault("obstacles", {}).setdefault("random", {"fraction": 0.1, "seed": 1})
    if "dynamic" not in base:
        base["dynamic"] = [{"indices": [n // 2], "appear": 5, "vanish": 40}]
paths = sorted(set(leaves(base)) | set(extra), key=str)
slowest, report = 0.0, []
for at in paths:
    m = top(at)
    for value in (0, m, m + 1, 2**31 - 1, 2**31, 2**63, math.nan, math.inf):
        case = json.loads(json.dumps(base))
        try:
            put(case, at, value)
        except (KeyError, IndexError, TypeError):
            continue
        text = json.dumps(case, allow_nan=True)
        t0 = time.process_time()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                sc = parse_scenario(text, path.parent)
                run_scenario(sc)
        except ScenarioError as e:
            if not str(e) or "\n" in str(e) or len(str(e)) > 400:
                report.append(f"{at}={value}: not one short line: {str(e)[:200]!r}")
        except Exception:
            report.append(f"{at}={value}: " + traceback.format_exc().splitlines()[-1])
        dt = time.process_time() - t0
        slowest = max(slowest, dt)
        if dt > RUN_S_LIMIT:
            report.append(f"{at}={value}: {dt:.1f} s")
peak = max(int(l.split()[1]) * 1024 for l in open("/proc/self/status")
           if l.startswith("VmHWM:"))
print(json.dumps({"cases": len(paths) * 8, "slowest": slowest, "peak": peak,
                  "problems": report}))
""".replace("RUN_S_LIMIT", str(RUN_S))


# Reads a scenario path per line; forks a child that runs CHILD on it (its stdout and
# stderr to files) and answers one JSON line: the child's exit status, stdout and stderr.
FORKER = r"""
import json, os, sys, tempfile, time, traceback
from pathlib import Path
import numpy as np  # noqa: F401  (what every child imports, imported once)
from sfc_core.run import run_scenario
from sfc_core.scenario import parse_scenario
from sfc_core.warm import warm_kernels

warm_kernels()
example = Path(sys.argv[2])
run_scenario(parse_scenario(example.read_text(), example.parent))
child = compile(Path(sys.argv[1]).read_text(), "fuzz child", "exec")
for line in sys.stdin:
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        pid = os.fork()
        if pid == 0:
            status = 1
            try:
                os.dup2(out.fileno(), 1)
                os.dup2(err.fileno(), 2)
                sys.argv = ["fuzz child", line.strip()]
                exec(child, {"__name__": "__main__"})
                status = 0
            except SystemExit as e:
                status = 0 if e.code is None else e.code if isinstance(e.code, int) else 1
            except BaseException:
                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(status)
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() > deadline:
                os.kill(pid, 9)
                _, status = os.waitpid(pid, 0)
                break
            time.sleep(0.05)
        out.seek(0)
        err.seek(0)
        print(json.dumps({"status": os.waitstatus_to_exitcode(status), "out": out.read(),
                          "err": err.read()}), flush=True)
""".replace("TIMEOUT_S", "1800")


@pytest.fixture(scope="module")
def forker(tmp_path_factory):
    child = tmp_path_factory.mktemp("fuzz") / "child.py"
    child.write_text(CHILD)
    proc = subprocess.Popen([sys.executable, "-c", FORKER, str(child),
                             str(ROOT / "static_scenarios" / "example1.json")], cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)

    def run(path) -> dict:
        proc.stdin.write(f"{path}\n")
        proc.stdin.flush()
        line = proc.stdout.readline()
        assert line, "the forking process died: " + proc.stderr.read()[-2000:]
        return json.loads(line)

    yield run
    proc.stdin.close()
    proc.wait(timeout=60)


@pytest.mark.subprocess
@pytest.mark.parametrize("name", STATIC)
def test_every_numeric_field_at_its_bounds(forker, name) -> None:
    done = forker(ROOT / "static_scenarios" / f"{name}.json")
    assert done["status"] == 0, done["err"][-2000:]
    out = json.loads(done["out"].strip().splitlines()[-1])
    assert out["problems"] == [], out["problems"][:10]
    assert out["slowest"] <= RUN_S and out["peak"] <= PEAK_BYTES, out

"""``run --json`` on every static scenario, on 200 seeded random maps and on 120 seeded runs of
the team planner (several agents, voxels, failures, changing maps), each reduced to a
SHA-256 of its bytes with the timing fields zeroed: the record that a faster kernel gives
byte-identical runs (issue 27).  ``tests/data/identical_runs.json`` holds the digests the
kernel before issue 27 printed (the team runs': the team loop before its issue-27 work);
``tests/core/test_identical_runs.py`` compares against it.

    .venv/bin/python tests/identical_runs.py --write   # re-record (only for a change of the
                                                        # document itself, never a kernel's)
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from helpers import ROOT, STATIC, run_cli  # noqa: E402

RECORD = HERE / "data" / "identical_runs.json"
# Every timing field is a key ending in "seconds" with a number: the only bytes that differ
# between two runs of one kernel.
_SECONDS = re.compile(rb'("[A-Za-z_]*seconds"): ?-?[0-9][0-9.eE+-]*')

CURVES_2D = ("hilbert", "moore", "peano", "zorder", "boustrophedon", "gilbert")
STRATEGIES = ("paper", "nearest", "ba-star")


def digest(stdout: str) -> str:
    return hashlib.sha256(_SECONDS.sub(rb"\1: 0", stdout.encode())).hexdigest()


def random_scenarios(count: int = 200, seed: int = 27) -> list[tuple[str, dict, str]]:
    """(name, scenario, strategy) for ``count`` seeded maps: every 2D curve, iterations up
    to 6 (peano 4), 0-45 % clutter, clustered or not, a random start, every strategy."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        curve = CURVES_2D[i % len(CURVES_2D)]
        top = 4 if curve == "peano" else 6
        iteration = int(rng.integers(2, top + 1))
        side = (3 if curve == "peano" else 2) ** iteration
        obstacles = {"random": {"fraction": round(float(rng.uniform(0, 0.45)), 3),
                                "seed": int(rng.integers(1 << 30)),
                                "clustering": round(float(rng.choice([0, 0, 0.5, 0.8])), 2)}}
        start = int(rng.integers(side * side)) if i % 3 else 0
        scenario = {"name": f"random {i}", "curve": curve, "iteration": iteration,
                    "start": start, "obstacles": obstacles}
        out.append((f"random_{i:03d}", scenario, STRATEGIES[(i // len(CURVES_2D)) % 3]))
    return out


def team_scenarios(count: int = 120, seed: int = 2711) -> list[tuple[str, dict, list[str]]]:
    """(name, scenario, extra CLI args) for ``count`` seeded runs of the team planner: K = 2-8
    agents on every 2D curve and on voxels (hilbert3d, gilbert3d), either split, some with a
    failure (``--fail``); every third a changing map (2D: 1-60 random movers, at most an
    eighth of the cells, and a span), with one agent or a few.  Iterations up to 7 (peano 4,
    voxels 3), so some runs are long enough for the A* of far targets and the movers' timing
    wheel to matter."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        dynamic = i % 3 == 2
        voxels = not dynamic and i % 5 == 1
        curve = (("hilbert3d", "gilbert3d")[i % 2] if voxels else
                 CURVES_2D[int(rng.integers(len(CURVES_2D)))])
        top = 3 if voxels else 4 if curve == "peano" else 7 if i % 4 == 0 else 5
        iteration = int(rng.integers(2, top + 1))
        base = 3 if curve == "peano" else 2
        n = base ** (iteration * (3 if voxels else 2))
        k = int(rng.integers(1, 4)) if dynamic else int(rng.integers(2, 9))
        k = min(k, n // 4)
        fraction = round(float(rng.uniform(0, 0.4)), 3)
        scenario: dict = {"name": f"team {i}", "curve": curve, "iteration": iteration,
                          "start": 0,
                          "obstacles": {"random": {"fraction": fraction,
                                                   "seed": int(rng.integers(1 << 30))}}}
        if dynamic:
            scenario["dynamic"] = [{"random_movers": min(int(rng.integers(1, 61)), n // 8),
                                    "seed": int(rng.integers(1 << 30))},
                                   {"indices": [int(rng.integers(1, n))],
                                    "appear": int(rng.integers(0, 50)),
                                    "vanish": int(rng.integers(60, 400))}]
        args = ["--agents", str(k), "--split", ("balanced", "equal")[i % 2]]
        if k > 1 and i % 7 == 3:
            args += ["--fail", f"{int(rng.integers(k))}@{int(rng.integers(1, 40))}"]
        out.append((f"team_{i:03d}", scenario, args))
    return out


def run_all() -> dict[str, str]:
    """The digests of today's build, by case name."""
    got: dict[str, str] = {}
    for path in sorted(STATIC.glob("*.json")):
        out = run_cli("run", str(path), "--json")
        assert out.returncode == 0, (path.name, out.stderr)
        got[f"static/{path.stem}"] = digest(out.stdout)
    with tempfile.TemporaryDirectory() as tmp:
        for name, scenario, strategy in random_scenarios():
            path = Path(tmp) / f"{name}.json"
            scenario = dict(scenario)
            # A random start may fall on a blocked cell; the loader says so in one line, and
            # that line is the case's record then.
            path.write_text(json.dumps(scenario))
            out = run_cli("run", str(path), "--json", "--strategy", strategy)
            got[name] = digest(out.stdout if out.returncode == 0 else out.stderr)
        for name, scenario, args in team_scenarios():
            path = Path(tmp) / f"{name}.json"
            path.write_text(json.dumps(scenario))
            out = run_cli("run", str(path), "--json", *args)
            got[name] = digest(out.stdout if out.returncode == 0 else out.stderr)
    return got


if __name__ == "__main__":
    digests = run_all()
    if "--write" in sys.argv:
        RECORD.parent.mkdir(exist_ok=True)
        RECORD.write_text(json.dumps(digests, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(digests)} digests to {RECORD.relative_to(ROOT)}")
    else:
        want = json.loads(RECORD.read_text())
        bad = [k for k in want if digests.get(k) != want[k]]
        print(f"{len(want) - len(bad)} of {len(want)} identical; differ: {bad}")

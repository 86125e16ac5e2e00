"""``run --json`` on every static scenario and on 200 seeded random maps, each reduced to a
SHA-256 of its bytes with the timing fields zeroed: the record that a faster kernel gives
byte-identical runs (issue 27).  ``tests/data/identical_runs.json`` holds the digests the
kernel before issue 27 printed; ``tests/core/test_identical_runs.py`` compares against it.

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

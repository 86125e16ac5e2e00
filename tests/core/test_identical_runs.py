"""Issue 27: a faster kernel must give the very same runs.  ``run --json`` on every static
scenario, on 200 seeded random maps (every 2D curve and strategy, random starts) and on 120
seeded team runs (several agents, voxels, failures, movers) must hash
to what the kernel before issue 27 printed, timing fields aside (``tests/identical_runs.py``
records and explains the digests)."""

from __future__ import annotations

import json

from helpers import claim
from identical_runs import RECORD, random_scenarios, run_all, team_scenarios


def test_run_json_is_byte_identical_to_the_record():
    want = json.loads(RECORD.read_text())
    got = run_all()
    claim(sum(1 for k in got if k.startswith("random_")))  # the docs' 200 random maps
    assert len(random_scenarios()) == 200
    assert len(team_scenarios()) == 120
    assert set(got) == set(want)
    differ = sorted(k for k in want if got[k] != want[k])
    assert not differ, f"run --json changed on {len(differ)} cases: {differ[:10]}"

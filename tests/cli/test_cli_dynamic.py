"""``sfc-viewer run`` on a scenario with a changing map (issue 12): each bad ``dynamic``,
``patience``, ``retry`` or ``retries`` value is exit code 2 and one line naming the field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT
from helpers import run_cli as cli

from sfc_core.grid import graph_for, index_grid

WALL = {"cells": [[1, 1]], "appear": 0, "vanish": 40}
BAD = [
    ({"dynamic": [WALL, WALL, {"mover": [[3, 5], [3, 6], [3, 7], [3, 8], [3, 7], [3, 9]]}]},
     "dynamic[2].mover[5]: (3, 9) is not next to (3, 7)"),
    ({"dynamic": [{"cells": [[2, 2]], "appear": -1}]}, "dynamic[0].appear: -1 is negative"),
    ({"dynamic": [WALL, {"cells": [[2, 2]], "appear": 5, "vanish": 3}]},
     "dynamic[1].vanish: 3 is not after appear 5"),
    ({"dynamic": [{"cells": [[2, 16]]}]}, "dynamic[0].cells[0]: (2, 16) is outside the 16 x 16"),
    ({"dynamic": [{"indices": [256]}]}, "dynamic[0].indices[0]: 256 is outside 0..255"),
    ({"dynamic": [{"mover": [[0, 1], [1, 1], [2, 1]], "loop": True}]},
     "dynamic[0].loop: the last cell (2, 1) is not next to the first (0, 1)"),
    ({"dynamic": [{"mover": [[0, 1]], "speed": 2}]}, "dynamic[0]: unknown field 'speed'"),
    ({"dynamic": [WALL, {"vanish": 9}]}, "dynamic[1]: not an obstacle entry"),
    ({"dynamic": [{"mover": [[0, 1]], "vanish": 9}]},
     "dynamic[0].vanish: not a key of a mover entry"),
    ({"dynamic": [{"random_movers": 300, "seed": 1}]},
     "dynamic[0].random_movers: 300 walkers but only 255 free cells"),
    ({"dynamic": "door"}, "dynamic: expected array | null, got str"),
    ({"patience": -1}, "patience: -1 is negative"),
    ({"retry": 0}, "retry: 0 must be at least 1"),
    ({"retries": -1}, "retries: -1 is negative"),
    ({"retries": 2**40}, "retries: 1099511627776 is over the limit of 2,147,483,647"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_dynamic_values_give_one_line_naming_the_field(tmp_path: Path, extra: dict,
                                                           message: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"iteration": 4, "obstacles": {"indices": [5]}} | extra))
    out = cli("run", str(path))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith(f"sfc-viewer: error: {message}")
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_a_mosaic_refuses_a_changing_map(tmp_path: Path) -> None:
    scn = json.loads((ROOT / "static_scenarios" / "nonuniform_mosaic.json").read_text())
    for key, value in (("dynamic", [WALL]), ("patience", 2)):
        path = tmp_path / "m.json"
        path.write_text(json.dumps(scn | {key: value}))
        out = cli("run", str(path))
        assert out.returncode == 2
        assert out.stderr.startswith(f"sfc-viewer: error: {key}: a mosaic has no clock: ")
        assert out.stderr.count("\n") == 1


def _eventually_free(scn: dict) -> np.ndarray:
    """From the scenario file alone: the free cells that no span blocks for good, off every
    looping mover's walk and a stopping mover's last cell, reachable from the start through
    such cells (igraph) -- the cells the completeness claim is about."""
    graph = graph_for(scn["curve"], scn["iteration"])
    at = index_grid(graph.cells)
    never = np.zeros(graph.n, bool)
    never[[int(at[y, x]) for x, y in scn["obstacles"]["cells"]]] = True
    for entry in scn["dynamic"]:
        if "mover" in entry:
            walk = entry["mover"] if entry.get("loop") else entry["mover"][-1:]
            never[[int(at[y, x]) for x, y in walk]] = True
        elif entry.get("vanish") is None:
            never[[int(at[y, x]) for x, y in entry["cells"]]] = True
    return graph.reachable(scn["start"], never)


@pytest.mark.parametrize("name", ["door", "crossing_movers"])
def test_the_dynamic_static_scenarios_cover_every_eventually_free_cell(name: str) -> None:
    path = ROOT / "static_scenarios" / f"{name}.json"
    scn = json.loads(path.read_text())
    out = cli("run", str(path), "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    m = doc["metrics"]
    assert doc["finished"] and m["standoffs"] == 0 and m["never_free_when_sensed"] == 0
    want = _eventually_free(scn)
    visited = np.zeros(len(want), bool)
    visited[doc["path"]] = True
    missed = np.flatnonzero(want & ~visited).tolist()
    assert not missed, f"eventually free cells never visited: {missed}"
    assert m["eventually_free"] == int(want.sum())
    assert m["coverage_of_eventually_free"] == 100.0
    # the agent never stood where a mover was at that step
    pos, movers = np.asarray(doc["positions"]), np.asarray(doc["movers"])
    assert not (movers == pos[:len(movers), None]).any()
    if name == "door":  # through the door, only once it has opened at t = 40
        at = index_grid(graph_for("hilbert", 4).cells)
        door = [int(at[4, 4]), int(at[4, 5])]
        assert visited[door].all() and np.isin(pos[:40], door).sum() == 0

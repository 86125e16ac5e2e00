"""Compare on voxels (issue 26): run B runs on the same voxels as A with another 3D curve,
another strategy or other agents, and is the run the CLI makes of that choice: B's path,
voxel by voxel, and its metrics are ``sfc-viewer run --json``'s on the same scenario."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import STATIC, run_cli

from app.session import UserError

WAREHOUSE = str(STATIC / "warehouse_3d.json")

CHOICES = {  # B's choice in the viewer -> the same run on the command line
    "curve": ({"curve": "gilbert3d"}, ["--curve", "gilbert3d"]),
    "strategy": ({"strategy": "nearest"}, ["--strategy", "nearest"]),
    "agents": ({"agents": 3}, ["--agents", "3"]),
}


@pytest.mark.parametrize("which", list(CHOICES))
def test_run_b_on_voxels_is_the_cli_run_of_bs_choice(ctl, which) -> None:
    choice, flags = CHOICES[which]
    ctl.load_static("warehouse_3d")
    a_cells = np.asarray(ctl.snapshot().cells)
    a_blocked = np.asarray(ctl.snapshot().blocked)
    ctl.set_compare(**choice)
    ctl.run_to_end()
    snap = ctl.snapshot()
    cmp = snap.compare
    assert cmp is not None and cmp.finished and snap.mode.value == "finished"
    assert snap.dim == 3 and snap.metrics.coverage == 100.0 == cmp.metrics.coverage
    # B's voxels are A's, by place (B's curve numbers them in its own order).
    b_cells = np.asarray(cmp.cells)
    at = {tuple(c): bool(v) for c, v in zip(a_cells.tolist(), a_blocked)}
    assert [at[tuple(c)] for c in b_cells.tolist()] == np.asarray(cmp.blocked).tolist()
    assert tuple(b_cells[cmp.start]) == tuple(a_cells[snap.start])
    # B's moves go between 6-neighbours and never into a blocked voxel.
    path = np.asarray(cmp.path)
    steps = np.abs(np.diff(b_cells[path], axis=0)).sum(axis=1)
    assert set(steps.tolist()) <= {1} and not np.asarray(cmp.blocked)[path].any()
    # The CLI's run of the same choice on the scenario file: the same run.
    doc = json.loads(run_cli("run", WAREHOUSE, *flags, "--json").stdout)
    mine = json.loads(ctl.run_json())["compare"]
    assert mine["curve"] == doc["curve"] and mine["strategy"] == doc["strategy"]
    assert mine["path"] == doc["path"]
    for key in ("moves", "unique", "revisits", "coverage", "detected"):
        assert mine["metrics"][key] == doc["metrics"][key], key
    if which == "agents":
        assert cmp.k == 3 and len(cmp.agents) == 3 and snap.k == 1
        assert mine["agents"] == doc["agents"]  # every agent's positions, visits, waits


def test_compare_on_voxels_follows_edits_and_the_dimension(ctl) -> None:
    ctl.load_static("warehouse_3d")
    with pytest.raises(UserError, match="compare: B's curve moore is 2D"):
        ctl.set_compare(curve="moore")
    ctl.set_compare(curve="gilbert3d")
    ctl.step(40)
    snap = ctl.snapshot()
    grid = np.asarray(snap.voxel_grid)
    free = [(x, y, z) for z in range(16) for y in range(8, 16) for x in range(8, 16)
            if not snap.blocked[grid[z, y, x]] and not snap.visit_count[grid[z, y, x]]]
    x, y, z = free[0]
    ctl.toggle_cell(x, y, z)  # an edit restarts both runs at t = 0, B on the new voxels
    snap = ctl.snapshot()
    assert snap.t == 0 and snap.compare is not None and snap.compare.t == 0
    b_grid = {tuple(c): i for i, c in enumerate(np.asarray(snap.compare.cells).tolist())}
    assert snap.compare.blocked[b_grid[(x, y, z)]]
    # Back to a 2D curve: B's 3D curve is no curve of that map, so compare goes off.
    ctl.set_curve("hilbert")
    assert ctl.snapshot().compare is None and ctl.snapshot().dim == 2
    # B "same as A" with another strategy carries over into the voxels.
    ctl.set_compare(strategy="nearest")
    ctl.set_curve("hilbert3d")
    snap = ctl.snapshot()
    assert snap.dim == 3 and snap.compare is not None
    assert snap.compare.curve == "hilbert3d" and snap.compare.strategy == "nearest"


def test_compare_on_voxels_loaded_over_a_mosaic_takes_bs_curve(app) -> None:
    """Voxels loaded while the 2D map is a mosaic: the map shown has no regions, so the Run
    tab's Compare takes B's 3D curve (it read the mosaic kept underneath, and B ran on A's
    curve)."""
    c = app.controller
    c.load_static("nonuniform_mosaic")
    c.load_static("warehouse_3d")
    assert c.regions() == []
    run = app.panel.run
    app.panel.sync(c.snapshot(), force=True)
    run.compare_curve.value = "gilbert3d"
    run.compare_on.value = True
    run.apply_compare()
    cmp = c.snapshot().compare
    assert cmp is not None and cmp.curve == "gilbert3d"

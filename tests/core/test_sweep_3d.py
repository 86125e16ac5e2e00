"""Sweeps over 3D curves: one voxel map per seed, shared by every 3D curve of the sweep."""

from __future__ import annotations

import numpy as np

from sfc_core.curves import curve_cells
from sfc_core.experiments.sweep import SweepSpec, _shared_masks, run_task, tasks
from sfc_core.map import random_mask


def test_3d_curves_share_the_same_voxels_and_2d_ones_their_own_cells() -> None:
    spec = SweepSpec(curves=("hilbert3d", "gilbert3d", "boustrophedon3d", "hilbert", "zorder"),
                     strategies=("paper",), iterations=(3,), blocked=(0.3,),
                     clusterings=(0.6,), runs=1, seed=4)
    task = tasks(spec)[0]
    masks = _shared_masks(task)
    # the map is the scenario's clutter of that seed (the first curve draws it)
    cells = curve_cells("hilbert3d", 3)
    np.testing.assert_array_equal(masks["hilbert3d"], random_mask(
        512, fraction=0.3, clustering=0.6, seed=task.map_seed, start=0, cells=cells))
    voxels = {c: {tuple(v) for v in curve_cells(c, 3)[masks[c]].tolist()}
              for c in ("hilbert3d", "gilbert3d", "boustrophedon3d")}
    assert len(voxels["hilbert3d"]) == round(0.3 * 512)
    assert voxels["hilbert3d"] == voxels["gilbert3d"] == voxels["boustrophedon3d"]
    flat = {c: {tuple(v) for v in curve_cells(c, 3)[masks[c]].tolist()} for c in ("hilbert",
                                                                               "zorder")}
    assert flat["hilbert"] == flat["zorder"] and len(flat["hilbert"]) == round(0.3 * 64)
    assert all(not m[0] for m in masks.values())  # every curve's start is free


def test_a_3d_row_counts_voxels() -> None:
    spec = SweepSpec(curves=("boustrophedon3d",), strategies=("paper", "nearest"),
                     iterations=(2,), blocked=(0.1,), runs=1)
    rows = run_task(tasks(spec)[0])
    assert [r["cells"] for r in rows] == [64, 64] and not any(r["error"] for r in rows)
    assert all(r["coverage"] == 100.0 for r in rows)
    assert np.isfinite([r["length"] for r in rows]).all()

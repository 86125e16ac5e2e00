"""A sweep over 3D curves (alone or with 2D ones): one voxel map per cube, paired across the
3D curves, and the rows count voxels."""

from __future__ import annotations

import sfc_core.experiments.sweep as sweep
from sfc_core.curves import curve_cells
from sfc_core.experiments.sweep import SweepSpec, run_sweep, tasks

SPEC = SweepSpec(curves=("hilbert3d", "gilbert3d", "boustrophedon3d", "hilbert"),
                 strategies=("paper", "nearest", "ba-star"), iterations=(3,),
                 blocked=(0.0, 0.3), runs=2, seed=2)


def test_the_3d_curves_share_one_voxel_map_and_the_2d_curve_its_own():
    task = tasks(SPEC)[2]  # blocked 0.3
    masks = sweep._shared_masks(task)
    cellsets = {c: {tuple(v) for v in curve_cells(c, 3)[m].tolist()} for c, m in masks.items()}
    assert cellsets["hilbert3d"] == cellsets["gilbert3d"] == cellsets["boustrophedon3d"]
    assert len(cellsets["hilbert3d"]) == round(0.3 * 512)
    assert all(len(v) == 3 for v in cellsets["hilbert3d"])
    assert len(cellsets["hilbert"]) == round(0.3 * 64)  # its own 8 x 8 lattice
    for c, m in masks.items():
        assert not m[0], c  # every curve's start stays free


def test_3d_rows_count_voxels_and_cover_everything_reachable():
    rows = run_sweep(SPEC, workers=1)
    assert len(rows) == len(tasks(SPEC)) * 4 * 3
    assert not any(r["error"] for r in rows)
    assert all(r["coverage"] == 100.0 for r in rows)
    assert {r["cells"] for r in rows if r["curve"] != "hilbert"} == {512}
    assert {r["cells"] for r in rows if r["curve"] == "hilbert"} == {64}

"""The session on a 3D curve (issue 13): the voxel map, its edits and the way back to 2D."""

from __future__ import annotations

import numpy as np
import pytest

from app.session import UserError
from sfc_core.curves import CURVES

pytestmark = pytest.mark.skipif("hilbert3d" not in CURVES,
                                reason="needs the 3D curves (branch h1, '3d curves:')")


def test_3d_curve_runs_the_same_planner_and_back_to_2d(ctl):
    before = ctl.snapshot()
    blocked_2d = np.asarray(before.blocked).copy()
    ctl.set_curve("hilbert3d")
    s = ctl.snapshot()
    assert s.dim == 3 and s.cells.shape == (16 ** 3, 3) and s.side == 16
    ctl.step(20)
    s = ctl.snapshot()
    assert s.t == 20 and len(s.path) > 1
    # consecutive path voxels are face neighbours (the planner's moves, replayed)
    steps = np.abs(np.diff(s.cells[s.path], axis=0)).sum(axis=1)
    assert set(steps.tolist()) <= {1}
    # a paused edit goes to the live planner; the run keeps its steps
    grid = np.asarray(s.voxel_grid)
    x, y, z = 15, 15, 15
    was = bool(s.blocked[grid[z, y, x]])
    ctl.toggle_cell(x, y, z)
    s2 = ctl.snapshot()
    assert bool(s2.blocked[grid[z, y, x]]) != was and s2.t == 20
    assert ctl.undo().startswith("toggle (15, 15, 15)")
    ctl.paint_box(0, 8, 8, 3, 9, 8, True)
    assert np.asarray(ctl.snapshot().blocked)[grid[8, 8:10, 0:4].ravel()].all()
    with pytest.raises(UserError, match="toggle: a 3D curve needs a z"):
        ctl.toggle_cell(1, 1)
    with pytest.raises(UserError, match="outside the 16x16x16"):
        ctl.toggle_cell(1, 1, 16)
    with pytest.raises(UserError, match="iteration 7 has 2,097,152 voxels"):
        ctl.set_iteration(7)
    with pytest.raises(UserError, match="agents: a 3D curve runs one agent"):
        ctl.set_agents(2)
    with pytest.raises(UserError, match="compare"):
        ctl.set_compare("hilbert3d")
    ctl.set_curve(before.curve)
    back = ctl.snapshot()
    assert back.dim == 2 and back.side == before.side
    assert np.array_equal(np.asarray(back.blocked), blocked_2d)

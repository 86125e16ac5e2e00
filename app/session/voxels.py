"""The map on a 3D curve (issue 13): voxels, edited by the viewer, run by the same
``Run`` (planner and event replay) and driven by the same controller state machine as a 2D
map.  ``get_curve(curve).dim == 3`` is what puts the session here.

The 2D map (``MapEditor``) is left as it was while a 3D curve is shown, so switching back
to a 2D curve gives the user's 2D map back exactly.  The voxel map is a blocked mask over
the waypoints; ``index_grid`` gives its [z, y, x] -> waypoint grid.  Edits while paused go
to the live planner as in 2D (``Run.record_edit``: cells it has visited stay free); edits
are undoable on their own stack (``undo``/``redo``) while the 3D map is shown.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.curves import get_curve
from sfc_core.grid import index_grid
from sfc_core.layout import Layout, lattice_layout
from sfc_core.map import random_mask
from sfc_core.scenario import Scenario

from .inputs import UserError, coord, random_inputs
from .refusals import VOXELS_CHANGING
from .mode import Mode
from .timeline import Run

if TYPE_CHECKING:
    from .controller import Controller

MAX_VIEW_ITERATION = 6  # 262,144 voxels: the largest 3D lattice the viewer draws
DEFAULT_ITERATION = 4  # 4,096 voxels when a 3D curve is first picked
DEFAULT_CLUTTER = (0.15, 0.5, 0)  # fraction, clustering, seed of a new 3D map
UNDO_DEPTH = 50


def is_3d(curve: str) -> bool:
    """Whether ``curve`` orders voxels (``Curve.dim == 3``) rather than cells."""
    return getattr(get_curve(curve), "dim", 2) == 3


def check_view_iteration(curve: str, k: int, action: str) -> None:
    c = get_curve(curve)
    if not c.min_iteration <= k <= c.max_iteration:
        raise UserError(f"{action}: iteration {k} is outside {c.min_iteration}.."
                        f"{c.max_iteration} for {curve}")
    if k > MAX_VIEW_ITERATION:
        n = c.side(k) ** 3
        raise UserError(f"{action}: {curve} iteration {k} has {n:,} voxels; the viewer draws "
                        f"3D curves up to iteration {MAX_VIEW_ITERATION} "
                        f"({8 ** MAX_VIEW_ITERATION:,} voxels); plan bigger ones headless "
                        "with `sfc-viewer run`")


class VoxelMap:
    """The 3D map (None layout: the session is on a 2D curve).  Runs under the controller's
    lock."""

    def __init__(self, ctl: Controller) -> None:
        self.ctl = ctl
        self.layout: Layout | None = None
        self.grid: np.ndarray | None = None  # (D, H, W) [z, y, x] -> waypoint
        self.mask = np.zeros(0, bool)  # the drawn truth, per waypoint
        self.start = 0
        self.undo: list[tuple[np.ndarray, int, str]] = []
        self.redo: list[tuple[np.ndarray, int, str]] = []
        # The last 3D map, kept while a 2D curve is shown: (side, [z, y, x] blocked, start xyz)
        self._kept: tuple[int, np.ndarray, tuple[int, int, int]] | None = None
        self._last_iteration = DEFAULT_ITERATION
        # Provenance, as the 2D map's (MapState): the snapshot and the Files tab show it.
        self.name, self.description = "3D map", "seeded random clutter"
        self.origin: str | None = None  # the static scenario the voxels came from
        self.edited = False
        self.warnings: tuple[str, ...] = ()

    @property
    def active(self) -> bool:
        return self.layout is not None

    @property
    def side(self) -> int:
        return 0 if self.grid is None else int(self.grid.shape[0])

    # -- entering, leaving, relayout ---------------------------------------------------------
    def enter(self, curve: str, k: int | None = None) -> None:
        """Show the 3D map on ``curve`` at iteration ``k`` (None: the last 3D iteration).
        The voxels keep their places (by cell, on the same side) across 3D curves; a new
        side, or the first 3D curve, starts from seeded clutter."""
        ctl = self.ctl
        k = self._last_iteration if k is None else int(k)
        check_view_iteration(curve, k, "curve" if self.layout is None or
                             self.layout.curve != curve else "iteration")
        if self.layout is not None and (self.layout.curve, self.layout.iteration) == (curve, k):
            return
        ctl.pause_if_running()
        ctl.comparison.fit_dim(3)  # a B on a 2D curve of its own: compare off
        layout = lattice_layout(curve, k)
        grid = index_grid(layout.cells)
        side = int(grid.shape[0])
        if self.active:
            self._kept = self._keep()
        kept = self._kept
        if kept is not None and kept[0] == side:
            mask = kept[1][tuple(np.asarray(layout.cells, np.int64)[:, ::-1].T)]
            sx, sy, sz = kept[2]
            start = int(grid[sz, sy, sx])
        else:
            start = 0
            f, c, s = DEFAULT_CLUTTER
            mask = random_mask(layout.n, fraction=f, clustering=c, seed=s, start=start,
                               cells=layout.cells)
            self.name, self.description = "3D map", "seeded random clutter"
            self.edited, self.warnings = False, ()
        self.origin = None  # a file's voxels on another lattice are no longer that file
        mask = np.asarray(mask, bool).copy()
        mask[start] = False
        self.layout, self.grid, self.mask, self.start = layout, grid, mask, start
        self._last_iteration = k
        # The stacks hold masks in the old curve's waypoint order.
        self.undo.clear()
        self.redo.clear()
        ctl.new_run()
        ctl.changed(grid=True, scenario=True)

    def leave(self) -> None:
        """Back to the 2D map (kept as it was); the 3D map is kept for the next 3D curve."""
        if not self.active:
            return
        self._kept = self._keep()
        self.ctl.comparison.fit_dim(2)  # a B on a 3D curve of its own: compare off
        self.layout, self.grid = None, None
        self.mask = np.zeros(0, bool)
        self.undo.clear()
        self.redo.clear()

    def _keep(self) -> tuple[int, np.ndarray, tuple[int, int, int]]:
        assert self.layout is not None and self.grid is not None
        truth = self.ctl.run.head if self.ctl.run is not None else self.mask
        vox = np.asarray(truth, bool)[self.grid]
        x, y, z = (int(v) for v in self.layout.cells[self.start])
        return self.side, vox, (x, y, z)

    def fresh_run(self) -> Run:
        assert self.layout is not None
        return Run(self.layout, self.mask.copy(), self.start, self.ctl.strategy)

    def load(self, sc: Scenario, origin: str | None = None) -> None:
        """Show a 3D scenario's voxels (the 2D map is kept as it was).  Loading over a 3D
        map on the same curve and iteration is undoable; another lattice starts new stacks
        (they hold masks in the old curve's waypoint order)."""
        ctl = self.ctl
        check_view_iteration(sc.curve, sc.iteration, "scenario")
        if sc.spec.dynamic:  # drawn static it would be another map than the file's
            raise UserError(VOXELS_CHANGING.format(name=sc.name))
        layout = lattice_layout(sc.curve, sc.iteration)
        mask = np.asarray(sc.blocked_mask(), bool).copy()
        starts = list(sc.starts)
        start = int(starts[0]) if starts else int(sc.start)
        ctl.pause_if_running()
        ctl.comparison.fit_dim(3)
        if self.layout is not None and (self.layout.curve, self.layout.iteration) == (
                layout.curve, layout.iteration):
            self._remember(f"load {sc.name}")
        else:
            self.undo.clear()
            self.redo.clear()
        self.layout, self.grid = layout, index_grid(layout.cells)
        self.mask, self.start = mask, start
        self._last_iteration = layout.iteration
        self.name, self.description, self.origin = sc.name, sc.description, origin
        self.edited, self.warnings = False, tuple(sc.warnings)
        ctl.new_run()
        ctl.changed(grid=True, scenario=True)

    def scenario_dict(self, *, lists: bool = True) -> dict[str, Any]:
        """The voxel map as a 3D scenario: every blocked voxel as a cell [x, y, z] (edits
        are per voxel, so shapes are not kept), which loads back to the same voxels.  With
        ``lists=False`` the cells stay an (n, 3) array (``files.with_lists`` turns them into
        lists after the lock is released)."""
        assert self.layout is not None
        blocked = np.asarray(self.mask, bool).copy()
        blocked[self.start] = False
        cells = np.asarray(self.layout.cells)[np.flatnonzero(blocked)]
        obstacles: dict[str, Any] = {}
        if len(cells):
            obstacles["cells"] = cells.tolist() if lists else cells
        return {"name": self.name, "description": self.description,
                "curve": self.layout.curve, "iteration": self.layout.iteration,
                "start": int(self.start), "obstacles": obstacles}

    # -- cells ----------------------------------------------------------------------------------
    def voxel(self, x: Any, y: Any, z: Any, action: str) -> tuple[int, int, int, int]:
        """(x, y, z, the waypoint there), or UserError naming ``action`` outside the grid."""
        if z is None:
            raise UserError(f"{action}: a 3D curve needs a z (layer) as well as x and y")
        cx, cy, cz = (coord(v, f"{action}: {n}") for v, n in ((x, "x"), (y, "y"), (z, "z")))
        s = self.side
        if not (0 <= cx < s and 0 <= cy < s and 0 <= cz < s):
            raise UserError(f"{action}: voxel ({cx}, {cy}, {cz}) is outside the {s}x{s}x{s} "
                            f"grid (x, y and z in 0..{s - 1})")
        assert self.grid is not None
        return cx, cy, cz, int(self.grid[cz, cy, cx])

    # -- edits ------------------------------------------------------------------------------------
    def _remember(self, label: str) -> None:
        self.undo.append((self.mask.copy(), self.start, label))
        del self.undo[:-UNDO_DEPTH]
        self.redo.clear()

    def edit(self, label: str, make: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> None:
        """Apply an obstacle edit: online from the paused step (only unsensed voxels can
        change what the planner does; visited ones stay free), else a fresh run at t = 0.
        ``make(shown, visited)`` returns the new blocked mask, raising UserError first."""
        ctl = self.ctl
        ctl.pause_if_running()
        run = ctl.run
        # With compare on, an edit restarts both runs at t = 0 (as on a 2D map).
        online = ctl.mode == Mode.PAUSED and ctl.comparison.run_b is None
        t = ctl.cursor if online else 0
        if online:
            shown = np.asarray(run.mask_at(t), bool)
            visited = run.walk_to(t).visits > 0
        else:
            shown = np.asarray(run.head, bool)
            visited = np.zeros(len(shown), bool)
            visited[run.start] = True
        new = np.asarray(make(shown.copy(), visited), bool)
        new[visited] = False
        if np.array_equal(new, shown):
            return
        self._remember(label)
        self.mask = new
        self.edited = True
        if online and t > 0:
            if t < run.total:
                run.truncate(t)
            run.record_edit(t, new)
            ctl.settle()
        else:
            ctl.new_run()
        ctl.changed(scenario=True)

    def toggle(self, x: Any, y: Any, z: Any) -> None:
        cx, cy, cz, wp = self.voxel(x, y, z, "toggle")

        def make(shown, visited):
            if wp == self.ctl.run.start:
                raise UserError(f"toggle: voxel ({cx}, {cy}, {cz}) is the start; move the "
                                "start first")
            if visited[wp]:
                raise UserError(f"toggle: voxel ({cx}, {cy}, {cz}) was already visited by "
                                "the agent; only voxels it has not sensed can change")
            shown[wp] = not shown[wp]
            return shown

        self.edit(f"toggle ({cx}, {cy}, {cz})", make)

    def paint_box(self, x0: Any, y0: Any, z0: Any, x1: Any, y1: Any, z1: Any,
                  blocked: bool) -> None:
        """Block (or free) the voxels of the inclusive box, clipped to the grid."""
        lo = [coord(v, f"paint: {n}") for v, n in ((x0, "x0"), (y0, "y0"), (z0, "z0"))]
        hi = [coord(v, f"paint: {n}") for v, n in ((x1, "x1"), (y1, "y1"), (z1, "z1"))]
        lo, hi = [min(a, b) for a, b in zip(lo, hi)], [max(a, b) for a, b in zip(lo, hi)]
        s = self.side
        if any(h < 0 or a >= s for a, h in zip(lo, hi)):
            raise UserError(f"paint: box {tuple(lo)}-{tuple(hi)} is outside the {s}x{s}x{s} "
                            "grid")
        (a0, b0, c0), (a1, b1, c1) = ([max(v, 0) for v in lo], [min(v, s - 1) for v in hi])
        assert self.grid is not None
        idx = self.grid[c0:c1 + 1, b0:b1 + 1, a0:a1 + 1].ravel()
        self.paint_indices(idx, blocked)

    def set_cells(self, cells: Iterable, blocked: bool) -> None:
        try:
            seq = list(cells)
        except TypeError:
            raise UserError("paint: cells must be a list of (x, y, z) triples") from None
        idx = []
        for i, c in enumerate(seq):
            try:
                x, y, z = c
            except (TypeError, ValueError):
                raise UserError(f"paint: cells[{i}] must be an (x, y, z) triple on a 3D "
                                f"curve, got {c!r}") from None
            idx.append(self.voxel(x, y, z, f"paint: cells[{i}]")[3])
        self.paint_indices(np.asarray(idx, np.int64), blocked)

    def paint_indices(self, idx: np.ndarray, blocked: bool) -> None:
        idx = idx[idx != self.ctl.run.start]
        if idx.size == 0:
            return

        def make(shown, visited):
            shown[idx] = bool(blocked)
            return shown

        self.edit(f"{'paint' if blocked else 'erase'} {idx.size} voxels", make)

    def clear(self) -> None:
        self.edit("clear all obstacles", lambda shown, visited: np.zeros_like(shown))

    def set_random(self, fraction: Any, clustering: Any, seed: Any) -> None:
        f, c, s = random_inputs(fraction, clustering, seed)
        assert self.layout is not None
        try:
            mask = random_mask(self.layout.n, fraction=f, clustering=c, seed=s,
                               start=self.ctl.run.start, cells=self.layout.cells)
        except ValueError as e:
            raise UserError(f"random: {e}") from None
        self.edit(f"random obstacles {100 * f:g} %, seed {s}",
                  lambda shown, visited: np.asarray(mask, bool).copy())

    def set_start(self, x: Any, y: Any, z: Any) -> None:
        cx, cy, cz, wp = self.voxel(x, y, z, "start")
        if self.ctl.run.head[wp]:
            raise UserError(f"start: voxel ({cx}, {cy}, {cz}) is blocked; free it first or "
                            "pick another")
        if wp == self.start:
            return
        self._remember(f"start ({cx}, {cy}, {cz})")
        self.start = wp
        self.edited = True
        self.ctl.new_run()
        self.ctl.changed(scenario=True)

    def walk_history(self, action: str) -> str:
        src, dst = (self.undo, self.redo) if action == "undo" else (self.redo, self.undo)
        if not src:
            raise UserError(f"{action}: nothing to {action} on this 3D map")
        mask, start, label = src.pop()
        dst.append((self.mask.copy(), self.start, label))
        self.ctl.pause_if_running()
        self.mask, self.start = mask, start
        self.edited = True
        self.ctl.new_run()
        self.ctl.changed(scenario=True)
        return label

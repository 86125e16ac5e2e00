"""Compare mode: a second run B on the same map with another curve and/or strategy.

B has the same blocked cells (on another lattice, peano's 3^k, the iteration whose side is
nearest and the map carried by area, ``MapLayers.carried``) and the same start cell (on
another lattice: the lowest free waypoint of B on the start cell's area).  Both runs share
one cursor, the step clock t: each run shows min(t, its own total), so a step is one event
of each, and a run that finished early stays on its FINISH event while the other goes on.
While compare is on, every map edit, a start, curve, iteration or strategy change, a load,
and any change of B's choice restart both runs at t = 0.  Turning compare off keeps run A
where it is.  On a mosaic, B keeps A's regions and their curves and may take another
strategy and/or crossing; a choice that stops fitting (B's own curve on a mosaic, B's own
crossing on a plain grid) turns compare off.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sfc_core.curves import CURVES, get_curve
from sfc_core.grid import index_grid
from sfc_core.layout import Layout, lattice_layout, nearest_iteration
from sfc_core.strategies import STRATEGIES

from .agents import MAX_AGENTS, AgentsRun
from .editing import with_first
from .inputs import UserError, integer
from .refusals import AGENTS_ON_MOSAIC, COMPARE_CHANGING_CURVE, COMPARE_CHANGING_STRATEGY
from .regions import CROSSINGS
from .timeline import Run

if TYPE_CHECKING:
    from .controller import Controller

# B's choice: (curve, strategy, crossing), None entries "same as A".
CompareSpec = tuple[str | None, str | None, str | None]


def _is_off(v: object) -> bool:
    return isinstance(v, str) and v.lower() == "off"


class Comparison:
    """B's choice and run B (None while compare is off).  Runs under the controller's lock."""

    def __init__(self, ctl: Controller) -> None:
        self.ctl = ctl
        self.spec: CompareSpec | None = None
        self.run_b: Run | None = None
        self.agents: int | None = None  # B's agent count (None: A's), with compare on

    def choice(self) -> tuple[str, str, int, str]:
        """B's (curve, strategy, iteration, crossing): "same as A" resolved, and on another
        lattice the iteration whose side is nearest A's."""
        assert self.spec is not None  # asked only with compare on
        curve_spec, strategy_spec, crossing_spec = self.spec
        a = self.ctl.voxels.layout or self.ctl.maps.layout
        curve = curve_spec or a.curve
        strategy = strategy_spec or self.ctl.strategy
        crossing = crossing_spec or self.ctl.mosaic.crossing
        if curve == a.curve:
            return curve, strategy, a.iteration, crossing
        return curve, strategy, nearest_iteration(curve, a.side), crossing

    def fit(self, layout: Layout) -> None:
        """Compare off when B's choice does not fit the new layout: a curve of its own on a
        mosaic (its regions keep theirs), a crossing of its own on a plain grid."""
        spec = self.spec
        if spec is not None and (spec[0] if layout.is_mosaic else spec[2]) is not None:
            self.spec = None

    def fit_dim(self, dim: int) -> None:
        """Compare off when B's own curve is of another dimension than the map now shown
        (a 2D curve's B on voxels, or a 3D curve's B back on the 2D map)."""
        spec = self.spec
        if spec is not None and spec[0] is not None and (get_curve(spec[0]).dim == 3) != (
                dim == 3):
            self.spec, self.agents, self.run_b = None, None, None

    def _make_b_voxels(self, curve: str, strategy: str, k: int) -> Run:
        """Run B on the voxel map shown: the same voxels (by place, on B's curve's waypoint
        order) and the same start voxel; on the shared clock when A or B has agents."""
        ctl = self.ctl
        vox = ctl.voxels
        a = vox.layout
        assert a is not None and vox.grid is not None
        if curve == a.curve and k == a.iteration:
            b, mask, start = a, vox.mask.copy(), vox.start
        else:
            b = lattice_layout(curve, k)
            xyz = np.asarray(b.cells, np.int64)
            mask = np.asarray(vox.mask, bool)[vox.grid[xyz[:, 2], xyz[:, 1], xyz[:, 0]]]
            sx, sy, sz = (int(v) for v in a.cells[vox.start])
            start = int(index_grid(b.cells)[sz, sy, sx])
        if ctl.team_clock():
            return ctl.agents_run(b, mask, start, self.agents or ctl.agents)
        return Run(b, mask, start, strategy)

    def make_b(self) -> Run | None:
        """Run B at t = 0 (None with compare off): A's map (carried by area onto another
        lattice), A's start cell; on a mosaic, A's mosaic with B's strategy and crossing."""
        if self.spec is None:
            return None
        ctl = self.ctl
        maps = ctl.maps
        curve, strategy, k, crossing = self.choice()
        if ctl.voxels.active:
            return self._make_b_voxels(curve, strategy, k)
        if ctl.clocked():  # A or B has several agents: B on the shared clock too
            kb = self.agents or ctl.agents
            if maps.layout.is_mosaic:
                return ctl.agents_run(maps.layout, maps.layers.render(maps.layout, maps.start),
                                      maps.start, kb)
            a, b = maps.layout, lattice_layout(curve, k)
            layers = maps.layers if b.side == a.side else maps.layers.carried(b.side)
            start = maps.map_start(a, b, layers.render(b), maps.start, keep_zero=False)
            mask_b = layers.render(b, start)
            # the scenario's starts for B too, on their places: K against K' from one start
            starts = with_first(tuple(maps.map_start(a, b, mask_b, s, keep_zero=False)
                                      for s in maps.starts), start, mask_b)
            return ctl.agents_run(b, mask_b, start, kb, starts)
        if maps.layout.is_mosaic:
            return Run(maps.layout, maps.layers.render(maps.layout, maps.start),
                       maps.start, strategy, crossing)
        a, b = maps.layout, lattice_layout(curve, k)
        layers = maps.layers if b.side == a.side else maps.layers.carried(b.side)
        start = maps.map_start(a, b, layers.render(b), maps.start, keep_zero=False)
        return Run(b, layers.render(b, start), start, strategy)

    def set(self, curve: str | None, strategy: str | None, crossing: str | None,
            agents: int | None = None) -> None:
        """See ``Controller.set_compare``."""
        mosaic = not self.ctl.voxels.active and self.ctl.maps.layout.is_mosaic
        kb = None
        if agents is not None and not _is_off(agents):
            kb = integer(agents, "compare: agents")
            if not 1 <= kb <= MAX_AGENTS:
                raise UserError(f"compare: agents: {kb} is outside 1..{MAX_AGENTS} "
                                "(or None for A's)")
        if (any(_is_off(v) for v in (curve, strategy, crossing, agents))
                or (curve is None and strategy is None and crossing is None and kb is None)):
            spec = None
            kb = None
        else:
            if curve is not None and (not isinstance(curve, str) or curve not in CURVES):
                raise UserError(f"compare: curve {curve!r} is not one of {', '.join(CURVES)}"
                                " (or None for A's)")
            if strategy is not None and (not isinstance(strategy, str)
                                         or strategy not in STRATEGIES):
                raise UserError(f"compare: strategy {strategy!r} is not one of "
                                f"{', '.join(STRATEGIES)} (or None for A's)")
            if crossing is not None and (not isinstance(crossing, str)
                                         or crossing not in CROSSINGS):
                raise UserError(f"compare: crossing {crossing!r} is not one of "
                                f"{', '.join(CROSSINGS)} (or None for A's)")
            if mosaic and curve is not None:
                raise UserError("compare: curve: not for a mosaic, whose regions keep their "
                                "own curves; compare another strategy or crossing")
            if not mosaic and crossing is not None:
                raise UserError("compare: crossing: the scenario is not a mosaic, so there "
                                "are no regions to cross (split it first)")
            spec = (curve, strategy, crossing)
            self._fits_changing_map(curve, strategy)
            if mosaic and kb is not None and kb > 1:
                raise UserError(f"compare: {AGENTS_ON_MOSAIC}")
            several = max(kb or 1, self.ctl.agents) > 1
            if several and (strategy or self.ctl.strategy) != "paper":
                raise UserError("compare: agents: several agents follow the paper's rule "
                                "only; choose B strategy paper")
            if several and mosaic and (crossing or self.ctl.mosaic.crossing) == "handover":
                raise UserError("compare: agents: several agents cross a mosaic unified only")
        if spec == self.spec and kb == self.agents:
            return
        ctl = self.ctl
        ctl.pause_if_running()
        old = (self.spec, self.agents)
        self.spec, self.agents = spec, kb
        if spec is None:
            self.run_b = None
            if ctl.agents == 1 and isinstance(ctl.run, AgentsRun):
                ctl.new_run()  # A was on B's clock only for B's agents: back to its own
            else:
                ctl.set_cursor(min(ctl.cursor, ctl.run.total))
                ctl.settle()
        else:
            try:
                ctl.new_run()
            except UserError:
                self.spec, self.agents = old
                raise
        ctl.changed()

    def _fits_changing_map(self, curve: str | None, strategy: str | None) -> None:
        """UserError when B's choice would run A's changing map static or by another rule:
        the schedule is written on the drawn lattice's waypoints (random walkers start on
        waypoints), and the clocked planner follows the paper's rule only."""
        ctl = self.ctl
        maps = ctl.maps
        lay = maps.layout
        if ctl.voxels.active:  # the viewer draws voxels without a clock (VOXELS_CHANGING)
            return
        if not (maps.dynamic and not lay.is_mosaic and maps.drawn is not None
                and maps.drawn.lattice == (lay.curve, lay.iteration)):
            return
        if curve is not None and curve != lay.curve:
            raise UserError(COMPARE_CHANGING_CURVE.format(
                curve=curve, drawn=f"{lay.curve} iteration {lay.iteration}"))
        if strategy is not None and strategy != "paper":
            raise UserError(COMPARE_CHANGING_STRATEGY.format(strategy=strategy))

    def shown_spec(self) -> tuple | None:
        """B's choice as given (None entries: same as A), or None: on a plain grid
        (curve, strategy), on a mosaic (curve, strategy, crossing)."""
        spec = self.spec
        if spec is None or (not self.ctl.voxels.active and self.ctl.maps.layout.is_mosaic):
            return spec
        return spec[:2]

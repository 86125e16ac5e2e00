"""The resolution of the search: curve and iteration, tight spaces and the sensing radius
(Sec. IV).

``refine`` runs ``sfc_core.experiments.refine.refine`` on the current map and moves to the iteration
where the sealed area first reached its minimum (on a mosaic it raises only the regions
that hold sealed area); ``suggest`` answers Eq. (1) (``sfc_core.sensing``) for a region
side L and a sensing radius s on the current curve, and ``use_suggested`` switches to it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sfc_core.curves import CURVES, check_iteration, get_curve
from sfc_core.experiments.refine import refine as refine_table
from sfc_core.layout import nearest_iteration
from sfc_core.scenario import parse_scenario
from sfc_core.sensing import half_diagonal, min_iteration, paper_iteration

from .inputs import UserError, integer, positive_number
from .regions import MAX_MOSAIC_SIDE, no_mosaic, region_iteration_cap
from .voxels import is_3d

if TYPE_CHECKING:
    from .controller import Controller


def refined_iteration(rows: list[dict]) -> int | list[int]:
    """The iteration of a refine table where the sealed area first reached its minimum (on
    a mosaic, every region's iteration)."""
    if not rows:
        raise UserError("refine: the table is empty")
    low = min(r["sealed_area"] for r in rows)
    best = next(r["iteration"] for r in rows if r["sealed_area"] <= low + 1e-12)
    return [int(k) for k in best] if isinstance(best, (list, tuple)) else int(best)


class Resolution:
    """Curve, iteration, refine and Eq. (1).  ``set_curve`` and ``set_iteration`` run under
    the controller's lock; ``refine`` and ``suggest`` take it themselves."""

    def __init__(self, ctl: Controller) -> None:
        self.ctl = ctl

    def set_iteration(self, k: Any) -> None:
        voxels = self.ctl.voxels
        if voxels.layout is not None:
            voxels.enter(voxels.layout.curve, integer(k, "iteration"))
            return
        layout = self.ctl.maps.layout
        no_mosaic(layout, "iteration")
        it = integer(k, "iteration")
        try:
            check_iteration(layout.curve, it)
        except ValueError as e:
            raise UserError(str(e)) from None
        self.ctl.maps.relayout(layout.curve, it)

    def set_curve(self, name: Any) -> None:
        """Switch curve on the same map.  The iteration is kept when the new curve has the
        same base, else the one whose grid side is nearest (peano is 3^k)."""
        ctl = self.ctl
        layout = ctl.maps.layout
        no_mosaic(layout, "curve")
        if not isinstance(name, str) or name not in CURVES:
            raise UserError(f"curve: {name!r} is not one of {', '.join(CURVES)}")
        voxels = ctl.voxels
        if is_3d(name):  # the voxel map (issue 13); the 2D map is kept as it was
            voxels.enter(name, None if not voxels.active else
                         nearest_iteration(name, voxels.side))
            return
        if voxels.active:
            voxels.leave()
            k = nearest_iteration(name, layout.side)
            if (layout.curve, layout.iteration) == (name, k):
                ctl.new_run()  # back on the 2D map as it was
                ctl.changed(grid=True)
                return
        ctl.maps.relayout(name, nearest_iteration(name, layout.side))

    def refine(self, max_iteration: Any) -> list[dict]:
        """See ``Controller.refine``: the table is computed without the lock, so other tabs
        stay served; if the map changed meanwhile, nothing is switched."""
        ctl = self.ctl
        k = integer(max_iteration, "refine: max_iteration")
        with ctl.lock:
            maps = ctl.maps
            layout, layers, start, strategy = maps.layout, maps.layers, maps.start, ctl.strategy
            crossing = ctl.mosaic.crossing if layout.is_mosaic else "unified"
            if layout.mosaic is not None:
                regions = list(layout.mosaic.regions)
                lo = min(r.iteration for r in regions)
                hi = max(get_curve(r.curve).max_iteration for r in regions)
                where = "from the lowest region iteration to the curves' highest"
            else:
                lo, hi = layout.iteration, get_curve(layout.curve).max_iteration
                where = f"from the current iteration to {layout.curve}'s highest"
            if not lo <= k <= hi:
                raise UserError(f"refine: max_iteration {k} is outside {lo}..{hi} ({where})")
            doc = ctl.scenario_json()
        try:
            rows = [r.as_dict() for r in refine_table(parse_scenario(doc), k, strategy,
                                                      crossing, MAX_MOSAIC_SIDE)]
        except ValueError as e:  # ScenarioError is one too
            raise UserError(f"refine: {e}") from None
        best = refined_iteration(rows)
        with ctl.lock:
            maps = ctl.maps
            if (maps.layout is not layout or maps.layers is not layers
                    or maps.start != start or ctl.strategy != strategy
                    or (layout.is_mosaic and ctl.mosaic.crossing != crossing)):
                raise UserError("refine: the map changed while refining; press Refine again")
            if isinstance(best, list):  # a mosaic's: one iteration per region
                before = ctl.version
                ctl.mosaic.set_iterations(best, "refine")
                if ctl.version != before:
                    ctl.notify()  # as a public method does (set_iteration's path)
            else:
                ctl.set_iteration(best)
        return rows

    def suggest(self, side: Any, radius: Any) -> dict:
        """See ``Controller.suggest_iteration``."""
        L = positive_number(side, "region side L")
        s = positive_number(radius, "sensing radius s")
        if not L / s <= 1e250:  # beyond, base^k overflows a float
            raise UserError(f"sensing radius s: {s:g} is too small next to L = {L:g} "
                            "(L / s beyond 1e250)")
        with self.ctl.lock:
            layout = self.ctl.maps.layout
            name = layout.curve
            regions = list(layout.mosaic.regions) if layout.mosaic is not None else []
        curve = get_curve(name)
        least = min_iteration(L, s, base=curve.base)
        paper = paper_iteration(L, s)
        it = min(max(least, curve.min_iteration), curve.max_iteration)
        per_region = []
        for i, r in enumerate(regions):
            c = get_curve(r.curve)
            k = min_iteration(L * r.size, s, base=c.base)
            # the curve's range, and the finest lattice the viewer draws
            k_it = min(max(k, c.min_iteration), region_iteration_cap(r))
            per_region.append({"region": i, "side": L * r.size, "least": k, "iteration": k_it,
                               "current": r.iteration, "suggested": max(k_it, r.iteration),
                               "capped": k_it < k})
        return {
            **({"regions": per_region} if regions else {}),
            "side": L, "radius": s, "curve": name, "base": curve.base,
            "least": least, "half_diagonal": half_diagonal(L, least, curve.base),
            "paper": paper,
            "paper_half_diagonal": None if paper is None else half_diagonal(L, paper, 2),
            "iteration": it, "clamped": it != least,
            "min_iteration": curve.min_iteration, "max_iteration": curve.max_iteration,
        }

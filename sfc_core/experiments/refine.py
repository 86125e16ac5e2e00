"""Tight spaces: raise the iteration until the sealed pocket opens.

The paper (Sec. IV-A, Fig. "inv"): "In a situation with tight spaces, certain reachable
regions may get blocked due to the iteration of SFC used.  In such cases, the iteration of SFC
can be increased.  This would yield a better approximation of the obstacle and hence better
coverage."  ``refine`` steps the iteration up from the scenario's own, with the shapes
re-rasterised and hand-given cells carried over by area (``map.MapLayers``), until
``sealed_area`` stops falling or the limit is reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curves import curve_cells, get_curve
from ..grid import graph_for, index_grid
from ..layout import lattice_layout
from ..map import MapLayers
from ..metrics import compute_metrics
from ..planner import Stepper, plan


@dataclass(frozen=True)
class RefineRow:
    iteration: int | list[int]  # a mosaic: every region's iteration
    cells: int
    sealed_area: float
    moves: int
    coverage: float
    reachable: int

    def as_dict(self) -> dict:
        return self.__dict__.copy()


def _start_at(cells_from: np.ndarray, start: int, cells_to: np.ndarray) -> int:
    """The waypoint of the new lattice that contains the old start cell's centre."""
    side_from = int(cells_from.max()) + 1
    side_to = int(cells_to.max()) + 1
    x, y = (np.floor((cells_from[start] + 0.5) / side_from * side_to)).astype(int)
    return int(index_grid(cells_to)[y, x])


# Why a changing map is refused (docs/guide/map-kinds.md), and what to do instead.
DYNAMIC_REFUSAL = (
    "refine re-grids the map at each iteration, and a schedule belongs to the lattice it "
    "was written on (a mover that steps one cell a tick here would jump two cells a tick "
    "one iteration up); refine the map without 'dynamic', then write the schedule for the "
    "iteration refine chose")


def refine(scenario, max_iteration: int | None = None, strategy: str = "paper",
           crossing: str = "unified", max_side: int | None = None) -> list[RefineRow]:
    """The table of iteration against sealed area, moves and coverage (``crossing``: how a
    mosaic's runs cross between regions, as in ``run.run_scenario``; ``max_side``: a
    mosaic's cells stay at least 1/max_side of the square)."""
    if crossing not in ("unified", "handover"):
        raise ValueError(f"crossing: {crossing!r} must be unified or handover")
    if scenario.dynamic:
        raise ValueError(f"dynamic: {DYNAMIC_REFUSAL}")
    if scenario.mosaic is not None:
        return refine_mosaic(scenario, max_iteration, strategy, crossing, max_side)
    curve = get_curve(scenario.curve)
    top = curve.max_iteration if max_iteration is None else max_iteration
    if not scenario.iteration <= top <= curve.max_iteration:
        raise ValueError(f"max_iteration: {top} is outside "
                         f"{scenario.iteration}..{curve.max_iteration}")
    cells0 = curve_cells(scenario.curve, scenario.iteration)
    side0 = curve.side(scenario.iteration)
    grid0 = np.zeros(side0 * side0, dtype=bool)
    grid0[lattice_layout(scenario.curve, scenario.iteration).flat] = scenario.blocked_mask()
    layers = MapLayers.from_blocked(scenario.obstacles.shapes, grid0.reshape(side0, side0))
    rows: list[RefineRow] = []
    for k in range(scenario.iteration, top + 1):
        cells = curve_cells(scenario.curve, k)
        start = _start_at(cells0, scenario.start, cells)
        blocked = layers.carried(curve.side(k)).render(lattice_layout(scenario.curve, k), start)
        graph = graph_for(scenario.curve, k)
        planner = plan(graph, blocked, start, strategy)
        m = compute_metrics(planner, reachable=graph.reachable_count(start, blocked))
        rows.append(RefineRow(k, graph.n, m.sealed_area, m.moves, m.coverage, m.reachable))
        if len(rows) > 1 and rows[-1].sealed_area >= rows[-2].sealed_area - 1e-12:
            break  # stopped falling
    return rows


def refine_mosaic(scenario, max_iteration: int | None = None, strategy: str = "paper",
                  crossing: str = "unified", max_side: int | None = None) -> list[RefineRow]:
    """The paper's advice to raise the iteration locally: each step raises only the regions
    that hold sealed area (up to ``max_iteration`` or the curve's limit), with shapes
    re-rasterised and hand-given cells carried over by area, until the sealed area stops
    falling or no sealed region can be refined further."""
    from ..mosaic import Region, build_mosaic, to_local

    mosaic = scenario.mosaic
    blocked0 = scenario.blocked_mask()
    top_shapes = list(scenario.obstacles.shapes)
    layers, iterations = [], []
    for i, (region, spec) in enumerate(zip(mosaic.regions, scenario.spec.regions)):
        a, b = mosaic.offsets[i], mosaic.offsets[i + 1]
        side = get_curve(region.curve).side(region.iteration)
        grid = np.zeros(side * side, dtype=bool)
        grid[lattice_layout(region.curve, region.iteration).flat] = blocked0[a:b]
        shapes = [to_local(sh, region.rect) for sh in [*spec.obstacles.shapes, *top_shapes]]
        layers.append(MapLayers.from_blocked(shapes, grid.reshape(side, side)))
        iterations.append(region.iteration)
    start_point = mosaic.graph.centres[scenario.start]
    rows: list[RefineRow] = []
    while True:
        regions = [Region(r.rect, k, r.curve) for r, k in zip(mosaic.regions, iterations)]
        m = build_mosaic(regions)
        blocked = np.concatenate([
            lay.carried(get_curve(r.curve).side(r.iteration)).render(
                lattice_layout(r.curve, r.iteration))
            for lay, r in zip(layers, regions)])
        start = m.cell_at(*start_point)
        blocked[start] = False
        planner: Stepper
        if crossing == "handover":
            from ..planner import plan_handover

            planner = plan_handover(m, blocked, start, strategy)
        else:
            planner = plan(m.graph, blocked, start, strategy)
        metrics = compute_metrics(planner, reachable=m.graph.reachable_count(start, blocked))
        rows.append(RefineRow(list(iterations), m.graph.n, metrics.sealed_area, metrics.moves,
                              metrics.coverage, metrics.reachable))
        if len(rows) > 1 and rows[-1].sealed_area >= rows[-2].sealed_area - 1e-12:
            break  # stopped falling
        sealed = ~blocked & ~planner.visited  # free, and (Lemma 1) unreachable
        raise_ = [i for i, r in enumerate(regions)
                  if sealed[m.offsets[i]:m.offsets[i + 1]].any()
                  and r.iteration < min(get_curve(r.curve).max_iteration,
                                        max_iteration or get_curve(r.curve).max_iteration)
                  and (max_side is None
                       or get_curve(r.curve).side(r.iteration + 1) <= max_side * r.size + 1e-9)]
        if not raise_:
            break
        for i in raise_:
            iterations[i] += 1
    return rows

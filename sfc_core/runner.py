"""Scenario in, finished run out: the one-way flow scenario -> grid and obstacles -> planner
events -> metrics, shared by the CLI, the viewer and the experiments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import CellGraph, graph_for  # noqa: F401  (graph_for: also this module's)
from .planner import plan_handover
from .metrics import Metrics, compute_metrics
from .planner import OnlineEvasionPlanner, plan


@dataclass
class RunResult:
    name: str
    curve: str
    iteration: int
    graph: CellGraph
    planner: OnlineEvasionPlanner
    metrics: Metrics

    def to_json_dict(self) -> dict:
        p = self.planner
        det = p.detections
        return {
            "name": self.name,
            "curve": self.curve,
            "iteration": self.iteration,
            "start": p.start,
            "strategy": p.strategy,
            "cells": self.graph.cells.tolist(),
            "path": p.path.tolist(),
            "first_visits": p.first_visits.tolist(),
            "detected": det[:, 0].tolist(),
            "detected_from": det[:, 1].tolist(),
            "metrics": self.metrics.as_dict(),
            **self._mosaic_fields(),
        }

    def _mosaic_fields(self) -> dict:
        """For a mosaic: each cell's square (lower-left corner and side, unit square) and the
        handovers A -> B -> C of a region-by-region run."""
        if self.graph.areas is None:
            return {}
        side = np.sqrt(self.graph.areas)
        out = {"squares": np.column_stack([self.graph.centres - side[:, None] / 2,
                                           side]).tolist()}
        handovers = getattr(self.planner, "handovers", None)
        if handovers is not None:
            out["handovers"] = [{"region": h.region, "a": int(h.a), "b": int(h.b),
                                 "c": int(h.c), "t_a": h.t_a, "t_b": h.t_b, "t_c": h.t_c}
                                for h in handovers]
            out["sweep_from"] = self.planner.sweep_from
        return out

    def summary(self) -> str:
        m = self.metrics
        crossing = ", handover" if hasattr(self.planner, "handovers") else ""
        where = (f"a mosaic of {self.graph.n} cells{crossing}" if self.graph.areas is not None else
                 f"{self.curve} iteration {self.iteration}, {self.graph.n} cells")
        lines = [
            f"{self.name}: {where}, start {self.planner.start}, {self.planner.strategy}",
            f"  moves {m.moves}, distinct cells {m.unique}, revisits {m.revisits}",
            f"  coverage {m.coverage:.1f}% of {m.reachable} reachable free cells",
            f"  obstacles: {m.blocked} blocked, {m.detected} detected, {m.undetected} never sensed",
            f"  path length {m.length:.4f} (unit square), {m.turns} turns, "
            f"planner {m.seconds * 1e3:.2f} ms",
        ]
        for h in getattr(self.planner, "handovers", ()):
            lines.append(f"  into region {h.region}: A {h.a} -> B {h.b} -> C {h.c} "
                         f"(events {h.t_a}..{h.t_c})")
        sweep = getattr(self.planner, "sweep_from", None)
        if sweep is not None and sweep < len(self.planner.log) - 1:
            lines.append(f"  the sweep-up from event {sweep} picks up the rest")
        return "\n".join(lines)


def run_blocked(curve: str, iteration: int, blocked: np.ndarray, start: int = 0,
                name: str = "", strategy: str = "paper") -> RunResult:
    graph = graph_for(curve, iteration)
    planner = plan(graph, blocked, start, strategy)
    return RunResult(name, curve, iteration, graph, planner, compute_metrics(planner))


def run_scenario(scenario, strategy: str = "paper", crossing: str = "unified") -> RunResult:
    """Run a scenario to the end.  A mosaic is crossed ``unified`` (Algorithm 1 on the whole
    mosaic graph) or by ``handover`` (region by region, the paper's remark)."""
    if crossing not in ("unified", "handover"):
        raise ValueError(f"crossing: {crossing!r} must be unified or handover")
    if scenario.mosaic is None:
        return run_blocked(scenario.curve, scenario.iteration, scenario.blocked_mask(),
                           scenario.start, scenario.name, strategy)
    graph, blocked = scenario.mosaic.graph, scenario.blocked_mask()
    if crossing == "handover":
        planner = plan_handover(scenario.mosaic, blocked, scenario.start, strategy)
    else:
        planner = plan(graph, blocked, scenario.start, strategy)
    return RunResult(scenario.name, "mosaic", 0, graph, planner,
                     compute_metrics(planner, reachable=graph.reachable_count(scenario.start,
                                                                               blocked)))

"""Scenario in, finished run out: the one-way flow scenario -> grid and obstacles -> planner
events -> metrics, shared by the CLI, the viewer and the experiments; and the one run
document (``run_document``) that the CLI's ``run --json`` and the viewer's run JSON both
export."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .curves import get_curve
from .grid import CellGraph, graph_for
from .metrics import Metrics, compute_metrics
from .planner import EventKind, HandoverPlanner, OnlineEvasionPlanner, plan, plan_handover

if TYPE_CHECKING:
    from .mosaic import Mosaic
    from .planner import Handover

EVENT_KINDS = [k.name.lower() for k in EventKind]  # the names of the codes in "events.kind"


def handover_dicts(handovers: Iterable[Handover]) -> list[dict[str, int]]:
    """The run document's ``handovers``: each A -> B -> C crossing and its event counts."""
    return [{"region": int(h.region), "a": int(h.a), "b": int(h.b), "c": int(h.c),
             "t_a": int(h.t_a), "t_b": int(h.t_b), "t_c": int(h.t_c)} for h in handovers]


def run_document(
    *,
    curve: str,
    iteration: int,
    side: int,
    start: int,
    strategy: str,
    events: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    path: np.ndarray,
    cells: np.ndarray,
    metrics: dict[str, Any],
    initial_blocked: np.ndarray,
    finished: bool,
    edits: Iterable[tuple[int, np.ndarray, np.ndarray]] = (),
    crossing: str | None = None,
    handovers: Sequence[Handover] | None = None,
    sweep_from: int | None = None,
) -> dict[str, Any]:
    """A run as one JSON-ready dict, read off its event log.

    ``events`` is the log's (kind, cell, source, target) arrays; ``cells`` each waypoint's
    lattice cell; ``edits`` the ground-truth edits as (t, waypoints, their new values);
    ``crossing`` is given for a mosaic, ``handovers`` and ``sweep_from`` for a run crossed
    region by region.  The keys: the lattice, the start and strategy, ``path`` (start first,
    revisits included) and its ``cells_of_path``, ``first_visits``, ``detected`` (in
    sensing order) and ``detected_from``, the whole event log, ``initial_blocked``,
    ``edits`` and ``metrics``."""
    kind, cell, source, target = events
    det = kind == EventKind.DETECT
    path = np.asarray(path)
    doc: dict[str, Any] = {
        "curve": curve,
        "iteration": iteration,
        "side": side,
        "start": start,
        "strategy": strategy,
        **({"crossing": crossing} if crossing is not None else {}),
        "finished": finished,
        "path": path.tolist(),
        "cells_of_path": np.asarray(cells)[path].tolist(),
        "first_visits": np.concatenate([[start], cell[kind == EventKind.VISIT]]).tolist(),
        "detected": cell[det].tolist(),
        "detected_from": source[det].tolist(),
        "events": {
            "kinds": EVENT_KINDS,
            "kind": kind.tolist(),
            "cell": cell.tolist(),
            "source": source.tolist(),
            "target": target.tolist(),
        },
        "initial_blocked": np.flatnonzero(initial_blocked).tolist(),
        "edits": [{"t": t, "blocked": idx[vals].tolist(), "freed": idx[~vals].tolist()}
                  for t, idx, vals in edits],
        "metrics": metrics,
    }
    if handovers is not None:
        doc["handovers"] = handover_dicts(handovers)
        doc["sweep_from"] = sweep_from
    return doc


@dataclass
class RunResult:
    name: str
    curve: str
    iteration: int
    graph: CellGraph
    planner: OnlineEvasionPlanner | HandoverPlanner  # the handover's on a mosaic crossed so
    metrics: Metrics
    mosaic: Mosaic | None = None
    crossing: str = "unified"

    def to_json_dict(self) -> dict:
        """The run document (``run_document``), with the scenario's name, every waypoint's
        ``cells`` and, on a mosaic, each cell's square (lower-left corner and side, unit
        square)."""
        p = self.planner
        lg = p.log
        mosaic = self.mosaic
        doc = run_document(
            curve=self.curve, iteration=self.iteration,
            side=mosaic.side if mosaic is not None else get_curve(self.curve).side(self.iteration),
            start=p.start, strategy=p.strategy, events=(lg.kind, lg.cell, lg.source, lg.target),
            path=p.path, cells=self.graph.cells, metrics=self.metrics.as_dict(),
            initial_blocked=p.blocked, finished=p.finished,
            crossing=self.crossing if mosaic is not None else None,
            handovers=getattr(p, "handovers", None), sweep_from=getattr(p, "sweep_from", None))
        out = {"name": self.name, **doc, "cells": self.graph.cells.tolist()}
        if self.graph.areas is not None:
            side = np.sqrt(self.graph.areas)
            out["squares"] = np.column_stack([self.graph.centres - side[:, None] / 2,
                                              side]).tolist()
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
    planner: OnlineEvasionPlanner | HandoverPlanner
    if crossing == "handover":
        planner = plan_handover(scenario.mosaic, blocked, scenario.start, strategy)
    else:
        planner = plan(graph, blocked, scenario.start, strategy)
    return RunResult(scenario.name, "mosaic", 0, graph, planner,
                     compute_metrics(planner, reachable=graph.reachable_count(scenario.start,
                                                                               blocked)),
                     scenario.mosaic, crossing)

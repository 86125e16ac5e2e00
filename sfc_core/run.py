"""Scenario in, finished run out: the one-way flow scenario -> grid and obstacles -> planner
events -> metrics, shared by the CLI, the viewer and the experiments; and the one run
document (``run_document``) that the CLI's ``run --json`` and the viewer's run JSON both
export."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .curves import get_curve
from .grid import CellGraph, graph_for
from .jsonout import Gather
from .metrics import (
    DynamicMetrics, Metrics, TeamMetrics, compute_dynamic_metrics, compute_metrics,
    compute_team_metrics, never_free_when_sensed,
)
from .planner import EventKind, HandoverPlanner, OnlineEvasionPlanner, plan_handover

if TYPE_CHECKING:
    from .mosaic import Mosaic
    from .planner import Handover
    from .planner.agents import MultiAgentPlanner

EVENT_KINDS = [k.name.lower() for k in EventKind]  # the names of the codes in "events.kind"


def _as_list(a: Any) -> list:
    return np.asarray(a).tolist()


def _as_array(a: Any) -> np.ndarray:
    """An array left for ``jsonout`` to print (it prints what ``tolist`` would give)."""
    return np.asarray(a)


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
    arrays: bool = False,
) -> dict[str, Any]:
    """A run as one JSON-ready dict, read off its event log.

    ``events`` is the log's (kind, cell, source, target) arrays; ``cells`` each waypoint's
    lattice cell; ``edits`` the ground-truth edits as (t, waypoints, their new values);
    ``crossing`` is given for a mosaic, ``handovers`` and ``sweep_from`` for a run crossed
    region by region.  The keys: the lattice, the start and strategy, ``path`` (start first,
    revisits included) and its ``cells_of_path`` (rows [x, y], or [x, y, z] on a 3D curve,
    whose document also says ``"dim": 3``), ``first_visits``, ``detected`` (in
    sensing order) and ``detected_from``, the whole event log, ``initial_blocked``,
    ``edits`` and ``metrics``.  With ``arrays`` the lists are left as numpy arrays, for
    ``sfc_core.jsonout`` to print without making Python lists of them."""
    kind, cell, source, target = events
    out = _as_array if arrays else _as_list
    det = kind == EventKind.DETECT
    path = np.asarray(path)
    dim = np.shape(cells)[1]
    doc: dict[str, Any] = {
        "curve": curve,
        "iteration": iteration,
        "side": side,
        **({"dim": dim} if dim != 2 else {}),  # a 2D document stays as it always was
        "start": start,
        "strategy": strategy,
        **({"crossing": crossing} if crossing is not None else {}),
        "finished": finished,
        "path": out(path),
        "cells_of_path": (Gather(cells, path) if arrays else
                          np.asarray(cells)[path].tolist()),
        "first_visits": out(np.concatenate([[start], cell[kind == EventKind.VISIT]])),
        "detected": out(cell[det]),
        "detected_from": out(source[det]),
        "events": {
            "kinds": EVENT_KINDS,
            "kind": out(kind),
            "cell": out(cell),
            "source": out(source),
            "target": out(target),
        },
        "initial_blocked": out(np.flatnonzero(initial_blocked)),
        "edits": [{"t": t, "blocked": out(idx[vals]), "freed": out(idx[~vals])}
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
    path: np.ndarray | None = None  # the planner's path, when already read off its log

    def to_json_dict(self, arrays: bool = False, compact: bool = False) -> dict:
        """The run document (``run_document``), with the scenario's name, every waypoint's
        ``cells`` and, on a mosaic, each cell's square (lower-left corner and side, unit
        square).  ``arrays``: see ``run_document``; ``compact`` leaves ``cells`` out where
        the curve and iteration give them (not on a mosaic)."""
        out_ = _as_array if arrays else _as_list
        p = self.planner
        lg = p.log
        mosaic = self.mosaic
        doc = run_document(
            curve=self.curve, iteration=self.iteration,
            side=mosaic.side if mosaic is not None else get_curve(self.curve).side(self.iteration),
            start=p.start, strategy=p.strategy, events=(lg.kind, lg.cell, lg.source, lg.target),
            path=p.path if self.path is None else self.path, cells=self.graph.cells,
            metrics=self.metrics.as_dict(), initial_blocked=p.blocked, finished=p.finished,
            crossing=self.crossing if mosaic is not None else None,
            handovers=getattr(p, "handovers", None), sweep_from=getattr(p, "sweep_from", None),
            arrays=arrays)
        out = {"name": self.name, **doc}
        if not (compact and mosaic is None):
            out["cells"] = out_(self.graph.cells)
        if self.graph.areas is not None:
            side = np.sqrt(self.graph.areas)
            out["squares"] = out_(np.column_stack([self.graph.centres - side[:, None] / 2,
                                                   side]))
        return out

    def summary(self) -> str:
        m = self.metrics
        crossing = ", handover" if hasattr(self.planner, "handovers") else ""
        three = self.graph.cells.shape[1] == 3
        unit = "voxels" if three else "cells"
        where = (f"a mosaic of {self.graph.n} cells{crossing}" if self.graph.areas is not None else
                 f"{self.curve} iteration {self.iteration}, {self.graph.n} {unit}")
        lines = [
            f"{self.name}: {where}, start {self.planner.start}, {self.planner.strategy}",
            f"  moves {m.moves}, distinct {unit} {m.unique}, revisits {m.revisits}",
            f"  coverage {m.coverage:.1f}% of {m.reachable} reachable free {unit}",
            f"  obstacles: {m.blocked} blocked, {m.detected} detected, {m.undetected} never sensed",
            f"  path length {m.length:.4f} (unit {'cube' if three else 'square'}), "
            f"{m.turns} turns, planner {m.seconds * 1e3:.2f} ms",
        ]
        for h in getattr(self.planner, "handovers", ()):
            lines.append(f"  into region {h.region}: A {h.a} -> B {h.b} -> C {h.c} "
                         f"(events {h.t_a}..{h.t_c})")
        sweep = getattr(self.planner, "sweep_from", None)
        if sweep is not None and sweep < len(self.planner.log) - 1:
            lines.append(f"  the sweep-up from event {sweep} picks up the rest")
        return "\n".join(lines)


# Events a run to the end emits per cell, about: a move per cell and its revisits, a detection
# per obstacle (2.1 at 30 % obstacles on Hilbert).  Reserved up front, the event log is never
# copied as it grows (0.3 s of copies at a million cells); unwritten, the room costs nothing.
EVENTS_PER_CELL = 3


def plan_reserved(graph: CellGraph, blocked: np.ndarray, start: int = 0,
                  strategy: str = "paper") -> OnlineEvasionPlanner:
    """``planner.plan`` with the event log sized for the whole run first."""
    planner = OnlineEvasionPlanner(graph, blocked, start, strategy)
    planner.log.reserve(EVENTS_PER_CELL * graph.n)
    planner.run_to_end()
    return planner


def run_blocked(curve: str, iteration: int, blocked: np.ndarray, start: int = 0,
                name: str = "", strategy: str = "paper") -> RunResult:
    graph = graph_for(curve, iteration)
    planner = plan_reserved(graph, blocked, start, strategy)
    path = planner.path  # read off the log once, for the metrics and the document
    return RunResult(name, curve, iteration, graph, planner,
                     compute_metrics(planner, path=path), path=path)


def run_scenario(scenario, strategy: str = "paper", crossing: str = "unified", *,
                 agents: int | None = None, split: str | None = None,
                 failures: Mapping[int, int] | None = None) -> RunResult | TeamResult:
    """Run a scenario to the end.  A mosaic is crossed ``unified`` (Algorithm 1 on the whole
    mosaic graph) or by ``handover`` (region by region, the paper's remark).

    ``agents`` (default: the scenario's) agents share the curve, cut by ``split`` (default:
    the scenario's); ``failures`` maps an agent to the step it fails at.  One agent with no
    failure is today's single-agent run (a RunResult, from ``starts[0]`` when the scenario
    gives it); anything else runs ``run_agents`` (a TeamResult).  So does a scenario whose
    map changes with time (``dynamic``), with one agent or K: only the team planner reads
    the schedule."""
    if crossing not in ("unified", "handover"):
        raise ValueError(f"crossing: {crossing!r} must be unified or handover")
    k = scenario.agents if agents is None else agents
    if k != 1 or failures or scenario.dynamic:
        if strategy != "paper" and scenario.dynamic:
            raise ValueError(f"strategy: a changing map runs the paper's rule only, not "
                             f"{strategy!r}")
        if strategy != "paper":
            raise ValueError(f"strategy: several agents run the paper's rule only, not "
                             f"{strategy!r}")
        return run_agents(scenario, k, split, failures)
    if scenario.mosaic is None:
        starts = scenario.starts
        return run_blocked(scenario.curve, scenario.iteration, scenario.blocked_mask(),
                           starts[0] if starts else scenario.start, scenario.name, strategy)
    graph, blocked = scenario.mosaic.graph, scenario.blocked_mask()
    planner: OnlineEvasionPlanner | HandoverPlanner
    if crossing == "handover":
        planner = plan_handover(scenario.mosaic, blocked, scenario.start, strategy)
    else:
        planner = plan_reserved(graph, blocked, scenario.start, strategy)
    return RunResult(scenario.name, "mosaic", 0, graph, planner,
                     compute_metrics(planner, reachable=graph.reachable_count(scenario.start,
                                                                               blocked)),
                     scenario.mosaic, crossing)


def single_agent_moves(graph: CellGraph, blocked: np.ndarray, start: int) -> int:
    """One agent's moves on the map from ``start``: the speed-up's numerator."""
    return int(plan_reserved(graph, blocked, start, "paper").moves)


def run_agents(scenario, agents: int | None = None, split: str | None = None,
               failures: Mapping[int, int] | None = None) -> TeamResult:
    """K agents (default: the scenario's) on the scenario's curve, cut by ``split`` (default:
    the scenario's), to the end; ``failures``: agent -> the step it fails at.  ValueError
    naming the field ("agents: ...", "fail: ...") on bad values."""
    from .planner.agents import MultiAgentPlanner
    from .planner.split import split_curve

    k = scenario.agents if agents is None else int(agents)
    if scenario.mosaic is not None:
        raise ValueError(f"agents: several agents run on one curve only, and "
                         f"{scenario.name!r} is a mosaic")
    split = split or scenario.split
    starts = scenario.starts
    if len(starts) > k:
        raise ValueError(f"agents: {k} agent{'s' * (k > 1)} but the scenario gives "
                         f"{len(starts)} starts")
    failures = dict(failures or {})
    for agent, t in failures.items():
        if not 0 <= agent < k:
            raise ValueError(f"fail: agent {agent} is outside 0..{k - 1}")
        if t < 0:
            raise ValueError(f"fail: step {t} for agent {agent} is negative")
    graph = graph_for(scenario.curve, scenario.iteration)
    blocked = scenario.blocked_mask()
    cut = split_curve(graph, blocked, k, split, start=scenario.start, starts=starts or None)
    if scenario.dynamic:
        schedule = scenario.schedule()
        changing = {"schedule": schedule, "patience": scenario.patience,
                    "retry": scenario.retry, "retries": scenario.retries}
        planner = MultiAgentPlanner(graph, blocked, cut.starts.tolist(), cut.segments, failures,
                                    **changing)
        planner.run_to_end()
        if k == 1:
            single = planner.time
        else:  # one agent on the same changing map: its makespan (waits included)
            alone = MultiAgentPlanner(graph, blocked, [int(cut.starts[0])], [(0, graph.n - 1)],
                                      **changing)
            alone.run_to_end()
            single = alone.time
        return TeamResult(scenario.name, scenario.curve, scenario.iteration, graph, planner,
                          compute_dynamic_metrics(planner, single, schedule), split)
    planner = MultiAgentPlanner(graph, blocked, cut.starts.tolist(), cut.segments, failures)
    planner.run_to_end()
    single = single_agent_moves(graph, blocked, int(cut.starts[0]))
    return TeamResult(scenario.name, scenario.curve, scenario.iteration, graph, planner,
                      compute_team_metrics(planner, single), split)


def agent_dicts(planner: MultiAgentPlanner, changing: bool | None = None,
                arrays: bool = False) -> list[dict[str, Any]]:
    """The run document's ``agents``: one entry per agent; on a ``changing`` map (default:
    the planner's) with each detection's step (``detected_at``) and its ``reroutes``.
    ``arrays``: see ``run_document``."""
    changing = planner.dynamic if changing is None else changing
    as_ = _as_array if arrays else _as_list
    out = []
    positions = planner.positions
    for i in range(planner.k):
        det = planner.detections(i)
        fin, fail = int(planner.finished_at[i]), int(planner.failed_at[i])
        out.append({
            "start": int(planner.starts[i]),
            "segment": planner.initial_segments[i].tolist(),
            "positions": as_(positions[:, i]),
            "first_visits": as_(planner.first_visits(i)),
            "detected": as_(det[:, 0]),
            "detected_from": as_(det[:, 1]),
            "finished_at": fin if fin >= 0 else None,
            "failed_at": fail if fail >= 0 else None,
            "moves": int(planner.moves[i]),
            "waits": int(planner.waits[i]),
        })
        if changing:  # a static run's document stays as it was
            out[-1]["detected_at"] = as_(planner.detection_times(i))
            out[-1]["reroutes"] = int(planner.reroutes[i])
    return out


@dataclass
class TeamResult:
    """A finished run of K agents on one curve."""

    name: str
    curve: str
    iteration: int
    graph: CellGraph
    planner: MultiAgentPlanner
    metrics: TeamMetrics
    split: str = "balanced"

    def to_json_dict(self, arrays: bool = False, compact: bool = False) -> dict:
        """The run document as for one agent, its path, visits, detections and events those
        of agent 0 and its metrics the team's (``TeamMetrics``), plus ``split`` and
        ``agents``: one entry per agent (``agent_dicts``).  On a changing map, agent 0's
        ``positions`` (its cell at every step) and ``detected_at`` (aligned with
        ``detected``), ``movers`` (each step's mover cells, -1 before a mover starts, as they
        actually walked) and ``never_free_when_sensed`` (the cells of that metric).
        ``arrays`` and ``compact``: as for one agent."""
        as_ = _as_array if arrays else _as_list
        p = self.planner
        doc = run_document(
            curve=self.curve, iteration=self.iteration,
            side=get_curve(self.curve).side(self.iteration), start=int(p.starts[0]),
            strategy=p.strategy, events=p.agent_events(0), path=p.path(0),
            cells=self.graph.cells, metrics=self.metrics.as_dict(), initial_blocked=p.blocked,
            finished=p.finished, arrays=arrays)
        changing = isinstance(self.metrics, DynamicMetrics)
        out = {"name": self.name, **doc,
               **({} if compact else {"cells": as_(self.graph.cells)}),
               "split": self.split, "agents": agent_dicts(p, changing, arrays)}
        if changing:
            out["positions"] = as_(p.positions[:, 0])
            out["detected_at"] = as_(p.detection_times(0))
            out["movers"] = as_(p.mover_positions)
            out["never_free_when_sensed"] = as_(never_free_when_sensed(p))
        return out

    def summary(self) -> str:
        m, p = self.metrics, self.planner
        three = self.graph.cells.shape[1] == 3
        unit = "voxels" if three else "cells"
        lines = [
            f"{self.name}: {self.curve} iteration {self.iteration}, {self.graph.n} {unit}, "
            f"{m.agents} agent{'s' * (m.agents != 1)} ({self.split} split), {p.strategy}",
            f"  makespan {m.makespan} steps, total moves {m.total_moves}, waits {m.waits}, "
            f"overlap {m.overlap} {unit}, speed-up {m.speedup:.2f}",
            f"  distinct {unit} {m.unique}, revisits {m.revisits}",
            f"  coverage {m.coverage:.1f}% of {m.reachable} reachable free {unit}",
            f"  obstacles: {m.blocked} blocked, {m.detected} detected, {m.undetected} never sensed",
            f"  path length {m.length:.4f} (unit {'cube' if three else 'square'}, all agents), "
            f"{m.turns} turns, "
            f"planner {m.seconds * 1e3:.2f} ms",
        ]
        if isinstance(m, DynamicMetrics):
            lines.append(
                f"  changing map: {len(p.movers_at(0))} movers, waits {m.waits}, "
                f"reroutes {m.reroutes}, retried {m.retried}, {m.never_free_when_sensed} "
                f"never free when sensed; coverage {m.coverage_of_eventually_free:.1f}% of "
                f"{m.eventually_free} eventually free cells")
        for i in range(p.k):
            a, b = (int(v) for v in p.initial_segments[i])
            start = int(p.starts[i])
            where = "" if a <= start <= b else " (outside it: no free cell of its own was left)"
            fail, fin = int(p.failed_at[i]), int(p.finished_at[i])
            end = (f"failed at step {fail}" if fail >= 0 else
                   f"finished at step {fin}" if fin >= 0 else "not finished")
            lines.append(f"  agent {i}: segment {a}..{b}, start {start}{where}, "
                         f"{int(p.moves[i])} moves, {int(p.waits[i])} waits, "
                         f"{len(p.first_visits(i))} {unit} first visited, {end}")
        return "\n".join(lines)

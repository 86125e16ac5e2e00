"""The run as documents: the run JSON (scenario, path, events, edits and metrics, and run
B's part with compare on) and the path CSV.  Arrays are copied under the controller's lock
and encoded after it is released."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

from sfc_core.planner import EventKind
from sfc_core.run import agent_dicts, handover_dicts, run_document, single_agent_moves

from .agents import AgentsRun
from .files import scenario_dict, with_lists
from .snapshot import run_metrics
from .timeline import Run

if TYPE_CHECKING:
    from .controller import Controller

DETECT = int(EventKind.DETECT)


def handover_json(run: Run) -> dict:
    """A handover run's handovers and sweep-up start for the run JSON ({} otherwise)."""
    if run.crossing != "handover":
        return {}
    return {"handovers": handover_dicts(run.handovers), "sweep_from": run.sweep_from}


def _final_metrics(run: Run | AgentsRun) -> dict:
    total = run.total
    w = run.walk_to(total)
    return run_metrics(run, total, w.visits, w.detected, run.mask_at(total)).as_dict()


def _compare_json(ctl: Controller) -> dict | None:
    """Run B's part of the run JSON (everything computed so far), under the lock."""
    rb = ctl.comparison.run_b
    if rb is None:
        return None
    total = rb.total
    path = rb.path_at(total)
    lg = rb.planner.log
    det = lg.kind == DETECT
    return {
        "curve": rb.layout.curve,
        "iteration": rb.layout.iteration,
        "side": rb.layout.side,
        "strategy": rb.strategy,
        **({"crossing": rb.crossing} if rb.layout.is_mosaic else {}),
        **handover_json(rb),
        "start": rb.start,
        "cursor": min(ctl.cursor, total),
        "finished": rb.finished,
        "path": path.tolist(),
        "cells_of_path": rb.layout.cells[path].tolist(),
        "detected": lg.cell[det].tolist(),
        "initial_blocked": np.flatnonzero(rb.init_mask).tolist(),
        "metrics": _team_metrics(rb) if isinstance(rb, AgentsRun) else _final_metrics(rb),
        **({"split": rb.split, "stops": [[t, a] for t, a in rb.stopped],
            "agents": agent_dicts(rb.planner)} if isinstance(rb, AgentsRun) else {}),
    }


def _team_metrics(run: AgentsRun) -> dict:
    """The run's metrics and the team's (as the CLI's document has them), so K against K'
    compares like with like: ``speedup`` is one agent's moves on the same map over the
    makespan (None until the run finished, or after ground-truth edits, which one agent's
    run on the first map would not know)."""
    p = run.planner
    total = run.total
    makespan = total if run.finished else None
    speedup = None
    if makespan and not run.edits:
        speedup = single_agent_moves(run.layout.graph, run.init_mask,
                                     int(run.starts[0])) / makespan
    return {**_final_metrics(run), "agents": run.k, "makespan": makespan,
            "total_moves": int(p.moves.sum()), "overlap": run.overlap_at(total),
            "waits": int(p.waits.sum()), "speedup": speedup}


def _team_json(run: AgentsRun) -> dict:
    """What a run of several agents adds: agent 0's events and path at the top (as the
    CLI's document), the team's metrics, the split, the stops and every agent."""
    p = run.planner
    return {
        "events": p.agent_events(0), "path": p.path(0),
        "metrics": _team_metrics(run),
        "extra": {"split": run.split, "stops": [[t, a] for t, a in run.stopped],
                  "agents": agent_dicts(p)},
    }


def run_json(ctl: Controller) -> bytes:
    """See ``Controller.run_json``: ``sfc_core.run.run_document`` (the CLI's document) with
    the scenario, the cursor and run B's part."""
    with ctl.lock:
        run = ctl.run
        total = run.total
        lg = run.planner.log
        compare = _compare_json(ctl)
        kinds, cell, source, target = (
            a.copy() for a in (lg.kind, lg.cell, lg.source, lg.target))
        path = run.path_at(total)  # a prefix of an append-only buffer: stable
        metrics = _final_metrics(run)
        team = _team_json(run) if isinstance(run, AgentsRun) else None
        if team is not None:
            kinds, cell, source, target = team["events"]
            path, metrics = team["path"], team["metrics"]
        if ctl.voxels.active:  # the 3D map shown, not the 2D one kept under it
            scenario = ctl.voxels.scenario_dict(lists=False)
        else:
            scenario = scenario_dict(ctl.maps.capture(), lists=False, agents=ctl.agents,
                                     split=ctl.split)
        layout = run.layout
        head: dict[str, Any] = dict(
            curve=layout.curve, iteration=layout.iteration, side=layout.side,
            start=run.start, strategy=run.strategy, finished=run.finished,
            crossing=run.crossing if layout.is_mosaic else None,
            handovers=run.handovers if run.crossing == "handover" else None,
            sweep_from=run.sweep_from, initial_blocked=run.init_mask,
            edits=[(e.t, e.idx, e.vals) for e in run.edits])
        cursor = min(ctl.cursor, total)
    doc = {"scenario": with_lists(scenario), "cursor": cursor,
           **run_document(events=(kinds, cell, source, target), path=path,
                          cells=layout.cells, metrics=metrics, **head)}
    if team is not None:
        doc.update(team["extra"])
    if compare is not None:
        doc["compare"] = compare
    return msgspec.json.encode(doc)


def path_csv(ctl: Controller) -> bytes:
    """step,waypoint,x,y for every point of the path computed so far."""
    with ctl.lock:
        run = ctl.run
        path = run.path_at(run.total)
        cells = run.layout.cells
    table = np.column_stack([np.arange(len(path)), path, cells[path]])
    body = "\n".join(",".join(map(str, row)) for row in table.tolist())
    return ("step,waypoint,x,y\n" + body + "\n").encode()

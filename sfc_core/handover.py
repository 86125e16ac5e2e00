"""Region-by-region coverage of a mosaic with the paper's handover (Sec. V, Remark under
"Non-Uniform Coverage"):

    "In certain situations, agent is unable to get to the last point of the SFC ... The agent
    ends his journey at point A. ... agent can be moved to a waypoint (B) on the shared edge
    closest to A.  Eventually, moving to the closest waypoint on the next SFC and start using
    the proposed strategy."

Each region is covered with the strategy on its own curve, from where the agent entered it.
At the end of region i (at A) the agent takes B, the visited cell of region i on the border
with region i+1 that is nearest to A through visited cells (lowest index on a tie), and C,
the cell of region i+1 next to B nearest to B's centre; it senses C from B and, if C is
blocked, tries the next pair.  Reaching C, it starts the strategy there; under the min rule
its first targets are that region's lowest-numbered frontier cells, so it works its way to
the region's first waypoint when C connects to it, as the paper asks (an online agent cannot
plan a route to it through cells it has never sensed).  If region i offers no way in, B may lie in
any region covered so far; a region that no visited cell borders is skipped, and a last pass of Algorithm 1 over the whole mosaic, starting from everything
already known, picks up whatever the region-by-region order could not reach, so the run is
complete (Lemma 1) like the unified one.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .mosaic import Mosaic
from .planner import EventKind, OnlineEvasionPlanner
from .runner import graph_for


@dataclass
class Handover:
    region: int  # the region entered
    a: int  # where the previous region's coverage ended
    b: int  # the cell on the shared border the agent went to
    c: int  # the first cell of the next region, sensed from b


@dataclass(eq=False)
class HandoverRun:
    """The finished run, shaped like a planner for ``compute_metrics``."""

    graph: object
    blocked: np.ndarray
    start: int
    path_list: list[int] = field(default_factory=list)
    first_list: list[int] = field(default_factory=list)
    detections_list: list[tuple[int, int]] = field(default_factory=list)
    handovers: list[Handover] = field(default_factory=list)
    seconds: float = 0.0
    strategy: str = "paper"

    @property
    def path(self) -> np.ndarray:
        return np.array(self.path_list, dtype=np.int32)

    @property
    def first_visits(self) -> np.ndarray:
        return np.array(self.first_list, dtype=np.int32)

    @property
    def detections(self) -> np.ndarray:
        return np.array(self.detections_list, dtype=np.int32).reshape(-1, 2)

    @property
    def moves(self) -> int:
        return len(self.path_list) - 1

    @property
    def visited(self) -> np.ndarray:
        out = np.zeros(len(self.blocked), dtype=bool)
        out[self.path_list] = True
        return out

    @property
    def detected(self) -> np.ndarray:
        out = np.zeros(len(self.blocked), dtype=bool)
        out[[d for d, _ in self.detections_list]] = True
        return out

    @property
    def current(self) -> int:
        return self.path_list[-1]


def _absorb(run: HandoverRun, planner: OnlineEvasionPlanner, offset: int) -> None:
    log = planner.log
    for kind, cell, src in zip(log.kind.tolist(), log.cell.tolist(), log.source.tolist()):
        if kind in (EventKind.MOVE, EventKind.VISIT):
            run.path_list.append(cell + offset)
            if kind == EventKind.VISIT:
                run.first_list.append(cell + offset)
        elif kind == EventKind.DETECT:
            run.detections_list.append((cell + offset, src + offset))


def _bfs_visited(graph, visited: np.ndarray, source: int) -> tuple[dict, dict]:
    """Distances and parents from ``source`` through visited cells (a handover is rare and
    short, so plain Python suffices here)."""
    dist, parent = {source: 0}, {source: -1}
    queue = deque([source])
    while queue:
        u = queue.popleft()
        for w in graph.neighbours(u).tolist():
            if visited[w] and w not in dist:
                dist[w] = dist[u] + 1
                parent[w] = u
                queue.append(w)
    return dist, parent


def _walk(run: HandoverRun, parent: dict, target: int) -> None:
    back = []
    while target != -1 and target != run.current:
        back.append(target)
        target = parent[target]
    run.path_list.extend(reversed(back))


def _cross(run: HandoverRun, mosaic: Mosaic, region: int, into: int) -> bool:
    """Move from region ``region`` into region ``into`` (from any visited region if that one
    offers no way in); False if no border cell works."""
    return (_cross_from(run, mosaic, into, lambda b: mosaic.region[b] == region)
            or _cross_from(run, mosaic, into, lambda b: mosaic.region[b] != region))


def _cross_from(run: HandoverRun, mosaic: Mosaic, into: int, allowed) -> bool:
    graph, centres = mosaic.graph, mosaic.graph.centres
    visited, detected = run.visited, run.detected
    dist, parent = _bfs_visited(graph, visited, run.current)
    pairs = []
    for b in dist:
        if not allowed(b):
            continue
        for c in graph.neighbours(b).tolist():
            if mosaic.region[c] == into and not visited[c] and not detected[c]:
                gap = float(np.hypot(*(centres[c] - centres[b])))
                pairs.append((dist[b], b, gap, c))
    a = run.current
    for _, b, _, c in sorted(pairs):
        if detected[c]:
            continue
        _walk(run, parent, b)
        dist, parent = _bfs_visited(graph, visited, b)
        if run.blocked[c]:
            run.detections_list.append((c, b))
            detected[c] = True
            continue
        run.path_list.append(c)
        run.first_list.append(c)
        run.handovers.append(Handover(into, a, b, c))
        return True
    return False


def plan_handover(mosaic: Mosaic, blocked: np.ndarray, start: int = 0,
                  strategy: str = "paper") -> HandoverRun:
    t0 = time.perf_counter()
    blocked = np.asarray(blocked, dtype=bool)
    run = HandoverRun(mosaic.graph, blocked, start, [start], [start], strategy=strategy)
    region = int(mosaic.region[start])
    prev = region  # the last region covered
    for r in range(region, len(mosaic.regions)):
        entered = r == region or _cross(run, mosaic, prev, r)
        if entered:
            lo, hi = mosaic.offsets[r], mosaic.offsets[r + 1]
            reg = mosaic.regions[r]
            local = OnlineEvasionPlanner(graph_for(reg.curve, reg.iteration), blocked[lo:hi],
                                         run.current - lo, strategy)
            local.run_to_end()
            _absorb(run, local, lo)
            prev = r
    # The sweep-up: Algorithm 1 over the whole mosaic from everything already known.
    final = OnlineEvasionPlanner(mosaic.graph, blocked, run.current, "paper")
    final.resume_from(run.visited, run.detected)
    final.run_to_end()
    _absorb(run, final, 0)
    run.seconds = time.perf_counter() - t0
    return run

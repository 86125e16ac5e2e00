"""A naive transcription of Algorithm 1 (Wakode & Sinha, Sec. IV-A), line by line, with
igraph shortest paths on the visited subgraph.  Slow on purpose: it is the reference the
fast planner must agree with.  Ties: R[-2] is p's visited neighbour nearest to c, lowest
waypoint index first (the rule documented in sfc_core.planner)."""

from __future__ import annotations

import igraph as ig
import numpy as np


def algorithm1(graph_ig: ig.Graph, blocked: np.ndarray, start: int):
    visited = {start}
    detected: set[int] = set()
    c = start
    moves = 0
    first_visits = [start]
    detections: list[tuple[int, int]] = []
    while True:
        adjacent = {w for v in visited for w in graph_ig.neighbors(v)} - visited  # A(V, G)
        candidates = adjacent - detected
        if not candidates:  # line 4: all the reachable waypoints visited
            break
        p = min(candidates)  # line 5
        keep = sorted(visited | {p})
        local = {v: i for i, v in enumerate(keep)}
        sub = graph_ig.induced_subgraph(keep)
        # line 6: R = shortest route to p from c through visited cells
        route = sub.get_shortest_paths(local[c], to=local[p], output="vpath")[0]
        dist_c = sub.distances(source=[local[c]])[0]
        d = len(route) - 1
        penultimate = min(
            q for q in graph_ig.neighbors(p) if q in visited and dist_c[local[q]] == d - 1
        )
        moves += d - 1  # walk to R[-2]
        if blocked[p]:  # lines 8-10
            detected.add(p)
            detections.append((p, penultimate))
            c = penultimate
        else:  # lines 12-13
            moves += 1
            visited.add(p)
            first_visits.append(p)
            c = p
    return first_visits, detections, moves

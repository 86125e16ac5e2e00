"""Naive transcriptions of the next-waypoint rules, line by line, with igraph distances on the
visited subgraph.  Slow on purpose: they are the reference the fast planner must agree with.

Algorithm 1 (Wakode & Sinha, Sec. IV-A) with rule ``paper``; ``nearest`` and ``ba-star`` swap
only line 5, the choice of p.  Ties, as documented in sfc_core.planner: R[-2] is p's visited
neighbour nearest to c, lowest waypoint index first (BA*: the backtracking point itself)."""

from __future__ import annotations

import igraph as ig
import numpy as np


def compass_order(cells: np.ndarray, v: int, neighbours) -> list[int]:
    """v's neighbours ordered north, south, east, west (BA*'s priority); for voxels, then up
    and down: the layer first."""
    def rank(w):
        d = cells[w].astype(int) - cells[v]
        dx, dy, dz = d[0], d[1], (d[2] if len(d) > 2 else 0)
        return (4 if dz > 0 else 5 if dz < 0 else
                0 if dy > 0 else 1 if dy < 0 else 2 if dx > 0 else 3, w)
    return sorted(neighbours, key=rank)


def algorithm1(graph_ig: ig.Graph, blocked: np.ndarray, start: int, rule: str = "paper",
               cells: np.ndarray | None = None):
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
        keep = sorted(visited)
        local = {v: i for i, v in enumerate(keep)}
        dist_c = graph_ig.induced_subgraph(keep).distances(source=[local[c]])[0]
        dist = {v: dist_c[local[v]] for v in keep}  # through visited cells only

        def route_to(p):  # (length of R minus 1, R[-2]); called in this pass only
            return min((dist[q], q) for q in graph_ig.neighbors(p) if q in visited)  # noqa: B023

        if rule == "paper":  # line 5
            p = min(candidates)
            d, penultimate = route_to(p)
        elif rule == "nearest":
            _, p = min((route_to(p)[0], p) for p in candidates)
            d, penultimate = route_to(p)
        elif rule == "ba-star":
            near = [w for w in compass_order(cells, c, graph_ig.neighbors(c)) if w in candidates]
            if near:
                p, d, penultimate = near[0], 0, c
            else:
                d, penultimate = min((dist[s], s) for s in visited
                                     if set(graph_ig.neighbors(s)) & candidates)
                p = next(w for w in compass_order(cells, penultimate,
                                                  graph_ig.neighbors(penultimate))
                         if w in candidates)
        else:
            raise ValueError(rule)
        moves += d  # walk R to R[-2]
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

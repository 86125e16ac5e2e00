"""The route R through visited cells for a team of agents: A* with the Manhattan distance to
p, for numba.

With one agent the route is the breadth-first search of ``bfs.route_to_sense``, whose ties
the paper's runs are pinned to.  With several, V is shared and an agent's next target is often
far off (work it stole, a cell another agent's visit opened in its segment), and a BFS
explores the whole disc of V around it: at iteration 10 with 30 % obstacles and 8 agents that
was 700 million cells, 40 times the single agent's.  A* explores a corridor instead, and its
bucket queue costs O(1) a cell, so a team uses it for every route.  Its
heuristic, the Manhattan distance to p minus one, is consistent on a lattice, so the first
neighbour of p it closes is at the least distance: R is as short as the BFS's, only its ties
may differ."""

from __future__ import annotations

import numba as nb
import numpy as np

from .bfs import walk_back


def step_axes(ptr: np.ndarray, idx: np.ndarray, xs: np.ndarray, ys: np.ndarray,
              zs: np.ndarray) -> np.ndarray:
    """The step of every CSR entry of a lattice (route_astar's ``axis``): 0 +x, 1 -x, 2 +y,
    3 -y, 4 +z, 5 -z; 6 for a step that is not one unit along one axis."""
    out = np.empty(len(idx), np.int8)
    _fill_step_axes(np.asarray(ptr, np.int64), np.asarray(idx, np.int64),
                    np.asarray(xs, np.int64), np.asarray(ys, np.int64),
                    np.asarray(zs, np.int64), out)
    return out


@nb.njit(cache=True)
def _fill_step_axes(ptr, idx, xs, ys, zs, out):
    # compiled: numpy's temporaries took 1.1 s for the 12 million entries of 128^3 voxels
    for r in range(len(ptr) - 1):
        for k in range(ptr[r], ptr[r + 1]):
            j = idx[k]
            dx, dy, dz = xs[j] - xs[r], ys[j] - ys[r], zs[j] - zs[r]
            # A mosaic's steps between regions are not unit steps; its one agent never
            # runs A* (a team and a changing map are refused there), and 6 is never "nearer".
            if abs(dx) + abs(dy) + abs(dz) != 1:
                out[k] = 6
            elif dx != 0:
                out[k] = 0 if dx > 0 else 1
            elif dy != 0:
                out[k] = 2 if dy > 0 else 3
            else:
                out[k] = 4 if dz > 0 else 5


@nb.njit(cache=True)
def route_astar(ptr, idx, axis, visits, xs, ys, zs, c, p, stamp, route, seen, parent, dist,
                closed, now, later, slack):
    """Route from c through V to a visited neighbour of p nearest to c; fills ``route`` with
    the cells after c and returns their number (0: c is next to p; -1: none, or none at most
    ``slack`` cells longer than the Manhattan distance: a bound for detours, whose failed
    search would otherwise explore all of V).

    On a lattice a step changes f = g + h by 0 or 2, so the open set is two stacks, f and
    f + 2 (a bucket queue): O(1) a push, where a binary heap cost a quarter of the run.
    ``now`` and ``later`` are scratch of n cells each (a cell enters a bucket once).  ``zs``
    is each cell's layer on voxels (zeros on a 2D curve): the distance is over every axis, or
    a voxel a layer off p would pass for p's neighbour.

    ``axis[k]`` is the step of CSR entry k (``step_axes``: 0 +x, 1 -x, 2 +y, 3 -y, 4 +z,
    5 -z), so whether a neighbour is nearer p is one bit of a mask made once per closed cell,
    not three coordinate reads per neighbour; and a closed cell is next to p exactly when
    its f is its g (f = g + h - 1 holds at the close: the heuristic is consistent and every
    push is at f or f + 2), with no coordinate read at all (issue 27)."""
    for k in range(ptr[p], ptr[p + 1]):
        if idx[k] == c:
            return 0
    px, py, pz = xs[p], ys[p], zs[p]
    seen[c] = stamp
    dist[c] = 0
    f = abs(xs[c] - px) + abs(ys[c] - py) + abs(zs[c] - pz) - 1
    f_max = np.int64(f) + slack  # (int64 in Python too: xs are int32)
    n_now, n_later = 1, 0
    now[0] = c
    while True:
        if n_now == 0:
            if n_later == 0 or f + 2 > f_max:
                return -1
            now, later = later, now
            n_now, n_later = n_later, 0
            f += 2
        n_now -= 1
        v = now[n_now]
        if closed[v] == stamp:
            continue
        closed[v] = stamp
        dv = np.int64(dist[v])  # int64 in Python too (the CLI runs small maps without JIT)
        if dv == f and v != c:  # h(v) = 1
            return walk_back(v, dv, parent=parent, route=route)
        dx, dy, dz = px - xs[v], py - ys[v], pz - zs[v]
        # bit a of ``nearer``: a step along axis code a brings a cell nearer p
        nearer = (np.int64(dx > 0) | np.int64(dx < 0) << 1 | np.int64(dy > 0) << 2 |
                  np.int64(dy < 0) << 3 | np.int64(dz > 0) << 4 | np.int64(dz < 0) << 5)
        for k in range(ptr[v], ptr[v + 1]):
            w = idx[k]
            if visits[w] == 0 or closed[w] == stamp:
                continue
            if seen[w] == stamp and dist[w] <= dv + 1:
                continue
            seen[w] = stamp
            dist[w] = dv + 1
            parent[w] = v
            if (nearer >> axis[k]) & 1:  # h(w) = h(v) - 1: f stays (g + 1 + h(w) - 1)
                now[n_now] = w
                n_now += 1
            else:
                later[n_later] = w
                n_later += 1

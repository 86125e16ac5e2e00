"""The route R of Algorithm 1 (Wakode & Sinha, Sec. IV-A, line 6) through visited cells, found
within a bound, for numba: the very route of ``bfs.route_to_sense`` at a fraction of its cost.

``route_to_sense`` explores every visited cell up to the route's length d from c: a disc,
2 d^2 cells on open ground.  Its answer has a closed form: R[-2] is the lowest-index visited
neighbour of p at the least distance d, and the BFS tree path to it (neighbours expanded in
ascending index order) is the lexicographically least shortest path, cell by cell from c
(the queue orders each level as its cells' tree paths compare).  Every cell v on a shortest
path from c to a neighbour t of p has g(v) + h(v) <= d, with g the distance from c and
h(v) = |v - p|_1 - 1 (h(v) <= dist(v, t) + 1 - 1).  So on a lattice:

1. A* with h (consistent; a step changes g + h by 0 or 2, so two stacks are its queue, as in
   ``astar``) closes every visited cell with g + h <= d, and learns d;
2. the BFS of ``route_to_sense`` restricted to those cells gives the same R[-2] and the same
   path, since every shortest path to a neighbour of p lies inside them.

The two passes explore an ellipse round c and p instead of a disc round c.  A short route
(|c - p|_1 below ``BOUND_FROM``) keeps the plain BFS, cheaper there than two passes."""

from __future__ import annotations

import numba as nb
import numpy as np

from .bfs import walk_back

BOUND_FROM = 1000  # |c - p|_1 from which the bounded search pays (measured: see README)


@nb.njit(cache=True)
def close_within(ptr, idx, visits, xs, ys, zs, c, p, stamp, seen, g, closed, now, later):
    """Pass 1: A* from c towards the neighbours of p through visited cells; mark with
    ``closed[v] = stamp`` every visited cell with g(v) + h(v) <= d and return d, the least
    distance from c to a visited neighbour of p (-1: none)."""
    px, py, pz = xs[p], ys[p], zs[p]
    seen[c] = stamp
    g[c] = 0
    f = np.int64(abs(xs[c] - px) + abs(ys[c] - py) + abs(zs[c] - pz) - 1)
    n_now, n_later = 1, 0
    now[0] = c
    d = -1
    while True:
        if n_now == 0:
            if d >= 0 or n_later == 0:
                return d  # the whole bucket f = d is closed
            now, later = later, now
            n_now, n_later = n_later, 0
            f += 2
        n_now -= 1
        v = now[n_now]
        if closed[v] == stamp:
            continue
        closed[v] = stamp
        gv = np.int64(g[v])
        if d < 0 and abs(xs[v] - px) + abs(ys[v] - py) + abs(zs[v] - pz) == 1:
            d = gv  # h(v) = 0: v is next to p, at the least distance
        for k in range(ptr[v], ptr[v + 1]):
            w = idx[k]
            if visits[w] == 0 or closed[w] == stamp:
                continue
            if seen[w] == stamp and g[w] <= gv + 1:
                continue
            seen[w] = stamp
            g[w] = gv + 1
            if gv + abs(xs[w] - px) + abs(ys[w] - py) + abs(zs[w] - pz) == f:  # g + 1 + h - 1
                now[n_now] = w
                n_now += 1
            else:
                later[n_later] = w
                n_later += 1


@nb.njit(cache=True)
def route_within(ptr, idx, visits, c, p, stamp, closed, route, seen, parent, dist, queue):
    """Pass 2: ``bfs.route_to_sense`` over the cells with ``closed == stamp - 1`` only."""
    inside = stamp - 1
    for k in range(ptr[p], ptr[p + 1]):
        seen[idx[k]] = -stamp
    seen[c] = stamp
    dist[c] = 0
    head, tail = 0, 1
    queue[0] = c
    best, best_d = -1, -1
    while head < tail:
        u = queue[head]
        head += 1
        du = dist[u]
        if best_d >= 0 and du >= best_d:
            break
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            if seen[w] == stamp or closed[w] != inside or visits[w] == 0:
                continue
            next_to_p = seen[w] == -stamp
            seen[w] = stamp
            parent[w] = u
            dist[w] = du + 1
            queue[tail] = w
            tail += 1
            if next_to_p and (best_d < 0 or du + 1 == best_d) and (best < 0 or w < best):
                best = w
                best_d = du + 1
    return walk_back(best, best_d, parent=parent, route=route)

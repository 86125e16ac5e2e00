"""The breadth-first searches, for numba.

Most go through visited cells only: the agent only moves through cells it knows are free
(Algorithm 1 of Wakode & Sinha, line 6).  A search from the current cell c stops as soon as
the answer is known; stamps in ``seen`` (``Search.seen``) mark what this search has seen, so
nothing is cleared per call and the cost is the part of V the search actually explores.  Ties are
broken the same way everywhere: among the cells at the least distance, the lowest waypoint
index, and the route to it is the BFS tree path (neighbours expanded in ascending index
order).  ``reach`` is the other kind: the free cells connected to the start through free
cells, the reachable set of Lemma 1.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def is_open(visits, detected, w):
    """w is in A(V, G) - O if it is adjacent to V; here: neither visited nor detected."""
    return visits[w] == 0 and not detected[w]


@nb.njit(cache=True)
def walk_back(best, n, parent, route):
    """Write the BFS tree path ending at ``best`` (n cells, c excluded) into ``route``;
    return n.  (Arrays one by one, by keyword: see ``arrays``.)"""
    v = best
    for i in range(n - 1, -1, -1):
        route[i] = v
        v = parent[v]
    return n


@nb.njit(cache=True)
def route_to_sense(ptr, idx, visits, c, p, stamp, route, seen, parent, dist, queue):
    """Route from c to R[-2], the visited neighbour of p nearest to c (lowest index on a
    tie).  Fills ``route`` with the cells after c and returns their number (0: c is next
    to p already).  The hot path: arrays one by one, by keyword (see ``arrays``)."""
    for k in range(ptr[p], ptr[p + 1]):
        if idx[k] == c:
            return 0
    # p's neighbours carry -stamp until discovered, so spotting one costs O(1), not O(deg p):
    # a coarse mosaic cell can border a hundred fine ones.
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
            break  # every cell at distance best_d has been discovered
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            if visits[w] == 0 or seen[w] == stamp:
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


@nb.njit(cache=True)
def nearest_open(ptr, idx, visits, detected, c, stamp, seen, parent, dist, queue):
    """BFS from c through visited cells to the nearest cells of A(V, G) - O.

    Returns (q, p, d): d is the least distance from c of a visited cell next to an open cell;
    q is the lowest-index such cell and p the lowest-index open cell next to any of them.
    The search tree (``parent``, ``dist``, ``seen == stamp``) covers every cell up to
    distance d, for ``walk_back``.  (-1, -1, -1) if no open cell is left."""
    seen[c] = stamp
    dist[c] = 0
    head, tail = 0, 1
    queue[0] = c
    best_q, best_p, best_d = -1, -1, -1
    while head < tail:
        u = queue[head]
        head += 1
        du = dist[u]
        if best_d >= 0 and du > best_d:
            break  # the whole level best_d has been scanned
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            if is_open(visits, detected, w):
                if best_q < 0 or u < best_q:
                    best_q = u
                if best_p < 0 or w < best_p:
                    best_p = w
                best_d = du
            elif best_d < 0 and visits[w] > 0 and seen[w] != stamp:
                seen[w] = stamp
                parent[w] = u
                dist[w] = du + 1
                queue[tail] = w
                tail += 1
    return best_q, best_p, best_d


@nb.njit(cache=True)
def penultimate(ptr, idx, visits, p, d, stamp, seen, dist):
    """The lowest-index visited neighbour of p at distance d in the current search tree."""
    best = -1
    for k in range(ptr[p], ptr[p + 1]):
        w = idx[k]
        if visits[w] > 0 and seen[w] == stamp and dist[w] == d and (best < 0 or w < best):
            best = w
    return best


@nb.njit(cache=True)
def bfs_visited(adj, visits, source, search):
    """Every visited cell's distance from ``source`` through visited cells (-1: not
    reached) in ``search.dist`` and its BFS tree parent (-1 at the source) in
    ``search.parent``, neighbours expanded in ascending index order; returns how many cells
    were reached.  For a handover's walk to B."""
    ptr, idx = adj.ptr, adj.idx
    parent, dist, queue = search.parent, search.dist, search.queue
    dist[:] = -1
    parent[:] = -1
    dist[source] = 0
    head, tail = 0, 1
    queue[0] = source
    while head < tail:
        u = queue[head]
        head += 1
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            if visits[w] == 0 or dist[w] >= 0:
                continue
            dist[w] = dist[u] + 1
            parent[w] = u
            queue[tail] = w
            tail += 1
    return tail


@nb.njit(cache=True)
def reach(adj, blocked, start, seen):
    """Free cells connected to ``start`` through free cells, marked in ``seen``; returns
    their number.  Lemma 1's reachable set, for the live metrics (igraph's graph alone takes
    seconds to build at a million cells)."""
    ptr, idx = adj.ptr, adj.idx
    n = len(ptr) - 1
    if blocked[start]:
        return 0
    queue = np.empty(n, np.int32)
    seen[start] = True
    queue[0] = start
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            if not blocked[w] and not seen[w]:
                seen[w] = True
                queue[tail] = w
                tail += 1
    return tail

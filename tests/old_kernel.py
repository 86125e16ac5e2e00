"""The planner's kernel as it was before issue 27 (a binary heap with lazy deletion and a
BFS per route), kept as a test oracle until the new kernel has matched it on >= 2,000 random
maps; then deleted.  A copy of sfc_core/kernels/{heap,bfs,strategies,step}.py at 53698ba."""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from sfc_core.kernels.codes import NO_TARGET, SLOTS, EventKind, Slot, Strategy

HEAP_SIZE = SLOTS  # the old kernel's own slot, past the new kernel's: its heap's size




@nb.njit(cache=True, inline="always")
def heap_push(heap, size, v):
    """Push v; return the new size."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap[parent] <= v:
            break
        heap[i] = heap[parent]
        i = parent
    heap[i] = v
    return size + 1


@nb.njit(cache=True, inline="always")
def heap_pop(heap, size):
    """Drop the minimum heap[0]; return the new size."""
    size -= 1
    last = heap[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] < heap[child]:
            child += 1
        if heap[child] >= last:
            break
        heap[i] = heap[child]
        i = child
    if size > 0:
        heap[i] = last
    return size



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




@nb.njit(cache=True, inline="always")
def lowest_open(size, heap, visits, detected):
    """The paper's rule: drop the heap's visited or detected cells from the top (lazy
    deletion); return the new size.  heap[0] is then p = min(A(V, G) - O), unless the heap
    is empty.  (Arrays one by one, by keyword, as on every hot path: see ``arrays``.)"""
    while size > 0 and (visits[heap[0]] > 0 or detected[heap[0]]):
        size = heap_pop(heap, size)
    return size


@nb.njit(cache=True, inline="always")
def nearest_select(adj, cells, size, c, search, stamp):
    ptr, idx, visits, detected = adj.ptr, adj.idx, cells.visits, cells.detected
    seen, parent, dist = search.seen, search.parent, search.dist
    q, p, d = nearest_open(ptr, idx, visits, detected, c, stamp, seen=seen, parent=parent,
                           dist=dist, queue=search.queue)
    if p < 0:
        return -1, 0, size
    if d == 0:
        return p, 0, size
    q = penultimate(ptr, idx, visits, p, d, stamp, seen=seen, dist=dist)
    return p, walk_back(q, d, parent=parent, route=search.route), size


@nb.njit(cache=True, inline="always")
def _first_open(adj, visits, detected, v):
    ptr, didx = adj.ptr, adj.by_direction
    for k in range(ptr[v], ptr[v + 1]):
        w = didx[k]
        if is_open(visits, detected, w):
            return w
    return -1


@nb.njit(cache=True, inline="always")
def bastar_select(adj, cells, size, c, search, stamp):
    visits, detected = cells.visits, cells.detected
    p = _first_open(adj, visits, detected, c)
    if p >= 0:
        return p, 0, size
    s, _, d = nearest_open(adj.ptr, adj.idx, visits, detected, c, stamp, seen=search.seen,
                           parent=search.parent, dist=search.dist, queue=search.queue)
    if s < 0:
        return -1, 0, size
    return (_first_open(adj, visits, detected, s),
            walk_back(s, d, parent=search.parent, route=search.route), size)


@nb.njit(cache=True, inline="always")
def select(strategy, adj, cells, size, c, search, stamp):
    """The rules other than the paper's (which the loop runs inline): (p, route length,
    heap size), with p = -1 when A(V, G) - O is empty and the route in ``search.route``."""
    if strategy == Strategy.NEAREST:
        return nearest_select(adj, cells, size, c, search, stamp)
    return bastar_select(adj, cells, size, c, search, stamp)




@nb.njit(cache=True)
def advance(adj, cells, search, state, max_events, events):
    """Run until ``max_events`` events are written to ``events`` or the run finishes; return
    how many were written."""
    # Every array is taken out of its tuple once, here, and the hot calls get them one by
    # one, by keyword: a field read in the loop, or a tuple passed to a call, costs a
    # reference count per array each time, which slowed the loop by a quarter.
    blocked, visits, detected = cells.blocked, cells.visits, cells.detected
    queued, heap = cells.queued, cells.heap
    route, seen, parent, dist, queue = (search.route, search.seen, search.parent, search.dist,
                                        search.queue)
    ptr, idx = adj.ptr, adj.idx
    ev_kind, ev_cell, ev_source, ev_target = events.kind, events.cell, events.source, events.target
    n_ev = 0
    while n_ev < max_events and state[Slot.DONE] == 0:
        c = state[Slot.CURRENT]
        if state[Slot.TARGET] == NO_TARGET:
            state[Slot.STAMP] += 1
            stamp = state[Slot.STAMP]
            if state[Slot.STRATEGY] == Strategy.PAPER:
                # The paper's rule, unrolled here: it is the hot path, and an inlined call
                # costs a reference count per array argument on every step.
                size = lowest_open(state[HEAP_SIZE], heap=heap, visits=visits,
                                   detected=detected)
                p = heap[0] if size > 0 else -1
                rlen = 0 if p < 0 else route_to_sense(
                    ptr, idx, visits, c, p, stamp, route=route, seen=seen, parent=parent,
                    dist=dist, queue=queue)
            else:
                p, rlen, size = select(state[Slot.STRATEGY], adj, cells,
                                       state[HEAP_SIZE], c, search, stamp)
            state[HEAP_SIZE] = size
            if p < 0:
                state[Slot.DONE] = 1
                ev_kind[n_ev] = EventKind.FINISH
                ev_cell[n_ev] = c
                ev_source[n_ev] = c
                ev_target[n_ev] = NO_TARGET
                n_ev += 1
                break
            state[Slot.TARGET] = p
            state[Slot.ROUTE_LEN] = rlen
            state[Slot.ROUTE_POS] = 0
        p = state[Slot.TARGET]
        if state[Slot.ROUTE_POS] < state[Slot.ROUTE_LEN]:
            nxt = route[state[Slot.ROUTE_POS]]
            state[Slot.ROUTE_POS] += 1
            visits[nxt] += 1
            state[Slot.CURRENT] = nxt
            state[Slot.MOVES] += 1
            ev_kind[n_ev] = EventKind.MOVE
            ev_cell[n_ev] = nxt
        elif blocked[p]:
            detected[p] = True
            state[Slot.TARGET] = NO_TARGET
            ev_kind[n_ev] = EventKind.DETECT
            ev_cell[n_ev] = p
        else:
            visits[p] += 1
            state[Slot.CURRENT] = p
            state[Slot.MOVES] += 1
            state[Slot.TARGET] = NO_TARGET
            size = state[HEAP_SIZE]
            for k in range(ptr[p], ptr[p + 1]):
                w = idx[k]
                if not queued[w] and visits[w] == 0 and not detected[w]:
                    queued[w] = True
                    size = heap_push(heap, size, w)
            state[HEAP_SIZE] = size
            ev_kind[n_ev] = EventKind.VISIT
            ev_cell[n_ev] = p
        ev_source[n_ev] = c
        ev_target[n_ev] = p
        n_ev += 1
    return n_ev

class Cells(NamedTuple):
    """The old kernel's per-waypoint arrays: its frontier was a heap and a queued mask."""

    blocked: np.ndarray
    visits: np.ndarray
    detected: np.ndarray
    queued: np.ndarray
    heap: np.ndarray


def old_plan(graph, blocked, start=0, strategy="paper"):
    """Run the old kernel to the end: (kind, cell, source, target) of its events."""
    from sfc_core.kernels.arrays import Adjacency, Events, Search
    from sfc_core.strategies import strategy_code

    code = strategy_code(strategy)
    n = graph.n
    adj = Adjacency.of(graph.nbr_ptr, graph.nbr_idx,
                       graph.nbr_idx_by_direction if code == Strategy.BA_STAR else None)
    cells = Cells(np.asarray(blocked, np.bool_).copy(), np.zeros(n, np.int32),
                  np.zeros(n, np.bool_), np.zeros(n, np.bool_), np.empty(n, np.int32))
    cells.visits[start] = 1
    state = np.zeros(SLOTS + 1, np.int64)
    state[Slot.STRATEGY] = code
    state[Slot.CURRENT] = start
    state[Slot.TARGET] = NO_TARGET
    cells.queued[start] = True
    size = 0
    for w in graph.neighbours(start):
        cells.queued[w] = True
        size = heap_push(cells.heap, size, np.int32(w))
    state[HEAP_SIZE] = size
    parts = []
    search = Search.empty(n)
    while state[Slot.DONE] == 0:  # a run may take more events than any fixed guess
        cap = 3 * n + 8
        ev = Events(np.empty(cap, np.int8), np.empty(cap, np.int32), np.empty(cap, np.int32),
                    np.empty(cap, np.int32))
        got = advance(adj, cells, search, state, cap, ev)
        parts.append([a[:got] for a in ev])
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))

"""The planner's hot loop: Algorithm 1 of Wakode & Sinha (Sec. IV-A), one event per pass,
compiled by numba.

In plain Python the per-step overhead alone would put an iteration-10 run (1M cells) at
several seconds, and no graph library offers an incremental "min frontier + route through
known cells" search.  The loop is resumable: everything it needs between calls is in
``Cells``, the scalar ``state`` (indexed by ``Slot``) and the route in ``Search``.
"""

from __future__ import annotations

import numba as nb

from .bfs import route_to_sense
from .codes import NO_TARGET, EventKind, Slot, Strategy
from .heap import heap_push
from .strategies import lowest_open, select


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
                size = lowest_open(state[Slot.HEAP_SIZE], heap=heap, visits=visits,
                                   detected=detected)
                p = heap[0] if size > 0 else -1
                rlen = 0 if p < 0 else route_to_sense(
                    ptr, idx, visits, c, p, stamp, route=route, seen=seen, parent=parent,
                    dist=dist, queue=queue)
            else:
                p, rlen, size = select(state[Slot.STRATEGY], adj, cells,
                                       state[Slot.HEAP_SIZE], c, search, stamp)
            state[Slot.HEAP_SIZE] = size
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
            size = state[Slot.HEAP_SIZE]
            for k in range(ptr[p], ptr[p + 1]):
                w = idx[k]
                if not queued[w] and visits[w] == 0 and not detected[w]:
                    queued[w] = True
                    size = heap_push(heap, size, w)
            state[Slot.HEAP_SIZE] = size
            ev_kind[n_ev] = EventKind.VISIT
            ev_cell[n_ev] = p
        ev_source[n_ev] = c
        ev_target[n_ev] = p
        n_ev += 1
    return n_ev

"""The planner's hot loop: Algorithm 1 of Wakode & Sinha (Sec. IV-A), one event per pass,
compiled by numba.

In plain Python the per-step overhead alone would put an iteration-10 run (1M cells) at
several seconds, and no graph library offers an incremental "min frontier + route through
known cells" search.  The loop is resumable: everything it needs between calls is in
``Cells``, the scalar ``state`` (indexed by ``Slot``) and the route in ``Search``.

The frontier A(V, G) - O is a 64-ary bit tree (``counts``), kept exact: a cell is set when a
neighbour is visited and it is neither visited nor detected, cleared when it is visited or
detected.  The paper's p = min(A(V, G) - O) is then one word read a level.  A route is
searched by ``route.route_bfs``, the same route as ``bfs.route_to_sense``'s.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .codes import NO_TARGET, EventKind, Slot, Strategy
from .counts import bits_clear, bits_first, bits_set
from .lattice import RESTAMP, VISITED, route_lattice, route_monotone
from .route import route_bfs
from .strategies import first_open, search_near

_ONE = np.uint64(1)


@nb.njit(cache=True)
def advance(adj, cells, search, lattice, state, max_events, events):
    """Run until ``max_events`` events are written to ``events`` or the run finishes; return
    how many were written."""
    # Every array is taken out of its tuple once, here, and the hot calls get them one by
    # one: a field read in the loop, or a tuple passed to a call, costs a reference count per
    # array each time, which slowed the loop by a quarter.
    blocked, visits, detected = cells.blocked, cells.visits, cells.detected
    front, offsets = cells.front, cells.front_offsets
    route, seen, parent, dist, queue = (search.route, search.seen, search.parent, search.dist,
                                        search.queue)
    ptr, idx, didx = adj.ptr, adj.idx, adj.by_direction
    ev_kind, ev_cell, ev_source, ev_target = events.kind, events.cell, events.source, events.target
    # The paper's route on a full 2D lattice is searched row-major (``lattice``); width 0:
    # through the CSR.
    rm_of, l_ci, l_cell, l_sab, l_lab, l_queue, l_wp = (
        lattice.rm_of, lattice.ci_of, lattice.cell, lattice.sab, lattice.lab, lattice.queue,
        lattice.width)
    # The scalar state lives in locals while the loop runs: a slot of ``state`` is memory
    # that any store to another array might alias, so each of its reads was a load.
    c = state[Slot.CURRENT]
    p = state[Slot.TARGET]
    rlen = state[Slot.ROUTE_LEN]
    rpos = state[Slot.ROUTE_POS]
    stamp = state[Slot.STAMP]
    moves = state[Slot.MOVES]
    strategy = state[Slot.STRATEGY]
    done = state[Slot.DONE]
    n_ev = 0
    while n_ev < max_events and done == 0:
        src = c
        if p == NO_TARGET:
            rlen = 0
            rpos = 0
            if strategy == Strategy.PAPER:
                p = bits_first(front, offsets)
                if p >= 0:
                    next_to_c = False
                    for k in range(ptr[p], ptr[p + 1]):
                        next_to_c |= idx[k] == c
                    if not next_to_c and l_wp > 0:
                        # as short as it can be (one cell next to both, or a monotone path
                        # over visited cells): no search (``lattice.route_monotone``)
                        rlen = route_monotone(l_cell, l_ci, l_wp, rm_of[c], rm_of[p], route,
                                              l_queue)
                        next_to_c = rlen > 0
                    if not next_to_c:
                        stamp += 1
                        if l_wp > 0:
                            if stamp > RESTAMP:  # (never at a million cells: ~1.4 M)
                                l_sab[:] = 0
                                seen[:] = 0
                                stamp = 1
                            rlen = route_lattice(l_cell, l_sab, l_lab, l_ci, l_wp, rm_of[c],
                                                 rm_of[p], stamp, route, l_queue)
                            stamp += rlen  # the values it wrote: stamp .. stamp + rlen
                        else:
                            rlen = route_bfs(ptr, idx, visits, c, p, stamp, route, seen,
                                             parent, queue)
            else:
                # (never taken: nearest and BA* run ``step_near.advance_near``.  Kept: with
                # the shortcut above, the loop without it measured slower on the empty map,
                # docs/performance.md, issue 27's fifth session.)
                # nearest and BA*: first a look at c's own neighbours (the usual case, no
                # search), in index order (nearest) or compass order (BA*).
                p = first_open(ptr, idx if strategy == Strategy.NEAREST else didx, visits,
                               detected, c)
                if p < 0:
                    stamp += 1
                    p, rlen = search_near(strategy, ptr, idx, didx, visits, detected, c,
                                          stamp, route, seen, parent, dist, queue)
            if p < 0:
                done = 1
                ev_kind[n_ev] = EventKind.FINISH
                ev_cell[n_ev] = c
                ev_source[n_ev] = c
                ev_target[n_ev] = NO_TARGET
                n_ev += 1
                break
        if rpos < rlen:
            # The route's moves in one tight loop: each is a step onto a visited cell.
            stop = min(rlen - rpos, max_events - n_ev)
            for j in range(stop):
                ev_source[n_ev + j] = c
                c = route[rpos + j]
                visits[c] += 1
                ev_kind[n_ev + j] = EventKind.MOVE
                ev_cell[n_ev + j] = c
                ev_target[n_ev + j] = p
            rpos += stop
            moves += stop
            n_ev += stop
            continue
        if blocked[p]:
            detected[p] = True
            take_out(front, offsets, p)
            ev_kind[n_ev] = EventKind.DETECT
            ev_cell[n_ev] = p
            ev_target[n_ev] = p
            p = NO_TARGET
        else:
            visits[p] += 1
            if l_wp > 0:
                l_cell[rm_of[p]] |= VISITED
            c = p
            moves += 1
            take_out(front, offsets, p)
            for k in range(ptr[p], ptr[p + 1]):
                # Branch-free: whether w is open is a coin toss on a cluttered map.
                w = idx[k]
                is_open = np.uint64((visits[w] == 0) & (not detected[w]))
                i = w >> 6
                old = front[i]
                if old != 0:
                    front[i] = old | (is_open << np.uint64(w & 63))
                elif is_open:
                    bits_set(front, offsets, w)  # the levels above learn of the word
            ev_kind[n_ev] = EventKind.VISIT
            ev_cell[n_ev] = p
            ev_target[n_ev] = p
            p = NO_TARGET
        ev_source[n_ev] = src
        n_ev += 1
    state[Slot.CURRENT] = c
    state[Slot.TARGET] = p
    state[Slot.ROUTE_LEN] = rlen
    state[Slot.ROUTE_POS] = rpos
    state[Slot.STAMP] = stamp
    state[Slot.MOVES] = moves
    state[Slot.DONE] = done
    return n_ev


@nb.njit(cache=True, inline="always")
def take_out(front, offsets, w):
    """Take w out of the bit tree: one word unless that word empties."""
    i = w >> 6
    new = front[i] & ~(_ONE << np.uint64(w & 63))
    if new == 0:
        bits_clear(front, offsets, w)
    else:
        front[i] = new

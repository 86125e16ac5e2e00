"""The hot loop of ``nearest`` and BA* (``kernels.strategies``): ``step.advance`` with their
choice of p only, so that the paper's loop carries none of their code (beside it, the paper's
loop ran 15-20 ms slower on the empty map at iteration 10).

On a full 2D lattice their searches for the nearest open cell run over the row-major copy
(``near_lattice``), c's own neighbours are looked at there, and BA*'s visits read their
neighbours' open bits there too; else through the CSR (``strategies.search_near``).  Either
way the choices, routes and events are the same.  Whatever is not the choice of p (the
route's moves, sensing, the frontier's bit tree, the events) is ``step.advance``'s.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .codes import NO_TARGET, EventKind, Slot, Strategy
from .counts import bits_first, bits_set
from .lattice import CLOSED, VISITED, step_offset
from .near_lattice import COMPASS, NEAR_RESTAMP, open_first, search_near_lattice
from .step import take_out
from .strategies import first_open, search_near


@nb.njit(cache=True)
def advance_near(adj, cells, search, lattice, state, max_events, events):
    """``step.advance`` for nearest and BA*: run until ``max_events`` events are written to
    ``events`` or the run finishes; return how many were written."""
    # Every array is taken out of its tuple once, here, and the hot calls get them one by
    # one: a field read in the loop, or a tuple passed to a call, costs a reference count per
    # array each time, which slowed the loop by a quarter.
    blocked, visits, detected = cells.blocked, cells.visits, cells.detected
    front, offsets = cells.front, cells.front_offsets
    route, seen, parent, dist, queue = (search.route, search.seen, search.parent, search.dist,
                                        search.queue)
    ptr, idx, didx = adj.ptr, adj.idx, adj.by_direction
    ev_kind, ev_cell, ev_source, ev_target = events.kind, events.cell, events.source, events.target
    # On a full 2D lattice the searches run row-major (``near_lattice``); width 0: the CSR.
    rm_of, l_ci, l_cell, l_lab, l_queue, l_wp = (
        lattice.rm_of, lattice.ci_of, lattice.cell, lattice.lab, lattice.queue, lattice.width)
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
            # nearest and BA*: first a look at c's own neighbours (the usual case, no
            # search), in index order (nearest) or compass order (BA*); then, unless
            # A(V, G) - O is empty, a search (on a full 2D lattice over its row-major
            # copy, ``near_lattice``: the same choices).
            if l_wp > 0:
                rc = rm_of[c]
                w = open_first(l_cell, rc, COMPASS if strategy == Strategy.BA_STAR
                               else l_cell[rc], l_wp)
                p = l_ci[w] if w >= 0 else -1
            else:
                p = first_open(ptr, idx if strategy == Strategy.NEAREST else didx, visits,
                               detected, c)
            if p < 0 and bits_first(front, offsets) >= 0:
                stamp += 1
                if l_wp > 0:
                    if stamp > NEAR_RESTAMP:
                        l_lab[:] = 0
                        stamp = 1
                    # ``lab`` is their search's word (the paper's route does not run)
                    p, rlen, used = search_near_lattice(strategy, l_cell, l_lab, l_ci,
                                                        l_wp, rm_of[c], stamp, route,
                                                        l_queue)
                    stamp += used
                else:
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
            if l_wp > 0:
                l_cell[rm_of[p]] |= CLOSED
            take_out(front, offsets, p)
            ev_kind[n_ev] = EventKind.DETECT
            ev_cell[n_ev] = p
            ev_target[n_ev] = p
            p = NO_TARGET
        else:
            visits[p] += 1
            c = p
            moves += 1
            take_out(front, offsets, p)
            if l_wp > 0:
                l_cell[rm_of[p]] |= VISITED
            if l_wp > 0 and strategy == Strategy.BA_STAR:
                # BA*'s boustrophedon jumps about the curve's index, so its neighbours' open
                # bits are read off the lattice; along the curve (paper, nearest) the CSR's
                # reads are near.
                rp = rm_of[p]
                for d in range(4):
                    u = rp + step_offset(d, l_wp)
                    is_open = np.uint64(l_cell[u] < CLOSED)
                    w = max(l_ci[u], 0)  # (a pad is closed: cell 0's word is rewritten)
                    i = w >> 6
                    old = front[i]
                    if old != 0:
                        front[i] = old | (is_open << np.uint64(w & 63))
                    elif is_open:
                        bits_set(front, offsets, w)
            else:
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

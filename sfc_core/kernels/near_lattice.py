"""``nearest`` and BA* (``kernels.strategies``) on a full W x H lattice, over the row-major
copy of the grid (``kernels.lattice``): the same choices of p and the same routes as
``strategies.first_open`` and ``strategies.search_near``, found with no CSR reads.

Both rules look for the nearest open cell of A(V, G) - O through visited cells (Wakode &
Sinha, Sec. IV-A, Remark: other ways to pick the next waypoint among the connected ones), so
the search is one-ended: a BFS from c, level by level, until a cell with an open neighbour is
met.  A lattice byte says at once whether a cell is visited (bit 7), open (bits 6 and 7 clear)
or neither (bit 6: detected, or a pad of the border), so a neighbour costs one byte read
where the CSR search read its index, its visit count and its detected flag from three arrays
scattered in curve order.  A cell's neighbours are expanded in the order of their waypoint
indices (the byte's bits 0-5), so the BFS tree, its ties and the routes are those of
``bfs.nearest_open``.  Seen stamp, distance and BFS parent are one int32 per cell (base +
distance, the base growing past every value written so nothing is cleared, and the step that
reached the cell).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .codes import Strategy
from .lattice import CLOSED, VISITED, all_dirs, step_offset

# BA*'s compass (north, south, east, west: +y, -y, +x, -x, as ``CellGraph.nbr_idx_by_direction``
# orders them by centres) as a lattice order byte: directions 3, 2, 1 (and 0).
COMPASS = 3 | (2 << 2) | (1 << 4)


@nb.njit(cache=True, inline="always")
def open_first(cell, u, code, wp):
    """The first neighbour of u in the order ``code`` that is open (neither visited nor
    detected, nor a pad), as a row-major cell, or -1.  Branch-free: on a cluttered map
    whether a neighbour is open is a coin toss."""
    dirs = all_dirs(code)
    p = -1
    for j in range(4):
        w = u + step_offset((dirs >> (2 * j)) & 3, wp)
        p = w if (p < 0) & (cell[w] < CLOSED) else p
    return p


SEEN = (1 << 30) - 1  # a search word's low 30 bits: base + distance; bits 30-31: the step in
NEAR_RESTAMP = 1 << 29  # a base past this starts the words afresh (room for base + d)


@nb.njit(cache=True)
def search_near_lattice(strategy, cell, word, ci_of, wp, c, base, route, queue):
    """``strategies.search_near`` on the lattice, for a c (row-major) with no open
    neighbour: (p, route length, the largest distance written), p a waypoint (-1 when
    A(V, G) - O is empty), the route's waypoints in ``route``.  ``base`` must exceed the low
    30 bits of every ``word``; those written are base to base + the distance returned.

    The BFS from c holds one int32 a cell: base + its distance, and in bits 30-31 the
    direction of the step that reached it (its BFS parent), so the search touches 4 bytes a
    cell beside the lattice byte (a parent array beside the stamps was a third slower).  A
    level is enqueued branch-free (whether a neighbour joins is a coin toss on a cluttered
    map); once a cell at distance d has an open neighbour nothing more is enqueued, the rest
    of that level is scanned, and q is the lowest-index cell of it with an open neighbour,
    p the lowest-index open cell next to any (``bfs.nearest_open``).  nearest goes to p from
    its lowest-index visited neighbour at distance d (``bfs.penultimate``); BA* to q's first
    open neighbour by compass.  The route is q's BFS tree path, walked back by the steps."""
    word[c] = base
    queue[0] = c
    head, tail, end = 0, 1, 1  # ``end``: the end of the level being dequeued
    best_q, best_p, best_d = -1, -1, -1  # row-major cells
    big = np.int64(len(ci_of))
    qi, pi = big, big  # their waypoint indices
    du = 0
    while head < tail:
        if head == end:
            if best_d >= 0:
                break  # the whole level best_d has been scanned
            du += 1
            end = tail
        u = queue[head]
        head += 1
        dirs = all_dirs(cell[u])
        if best_d < 0:
            nxt = base + du + 1
            near = False  # u has an open neighbour
            for j in range(4):
                d = (dirs >> (2 * j)) & 3
                w = u + step_offset(d, wp)
                b = cell[w]
                sw = word[w]
                fresh = (b >= VISITED) & ((sw & SEEN) < base)
                near |= b < CLOSED
                word[w] = (nxt | (d << 30)) if fresh else sw
                queue[tail] = w
                tail += fresh
            if not near:
                continue
        for j in range(4):
            w = u + step_offset((dirs >> (2 * j)) & 3, wp)
            if cell[w] < CLOSED:
                ui, wi = ci_of[u], ci_of[w]
                if ui < qi:
                    best_q, qi = u, ui
                if wi < pi:
                    best_p, pi = w, wi
                best_d = du
    # (a level past d may hold cells enqueued beside a cell at d: harmless, farther than d)
    used = (word[queue[tail - 1]] & SEEN) - base
    if best_q < 0:
        return -1, 0, used
    top = base + best_d
    if strategy == Strategy.NEAREST:
        q, qi = -1, big
        dirs = all_dirs(cell[best_p])
        for j in range(4):
            w = best_p + step_offset((dirs >> (2 * j)) & 3, wp)
            if (cell[w] >= VISITED) & ((word[w] & SEEN) == top) & (ci_of[w] < qi):
                q, qi = w, ci_of[w]
        p = pi
    else:
        q = best_q
        p = ci_of[open_first(cell, q, COMPASS, wp)]
    v = q
    for i in range(best_d - 1, -1, -1):
        route[i] = ci_of[v]
        v -= step_offset((word[v] >> 30) & 3, wp)
    return p, best_d, used


@nb.njit(cache=True)
def compass_fits(ptr, didx, rm_of, ci_of, wp):
    """Whether BA*'s compass order of the graph (``didx``) is ``COMPASS`` on the lattice."""
    for v in range(len(rm_of)):
        u = rm_of[v]
        k = ptr[v]
        dirs = all_dirs(COMPASS)
        for j in range(4):
            w = ci_of[u + step_offset((dirs >> (2 * j)) & 3, wp)]
            if w >= 0:
                if k >= ptr[v + 1] or didx[k] != w:
                    return False
                k += 1
        if k != ptr[v + 1]:
            return False
    return True

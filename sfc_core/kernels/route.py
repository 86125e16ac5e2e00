"""The route R of Algorithm 1 (Wakode & Sinha, Sec. IV-A, line 6) through visited cells, for
numba: the route of ``bfs.route_to_sense``, found faster.

R[-2] is the lowest-index visited neighbour of p at the least distance d from c, and R is the
BFS tree path to it with neighbours expanded in ascending index order (which is the
lexicographically least shortest path, cell by cell from c).  On a map with 30 % clutter
whether a neighbour joins the queue is a coin toss, and the branch on it was mispredicted
about as often; here the BFS is branch-free in its inner loop, and it stops as soon as p's
least visited neighbour is reached (nothing can beat it in the tie)."""

from __future__ import annotations

import numba as nb

from .bfs import walk_back


@nb.njit(cache=True)
def route_bfs(ptr, idx, visits, c, p, stamp, route, seen, parent, queue):
    """``bfs.route_to_sense``, the same answer, without a branch on whether a neighbour joins
    the queue (on a cluttered map that is a coin toss the CPU mispredicts): every neighbour
    is written, most of them with what they held, and levels are counted by the queue's
    marks instead of a distance per cell.  It stops as soon as it finds p's least visited
    neighbour, the tie's winner whatever else the level holds.  c must not be next to p."""
    first = -1  # p's least visited neighbour: found, it ends the search at once
    for k in range(ptr[p], ptr[p + 1]):
        w = idx[k]
        seen[w] = -stamp
        if first < 0 and visits[w] != 0:
            first = w  # (ascending)
    seen[c] = stamp
    head, tail = 0, 1
    queue[0] = c
    best = -1
    du = 0
    level_end = 1  # the queue's cells before this index are at distance du
    while head < tail:
        if head == level_end:
            if best >= 0:
                break  # every cell at distance du has been discovered
            du += 1
            level_end = tail
        u = queue[head]
        head += 1
        for k in range(ptr[u], ptr[u + 1]):
            w = idx[k]
            sw = seen[w]
            fresh = (visits[w] != 0) & (sw != stamp)
            seen[w] = stamp if fresh else sw
            parent[w] = u if fresh else parent[w]
            queue[tail] = w
            tail += fresh
            if fresh & (sw == -stamp) & ((best < 0) | (w < best)):
                best = w
                if w == first:
                    # No other neighbour of p can win the tie, and w's tree path is final.
                    return walk_back(w, du + 1, parent=parent, route=route)
    return walk_back(best, du + 1, parent=parent, route=route)


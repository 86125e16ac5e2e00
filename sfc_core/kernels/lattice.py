"""The route R of Algorithm 1 (Wakode & Sinha, Sec. IV-A, line 6) on a full W x H lattice,
searched over a row-major copy of the grid kept beside the curve order: the same route as
``route.route_bfs``, found with no CSR reads.

In curve order a cell's neighbours are four entries of the CSR (``ptr``, then ``idx``), and
their visit counts lie anywhere in a 4 MB array.  Row-major, a neighbour is ``u +- 1`` or
``u +- W`` of a grid padded by one cell on every side (pads are never visited, so no bound is
tested), and one byte per cell holds both whether it is visited (bit 7) and the order of its
four neighbours by waypoint index (bits 0-5: three 2-bit directions, the fourth follows);
bit 6 closes a cell to ``kernels.near_lattice``'s search for open cells (pads, detected cells).
Expanding each cell's neighbours in that order is what makes the BFS tree path the one of
``bfs.route_to_sense`` (the lexicographically least shortest path): the tie rule is kept
exactly, only the memory it reads is smaller and nearer.  The seen stamp and the BFS parent
of a cell sit side by side (``sp[2u]``, ``sp[2u + 1]``), one cache line for both.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

VISITED = 0x80  # bit 7 of a lattice cell byte
# bit 6: not open to a search for open cells: a pad, or (in the single agent's loop) a
# detected cell; a byte below CLOSED is an open cell (``kernels.near_lattice``)
CLOSED = 0x40


class Lattice(NamedTuple):
    """The row-major view of a full 2D lattice (``width`` 0: the graph is not one)."""

    rm_of: np.ndarray  # (n,) int32: waypoint -> padded row-major cell
    ci_of: np.ndarray  # (P,) int32: padded row-major cell -> waypoint (-1: pad)
    cell: np.ndarray  # (P,) uint8: neighbour order (bits 0-5) | CLOSED | VISITED
    sab: np.ndarray  # (2P,) int32: per cell, the two searches' base + distance
    lab: np.ndarray  # (P,) int32: the backward search's label (see ``route_lattice``), or
    # nearest's and BA*'s search word (``near_lattice``)
    queue: np.ndarray  # (3P,) int32: the two searches' queues and the meeting cells
    width: int  # the padded row's length, W + 2


def no_lattice() -> Lattice:
    return Lattice(np.zeros(1, np.int32), np.zeros(1, np.int32), np.zeros(1, np.uint8),
                   np.zeros(2, np.int32), np.zeros(1, np.int32), np.zeros(3, np.int32), 0)


@nb.njit(cache=True)
def _codes(ptr, idx, rm_of, ci_of, wp, order):
    """Each cell's neighbour order by waypoint index into ``order`` (pads, index -1, sort
    last); False if the CSR is not the 4-neighbour lattice of the row-major layout."""
    n = len(rm_of)
    offs = np.array([-1, 1, -wp, wp], np.int64)
    keys = np.empty(4, np.int64)
    dirs = np.empty(4, np.int64)
    for v in range(n):
        u = rm_of[v]
        inside = 0
        for d in range(4):
            w = ci_of[u + offs[d]]
            keys[d] = w if w >= 0 else n + d
            inside += w >= 0
        if ptr[v + 1] - ptr[v] != inside:
            return False
        for d in range(4):
            dirs[d] = d
        for i in range(1, 4):  # insertion sort of four
            j = i
            while j > 0 and keys[dirs[j - 1]] > keys[dirs[j]]:
                dirs[j - 1], dirs[j] = dirs[j], dirs[j - 1]
                j -= 1
        for i in range(inside):
            if idx[ptr[v] + i] != keys[dirs[i]]:
                return False
        order[u] = dirs[0] | (dirs[1] << 2) | (dirs[2] << 4)
    return True


def lattice_codes(ptr: np.ndarray, idx: np.ndarray, cells: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
    """(rm_of, ci_of, order, width) for a graph whose CSR is exactly the 4-neighbour lattice
    of its cells on a full W x H rectangle, else None (a mosaic, voxels)."""
    cells = np.asarray(cells)
    n = len(cells)
    if cells.ndim != 2 or cells.shape[1] != 2 or n == 0 or len(ptr) != n + 1:
        return None
    w, h = (int(cells[:, j].max()) + 1 for j in range(2))
    if w * h != n or int(cells.min()) < 0:
        return None
    wp = w + 2
    rm_of = ((cells[:, 1].astype(np.int64) + 1) * wp + cells[:, 0] + 1).astype(np.int32)
    ci_of = np.full(wp * (h + 2), -1, np.int32)
    ci_of[rm_of] = np.arange(n, dtype=np.int32)
    if int((ci_of >= 0).sum()) != n:
        return None  # two waypoints on one cell
    order = np.full(len(ci_of), CLOSED, np.uint8)  # pads stay closed
    if not _codes(ptr, idx, rm_of, ci_of, wp, order):
        return None
    return rm_of, ci_of, order, wp


def lattice_for(codes: tuple[np.ndarray, np.ndarray, np.ndarray, int] | None,
                visits: np.ndarray) -> Lattice:
    """One run's lattice: the shared codes, this run's visited bits and search scratch."""
    if codes is None:
        return no_lattice()
    rm_of, ci_of, order, wp = codes
    cell = order.copy()
    cell[rm_of[visits > 0]] |= VISITED
    size = len(cell)
    return Lattice(rm_of, ci_of, cell, np.zeros(2 * size, np.int32), np.zeros(size, np.int32),
                   np.empty(3 * size, np.int32), wp)


@nb.njit(cache=True, inline="always")
def all_dirs(code):
    """The four directions of a cell's order as one byte (the fourth is 6 minus the rest)."""
    c6 = code & 0x3F
    return c6 | ((6 - (c6 & 3) - ((c6 >> 2) & 3) - (c6 >> 4)) << 6)


@nb.njit(cache=True, inline="always")
def step_offset(d, wp):
    """Direction 0, 1, 2, 3 -> -1, +1, -wp, +wp."""
    return (1 + (d >> 1) * (wp - 1)) * ((d & 1) * 2 - 1)


RESTAMP = 1 << 30  # a base past this starts the values afresh (int32 room for base + d)


@nb.njit(cache=True)
def route_lattice(cell, sab, lab, ci_of, wp, c, p, base, route, queue):
    """``route.route_bfs``'s route, by a search from both ends: c and p are row-major cells
    (c not next to p); the route's waypoints go to ``route`` and their number d is
    returned.  ``base`` must exceed every value of ``sab``: the values written are base to
    base + d, or their negatives, so the next search's base is base + d + 1.

    The single search from c fills a disc of radius d; most long routes are detours round a
    wall to a p two cells away, where two discs of radius d / 2 hold about half the cells.
    Forward from c (``sab[2u]`` = base + the distance da from c) and backward from Q, p's
    visited neighbours (``sab[2u + 1]`` = base + db, the distance to the nearest of Q, and
    in ``lab`` the least index among the cells of Q at that distance), a whole level at a
    time, the smaller frontier first.  When a level meets the other side at forward level la
    and backward level lb, d = la + lb and every shortest route to Q passes a meeting cell at
    la; R[-2] is q, the least label among them (the tie of ``bfs.route_to_sense``).  The
    route is then the lexicographically least shortest path to q, which is the BFS tree path
    of the single search: up to la, cell by cell the first neighbour in index order that lies
    on a shortest path to q (marked back from the meeting cells labelled q); beyond it, the
    first neighbour one step nearer q (db one less, label q)."""
    size = len(cell)
    qa, qb, qm = 0, size, 2 * size  # the queues' and the meeting list's offsets
    sab[2 * c] = base
    queue[qa] = c
    ha, ta = 0, 1
    hb, tb = 0, 0
    dirs = all_dirs(cell[p])
    for j in range(4):
        w = p + step_offset((dirs >> (2 * j)) & 3, wp)
        if cell[w] >= VISITED:
            sab[2 * w + 1] = base
            lab[w] = ci_of[w]
            queue[qb + tb] = w
            tb += 1
    la, lb = 0, 0  # levels expanded on each side
    meets = 0
    while meets == 0 and ha < ta and hb < tb:
        if ta - ha <= tb - hb:
            end = ta
            nxt = base + la + 1
            while ha < end:
                u = queue[qa + ha]
                ha += 1
                dirs = all_dirs(cell[u])
                for j in range(4):
                    w = u + step_offset((dirs >> (2 * j)) & 3, wp)
                    # Branch-free (whether w joins is a coin toss on a cluttered map).
                    sw = sab[2 * w]
                    fresh = (cell[w] >= VISITED) & (sw < base)
                    sab[2 * w] = nxt if fresh else sw
                    queue[qa + ta] = w
                    ta += fresh
                    if fresh & (sab[2 * w + 1] >= base):
                        queue[qm + meets] = w
                        meets += 1
            la += 1
        else:
            end = tb
            nxt = base + lb + 1
            while hb < end:
                u = queue[qb + hb]
                hb += 1
                lu = lab[u]
                dirs = all_dirs(cell[u])
                for j in range(4):
                    w = u + step_offset((dirs >> (2 * j)) & 3, wp)
                    sw = sab[2 * w + 1]
                    vis = cell[w] >= VISITED
                    fresh = vis & (sw < base)
                    lw = lab[w]
                    # the least label among Q's cells at the least distance
                    lab[w] = lu if fresh | (vis & (sw == nxt) & (lu < lw)) else lw
                    sab[2 * w + 1] = nxt if fresh else sw
                    queue[qb + tb] = w
                    tb += fresh
                    if fresh & (sab[2 * w] >= base):
                        queue[qm + meets] = w
                        meets += 1
            lb += 1
    d = la + lb
    q = -1
    for i in range(meets):
        lq = lab[queue[qm + i]]
        q = lq if q < 0 or lq < q else q
    # Mark the cells up to la on a shortest path to q.
    hm, tm = 0, 0
    top = base + la
    for i in range(meets):
        x = queue[qm + i]
        if lab[x] == q and sab[2 * x] == top:
            sab[2 * x] = -top  # negated: on a shortest path to q
            queue[qa + tm] = x
            tm += 1
    while hm < tm:
        x = queue[qa + hm]
        hm += 1
        below = -sab[2 * x] - 1  # the value of the cells one step nearer c
        if below < base:
            continue
        dirs = all_dirs(cell[x])
        for j in range(4):
            y = x + step_offset((dirs >> (2 * j)) & 3, wp)
            if sab[2 * y] == below:
                sab[2 * y] = -below
                queue[qa + tm] = y
                tm += 1
    u = c
    for k in range(1, d + 1):
        dirs = all_dirs(cell[u])
        for j in range(4):
            w = u + step_offset((dirs >> (2 * j)) & 3, wp)
            if k <= la:
                if sab[2 * w] == -(base + k):
                    break
            elif (sab[2 * w + 1] == base + d - k) & (lab[w] == q):
                break
        route[k - 1] = ci_of[w]
        u = w
    return d


@nb.njit(cache=True)
def _reaches(cell, wp, c, q, scratch):
    """Over the rectangle c..q, which visited cells reach q stepping only towards it:
    ``scratch[i * h + j]`` for the cell c + i * sx + j * sy; returns (h, sx, sy)."""
    cx, cy, qx, qy = c % wp, c // wp, q % wp, q // wp
    w, h = abs(qx - cx) + 1, abs(qy - cy) + 1
    sx = 1 if qx > cx else -1
    sy = wp if qy > cy else -wp
    for i in range(w - 1, -1, -1):
        for j in range(h - 1, -1, -1):
            r = np.int32(cell[c + i * sx + j * sy] >= VISITED)
            if r != 0 and (i < w - 1 or j < h - 1):
                on = np.int32(0)
                if i + 1 < w:
                    on = scratch[(i + 1) * h + j]
                if j + 1 < h:
                    on |= scratch[i * h + j + 1]
                r = on
            scratch[i * h + j] = r
    return h, sx, sy


@nb.njit(cache=True)
def route_monotone(cell, ci_of, wp, c, p, route, scratch):
    """``route_lattice``'s route when it is as short as it can be, else -1 (then search).

    A route to a neighbour q of p is at least M = |c - p|_1 - 1 long, and exactly M when q
    is M from c and visited cells lead from c to q stepping only towards q (a monotone path,
    inside the rectangle c..q).  Then d = M, R[-2] is the least-index such q (the tie of
    ``bfs.route_to_sense``), and the route is, cell by cell from c, the first neighbour in
    index order from which q is still monotonically reachable: the lexicographically least
    shortest path, the BFS tree path.  Which cells reach q is one pass over the rectangle
    (``_reaches``), so a curve's long jump across visited cells (Z-order's quadrant to
    quadrant: a rectangle a few cells wide) costs its rectangle, not the disc of radius d
    that the search from both ends sweeps; for M = 1, a look at the (at most two) cells
    next to both.  c must not be next to p."""
    cx, cy, px, py = c % wp, c // wp, p % wp, p // wp
    m = abs(cx - px) + abs(cy - py) - 1
    if m == 1:
        # a cell next to both: R is p's least visited neighbour next to c
        q = -1
        for d in range(4):
            w = p + step_offset(d, wp)
            gap = abs(w - c)
            if (cell[w] >= VISITED) & ((gap == 1) | (gap == wp)):
                cw = ci_of[w]
                q = cw if (q < 0) | (cw < q) else q
        if q >= 0:
            route[0] = q
            return 1
        return -1
    best, bq = -1, -1
    for axis in range(2):  # p's neighbours one step towards c: M from c
        if axis == 0:
            if cx == px:
                continue
            q = p - 1 if cx < px else p + 1
        else:
            if cy == py:
                continue
            q = p - wp if cy < py else p + wp
        if cell[q] < VISITED or (best >= 0 and ci_of[q] > best):
            continue
        _reaches(cell, wp, c, q, scratch)
        if scratch[0] != 0:
            best, bq = ci_of[q], q
    if bq < 0:
        return -1
    h, sx, sy = _reaches(cell, wp, c, bq, scratch)  # (the other's pass may be in scratch)
    w = abs(bq % wp - cx) + 1
    u, i, j = c, 0, 0
    for k in range(m):
        dirs = all_dirs(cell[u])
        for t in range(4):
            off = step_offset((dirs >> (2 * t)) & 3, wp)
            if off == sx and i + 1 < w and scratch[(i + 1) * h + j] != 0:
                i += 1
                break
            if off == sy and j + 1 < h and scratch[i * h + j + 1] != 0:
                j += 1
                break
        u = c + i * sx + j * sy
        route[k] = ci_of[u]
    return m


def astar_scratch(lattice: Lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A team's A* scratch over the lattice (``astar_lattice``): per cell its seen stamp,
    distance, parent and closed stamp, interleaved, and the two buckets."""
    size = len(lattice.cell)
    return (np.zeros(4 * size, np.int32), np.empty(size, np.int32),
            np.empty(size, np.int32))


@nb.njit(cache=True)
def astar_lattice(cell, asd, ci_of, wp, c, p, stamp, route, now, later, slack):
    """``astar.route_astar`` over the lattice, step for step (the same neighbour order, the
    same two buckets, so the same route and ties): c and p are row-major cells; the route's
    waypoints go to ``route``; returns their number (0: c is next to p; -1: none within
    ``slack``).  Seen stamp, distance, parent and closed stamp of a cell are
    ``asd[4u:4u + 4]``, one cache line; whether a step brings a cell nearer p is read off
    its direction, with no coordinate array."""
    dirs = all_dirs(cell[p])
    for j in range(4):
        if p + step_offset((dirs >> (2 * j)) & 3, wp) == c:
            return 0
    px, py = p % wp, p // wp
    asd[4 * c] = stamp
    asd[4 * c + 1] = 0
    f = abs(c % wp - px) + abs(c // wp - py) - 1
    f_max = np.int64(f) + slack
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
        if asd[4 * v + 3] == stamp:
            continue
        asd[4 * v + 3] = stamp
        dv = np.int64(asd[4 * v + 1])
        if dv == f and v != c:  # h(v) = 1
            u = v
            for i in range(dv - 1, -1, -1):
                route[i] = ci_of[u]
                u = asd[4 * u + 2]
            return dv
        dx, dy = px - v % wp, py - v // wp
        # bit d: a step in direction d (-x, +x, -y, +y) brings a cell nearer p
        nearer = (np.int64(dx < 0) | np.int64(dx > 0) << 1 | np.int64(dy < 0) << 2 |
                  np.int64(dy > 0) << 3)
        vdirs = all_dirs(cell[v])
        for j in range(4):
            d = (vdirs >> (2 * j)) & 3
            w = v + step_offset(d, wp)
            if cell[w] < VISITED or asd[4 * w + 3] == stamp:
                continue
            if asd[4 * w] == stamp and asd[4 * w + 1] <= dv + 1:
                continue
            asd[4 * w] = stamp
            asd[4 * w + 1] = dv + 1
            asd[4 * w + 2] = v
            if (nearer >> d) & 1:
                now[n_now] = w
                n_now += 1
            else:
                later[n_later] = w
                n_later += 1

"""The several-agent loop: Algorithm 1 of Wakode & Sinha (Sec. IV-A) for K agents on one
clock, compiled by numba (a Python loop over every agent at every step would put an
iteration-10 run at minutes).  ``sfc_core.planner.agents`` explains the model; this module
is its mechanics.

One call of ``advance`` runs whole clock steps.  A step has five phases:
  1. choose and sense (no time passes): each living agent without a target takes
     p = min(A(V, G) - O) inside its segment among the cells it can reach through V, or
     steals part of another segment; at the cell before p it senses p, and a blocked p
     joins O and the agent chooses again;
  2. each agent names the next cell of its route R;
  3. conflicts are settled: an agent moves only onto a cell that is empty or being left,
     never into a cell another agent takes this step, never swapping; a cycle of agents
     waiting on each other (a head-on meeting is the 2-cycle) hands its jobs round, and an
     agent blocked by one with no target hands it its job, as TSWAP does (Okumura and
     Defago, "Solving simultaneous target assignment and path planning efficiently with
     time-independent execution", ICAPS 2022);
  4. the moves happen; a first visit grows V, the frontier and the union-find of V;
  5. on a map that changes, the movers step (lazily: only those near an agent).

What an agent can reach is the part of V it stands in: a union-find over visited cells,
each root counting the (visited, unknown) neighbour pairs of its part.  A part whose count
is zero can never grow again, so an agent standing in it is finished for good.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from .astar import route_astar
from .codes import NO_TARGET, STANDOFF, EventKind
from .counts import bits_clear, bits_next, bits_set
from .lattice import RESTAMP, VISITED, astar_lattice, route_lattice
from .route import route_bfs


class AgentStatus(IntEnum):
    ACTIVE = 0  # has a target, or waits for one
    FINISHED = 1  # the part of V it stands in has no frontier: nothing can be left for it
    FAILED = 2  # stopped (``--fail``), and taken off the map


class Team(IntEnum):
    """Slots of the loop's int64 scalar state."""

    TIME = 0  # clock steps done
    EVENTS = 1  # events written so far
    DONE = 2  # 1 once no living agent has anything left
    STAMP = 3  # the latest BFS stamp
    RANGES = 4  # high-water mark of the segment table
    FREE = 5  # entries of the free-slot stack of the segment table
    NEED_ROUTE = 6  # > 0: a route this long did not fit the route rows; grow them and resume
    EXCHANGES = 7  # jobs handed over to settle a block
    STEALS = 8  # segments (or parts of them) taken over
    DYNAMIC = 9  # 1: the truth changes with time (a schedule: spans and movers)
    PATIENCE = 10  # steps an agent waits on a blocked route cell before it re-routes
    RETRY = 11  # steps after which a detected cell goes back into the frontier
    RETRIES = 12  # times a cell is retried at most
    QUEUE_HEAD = 13  # the retry queue: detections in time order, read from here
    QUEUE_TAIL = 14
    RETRIED = 15  # cells put back into the frontier
    PENDING = 16  # detections in the retry queue that will go back (tries left)
    MOVERS = 17  # movers on the wheel (``Changes.wheel``): still to be looked at
    MOVER_WAITS = 18  # rows of the movers' wait log written so far


TEAM_SLOTS = len(Team)


class Col(IntEnum):
    """Columns of the per-agent table (one int64 row per agent: one array, so a helper
    call costs one reference count, not fifteen)."""

    CELL = 0  # where it stands
    TARGET = 1  # p, or -1
    ROUTE_POS = 2  # cells of its route walked
    ROUTE_LEN = 3  # cells of its route before p; -1: to be searched
    STATUS = 4  # AgentStatus
    SEGMENT = 5  # its row in the segment table, or -1
    FAIL_AT = 6  # the step it fails at, or -1
    FINISHED_AT = 7
    FAILED_AT = 8
    MOVES = 9
    WAITS = 10
    NEXT = 11  # scratch, phase 2: the cell it wants
    VERDICT = 12  # scratch, phase 3: 0 open, 1 moves, 2 stays, 3 on the stack
    WAITED = 13  # steps waited on the blocked next cell of its route
    REROUTES = 14  # routes searched anew round a blocked cell
    SWEEP = 15  # the last cell back from O it chose: the next is sought from there on


AGENT_COLUMNS = len(Col)


class Seg(IntEnum):
    """Columns of the segment table: contiguous index ranges of the curve and their owners."""

    FIRST = 0  # -1: a free row
    LAST = 1
    OWNER = 2  # the agent holding it, or -1
    FREE = 3  # (a stack, not a field of the row) rows free for reuse


class Ev(IntEnum):
    """Columns of the event table."""

    TIME = 0  # the clock when it happened (a move: the step it ends)
    AGENT = 1
    KIND = 2  # EventKind
    CELL = 3
    SOURCE = 4
    TARGET = 5


EVENT_COLUMNS = len(Ev)


class Known(NamedTuple):
    """What the agents share: the truth they sense and what they know of it."""

    blocked: np.ndarray  # (n,) bool: the truth
    visits: np.ndarray  # (n,) int32: V is visits > 0
    detected: np.ndarray  # (n,) bool: O
    frontier: np.ndarray  # bit tree of A(V, G) - O (``counts.bit_tree``)
    levels: np.ndarray  # its levels' offsets
    again: np.ndarray  # bit tree (same levels) of the cells back from O: chosen after the rest
    unknown: np.ndarray  # per block of BLOCK cells, how many are neither visited nor detected
    part: np.ndarray  # (n,) int32: union-find parent over V
    part_size: np.ndarray  # (n,) int32: at a root, its cells (the smaller part links under)
    open_pairs: np.ndarray  # (n,) int32: at a root, its (visited, unknown) neighbour pairs
    occupant: np.ndarray  # (n,) int32: the agent on a cell, or -1
    claimed: np.ndarray  # (n,) int64: the step a cell was last claimed for a move
    movers_on: np.ndarray  # (n,) int32: movers on a cell now


class Changes(NamedTuple):
    """The truth's changes with time (``sfc_core.map.dynamic.Schedule``) and what the loop
    keeps of them: where each mover is, and when each cell was detected."""

    span_ptr: np.ndarray  # (n + 1,) int32: cell v blocked in [from, until) for its spans
    span_from: np.ndarray  # (m,) int64
    span_until: np.ndarray  # (m,) int64
    walk_ptr: np.ndarray  # (M + 1,) int32: mover j walks walk_cells[walk_ptr[j]:...]
    walk_cells: np.ndarray  # (L,) int32
    walk_start: np.ndarray  # (M,) int64
    walk_loop: np.ndarray  # (M,) bool
    walk_box: np.ndarray  # (L // BOX + M + 1, 6) int32: x min, x max, y min, y max, z min,
    # z max of each stretch of BOX steps of a walk (``walk_boxes``; z is 0 in 2D)
    mover_box: np.ndarray  # (M, 7) int32: a mover's current row of walk_box and its stretch
    # (-1: none yet), kept hot: walk_box read at random missed
    mover_cell: np.ndarray  # (M,) int32: where a tracked mover is (in movers_on); -1: not
    mover_delay: np.ndarray  # (M,) int64: steps it has waited for agents so far
    wheel: np.ndarray  # (WHEEL,) int32: the first mover to look at at step s (slot s mod
    # WHEEL), -1: none; a timing wheel, O(1) a look (a binary heap's pop and push took a
    # sixth of the movers' time)
    wheel_next: np.ndarray  # (M,) int32: the next mover in its slot, -1: the last
    detected_at: np.ndarray  # (n,) int64
    tries: np.ndarray  # (n,) int32: times a cell was detected
    queue: np.ndarray  # int64: the retry queue, (step << 32 | cell) in time order
    rerouted: np.ndarray  # (n,) int32: re-routes towards p since p was last chosen or given up
    wanted: np.ndarray  # (n,) int64: the step at which a mover, yielding, wants this cell
    # (kept by the target, not the agent: a job handed over keeps its count)


BLOCK = 1024  # the unknown cells are counted per block: one increment a visit, and a steal
NEAR = 2  # a lone agent's targets farther than this (Manhattan) are routed by A*
TRACK = 3  # movers this near an agent (Manhattan) are simulated step by step
NEVER = 1 << 40
WHEEL = 1024  # slots of the timing wheel: a mover is looked at again within WHEEL - 1 steps
DETOUR = 64  # a re-route this much longer than the Manhattan distance is given up
BOX = 256  # steps of a walk per box of ``Changes.walk_box``
CELL_BITS = (1 << 32) - 1  # a retry-queue entry is (detected at) << 32 | cell
# (rare) reads O(n / BLOCK + BLOCK) to count a segment's


@nb.njit(cache=True)
def count_unknown(lo, hi, unknown, visits, detected):
    """How many cells of lo..hi are neither visited nor detected."""
    total = 0
    a, b = lo // BLOCK, hi // BLOCK
    if a == b:
        for v in range(lo, hi + 1):
            total += visits[v] == 0 and not detected[v]
        return total
    for v in range(lo, (a + 1) * BLOCK):
        total += visits[v] == 0 and not detected[v]
    for blk in range(a + 1, b):
        total += unknown[blk]
    for v in range(b * BLOCK, hi + 1):
        total += visits[v] == 0 and not detected[v]
    return total


@nb.njit(cache=True)
def first_unknown(lo, unknown, visits, detected):
    """The least cell at or after lo that is neither visited nor detected, or -1."""
    n = len(visits)
    v = lo
    while v < n:
        if v % BLOCK == 0 and unknown[v // BLOCK] == 0:
            v += BLOCK
            continue
        if visits[v] == 0 and not detected[v]:
            return v
        v += 1
    return -1


class Lattice(NamedTuple):
    """What the A* route search of a team needs (``astar``): cell coordinates and scratch."""

    xs: np.ndarray  # (n,) int32
    ys: np.ndarray  # (n,) int32
    zs: np.ndarray  # (n,) int32: the layer on voxels, zeros on a 2D curve
    closed: np.ndarray  # (n,) int32 stamps
    now: np.ndarray  # (n,) int32: A*'s bucket of the least f
    later: np.ndarray  # (n,) int32: and of f + 2
    axis: np.ndarray  # (nnz,) int8: each CSR entry's step (``astar.step_axes``)
    # On a full 2D lattice (``grid.width`` > 0) the routes are searched row-major instead
    # (``kernels.lattice``: the same routes): the grid, and A*'s scratch over it.
    grid: Any
    asd: np.ndarray  # (4P,) int32
    rm_now: np.ndarray  # (P,) int32
    rm_later: np.ndarray  # (P,) int32


@nb.njit(cache=True)
def find(part, v):
    root = v
    while part[root] != root:
        root = part[root]
    while part[v] != root:  # path compression
        up = part[v]
        part[v] = root
        v = up
    return root


@nb.njit(cache=True)
def mark_visited(p, ptr, idx, visits, detected, frontier, levels, again, unknown, part, size,
                 pairs):
    """p's first visit: it leaves the frontier, its unknown neighbours join it, and its part
    of V merges with its visited neighbours'."""
    bits_clear(frontier, levels, p)
    bits_clear(again, levels, p)
    unknown[p // BLOCK] -= 1
    part[p] = p
    size[p] = 1
    pairs[p] = 0
    for k in range(ptr[p], ptr[p + 1]):
        w = idx[k]
        if visits[w] == 0 and not detected[w]:
            pairs[p] += 1
            bits_set(frontier, levels, w)
    for k in range(ptr[p], ptr[p + 1]):
        w = idx[k]
        if visits[w] > 0:
            rw = find(part, w)
            pairs[rw] -= 1  # the pair (w, p) is closed now
            rp = find(part, p)
            if rw != rp:
                if size[rw] > size[rp]:
                    rw, rp = rp, rw
                part[rw] = rp
                size[rp] += size[rw]
                pairs[rp] += pairs[rw]


@nb.njit(cache=True)
def mark_detected(p, ptr, idx, visits, detected, frontier, levels, again, unknown, part,
                  pairs):
    detected[p] = True
    bits_clear(frontier, levels, p)
    bits_clear(again, levels, p)
    unknown[p // BLOCK] -= 1
    for k in range(ptr[p], ptr[p + 1]):
        w = idx[k]
        if visits[w] > 0:
            pairs[find(part, w)] -= 1


@nb.njit(cache=True)
def blocked_now(v, t, blocked, movers_on, span_ptr, span_from, span_until):
    """The truth at step t: blocked for good, a mover on it, or inside one of its spans.
    (Arrays one by one: a tuple of fifteen passed per call cost a reference count each,
    three times the planner's time on a changing map.)"""
    if blocked[v] or movers_on[v] > 0:
        return True
    for s in range(span_ptr[v], span_ptr[v + 1]):
        if span_from[s] <= t < span_until[s]:
            return True
    return False


@nb.njit(cache=True)
def undetect(p, ptr, idx, visits, detected, frontier, levels, unknown, part, pairs):
    """p leaves O: unknown again, and in the frontier if it borders V."""
    detected[p] = False
    unknown[p // BLOCK] += 1
    for k in range(ptr[p], ptr[p + 1]):
        w = idx[k]
        if visits[w] > 0:
            pairs[find(part, w)] += 1
            bits_set(frontier, levels, p)


@nb.njit(cache=True)
def release_retries(t, ptr, idx, visits, detected, again, levels, unknown, part, pairs, queue,
                    detected_at, tries, st, ev):
    """Put back into the frontier (its ``again`` part, chosen after the rest) the detections
    older than the retry time, each cell at most ``RETRIES`` times."""
    while st[Team.QUEUE_HEAD] < st[Team.QUEUE_TAIL]:
        entry = queue[st[Team.QUEUE_HEAD]]
        p, at = entry & CELL_BITS, entry >> 32
        if at + st[Team.RETRY] > t:
            break
        st[Team.QUEUE_HEAD] += 1
        if detected[p] and detected_at[p] == at and tries[p] <= st[Team.RETRIES]:
            st[Team.PENDING] -= 1
            undetect(p, ptr, idx, visits, detected, again, levels, unknown, part, pairs)
            emit(ev, st, t, -1, EventKind.RETRY, p, p, p)
            st[Team.RETRIED] += 1


@nb.njit(cache=True)
def walk_place(a, count, loop):
    """The place in its walk of a mover that has made ``a`` >= 1 advances."""
    return (a - 1) % count if loop else min(a - 1, count - 1)


@nb.njit(cache=True, inline="always")
def wheel_put(wheel, wheel_next, j, tick, wake):
    """Mover j is looked at again at step ``wake`` (> tick), or sooner: a look too early
    only costs a look."""
    slot = min(wake, tick + WHEEL - 1) & (WHEEL - 1)
    wheel_next[j] = wheel[slot]
    wheel[slot] = j


def walk_boxes(walk_ptr: np.ndarray, walk_cells: np.ndarray, xs: np.ndarray,
               ys: np.ndarray, zs: np.ndarray) -> np.ndarray:
    """``Changes.walk_box``: the bounding box of every stretch of ``BOX`` steps of every walk,
    mover j's from row walk_ptr[j] // BOX + j on (room for its partial stretches at both
    ends).  On voxels the box has its layers too: a box of x and y alone put a mover a few
    layers off at distance 0, and it was looked at every step (a quarter of a run with 20
    movers at iteration 5; issue 26)."""
    m = len(walk_ptr) - 1
    boxes = np.zeros((int(walk_ptr[-1]) // BOX + m + 1, 6), np.int32)
    for j in range(m):
        first, last = int(walk_ptr[j]), int(walk_ptr[j + 1])
        if last == first:
            continue
        cells = walk_cells[first:last]
        pad = (-len(cells)) % BOX
        cells = np.concatenate([cells, np.full(pad, cells[-1], cells.dtype)]).reshape(-1, BOX)
        x, y, z = xs[cells], ys[cells], zs[cells]
        row = first // BOX + j
        boxes[row: row + len(cells)] = np.stack([x.min(1), x.max(1), y.min(1), y.max(1),
                                                 z.min(1), z.max(1)], 1)
    return boxes


@nb.njit(cache=True)
def note_detection(p, t, detected_at, tries, queue, st):
    detected_at[p] = t
    tries[p] += 1
    queue[st[Team.QUEUE_TAIL]] = (t << 32) | p
    st[Team.QUEUE_TAIL] += 1
    if tries[p] <= st[Team.RETRIES]:
        st[Team.PENDING] += 1


@nb.njit(cache=True)
def least_reachable(lo, hi, root, ptr, idx, visits, frontier, levels, part):
    """The least cell of A(V, G) - O in lo..hi next to the part of V rooted at ``root``."""
    x = lo
    while x <= hi:
        v = bits_next(frontier, levels, x)
        if v < 0 or v > hi:
            return -1
        for k in range(ptr[v], ptr[v + 1]):
            w = idx[k]
            if visits[w] > 0 and find(part, w) == root:
                return v
        x = v + 1
    return -1


@nb.njit(cache=True, inline="always")
def first_set(bits, levels, lo, hi):
    """The least cell of lo..hi in a bit tree, or -1."""
    v = bits_next(bits, levels, lo)
    return v if v <= hi else -1


@nb.njit(cache=True)
def new_row(segs, st):
    if st[Team.FREE] > 0:
        st[Team.FREE] -= 1
        return segs[st[Team.FREE], Seg.FREE]
    r = st[Team.RANGES]
    st[Team.RANGES] += 1
    return r


@nb.njit(cache=True)
def release(segs, st, r):
    """Nobody holds row r now.  It merges with a neighbouring row nobody holds, so the table
    keeps at most one such row between two held ones and a steal reads O(K) rows."""
    segs[r, Seg.OWNER] = -1
    for other in range(st[Team.RANGES]):
        if other == r or segs[other, Seg.FIRST] < 0 or segs[other, Seg.OWNER] >= 0:
            continue
        if segs[other, Seg.LAST] + 1 == segs[r, Seg.FIRST] or \
                segs[r, Seg.LAST] + 1 == segs[other, Seg.FIRST]:
            segs[r, Seg.FIRST] = min(segs[r, Seg.FIRST], segs[other, Seg.FIRST])
            segs[r, Seg.LAST] = max(segs[r, Seg.LAST], segs[other, Seg.LAST])
            segs[other, Seg.FIRST] = -1
            segs[st[Team.FREE], Seg.FREE] = other
            st[Team.FREE] += 1


@nb.njit(cache=True)
def take(team, segs, i, r):
    """Agent i holds segment row r; its holder (if any) holds nothing now."""
    j = segs[r, Seg.OWNER]
    if j >= 0:
        team[j, Col.SEGMENT] = -1
    segs[r, Seg.OWNER] = i
    team[i, Col.SEGMENT] = r


@nb.njit(cache=True)
def steal(i, root, ptr, idx, visits, detected, frontier, levels, unknown, part, team, segs,
          st):
    """Agent i's segment has nothing it can reach: take over the rest of the segment with the
    most unknown cells among those with a cell it can reach, splitting that rest at its
    midpoint when an active agent holds it.  Returns the new target, or -1."""
    best, best_unknown, best_q = -1, 0, -1
    for r in range(st[Team.RANGES]):
        lo, hi, j = segs[r, Seg.FIRST], segs[r, Seg.LAST], segs[r, Seg.OWNER]
        if lo < 0 or r == team[i, Col.SEGMENT]:
            continue
        left = count_unknown(lo, hi, unknown, visits, detected)
        if left <= best_unknown:
            continue
        q = least_reachable(lo, hi, root, ptr, idx, visits, frontier, levels, part)
        if q < 0:
            continue
        if j >= 0 and team[j, Col.STATUS] == AgentStatus.ACTIVE and q == team[j, Col.TARGET]:
            # that is j's p; the next one
            q = least_reachable(q + 1, hi, root, ptr, idx, visits, frontier, levels, part)
            if q < 0:
                continue
        best, best_unknown, best_q = r, left, q
    if best < 0:
        return -1
    r, q = best, best_q
    j = segs[r, Seg.OWNER]
    lo, hi = segs[r, Seg.FIRST], segs[r, Seg.LAST]
    old = team[i, Col.SEGMENT]
    if j < 0 or team[j, Col.STATUS] != AgentStatus.ACTIVE:
        take(team, segs, i, r)
    else:
        pj = team[j, Col.TARGET]
        mid = (first_unknown(lo, unknown, visits, detected) + hi) // 2  # the rest's midpoint
        m = max(mid, pj)  # the holder keeps its p
        upper = least_reachable(m + 1, hi, root, ptr, idx, visits, frontier, levels, part) \
            if m < hi else -1
        if upper >= 0:  # the thief takes the upper half
            s = new_row(segs, st)
            segs[s, Seg.FIRST], segs[s, Seg.LAST], segs[s, Seg.OWNER] = m + 1, hi, i
            segs[r, Seg.LAST] = m
            team[i, Col.SEGMENT] = s
            q = upper
        elif pj < 0 or q > pj:  # nothing it can reach there: it takes from q up
            m = q - 1
            if m < lo:
                take(team, segs, i, r)
            else:
                s = new_row(segs, st)
                segs[s, Seg.FIRST], segs[s, Seg.LAST], segs[s, Seg.OWNER] = m + 1, hi, i
                segs[r, Seg.LAST] = m
                team[i, Col.SEGMENT] = s
        else:  # q < pj: the thief takes the lower part
            m = max(min(mid, pj - 1), q)
            s = new_row(segs, st)
            segs[s, Seg.FIRST], segs[s, Seg.LAST], segs[s, Seg.OWNER] = lo, m, i
            segs[r, Seg.FIRST] = m + 1
            team[i, Col.SEGMENT] = s
    if old >= 0:
        release(segs, st, old)
    st[Team.STEALS] += 1
    return q


@nb.njit(cache=True)
def hand_over(a, b, team, segs):
    """Agent a takes agent b's job (target and segment); its route is searched anew."""
    team[a, Col.TARGET] = team[b, Col.TARGET]
    team[a, Col.SEGMENT] = team[b, Col.SEGMENT]
    team[a, Col.ROUTE_LEN] = -1
    if team[a, Col.SEGMENT] >= 0:
        segs[team[a, Col.SEGMENT], Seg.OWNER] = a


@nb.njit(cache=True)
def emit(ev, st, t, agent, kind, cell, source, target):
    e = st[Team.EVENTS]
    ev[e, Ev.TIME] = t
    ev[e, Ev.AGENT] = agent
    ev[e, Ev.KIND] = kind
    ev[e, Ev.CELL] = cell
    ev[e, Ev.SOURCE] = source
    ev[e, Ev.TARGET] = target
    st[Team.EVENTS] = e + 1


@nb.njit(cache=True)
def settle(i, team, stack, segs, occupant, claimed, st, tick):
    """Phase 3 for agent i, whose next cell is taken: follow the chain of agents each
    waiting on the next one's cell, then decide the whole chain."""
    top = 1
    stack[0] = i
    team[i, Col.VERDICT] = 3
    outcome = 2
    while True:
        a = stack[top - 1]
        u = team[a, Col.NEXT]
        j = occupant[u]
        if j < 0:
            outcome = 1 if claimed[u] != tick else 2
            break
        vj = team[j, Col.VERDICT]
        if vj == 0:
            team[j, Col.VERDICT] = 3
            stack[top] = j
            top += 1
            continue
        if vj == 3:  # a cycle from j to a: hand the jobs round it
            at = 0
            while stack[at] != j:
                at += 1
            held_t, held_s = team[j, Col.TARGET], team[j, Col.SEGMENT]
            for x in range(at, top - 1):
                hand_over(stack[x], stack[x + 1], team, segs)
            team[a, Col.TARGET] = held_t
            team[a, Col.SEGMENT] = held_s
            team[a, Col.ROUTE_LEN] = -1
            if held_s >= 0:
                segs[held_s, Seg.OWNER] = a
            for x in range(at, top):
                team[stack[x], Col.VERDICT] = 2
            top = at
            st[Team.EXCHANGES] += 1
            outcome = 2
            break
        if vj == 1:
            outcome = 1 if claimed[u] != tick and team[j, Col.NEXT] != team[a, Col.CELL] else 2
            break
        # j stands still: if it has no target, it takes a's job (it is one cell nearer)
        if team[j, Col.STATUS] == AgentStatus.ACTIVE and team[j, Col.TARGET] < 0:
            held_s = team[j, Col.SEGMENT]
            hand_over(j, a, team, segs)
            team[a, Col.TARGET] = NO_TARGET
            team[a, Col.SEGMENT] = held_s
            if held_s >= 0:
                segs[held_s, Seg.OWNER] = a
            st[Team.EXCHANGES] += 1
        outcome = 2
        break
    # unwind: each agent waits on the cell of the one above it on the stack
    for x in range(top - 1, -1, -1):
        a = stack[x]
        if x < top - 1:
            above = stack[x + 1]
            outcome = 1 if (team[above, Col.VERDICT] == 1
                            and claimed[team[above, Col.CELL]] != tick) else 2
        team[a, Col.VERDICT] = outcome
        if outcome == 1:
            claimed[team[a, Col.NEXT]] = tick


@nb.njit(cache=True)
def standoff(c, t, ptr, idx, blocked, ch):
    """Whether an agent on c can never move again: each neighbour of c is a static
    obstacle or holds a mover that never leaves while the agent stays, because its next cell
    is c (movers yield to agents) or its walk has ended there.  By induction the agent stays
    for good, and so do those movers."""
    for e in range(ptr[c], ptr[c + 1]):
        u = idx[e]
        if blocked[u]:
            continue
        held = False
        for j in range(len(ch.mover_cell)):
            if ch.mover_cell[j] != u:
                continue
            first, count = ch.walk_ptr[j], ch.walk_ptr[j + 1] - ch.walk_ptr[j]
            a = t + 2 - ch.walk_start[j] - ch.mover_delay[j]  # its advances by step t + 1
            w = ch.walk_cells[first + walk_place(a, count, ch.walk_loop[j])]
            if w == c or (w == u and not ch.walk_loop[j] and a >= count):
                held = True
                break
        if not held:
            return False
    return True


@nb.njit(cache=True)
def wait_or_reroute(i, u, t, ptr, idx, axis, visits, xs, ys, zs, team, routes, search, closed,
                    now, later, ch, st, ev, detected, frontier, levels, again, unknown, part,
                    pairs, blocked, movers_on):
    """Agent i's next route cell u is blocked now: it waits, up to its patience; then it
    searches a route round u and the movers (A*, with them closed beforehand).  No route, or
    more than ``RETRIES`` + 1 re-routes towards p: it gives p up until p's retry (p joins O
    as deferred), and if it is in a standoff (``standoff``) it is finished.  Returns the
    cell it steps to, or its own cell to wait."""
    c, p = team[i, Col.CELL], team[i, Col.TARGET]
    team[i, Col.WAITED] += 1
    if team[i, Col.WAITED] <= st[Team.PATIENCE]:
        emit(ev, st, t, i, EventKind.WAIT, u, c, p)
        return c
    team[i, Col.WAITED] = 0
    team[i, Col.REROUTES] += 1
    st[Team.STAMP] += 1
    stamp = st[Team.STAMP]
    closed[u] = stamp
    for j in range(len(ch.mover_cell)):  # the movers near it (the tracked ones)
        if ch.mover_cell[j] >= 0:
            closed[ch.mover_cell[j]] = stamp
    closed[c] = 0
    rl = route_astar(ptr, idx, axis, visits, xs, ys, zs, c, p, stamp, search.route,
                     search.seen, search.parent, search.dist, closed, now, later, DETOUR)
    ch.rerouted[p] += 1
    if rl < 0 or rl > routes.shape[1] or ch.rerouted[p] > st[Team.RETRIES] + 1:
        ch.rerouted[p] = 0
        emit(ev, st, t, i, EventKind.REROUTE, -1, c, p)
        mark_detected(p, ptr, idx, visits, detected, frontier, levels, again, unknown, part,
                      pairs)
        note_detection(p, t, ch.detected_at, ch.tries, ch.queue, st)
        team[i, Col.TARGET] = NO_TARGET
        if standoff(c, t, ptr, idx, blocked, ch):
            # every target left would be given up in turn, a patience apart, for ever
            team[i, Col.STATUS] = AgentStatus.FINISHED
            team[i, Col.FINISHED_AT] = t
            emit(ev, st, t, i, EventKind.FINISH, c, c, STANDOFF)
        return c
    emit(ev, st, t, i, EventKind.REROUTE, u, c, p)
    routes[i, :rl] = search.route[:rl]
    team[i, Col.ROUTE_LEN] = rl
    team[i, Col.ROUTE_POS] = 0
    if rl == 0 or blocked_now(search.route[0], t, blocked, movers_on, ch.span_ptr,
                              ch.span_from, ch.span_until):
        return c  # p is sensed first (next step), and a blocked cell is never entered
    return search.route[0]


@nb.njit(cache=True)
def advance_team(ptr, idx, known, lattice, changes, team, routes, stack, segs, search, st,
                 max_steps, ev, positions, mover_waits, room_per_step):
    """Run up to ``max_steps`` clock steps (fewer when the event or position buffers, whose
    room the caller checks, run short, or a route needs longer rows); return steps done."""
    k = team.shape[0]
    blocked, visits, detected = known.blocked, known.visits, known.detected
    frontier, unknown, part, pairs = (known.frontier, known.unknown, known.part,
                                      known.open_pairs)
    size, levels, again = known.part_size, known.levels, known.again
    occupant, claimed = known.occupant, known.claimed
    route, seen, parent, dist, queue = (search.route, search.seen, search.parent, search.dist,
                                        search.queue)
    xs, ys, closed = lattice.xs, lattice.ys, lattice.closed
    zs = lattice.zs
    now, later, axis = lattice.now, lattice.later, lattice.axis
    grid, asd, rm_now, rm_later = lattice.grid, lattice.asd, lattice.rm_now, lattice.rm_later
    rm_of, l_ci, l_cell, l_sab, l_lab, l_queue, l_wp = (
        grid.rm_of, grid.ci_of, grid.cell, grid.sab, grid.lab, grid.queue, grid.width)
    ch, movers_on = changes, known.movers_on
    span_ptr, span_from, span_until = ch.span_ptr, ch.span_from, ch.span_until
    retry_queue, detected_at, tries, wanted = ch.queue, ch.detected_at, ch.tries, ch.wanted
    walk_ptr, walk_cells, walk_start, walk_loop = (ch.walk_ptr, ch.walk_cells, ch.walk_start,
                                                   ch.walk_loop)
    walk_box, mover_box, mover_cell = ch.walk_box, ch.mover_box, ch.mover_cell
    mover_delay, wheel, wheel_next = ch.mover_delay, ch.wheel, ch.wheel_next
    dynamic = st[Team.DYNAMIC] == 1
    done = 0
    while done < max_steps and st[Team.DONE] == 0:
        t = st[Team.TIME]
        pending = st[Team.QUEUE_TAIL] - st[Team.QUEUE_HEAD]  # retries can come all at once
        if st[Team.EVENTS] + room_per_step + pending > ev.shape[0] or \
                t + 1 >= positions.shape[0] or \
                st[Team.MOVER_WAITS] + len(mover_cell) > mover_waits.shape[0]:
            break
        head = st[Team.QUEUE_HEAD]
        if dynamic and head < st[Team.QUEUE_TAIL] and \
                (retry_queue[head] >> 32) + st[Team.RETRY] <= t:  # some are due
            release_retries(t, ptr, idx, visits, detected, again, levels, unknown, part,
                            pairs, retry_queue, detected_at, tries, st, ev)
        for i in range(k):
            if team[i, Col.STATUS] == AgentStatus.ACTIVE and team[i, Col.FAIL_AT] == t:
                team[i, Col.STATUS] = AgentStatus.FAILED
                team[i, Col.FAILED_AT] = t
                occupant[team[i, Col.CELL]] = -1
                if team[i, Col.SEGMENT] >= 0:
                    release(segs, st, team[i, Col.SEGMENT])
                team[i, Col.SEGMENT] = -1
                team[i, Col.TARGET] = NO_TARGET
        # 1. choose and sense (no time passes)
        alive = False
        for i in range(k):
            while team[i, Col.STATUS] == AgentStatus.ACTIVE:
                c = team[i, Col.CELL]
                if team[i, Col.TARGET] < 0:
                    root = find(part, c)
                    r = team[i, Col.SEGMENT]
                    p = -1
                    # A lone agent's V is one part, so the whole frontier is in its reach: no
                    # look for a neighbour in its part (which cost a third of its run), and
                    # it holds the only segment, so it has nothing to steal.
                    if r >= 0 and k == 1:
                        p = first_set(frontier, levels, segs[r, Seg.FIRST], segs[r, Seg.LAST])
                    elif r >= 0:
                        p = least_reachable(segs[r, Seg.FIRST], segs[r, Seg.LAST], root, ptr,
                                            idx, visits, frontier, levels, part)
                    if p < 0 and k > 1 and bits_next(frontier, levels, 0) >= 0:
                        p = steal(i, root, ptr, idx, visits, detected, frontier, levels, unknown,
                                  part, team, segs, st)
                    if p < 0 and dynamic:  # the cells back from O, once nothing fresh is left
                        if r >= 0:
                            # in one sweep along the curve from the last such choice, then
                            # round again: least-first would run back for every cell let
                            # back behind it, a retry time after the last
                            lo, hi = segs[r, Seg.FIRST], segs[r, Seg.LAST]
                            sweep = team[i, Col.SWEEP]
                            if lo < sweep <= hi:
                                p = first_set(again, levels, sweep, hi) if k == 1 else \
                                    least_reachable(sweep, hi, root, ptr, idx, visits, again,
                                                    levels, part)
                            if p < 0:
                                p = first_set(again, levels, lo, hi) if k == 1 else \
                                    least_reachable(lo, hi, root, ptr, idx, visits, again,
                                                    levels, part)
                            if p >= 0:
                                team[i, Col.SWEEP] = p
                        if p < 0 and k > 1 and bits_next(again, levels, 0) >= 0:
                            p = steal(i, root, ptr, idx, visits, detected, again, levels,
                                      unknown, part, team, segs, st)
                    if p < 0:
                        # Nothing else to choose: on a map that changes, it waits for the next
                        # retry, never sensing a cell twice in one instant (sensing takes no
                        # time: an at-once retry would spend every retry on the same truth).
                        if pairs[root] == 0 and st[Team.PENDING] == 0:
                            # its part of V is closed: finished for good
                            team[i, Col.STATUS] = AgentStatus.FINISHED
                            team[i, Col.FINISHED_AT] = t
                            emit(ev, st, t, i, EventKind.FINISH, c, c, NO_TARGET)
                        break
                    team[i, Col.TARGET] = p
                    team[i, Col.ROUTE_LEN] = -1
                p = team[i, Col.TARGET]
                if team[i, Col.ROUTE_LEN] < 0:
                    if st[Team.STAMP] > RESTAMP:  # (never: ~ the moves, far below)
                        seen[:] = 0
                        closed[:] = 0
                        l_sab[:] = 0
                        asd[:] = 0
                        st[Team.STAMP] = 0
                    st[Team.STAMP] += 1
                    # One agent: the paper's run, ties and all (BFS).  On a changing map,
                    # where the run is its own anyway, a far target (a retry, typically) is
                    # routed by A*: BFS's search grows with the square of the distance.
                    adjacent = False
                    for e in range(ptr[p], ptr[p + 1]):
                        if idx[e] == c:
                            adjacent = True
                            break
                    if adjacent:
                        rl = 0
                    elif k == 1 and not (dynamic and abs(xs[c] - xs[p]) + abs(ys[c] - ys[p]) >
                                       NEAR):
                        # (route_bfs: route_to_sense's answer, branch-free; issue 27)
                        if l_wp > 0:
                            rl = route_lattice(l_cell, l_sab, l_lab, l_ci, l_wp, rm_of[c],
                                               rm_of[p], st[Team.STAMP], route, l_queue)
                            st[Team.STAMP] += rl  # it wrote stamp .. stamp + rl
                        else:
                            rl = route_bfs(ptr, idx, visits, c, p, st[Team.STAMP], route=route,
                                           seen=seen, parent=parent, queue=queue)
                    elif l_wp > 0:
                        rl = astar_lattice(l_cell, asd, l_ci, l_wp, rm_of[c], rm_of[p],
                                           st[Team.STAMP], route, rm_now, rm_later, NEVER)
                    else:
                        rl = route_astar(ptr, idx, axis, visits, xs, ys, zs, c, p,
                                         st[Team.STAMP], route, seen, parent, dist, closed, now,
                                         later, NEVER)
                    if rl < 0:  # cannot happen: targets are chosen reachable and jobs are
                        team[i, Col.TARGET] = NO_TARGET  # handed between neighbours
                        break
                    if rl > routes.shape[1]:
                        st[Team.NEED_ROUTE] = rl
                        return done
                    routes[i, :rl] = route[:rl]
                    team[i, Col.ROUTE_LEN] = rl
                    team[i, Col.ROUTE_POS] = 0
                if team[i, Col.ROUTE_POS] == team[i, Col.ROUTE_LEN] and (
                        blocked[p] or (dynamic and (movers_on[p] > 0 or (
                            span_ptr[p] < span_ptr[p + 1] and blocked_now(
                                p, t, blocked, movers_on, span_ptr, span_from,
                                span_until))))):
                    mark_detected(p, ptr, idx, visits, detected, frontier, levels, again,
                                  unknown, part, pairs)
                    emit(ev, st, t, i, EventKind.DETECT, p, c, p)
                    team[i, Col.TARGET] = NO_TARGET
                    if dynamic:
                        note_detection(p, t, detected_at, tries, retry_queue, st)
                    continue
                break
            if team[i, Col.STATUS] == AgentStatus.ACTIVE:
                alive = True
        if not alive:
            st[Team.DONE] = 1
            break
        # 2. the next cells
        tick = t + 1
        for i in range(k):
            team[i, Col.VERDICT] = 0
            if team[i, Col.STATUS] != AgentStatus.ACTIVE or team[i, Col.TARGET] < 0:
                team[i, Col.NEXT] = team[i, Col.CELL]
                team[i, Col.VERDICT] = 2
                if dynamic and team[i, Col.STATUS] == AgentStatus.ACTIVE and \
                        wanted[team[i, Col.CELL]] == t:
                    # an idle agent a mover waits on steps aside (else the mover, which
                    # always yields, and the agent, waiting for a retry, wait for ever)
                    c = team[i, Col.CELL]
                    for e in range(ptr[c], ptr[c + 1]):
                        u = idx[e]
                        if visits[u] > 0 and occupant[u] < 0 and claimed[u] != tick and \
                                not blocked_now(u, t, blocked, movers_on, span_ptr,
                                                span_from, span_until):
                            team[i, Col.NEXT] = u
                            team[i, Col.VERDICT] = 0
                            break
            elif team[i, Col.ROUTE_POS] < team[i, Col.ROUTE_LEN]:
                u = routes[i, team[i, Col.ROUTE_POS]]
                if dynamic and (blocked[u] or movers_on[u] > 0 or (
                        span_ptr[u] < span_ptr[u + 1] and blocked_now(
                            u, t, blocked, movers_on, span_ptr, span_from, span_until))):
                    u = wait_or_reroute(i, u, t, ptr, idx, axis, visits, xs, ys, zs, team, routes,
                                        search,
                                        closed, now, later, ch, st, ev, detected, frontier,
                                        levels, again, unknown, part, pairs, blocked,
                                        movers_on)
                else:
                    team[i, Col.WAITED] = 0
                team[i, Col.NEXT] = u
                if u == team[i, Col.CELL]:
                    team[i, Col.VERDICT] = 2
            else:
                team[i, Col.NEXT] = team[i, Col.TARGET]
        # 3. settle: a free, unclaimed cell is taken at once; anything else follows the chain
        for i in range(k):
            if team[i, Col.VERDICT] == 0:
                u = team[i, Col.NEXT]
                if occupant[u] < 0 and claimed[u] != tick:
                    team[i, Col.VERDICT] = 1
                    claimed[u] = tick
                else:
                    settle(i, team, stack, segs, occupant, claimed, st, tick)
        # 4. move
        for i in range(k):
            if team[i, Col.VERDICT] == 1:
                occupant[team[i, Col.CELL]] = -1
        for i in range(k):
            if team[i, Col.VERDICT] == 1:
                u, c = team[i, Col.NEXT], team[i, Col.CELL]
                occupant[u] = i
                team[i, Col.CELL] = u
                team[i, Col.MOVES] += 1
                visits[u] += 1
                if l_wp > 0:
                    l_cell[rm_of[u]] |= VISITED
                if team[i, Col.TARGET] < 0:  # stepping aside for a mover
                    emit(ev, st, tick, i, EventKind.MOVE, u, c, NO_TARGET)
                elif team[i, Col.ROUTE_POS] < team[i, Col.ROUTE_LEN]:
                    team[i, Col.ROUTE_POS] += 1
                    emit(ev, st, tick, i, EventKind.MOVE, u, c, team[i, Col.TARGET])
                else:
                    mark_visited(u, ptr, idx, visits, detected, frontier, levels, again,
                                 unknown, part, size, pairs)
                    emit(ev, st, tick, i, EventKind.VISIT, u, c, u)
                    team[i, Col.TARGET] = NO_TARGET
            elif team[i, Col.STATUS] == AgentStatus.ACTIVE:
                team[i, Col.WAITS] += 1
        # 5. the movers step t -> t + 1: each takes the next cell of its walk, unless an agent
        # stands there or has just stepped there (movers yield to agents): then it waits a
        # step, and the wait is logged.  Lazily: a mover's place is its walk at (steps since
        # its start - its waits), and only a mover within TRACK of an agent can wait or be
        # sensed, so only those are stepped (and kept in movers_on); one farther away is
        # looked at again, off the timing wheel, when it could first come that near.  An
        # untracked mover is first placed by the box round its walk's stretch of BOX steps
        # (walk_box): reading a walk of millions of cells at random cost a cache miss a look.
        # Written out here, not called: a call passing these 19 arrays cost a third of a run
        # with 50 movers, in reference counts (inline="always" as much).
        if dynamic and st[Team.MOVERS] > 0 and wheel[tick & (WHEEL - 1)] >= 0:
            slot = tick & (WHEEL - 1)
            nxt = wheel[slot]  # this step's movers (a wake is ahead of its step, fewer than
            wheel[slot] = -1  # WHEEL steps: none is put back into this slot)
            while nxt >= 0:
                j = nxt
                nxt = wheel_next[j]
                first, count = walk_ptr[j], walk_ptr[j + 1] - walk_ptr[j]
                if count == 0:
                    st[Team.MOVERS] -= 1  # nothing to walk: off the wheel for good
                    continue
                a = tick - walk_start[j] + 1 - mover_delay[j]  # advances by tick, unless it waits
                if a <= 0:  # not on the map yet: look again when it would appear
                    wheel_put(wheel, wheel_next, j, tick, walk_start[j] + mover_delay[j])
                    continue
                was = mover_cell[j]
                place = walk_place(a, count, walk_loop[j])
                if was < 0:
                    stretch = place // BOX
                    if mover_box[j, 6] != stretch:
                        b = first // BOX + j + stretch  # (its boxes start at first // BOX + j)
                        for e in range(6):
                            mover_box[j, e] = walk_box[b, e]
                        mover_box[j, 6] = stretch
                    x0, x1 = mover_box[j, 0], mover_box[j, 1]
                    y0, y1 = mover_box[j, 2], mover_box[j, 3]
                    z0, z1 = mover_box[j, 4], mover_box[j, 5]
                    near = NEVER
                    for i in range(k):
                        if team[i, Col.STATUS] != AgentStatus.FAILED:
                            c = team[i, Col.CELL]
                            near = min(near, max(0, x0 - xs[c], xs[c] - x1) +
                                       max(0, y0 - ys[c], ys[c] - y1) +
                                       max(0, z0 - zs[c], zs[c] - z1))  # zs: 0 in 2D
                    if near > TRACK + 1:  # still far for sure: no need to know where exactly
                        # it stays in the box to its stretch's end (untracked, it never
                        # waits), so only the agents close in on it, a cell a step at most
                        stay = BOX - place % BOX
                        if walk_loop[j]:
                            stay = min(stay, count - place)
                        elif place // BOX == (count - 1) // BOX:
                            stay = NEVER  # its last stretch: it ends standing in that box
                        wheel_put(wheel, wheel_next, j, tick,
                                  tick + max(1, min(near - TRACK, stay)))
                        continue
                w = walk_cells[first + place]
                if was < 0 and a >= 2 and occupant[w] >= 0:  # untracked: its walk's cell at t
                    was = walk_cells[first + walk_place(a - 1, count, walk_loop[j])]
                if w != was and occupant[w] >= 0:
                    wanted[w] = tick  # an idle agent there steps aside next step
                    mover_delay[j] += 1
                    row = st[Team.MOVER_WAITS]
                    mover_waits[row, 0] = t
                    mover_waits[row, 1] = j
                    st[Team.MOVER_WAITS] = row + 1
                    w = was
                if mover_cell[j] >= 0:
                    movers_on[mover_cell[j]] -= 1
                    mover_cell[j] = -1
                wake = tick + 1  # it could not appear: it tries again next step
                if w >= 0:
                    gap = NEVER
                    for i in range(k):
                        if team[i, Col.STATUS] != AgentStatus.FAILED:
                            c = team[i, Col.CELL]
                            gap = min(gap, abs(xs[c] - xs[w]) + abs(ys[c] - ys[w])
                                      + abs(zs[c] - zs[w]))  # zs: 0 in 2D
                    if gap <= TRACK:
                        movers_on[w] += 1
                        mover_cell[j] = w
                    else:
                        wake = tick + max(1, (gap - TRACK) // 2)
                wheel_put(wheel, wheel_next, j, tick, wake)
        st[Team.TIME] = tick
        for i in range(k):
            positions[tick, i] = team[i, Col.CELL]
        done += 1
    return done

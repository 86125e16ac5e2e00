"""One agent on a map with a clock: Algorithm 1 of Wakode & Sinha (Sec. IV-A) on a truth that
changes with time (issue 12's spans and movers), compiled by numba.

``agents.advance_team`` runs K agents and reads a schedule; with K = 1 most of its phases
(segments, steals, the settling of blocks between agents) never act, but each step still
paid for them, and each first visit, detection and event was a call passing up to twelve
arrays, each a reference count in and out.  This loop is ``advance_team`` for one living
agent on a changing map, step for step: the same choices, routes, waits, re-routes, retries
and movers' steps, so the same events (``tests/core/test_clock_loop.py`` runs both on random
schedules).  The hot helpers (a first visit, a detection, an event, the truth of a cell now)
are written out here; only the rare ones (a retry's release, a wait or re-route, A*) are
called.  The state it shares with the team loop stays in the same arrays, so a run may
switch between the two loops between calls (``MultiAgentPlanner.advance`` does, when the
agent is to fail).
"""

from __future__ import annotations

import numba as nb

from .agents import (
    BLOCK, BOX, NEAR, NEVER, TRACK, WHEEL, AgentStatus, Col, Ev, Seg, Team, find,
    note_detection, release_retries, wait_or_reroute, walk_place, wheel_put,
)
from .astar import route_astar
from .codes import NO_TARGET, EventKind
from .counts import bits_clear, bits_next, bits_set
from .lattice import RESTAMP, VISITED, astar_lattice, route_lattice
from .route import route_bfs


@nb.njit(cache=True)
def advance_clock(ptr, idx, known, lattice, changes, team, routes, stack, segs, search, st,
                  max_steps, ev, positions, mover_waits, room_per_step):
    """``agents.advance_team`` for one agent that will not fail, on a map with a clock (the
    same arguments, the same steps and events); returns the steps done."""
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
    n_movers = len(mover_cell)
    room = routes.shape[1]
    done = 0
    while done < max_steps and st[Team.DONE] == 0:
        t = st[Team.TIME]
        pending = st[Team.QUEUE_TAIL] - st[Team.QUEUE_HEAD]  # retries can come all at once
        if st[Team.EVENTS] + room_per_step + pending > ev.shape[0] or \
                t + 1 >= positions.shape[0] or \
                st[Team.MOVER_WAITS] + n_movers > mover_waits.shape[0]:
            break
        head = st[Team.QUEUE_HEAD]
        if head < st[Team.QUEUE_TAIL] and (retry_queue[head] >> 32) + st[Team.RETRY] <= t:
            release_retries(t, ptr, idx, visits, detected, again, levels, unknown, part,
                            pairs, retry_queue, detected_at, tries, st, ev)
        # 1. choose and sense (no time passes)
        while team[0, Col.STATUS] == AgentStatus.ACTIVE:
            c = team[0, Col.CELL]
            if team[0, Col.TARGET] < 0:
                r = team[0, Col.SEGMENT]
                p = -1
                # one agent: its V is one part and it holds the one segment (no steals)
                if r >= 0:
                    lo, hi = segs[r, Seg.FIRST], segs[r, Seg.LAST]
                    p = bits_next(frontier, levels, lo)
                    if p > hi:
                        p = -1
                    if p < 0:  # the cells back from O, in one sweep from the last such choice
                        sweep = team[0, Col.SWEEP]
                        if lo < sweep <= hi:
                            p = bits_next(again, levels, sweep)
                            if p > hi:
                                p = -1
                        if p < 0:
                            p = bits_next(again, levels, lo)
                            if p > hi:
                                p = -1
                        if p >= 0:
                            team[0, Col.SWEEP] = p
                if p < 0:
                    # nothing to choose: it waits for the next retry, or its part is closed
                    if pairs[find(part, c)] == 0 and st[Team.PENDING] == 0:
                        team[0, Col.STATUS] = AgentStatus.FINISHED
                        team[0, Col.FINISHED_AT] = t
                        e = st[Team.EVENTS]
                        ev[e, Ev.TIME], ev[e, Ev.AGENT], ev[e, Ev.KIND] = t, 0, EventKind.FINISH
                        ev[e, Ev.CELL], ev[e, Ev.SOURCE], ev[e, Ev.TARGET] = c, c, NO_TARGET
                        st[Team.EVENTS] = e + 1
                    break
                team[0, Col.TARGET] = p
                team[0, Col.ROUTE_LEN] = -1
            p = team[0, Col.TARGET]
            if team[0, Col.ROUTE_LEN] < 0:
                if st[Team.STAMP] > RESTAMP:  # (never: ~ the moves, far below)
                    seen[:] = 0
                    closed[:] = 0
                    l_sab[:] = 0
                    asd[:] = 0
                    st[Team.STAMP] = 0
                st[Team.STAMP] += 1
                adjacent = False
                for e in range(ptr[p], ptr[p + 1]):
                    if idx[e] == c:
                        adjacent = True
                        break
                if adjacent:
                    rl = 0
                elif abs(xs[c] - xs[p]) + abs(ys[c] - ys[p]) <= NEAR:
                    # (the team loop's rule: near in x and y, whatever the layers)
                    if l_wp > 0:
                        rl = route_lattice(l_cell, l_sab, l_lab, l_ci, l_wp, rm_of[c],
                                           rm_of[p], st[Team.STAMP], route, l_queue)
                        st[Team.STAMP] += rl
                    else:
                        rl = route_bfs(ptr, idx, visits, c, p, st[Team.STAMP], route, seen,
                                       parent, queue)
                elif l_wp > 0:
                    rl = astar_lattice(l_cell, asd, l_ci, l_wp, rm_of[c], rm_of[p],
                                       st[Team.STAMP], route, rm_now, rm_later, NEVER)
                else:
                    rl = route_astar(ptr, idx, axis, visits, xs, ys, zs, c, p, st[Team.STAMP],
                                     route, seen, parent, dist, closed, now, later, NEVER)
                if rl < 0:  # cannot happen: targets are chosen reachable
                    team[0, Col.TARGET] = NO_TARGET
                    break
                if rl > room:
                    st[Team.NEED_ROUTE] = rl
                    return done
                for e in range(rl):
                    routes[0, e] = route[e]
                team[0, Col.ROUTE_LEN] = rl
                team[0, Col.ROUTE_POS] = 0
            if team[0, Col.ROUTE_POS] == team[0, Col.ROUTE_LEN]:
                is_blocked = blocked[p] or movers_on[p] > 0
                if not is_blocked:
                    for s in range(span_ptr[p], span_ptr[p + 1]):
                        if span_from[s] <= t < span_until[s]:
                            is_blocked = True
                            break
                if is_blocked:
                    # p joins O (``agents.mark_detected``, written out)
                    detected[p] = True
                    bits_clear(frontier, levels, p)
                    bits_clear(again, levels, p)
                    unknown[p // BLOCK] -= 1
                    closed_pairs = 0
                    for e in range(ptr[p], ptr[p + 1]):
                        closed_pairs += visits[idx[e]] > 0
                    pairs[find(part, c)] -= closed_pairs  # (V is one part: see the visit)
                    e = st[Team.EVENTS]
                    ev[e, Ev.TIME], ev[e, Ev.AGENT], ev[e, Ev.KIND] = t, 0, EventKind.DETECT
                    ev[e, Ev.CELL], ev[e, Ev.SOURCE], ev[e, Ev.TARGET] = p, c, p
                    st[Team.EVENTS] = e + 1
                    team[0, Col.TARGET] = NO_TARGET
                    note_detection(p, t, detected_at, tries, retry_queue, st)
                    continue
            break
        if team[0, Col.STATUS] != AgentStatus.ACTIVE:
            st[Team.DONE] = 1
            break
        # 2. the next cell (one agent: nothing else claims a cell, so it is taken at once)
        tick = t + 1
        c = team[0, Col.CELL]
        nxt = c
        if team[0, Col.TARGET] < 0:
            if wanted[c] == t:
                # an idle agent a mover waits on steps aside
                for e in range(ptr[c], ptr[c + 1]):
                    u = idx[e]
                    if visits[u] > 0 and occupant[u] < 0 and claimed[u] != tick and \
                            not blocked[u] and movers_on[u] == 0:
                        free = True
                        for s in range(span_ptr[u], span_ptr[u + 1]):
                            if span_from[s] <= t < span_until[s]:
                                free = False
                                break
                        if free:
                            nxt = u
                            break
        elif team[0, Col.ROUTE_POS] < team[0, Col.ROUTE_LEN]:
            u = routes[0, team[0, Col.ROUTE_POS]]
            is_blocked = blocked[u] or movers_on[u] > 0
            if not is_blocked:
                for s in range(span_ptr[u], span_ptr[u + 1]):
                    if span_from[s] <= t < span_until[s]:
                        is_blocked = True
                        break
            if is_blocked:
                u = wait_or_reroute(0, u, t, ptr, idx, axis, visits, xs, ys, zs, team, routes,
                                    search, closed, now, later, ch, st, ev, detected, frontier,
                                    levels, again, unknown, part, pairs, blocked, movers_on)
            else:
                team[0, Col.WAITED] = 0
            nxt = u
        else:
            nxt = team[0, Col.TARGET]
        team[0, Col.NEXT] = nxt
        # 3-4. the move
        if nxt != c:
            team[0, Col.VERDICT] = 1
            claimed[nxt] = tick
            occupant[c] = -1
            occupant[nxt] = 0
            team[0, Col.CELL] = nxt
            team[0, Col.MOVES] += 1
            visits[nxt] += 1
            if l_wp > 0:
                l_cell[rm_of[nxt]] |= VISITED
            target = team[0, Col.TARGET]
            kind = EventKind.MOVE
            if target >= 0 and team[0, Col.ROUTE_POS] < team[0, Col.ROUTE_LEN]:
                team[0, Col.ROUTE_POS] += 1
            elif target >= 0:
                # p's first visit (``agents.mark_visited``, written out)
                kind = EventKind.VISIT
                bits_clear(frontier, levels, nxt)
                bits_clear(again, levels, nxt)
                unknown[nxt // BLOCK] -= 1
                # One agent's V is one part (it grows by a step from its own cells), so the
                # union-find's merges all end in c's root: nxt joins it under the root, whose
                # count of (visited, unknown) pairs gains nxt's unknown neighbours and loses
                # the pairs nxt closes, as the team loop's unions leave it.
                root = find(part, c)
                opened = 0
                for e in range(ptr[nxt], ptr[nxt + 1]):
                    w = idx[e]
                    if visits[w] == 0 and not detected[w]:
                        opened += 1
                        bits_set(frontier, levels, w)
                    elif visits[w] > 0:
                        opened -= 1
                part[nxt] = root
                size[nxt] = 1
                pairs[nxt] = 0
                size[root] += 1
                pairs[root] += opened
                team[0, Col.TARGET] = NO_TARGET
            e = st[Team.EVENTS]
            ev[e, Ev.TIME], ev[e, Ev.AGENT], ev[e, Ev.KIND] = tick, 0, kind
            ev[e, Ev.CELL], ev[e, Ev.SOURCE] = nxt, c
            ev[e, Ev.TARGET] = nxt if kind == EventKind.VISIT else target
            st[Team.EVENTS] = e + 1
        else:
            team[0, Col.VERDICT] = 2
            if team[0, Col.STATUS] == AgentStatus.ACTIVE:
                team[0, Col.WAITS] += 1
        # 5. the movers step t -> t + 1 (``advance_team``'s phase 5, for one agent)
        if st[Team.MOVERS] > 0 and wheel[tick & (WHEEL - 1)] >= 0:
            a_cell = team[0, Col.CELL]
            ax, ay, az = xs[a_cell], ys[a_cell], zs[a_cell]
            slot = tick & (WHEEL - 1)
            nj = wheel[slot]
            wheel[slot] = -1
            while nj >= 0:
                j = nj
                nj = wheel_next[j]
                first, count = walk_ptr[j], walk_ptr[j + 1] - walk_ptr[j]
                if count == 0:
                    st[Team.MOVERS] -= 1
                    continue
                a = tick - walk_start[j] + 1 - mover_delay[j]
                if a <= 0:
                    wheel_put(wheel, wheel_next, j, tick, walk_start[j] + mover_delay[j])
                    continue
                was = mover_cell[j]
                place = walk_place(a, count, walk_loop[j])
                if was < 0:
                    stretch = place // BOX
                    if mover_box[j, 6] != stretch:
                        b = first // BOX + j + stretch
                        for e in range(6):
                            mover_box[j, e] = walk_box[b, e]
                        mover_box[j, 6] = stretch
                    near = (max(0, mover_box[j, 0] - ax, ax - mover_box[j, 1]) +
                            max(0, mover_box[j, 2] - ay, ay - mover_box[j, 3]) +
                            max(0, mover_box[j, 4] - az, az - mover_box[j, 5]))
                    if near > TRACK + 1:
                        stay = BOX - place % BOX
                        if walk_loop[j]:
                            stay = min(stay, count - place)
                        elif place // BOX == (count - 1) // BOX:
                            stay = NEVER
                        wheel_put(wheel, wheel_next, j, tick,
                                  tick + max(1, min(near - TRACK, stay)))
                        continue
                w = walk_cells[first + place]
                if was < 0 and a >= 2 and occupant[w] >= 0:
                    was = walk_cells[first + walk_place(a - 1, count, walk_loop[j])]
                if w != was and occupant[w] >= 0:
                    wanted[w] = tick
                    mover_delay[j] += 1
                    row = st[Team.MOVER_WAITS]
                    mover_waits[row, 0] = t
                    mover_waits[row, 1] = j
                    st[Team.MOVER_WAITS] = row + 1
                    w = was
                if mover_cell[j] >= 0:
                    movers_on[mover_cell[j]] -= 1
                    mover_cell[j] = -1
                wake = tick + 1
                if w >= 0:
                    gap = abs(ax - xs[w]) + abs(ay - ys[w]) + abs(az - zs[w])
                    if gap <= TRACK:
                        movers_on[w] += 1
                        mover_cell[j] = w
                    else:
                        wake = tick + max(1, (gap - TRACK) // 2)
                wheel_put(wheel, wheel_next, j, tick, wake)
        st[Team.TIME] = tick
        positions[tick, 0] = team[0, Col.CELL]
        done += 1
    return done

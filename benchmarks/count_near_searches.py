"""Why nearest's and BA*'s cost a move grows with the map at 30 % clutter (issue 27): count the
work of their searches, iteration by iteration.

Both rules (Wakode & Sinha, Sec. IV-A, Remark) search, whenever c has no open neighbour, for
the nearest open cell through V: a BFS from c, level by level, until a level holds a cell next
to an open one (``kernels.near_lattice.search_near_lattice``).  This script replays a run's
events on the row-major lattice and, at each point where the loop searched, runs the same BFS
with a counter: how many cells it dequeued and how far it went.  It also times the planner
(CPU seconds, best of ``--repeat``) on the same map, so the work per move and the time per
move stand side by side.  Counting, not timing, is the point: the counts do not depend on the
machine's load.

    .venv/bin/python benchmarks/count_near_searches.py [--iterations 6,8,10] [--fraction 0.3]
"""

from __future__ import annotations

import argparse
import os
import time

import numba as nb
import numpy as np

from sfc_core.experiments.floor import random_blocked
from sfc_core.grid import graph_for
from sfc_core.kernels.lattice import CLOSED, VISITED, all_dirs, lattice_for, step_offset
from sfc_core.run import plan_reserved


@nb.njit(cache=False)
def _replay(kind, ev_cell, cell, rm_of, wp, start, hist):
    """(searches, dequeued cells, sum of route lengths); ``hist[b]`` += the cells dequeued by
    searches whose route length d has bit length b."""
    size = len(cell)
    seen = np.zeros(size, np.int64)
    queue = np.empty(size, np.int32)
    c = rm_of[start]
    base = 1
    searches, dequeued, dsum = 0, 0, 0
    i = -1
    n = len(kind)
    while i < n:
        # the loop chose a new p here (the start, or after a visit or a detection)
        has_open = False
        for d in range(4):
            has_open |= cell[c + step_offset(d, wp)] < CLOSED
        if not has_open:
            seen[c] = base
            queue[0] = c
            head, tail, end, du, found = 0, 1, 1, 0, -1
            while head < tail:
                if head == end:
                    if found >= 0:
                        break
                    du += 1
                    end = tail
                u = queue[head]
                head += 1
                dirs = all_dirs(cell[u])
                near = False
                for j in range(4):
                    w = u + step_offset((dirs >> (2 * j)) & 3, wp)
                    near |= cell[w] < CLOSED
                    if found < 0 and cell[w] >= VISITED and seen[w] < base:
                        seen[w] = base
                        queue[tail] = w
                        tail += 1
                if near:
                    found = du
            base += 1
            if found >= 0:  # (the last, failing search is skipped by the loop)
                searches += 1
                dequeued += head
                dsum += found
                b = 0
                while (1 << b) <= found:
                    b += 1
                hist[b] += head
        # on to the next choice: apply events until a visit or a detection
        i += 1
        while i < n:
            k, v = kind[i], ev_cell[i]
            if k == 0:
                c = rm_of[v]
            elif k == 1:
                cell[rm_of[v]] |= VISITED
                c = rm_of[v]
                break
            elif k == 2:
                cell[rm_of[v]] |= CLOSED
                break
            else:
                i = n
                break
            i += 1
    return searches, dequeued, dsum


def count(iteration: int, fraction: float, strategy: str, repeat: int) -> dict:
    graph = graph_for("hilbert", iteration)
    blocked = random_blocked(graph.n, fraction)
    best = float("inf")
    run = None
    for _ in range(repeat):
        c0 = time.thread_time()
        run = plan_reserved(graph, blocked, 0, strategy)
        best = min(best, time.thread_time() - c0)
    if run is None:  # --repeat 0: the counts only (they do not depend on the load)
        run = plan_reserved(graph, blocked, 0, strategy)
    codes = graph.lattice_codes
    visits0 = np.zeros(graph.n, np.int32)
    visits0[0] = 1
    lat = lattice_for(codes, visits0)
    hist = np.zeros(32, np.int64)
    searches, dequeued, dsum = _replay(run.log.kind, run.log.cell, lat.cell.copy(), lat.rm_of,
                                       lat.width, 0, hist)
    moves = run.moves
    # every search's route is d moves: the replay found the loop's searches if they add up
    assert dsum == int((run.log.kind == 0).sum()), (dsum, int((run.log.kind == 0).sum()))
    far = int(hist[5:].sum())  # searches whose route is 16 cells or longer
    return {"iteration": iteration, "strategy": strategy, "moves": moves,
            "searches": searches, "searches_per_1000_moves": round(1e3 * searches / moves, 1),
            "mean_route": round(dsum / max(searches, 1), 2),
            "dequeued_per_move": round(dequeued / moves, 2),
            "dequeued_share_routes_16_plus": round(far / max(dequeued, 1), 3),
            "cpu_ns_per_move": round(best / moves * 1e9, 1) if repeat else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iterations", default="6,8,10")
    ap.add_argument("--fraction", type=float, default=0.3)
    ap.add_argument("--strategy", default="nearest,ba-star")
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed runs, best of; 0: the counts only")
    a = ap.parse_args()
    if set(a.strategy.split(",")) - {"nearest", "ba-star"}:
        ap.error("--strategy: nearest and/or ba-star (the paper's rule searches otherwise)")
    for s in a.strategy.split(","):  # numba's compile or cache load, outside the times
        plan_reserved(graph_for("hilbert", 4), random_blocked(256, a.fraction), 0, s)
    rows = [count(k, a.fraction, s, a.repeat) for s in a.strategy.split(",")
            for k in (int(v) for v in a.iterations.split(","))]
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(str(r[k]) for k in keys))
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

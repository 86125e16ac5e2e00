"""The integer codes shared by the compiled loop and Python: event kinds, strategy codes and
the slots of the planner's scalar state.

They are IntEnums, which numba reads as compile-time constants, so the kernels say
``EventKind.DETECT`` where they used to say ``2``.  This module imports nothing else, so the
strategy registry and the event log can use the codes without loading numba."""

from __future__ import annotations

from enum import IntEnum


class EventKind(IntEnum):
    """What one step of Algorithm 1 (Wakode & Sinha, Sec. IV-A) did."""

    MOVE = 0  # a step along the route, onto a cell already visited
    VISIT = 1  # p was sensed free and the agent moved onto it: a first visit
    DETECT = 2  # p was sensed blocked from the current cell and joins O
    FINISH = 3  # A(V, G) - O is empty: every reachable waypoint is visited (target
    # STANDOFF: on a changing map, the agent can never move again)
    # on a map that changes with time (issue 12) only:
    WAIT = 4  # the next cell of the route is blocked now (a mover, a closed door): wait
    REROUTE = 5  # waited its patience out: a new route round the blocked cell (-1: none)
    RETRY = 6  # a detected cell goes back into the frontier


class Strategy(IntEnum):
    """The next-waypoint rule, as the loop dispatches on it (names: ``sfc_core.strategies``)."""

    PAPER = 0  # p = min(A(V, G) - O): Algorithm 1, line 5
    NEAREST = 1  # the nearest open cell by route length
    BA_STAR = 2  # BA*: boustrophedon motion with backtracking


class Slot(IntEnum):
    """Indices into the planner's int64 scalar state array (one array, so a single argument
    carries it all and the loop can update it in place)."""

    CURRENT = 0  # c
    TARGET = 1  # p, or NO_TARGET between choices
    ROUTE_LEN = 2  # cells of R still to walk before sensing p, as written in the route buffer
    ROUTE_POS = 3  # how many of them have been walked
    STAMP = 4  # the BFS stamp of the latest search
    DONE = 5  # 1 once FINISH is emitted
    MOVES = 6  # moves so far
    STRATEGY = 7  # a Strategy code


SLOTS = len(Slot)
NO_TARGET = -1
STANDOFF = -2  # a FINISH's target when each way out is held for good (kernels.agents.standoff)

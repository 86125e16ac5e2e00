"""Compile (or load from numba's on-disk cache) the kernels a session calls only later.

Why: the single-agent loop is compiled when the first planner is built, but the team loop
(several agents, or a changing map) and the area split were compiled by the first scenario
that needed them.  In the viewer that happened inside the controller's lock: with a cold
cache (a fresh install, or a kernel's file edited) on a 2-core machine at load 12-17, the
compile took over two minutes, and every other tab's upload waited on the lock for its
notice (issue 25's soak test).  A front end calls ``warm_kernels`` once at start, in a thread
of its own that holds no lock; with a warm cache it takes a few milliseconds.
"""

from __future__ import annotations

import numpy as np

__all__ = ["warm_kernels"]


def warm_kernels() -> None:
    """Compile or load every kernel a run may need beyond the single-agent planner's: on a
    4-cell grid, an area split (of a writable and of a read-only map) and a two-agent run
    (whose constructor runs it once)."""
    from .grid import graph_for
    from .planner.agents import MultiAgentPlanner
    from .planner.split import split_curve

    tiny = graph_for("hilbert", 1)
    free = np.zeros(tiny.n, bool)
    frozen = free.copy()
    frozen.setflags(write=False)  # the viewer's maps are read-only: numba types them apart
    for blocked in (free, frozen):
        split_curve(tiny, blocked, 2)
    MultiAgentPlanner(tiny, free, [0, 3], [(0, 1), (2, 3)])

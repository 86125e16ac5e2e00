"""The numba-compiled kernels of the planner (Wakode & Sinha, Algorithm 1) and its searches.

- ``codes``: the integer codes they share with Python (EventKind, Strategy, Slot).
- ``arrays``: their arrays, grouped by role into NamedTuples (Adjacency, Cells, Search, Events).
- ``counts``: the 64-ary bit tree that holds a frontier.
- ``bfs``: the breadth-first searches (routes through V, a handover's walk, the reachable set).
- ``route``: the single agent's route search.
- ``lattice``: the same route on a full 2D lattice, from both ends over a row-major copy.
- ``strategies``: the next-waypoint rules.
- ``step``: the planner's resumable loop.

Nothing is imported here, so ``sfc_core.kernels.codes`` stays free of numba."""

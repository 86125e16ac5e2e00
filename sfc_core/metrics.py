"""Metrics of a run: how much of the reachable region was covered, at what cost.

Revisits follow the paper's closing remark that the strategy "can be optimised to reduce the
total number of visits": moves - distinct + 1 counts every move that did not find a new cell.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Protocol

import numba as nb
import numpy as np

from .kernels.counts import INTERPRETED

if TYPE_CHECKING:
    from .grid import CellGraph


class RunState(Protocol):
    """What ``compute_metrics`` reads of a run: any planner (a ``Stepper``), or the viewer's
    run as it stood at some step."""

    @property
    def graph(self) -> CellGraph: ...
    @property
    def blocked(self) -> np.ndarray: ...
    @property
    def start(self) -> int: ...
    @property
    def path(self) -> np.ndarray: ...
    @property
    def visited(self) -> np.ndarray: ...
    @property
    def detected(self) -> np.ndarray: ...
    @property
    def moves(self) -> int: ...
    @property
    def seconds(self) -> float: ...


@dataclass(frozen=True)
class Metrics:
    moves: int
    unique: int  # distinct cells visited
    revisits: int
    reachable: int  # free cells connected to the start (ground truth: the numba BFS)
    coverage: float  # unique / reachable, in %
    blocked: int
    detected: int
    undetected: int  # blocked cells never sensed
    length: float  # path length in world units (the region is the unit square)
    turns: int
    seconds: float  # planner wall time
    sealed_area: float = 0.0  # free area (unit square) in free cells no route reaches

    def as_dict(self) -> dict:
        return asdict(self)


# Below this many waypoints numpy is as quick as the compiled pass and loads no machine code:
# a small run (interpreted kernels, see app.cli.startup) should not pay for a kernel load.
COMPILED_FROM = 4096


def _steps_numpy(centres: np.ndarray, path: np.ndarray) -> np.ndarray:
    return np.diff(centres[path], axis=0)


def path_length(centres: np.ndarray, path: np.ndarray) -> float:
    """Euclidean length of the path through the centres, in 2D or 3D."""
    if len(path) < 2:
        return 0.0
    if len(path) >= COMPILED_FROM and not INTERPRETED:
        return length_and_turns(centres, path)[0]
    steps = _steps_numpy(centres, path)
    # hypot folded over the columns: in 2D exactly the plain hypot the figures were made with
    return float(functools.reduce(np.hypot, steps.T).sum())


def count_turns(centres: np.ndarray, path: np.ndarray) -> int:
    """Direction changes along the path; a reversal counts as one turn."""
    if len(path) < 3:
        return 0
    if len(path) >= COMPILED_FROM and not INTERPRETED:
        return length_and_turns(centres, path)[1]
    steps = _steps_numpy(centres, path)
    unit = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    return int((np.abs(unit[1:] - unit[:-1]).sum(axis=1) > 1e-9).sum())


def length_and_turns(centres: np.ndarray, path: np.ndarray) -> tuple[float, int]:
    """``path_length`` and ``count_turns`` in one compiled pass over the path, with the very
    same values: each step's length as numpy's hypot gives it, summed by numpy (its pairwise
    sum, not a running one), and the same unit-vector test for a turn.  At a million cells
    the numpy forms take over a second, most of it allocating (n, dim) temporaries."""
    if len(path) < 2:
        return 0.0, 0
    centres = np.ascontiguousarray(centres, dtype=np.float64)
    path = np.ascontiguousarray(path)
    lengths = np.empty(len(path) - 1)
    turns = _step_lengths_turns(centres, path, lengths)
    return float(lengths.sum()), int(turns)


def measure_path(centres: np.ndarray, path: np.ndarray) -> tuple[float, int]:
    """(``path_length``, ``count_turns``): one compiled pass on a long path, numpy on a
    short one (and on any when the kernels run interpreted)."""
    if len(path) >= COMPILED_FROM and not INTERPRETED:
        return length_and_turns(centres, path)
    return path_length(centres, path), count_turns(centres, path)


@nb.njit(cache=True, error_model="numpy")
def _step_lengths_turns(centres, path, lengths):
    """Each step's length into ``lengths``; returns the turns (``count_turns``'s rule; a
    zero step gives NaN there, which is no turn, as in numpy)."""
    dim = centres.shape[1]
    d = np.zeros(dim)
    prev = np.zeros(dim)
    turns = 0
    for s in range(len(path) - 1):
        a, b = path[s], path[s + 1]
        sq = 0.0
        length = 0.0
        for j in range(dim):
            d[j] = centres[b, j] - centres[a, j]
            sq += d[j] * d[j]
            length = np.hypot(length, d[j])  # hypot(0, x) = |x|: exactly numpy's fold
        lengths[s] = length
        norm = np.sqrt(sq)
        change = 0.0
        for j in range(dim):
            u = d[j] / norm
            change += abs(u - prev[j])
            prev[j] = u
        if s >= 1 and change > 1e-9:
            turns += 1
    return turns


@nb.njit(cache=True)
def block_length_turns(centres, path, first, count, size):
    """Path length and turns of ``count`` consecutive blocks of ``size`` steps, from block
    ``first`` (1-based) on: block k holds the steps from point (k - 1) * size to k * size
    and the turns at points (k - 1) * size .. k * size - 1, each as ``path_length`` and
    ``count_turns`` measure them.  One compiled pass: a viewer that loads a run of millions
    of moves needs every block's prefix at once, and numpy per block takes a second."""
    lengths = np.zeros(count)
    turns = np.zeros(count, np.int64)
    dim = centres.shape[1]  # 2, or 3 for voxels
    d = np.zeros(dim)
    prev = np.zeros(dim)
    for q in range(count):
        s0 = (first + q - 1) * size
        total = 0.0
        n_turns = 0
        prev[:] = 0.0
        for s in range(max(s0 - 1, 0), s0 + size):
            sq = 0.0
            length = 0.0
            for j in range(dim):
                d[j] = centres[path[s + 1], j] - centres[path[s], j]
                sq += d[j] * d[j]
                length = np.hypot(length, d[j])  # in 2D exactly hypot(dx, dy)
            norm = np.sqrt(sq)
            if s >= s0:
                total += length
                if s >= 1:
                    change = 0.0
                    for j in range(dim):
                        change += abs(d[j] / norm - prev[j])
                    if change > 1e-9:
                        n_turns += 1
            for j in range(dim):
                prev[j] = d[j] / norm
        lengths[q] = total
        turns[q] = n_turns
    return lengths, turns


def compute_metrics(planner: RunState, reachable: int | None = None,
                    sealed: float | None = None, path: np.ndarray | None = None) -> Metrics:
    """Metrics of the planner's run so far; ``reachable`` (and ``sealed``, the sealed area)
    may be passed when the caller has them, to skip the searches, and ``path`` when the
    caller has read ``planner.path`` already."""
    graph = planner.graph
    blocked = planner.blocked
    if reachable is None:
        # the numba BFS, held to igraph's answer by the tests
        reachable = graph.reachable_count(planner.start, blocked)
    if path is None:
        path = planner.path
    length, turns = measure_path(graph.centres, path)
    unique = int(planner.visited.sum())
    detected = int(planner.detected.sum())
    n_blocked = int(blocked.sum())
    return Metrics(
        moves=planner.moves,
        unique=unique,
        revisits=planner.moves - unique + 1,
        reachable=reachable,
        coverage=100.0 * unique / reachable if reachable else 100.0,
        blocked=n_blocked,
        detected=detected,
        undetected=n_blocked - int((planner.detected & blocked).sum()),
        length=length,
        turns=turns,
        seconds=planner.seconds,
        sealed_area=(sealed_area(graph, blocked, planner.start, reachable) if sealed is None
                     else sealed),
    )


def sealed_area(graph, blocked: np.ndarray, start: int, reachable: int,
                reached: np.ndarray | None = None) -> float:
    """The free area, as a share of the unit square, in free cells that no route from the
    start reaches: a pocket sealed off by obstacles, or by a grid too coarse for a gap (the
    paper's tight spaces).  The free slivers inside blocked cells are left out: they are the
    rasterisation's cost at every iteration, shrink with each refinement, and are no pocket."""
    free = ~np.asarray(blocked, dtype=bool)
    if graph.areas is None:  # a lattice: every cell the same, so counting will do
        return (int(free.sum()) - reachable) / graph.n
    if reached is None:
        reached = graph.reachable_mask(start, blocked)
    return float(graph.areas[free & ~reached].sum())


@dataclass(frozen=True)
class TeamMetrics(Metrics):
    """A run of K agents on one curve (issue 11).  The keys of ``Metrics`` describe the team
    (the union of what the agents visited and sensed; ``moves`` and ``length`` summed over
    the agents; ``reachable`` the free cells connected to any start); the rest are new."""

    agents: int = 1
    makespan: int = 0  # clock steps until the last agent finished
    total_moves: int = 0
    overlap: int = 0  # cells visited by more than one agent
    waits: int = 0  # steps a living, unfinished agent stood still, summed
    speedup: float = 1.0  # one agent's moves on the same map from agent 0's start / makespan


class TeamState(Protocol):
    """What ``compute_team_metrics`` reads of a multi-agent run (``MultiAgentPlanner``)."""

    @property
    def graph(self) -> CellGraph: ...
    @property
    def blocked(self) -> np.ndarray: ...
    @property
    def starts(self) -> np.ndarray: ...
    @property
    def visited(self) -> np.ndarray: ...
    @property
    def detected(self) -> np.ndarray: ...
    @property
    def positions(self) -> np.ndarray: ...
    @property
    def moves(self) -> np.ndarray: ...
    @property
    def waits(self) -> np.ndarray: ...
    @property
    def seconds(self) -> float: ...
    @property
    def time(self) -> int: ...
    def path(self, i: int) -> np.ndarray: ...


def overlap_count(positions: np.ndarray, n: int) -> int:
    """Cells that more than one agent stood on: each column of ``positions`` is one agent's
    cell at every step."""
    # A mask per agent, not np.unique: numpy's hash-based unique took 1.1 s on the
    # million steps of one agent at iteration 10, the mask 2 ms.
    agents_on = np.zeros(n, np.int32)
    stood = np.zeros(n, bool)
    for i in range(positions.shape[1]):
        stood[:] = False
        stood[positions[:, i]] = True
        agents_on += stood
    return int((agents_on > 1).sum())


def compute_team_metrics(planner: TeamState, single_moves: int) -> TeamMetrics:
    """Metrics of a multi-agent run; ``single_moves`` is one agent's moves on the same map
    from agent 0's start (the speed-up's numerator)."""
    graph, blocked = planner.graph, planner.blocked
    reached = np.zeros(graph.n, bool)
    for s in planner.starts:
        if not reached[s]:
            reached |= graph.reachable_mask(int(s), blocked)
    reachable = int(reached.sum())
    unique = int(planner.visited.sum())
    detected = planner.detected
    n_blocked = int(blocked.sum())
    k = len(planner.starts)
    measured = [measure_path(graph.centres, planner.path(i)) for i in range(k)]
    total = int(planner.moves.sum())
    makespan = int(planner.time)
    return TeamMetrics(
        moves=total,
        unique=unique,
        revisits=total - unique + k,  # each start is visited without a move
        reachable=reachable,
        coverage=100.0 * unique / reachable if reachable else 100.0,
        blocked=n_blocked,
        detected=int(detected.sum()),
        undetected=n_blocked - int((detected & blocked).sum()),
        length=sum(m[0] for m in measured),
        turns=sum(m[1] for m in measured),
        seconds=planner.seconds,
        sealed_area=sealed_area(graph, blocked, int(planner.starts[0]), reachable, reached),
        agents=k,
        makespan=makespan,
        total_moves=total,
        overlap=overlap_count(planner.positions, graph.n),
        waits=int(planner.waits.sum()),
        speedup=single_moves / makespan if makespan else 1.0,
    )


@dataclass(frozen=True)
class DynamicMetrics(TeamMetrics):
    """A run on a map that changes with time (issue 12), one agent or K: the team's keys
    (``blocked`` the static obstacles, ``reachable`` and ``coverage`` against the static map)
    and what the changes cost and left."""

    reroutes: int = 0  # routes replanned round a blocked cell, or targets given up, summed
    retried: int = 0  # detected cells put back into the frontier
    never_free_when_sensed: int = 0  # cells in O at the end that are no static obstacle
    eventually_free: int = 0  # cells free from the schedule's last change on, reachable
    coverage_of_eventually_free: float = 100.0  # of those, visited, in %
    standoffs: int = 0  # movers that wait for good on an agent that waits for them


class DynamicState(TeamState, Protocol):
    """What ``compute_dynamic_metrics`` reads besides the team's."""

    @property
    def reroutes(self) -> np.ndarray: ...
    @property
    def retried(self) -> int: ...
    def movers_stuck(self) -> np.ndarray: ...


def eventually_free(graph: CellGraph, blocked: np.ndarray, schedule, starts,
                    stuck: np.ndarray | None = None) -> np.ndarray:
    """(n,) bool: the cells the completeness claim is about.  Free from the schedule's last
    change on (no static obstacle, no span that never vanishes, not on a looping mover's walk
    nor a stopped mover's last cell, nor where a mover waits for good: ``stuck``), and
    reachable from a start through such cells."""
    free = ~np.asarray(blocked, dtype=bool)
    forever = schedule.span_until == np.iinfo(np.int64).max
    if forever.any():
        owner = np.repeat(np.arange(graph.n), np.diff(schedule.span_ptr))
        free[owner[forever]] = False
    for j in range(schedule.movers):
        walk = schedule.walk(j)
        if len(walk):
            if schedule.walk_loop[j]:
                free[walk] = False
            else:
                free[walk[-1]] = False
    if stuck is not None:
        free[stuck[stuck >= 0]] = False
    reached = np.zeros(graph.n, dtype=bool)
    for s in starts:
        if free[s] and not reached[s]:
            reached |= graph.reachable_mask(int(s), ~free)
    return reached


def never_free_when_sensed(planner: TeamState) -> np.ndarray:
    """The cells in O at the end that are no static obstacle: each time they were sensed
    they were blocked (or no route reached them), so the run could not cover them."""
    return np.flatnonzero(planner.detected & ~planner.blocked)


def compute_dynamic_metrics(planner: DynamicState, single_moves: int, schedule
                            ) -> DynamicMetrics:
    """Metrics of a run on a changing map: ``compute_team_metrics``'s and issue 12's."""
    team = compute_team_metrics(planner, single_moves)
    stuck = planner.movers_stuck()
    target = eventually_free(planner.graph, planner.blocked, schedule, planner.starts, stuck)
    count = int(target.sum())
    seen = int((planner.visited & target).sum())
    return DynamicMetrics(
        **asdict(team),
        reroutes=int(planner.reroutes.sum()),
        retried=int(planner.retried),
        never_free_when_sensed=len(never_free_when_sensed(planner)),
        eventually_free=count,
        coverage_of_eventually_free=100.0 * seen / count if count else 100.0,
        standoffs=int((stuck >= 0).sum()),
    )

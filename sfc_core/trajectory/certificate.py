"""What a trajectory guarantees and what it costs, read off its samples: curvature against
1/R, clearance to the blocked cells (the detected ones and the ground truth) against the
robot radius, the cells it no longer covers, its length and its time."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np

if TYPE_CHECKING:
    from .model import Trajectory

CURVATURE_TOL = 1e-9  # relative slack for a curvature equal to the limit


@dataclass(frozen=True)
class Violation:
    sample: int   # the worst sample of a run of consecutive violating samples
    kind: str     # "curvature", "clearance_detected", "clearance_truth", "boundary"
    value: float
    limit: float

    def as_dict(self) -> dict[str, Any]:
        return {"sample": self.sample, "kind": self.kind, "value": self.value,
                "limit": self.limit}


@dataclass(frozen=True)
class Certificate:
    max_curvature: float
    curvature_limit: float        # 1/R (inf: no limit)
    min_clearance_detected: float  # inf: nothing detected
    min_clearance_truth: float
    min_clearance_boundary: float  # to the area's edge (negative: outside it)
    robot_radius: float
    coverage_loss: int
    length: float
    grid_length: float
    time: float
    fallbacks: int
    violations: tuple[Violation, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not self.violations

    def as_dict(self) -> dict[str, Any]:
        """The CLI's ``certificate``: every field (inf written as None) and the violations."""
        def num(v: float) -> float | None:
            return None if not np.isfinite(v) else float(v)
        return {
            "max_curvature": num(self.max_curvature),
            "curvature_limit": num(self.curvature_limit),
            "min_clearance_detected": num(self.min_clearance_detected),
            "min_clearance_truth": num(self.min_clearance_truth),
            "min_clearance_boundary": num(self.min_clearance_boundary),
            "robot_radius": self.robot_radius,
            "coverage_loss": self.coverage_loss,
            "length": self.length,
            "grid_length": self.grid_length,
            "time": num(self.time),
            "fallbacks": self.fallbacks,
            "violations": [v.as_dict() for v in self.violations],
        }

    def scaled(self, d: float) -> Certificate:
        """The same certificate with lengths in metres for a cell of side ``d``."""
        return Certificate(self.max_curvature / d, self.curvature_limit / d,
                           self.min_clearance_detected * d, self.min_clearance_truth * d,
                           self.min_clearance_boundary * d, self.robot_radius * d,
                           self.coverage_loss, self.length * d, self.grid_length * d,
                           self.time, self.fallbacks,
                           tuple(Violation(v.sample, v.kind,
                                           v.value / d if v.kind == "curvature" else v.value * d,
                                           v.limit / d if v.kind == "curvature" else v.limit * d)
                                 for v in self.violations))


@nb.njit(cache=True)
def _box_distance(px: float, py: float, qx: int, qy: int) -> float:
    dx = max(qx - px, 0.0, px - qx - 1.0)
    dy = max(qy - py, 0.0, py - qy - 1.0)
    return np.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True)
def clearances(xy: np.ndarray, s: np.ndarray, blocked: np.ndarray, need: float
               ) -> tuple[np.ndarray, float]:
    """Each sample's distance to the nearest blocked cell (the unit squares where
    ``blocked[x, y]``), exact where it is below ``need`` or below the running minimum, +inf
    where it is known to be above both; and the exact minimum over all samples.

    A ring of cells at Chebyshev distance m from a sample's cell is at least m - 1 away, so
    the search stops at the ring that cannot beat what it has; and the distance is
    1-Lipschitz in arc length, so samples that cannot come below the bar are skipped."""
    n = xy.shape[0]
    w, h = blocked.shape
    out = np.full(n, np.inf)
    best = np.inf
    reach = max(w, h) + 2
    i = 0
    while i < n:
        px, py = xy[i, 0], xy[i, 1]
        cx, cy = int(np.floor(px)), int(np.floor(py))
        bar = max(need, best)
        found = np.inf
        floor = np.inf  # a bound below the distance when the search stops early
        for m in range(reach):
            if max(m - 1, 0) >= min(found, bar) and m > 0:
                floor = max(m - 1, 0)
                break
            for qx in range(cx - m, cx + m + 1):
                if qx < 0 or qx >= w:
                    continue
                step = 1 if (qx == cx - m or qx == cx + m) else 2 * m
                qy = cy - m
                while qy <= cy + m:
                    if 0 <= qy < h and blocked[qx, qy]:
                        dist = _box_distance(px, py, qx, qy)
                        if dist < found:
                            found = dist
                    qy += step if m > 0 else 1
        if found < bar:
            out[i] = found
        if found < best:
            best = found
        i = next_sample(s, i, min(found, floor), need, best)
    return out, best


@nb.njit(cache=True)
def next_sample(s: np.ndarray, i: int, known: float, need: float, best: float) -> int:
    """The next sample whose clearance may come below the bar, after sample ``i`` known to
    be at least ``known`` away (+inf: no blocked cell anywhere): the distance is 1-Lipschitz
    in arc length ``s``, so the samples closer along the path than the margin are skipped."""
    n = s.shape[0]
    if not np.isfinite(known):
        return n
    j = i + 1
    margin = known - max(need, best)
    while margin > 0 and j < n and s[j] - s[i] < margin:
        j += 1
    return j


@nb.njit(cache=True)
def covered_cells(xy: np.ndarray, cells: np.ndarray, half: float, w: int, h: int
                  ) -> np.ndarray:
    """Which of ``cells`` (x, y) have their centre within ``half`` of the polyline through
    the samples (the chords: within spacing^2 kappa / 8 of the curve)."""
    grid = np.zeros((w, h), np.bool_)
    n = xy.shape[0]
    for i in range(max(n - 1, 1)):
        ax, ay = xy[i, 0], xy[i, 1]
        bx, by = xy[min(i + 1, n - 1), 0], xy[min(i + 1, n - 1), 1]
        lo_x = int(np.floor(min(ax, bx) - half - 0.5))
        hi_x = int(np.ceil(max(ax, bx) + half - 0.5))
        lo_y = int(np.floor(min(ay, by) - half - 0.5))
        hi_y = int(np.ceil(max(ay, by) + half - 0.5))
        ex, ey = bx - ax, by - ay
        ee = ex * ex + ey * ey
        for qx in range(max(lo_x, 0), min(hi_x, w - 1) + 1):
            for qy in range(max(lo_y, 0), min(hi_y, h - 1) + 1):
                if grid[qx, qy]:
                    continue
                ox, oy = qx + 0.5 - ax, qy + 0.5 - ay
                t = 0.0 if ee == 0 else min(max((ox * ex + oy * ey) / ee, 0.0), 1.0)
                dx, dy = ox - t * ex, oy - t * ey
                if dx * dx + dy * dy <= half * half:
                    grid[qx, qy] = True
    out = np.zeros(cells.shape[0], np.bool_)
    for k in range(cells.shape[0]):
        out[k] = grid[cells[k, 0], cells[k, 1]]
    return out


def _runs(bad: np.ndarray, value: np.ndarray, worst_is_max: bool) -> list[int]:
    """The worst sample of each run of consecutive True in ``bad``."""
    idx = np.flatnonzero(bad)
    if not len(idx):
        return []
    cut = np.flatnonzero(np.diff(idx) > 1) + 1
    out = []
    for run in np.split(idx, cut):
        v = value[run]
        out.append(int(run[np.argmax(v) if worst_is_max else np.argmin(v)]))
    return out


def _mask(xy: np.ndarray, w: int, h: int) -> np.ndarray:
    m = np.zeros((w, h), np.bool_)
    xy = np.asarray(xy, dtype=np.int64).reshape(-1, 2)
    if len(xy):
        m[xy[:, 0], xy[:, 1]] = True
    return m


def certify(traj: Trajectory, *, detected_xy: np.ndarray, truth_xy: np.ndarray,
            free_xy: np.ndarray, robot_radius: float, turning_radius: float | None,
            speed: float = 1.0, turn_rate: float | None = None,
            side: tuple[int, int] | None = None) -> Certificate:
    """The certificate of ``traj``, from its samples.  ``*_xy`` are (B, 2) cells (x, y): the
    blocked cells the agent detected, the ground truth's, and the free cells whose coverage
    is checked (the cells the grid path covered).  ``side`` is the area's (width, height) in
    cells (default: the smallest box holding every cell given)."""
    if robot_radius < 0:
        raise ValueError(f"robot_radius: {robot_radius} is negative")
    if turning_radius is not None and turning_radius <= 0:
        raise ValueError(f"turning_radius: {turning_radius} must be positive")
    if speed <= 0:
        raise ValueError(f"speed: {speed} must be positive")
    if turn_rate is not None and turn_rate <= 0:
        raise ValueError(f"turn_rate: {turn_rate} must be positive")
    smp = traj.samples
    xy = np.ascontiguousarray(smp[:, :2])
    s = np.ascontiguousarray(smp[:, 4])
    cells = [np.asarray(c, dtype=np.int64).reshape(-1, 2)
             for c in (detected_xy, truth_xy, free_xy)]
    if side is None:
        hi = np.max(np.concatenate([c for c in cells] + [np.zeros((1, 2), np.int64)]), axis=0)
        top = np.ceil(np.max(xy, axis=0)) if len(xy) else np.zeros(2)
        w, h = int(max(hi[0] + 1, top[0])), int(max(hi[1] + 1, top[1]))
    else:
        w, h = side
    det, truth, free = cells
    a = float(robot_radius)
    violations: list[Violation] = []
    kappa = np.abs(smp[:, 3])
    max_k = float(kappa.max()) if len(kappa) else 0.0
    limit = np.inf if turning_radius is None else 1.0 / turning_radius
    bad = kappa > limit * (1 + CURVATURE_TOL)
    violations += [Violation(i, "curvature", float(kappa[i]), limit)
                   for i in _runs(bad, kappa, True)]
    mins = []
    for kind, blocked in (("clearance_detected", det), ("clearance_truth", truth)):
        each, best = clearances(xy, s, _mask(blocked, w, h), a)
        violations += [Violation(i, kind, float(each[i]), a)
                       for i in _runs(each < a, each, False)]
        mins.append(float(best))
    edge = np.minimum.reduce([xy[:, 0], w - xy[:, 0], xy[:, 1], h - xy[:, 1]])
    violations += [Violation(i, "boundary", float(edge[i]), a)
                   for i in _runs(edge < a, edge, False)]
    covered = covered_cells(xy, free, a, w, h) if len(free) else np.zeros(0, bool)
    ds = np.diff(s)
    dth = np.abs(np.diff(smp[:, 2]))
    dt = ds / speed
    if turn_rate is not None:
        dt = np.maximum(dt, dth / turn_rate)
    grid_length = float(np.sum(np.hypot(*np.diff(traj.path, axis=0).T))) if len(traj.path) > 1 \
        else 0.0
    violations.sort(key=lambda v: v.sample)
    return Certificate(
        max_curvature=max_k, curvature_limit=limit,
        min_clearance_detected=mins[0], min_clearance_truth=mins[1],
        min_clearance_boundary=float(edge.min()) if len(edge) else np.inf,
        robot_radius=a, coverage_loss=int(np.count_nonzero(~covered)),
        length=float(s[-1]) if len(s) else 0.0, grid_length=grid_length,
        time=float(np.sum(dt)), fallbacks=len(traj.fallbacks), violations=tuple(violations))

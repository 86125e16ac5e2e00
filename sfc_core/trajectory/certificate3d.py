"""The certificate of a 3D trajectory (``arc3d``), as in 2D (``certificate``): curvature
against 1/r, clearance to the detected and the true blocked voxels (unit cubes) against the
drone's radius, clearance to the volume's faces, the voxels of the grid path it no longer
covers, its length and its time.  Own loops (numba): a sample's nearest blocked cube is
found shell by shell, and samples that cannot come below the bar are skipped, since the
distance is 1-Lipschitz in arc length."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from .certificate import CURVATURE_TOL, Certificate, Violation, _runs, next_sample

if TYPE_CHECKING:
    from .arc3d import Trajectory3


@nb.njit(cache=True)
def _cube_distance(px, py, pz, qx, qy, qz):
    dx = max(qx - px, 0.0, px - qx - 1.0)
    dy = max(qy - py, 0.0, py - qy - 1.0)
    dz = max(qz - pz, 0.0, pz - qz - 1.0)
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@nb.njit(cache=True)
def clearances3(xyz: np.ndarray, s: np.ndarray, blocked: np.ndarray, need: float
                ) -> tuple[np.ndarray, float]:
    """Each sample's distance to the nearest blocked cube (``blocked[x, y, z]``), exact where
    it is below ``need`` or the running minimum, +inf where it is known to be above both; and
    the exact minimum.  A shell of cubes at Chebyshev distance m from the sample's voxel is
    at least m - 1 away, so the search stops at the shell that cannot beat what it has."""
    n = xyz.shape[0]
    w, h, dd = blocked.shape
    out = np.full(n, np.inf)
    best = np.inf
    reach = max(w, max(h, dd)) + 2
    i = 0
    while i < n:
        px, py, pz = xyz[i, 0], xyz[i, 1], xyz[i, 2]
        cx, cy, cz = int(np.floor(px)), int(np.floor(py)), int(np.floor(pz))
        bar = max(need, best)
        found = np.inf
        floor = np.inf
        for m in range(reach):
            if m > 0 and max(m - 1, 0) >= min(found, bar):
                floor = max(m - 1, 0)
                break
            for qx in range(max(cx - m, 0), min(cx + m, w - 1) + 1):
                for qy in range(max(cy - m, 0), min(cy + m, h - 1) + 1):
                    edge = abs(qx - cx) == m or abs(qy - cy) == m
                    qz = cz - m
                    while qz <= cz + m:
                        if 0 <= qz < dd and blocked[qx, qy, qz]:
                            dist = _cube_distance(px, py, pz, qx, qy, qz)
                            if dist < found:
                                found = dist
                        qz += 1 if (edge or m == 0) else 2 * m
        if found < bar:
            out[i] = found
        if found < best:
            best = found
        i = next_sample(s, i, min(found, floor), need, best)
    return out, best


@nb.njit(cache=True)
def covered3(xyz: np.ndarray, cells: np.ndarray, half: float, w: int, h: int, dd: int
             ) -> np.ndarray:
    """Which of ``cells`` (x, y, z) have their centre within ``half`` of the polyline through
    the samples."""
    grid = np.zeros((w, h, dd), np.bool_)
    n = xyz.shape[0]
    for i in range(max(n - 1, 1)):
        a = xyz[i]
        b = xyz[min(i + 1, n - 1)]
        lo = np.empty(3, np.int64)
        hi = np.empty(3, np.int64)
        for e in range(3):
            lo[e] = int(np.floor(min(a[e], b[e]) - half - 0.5))
            hi[e] = int(np.ceil(max(a[e], b[e]) + half - 0.5))
        ex, ey, ez = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        ee = ex * ex + ey * ey + ez * ez
        for qx in range(max(lo[0], 0), min(hi[0], w - 1) + 1):
            for qy in range(max(lo[1], 0), min(hi[1], h - 1) + 1):
                for qz in range(max(lo[2], 0), min(hi[2], dd - 1) + 1):
                    if grid[qx, qy, qz]:
                        continue
                    ox, oy, oz = qx + 0.5 - a[0], qy + 0.5 - a[1], qz + 0.5 - a[2]
                    t = 0.0 if ee == 0 else min(max((ox * ex + oy * ey + oz * ez) / ee, 0.0),
                                                1.0)
                    dx, dy, dz = ox - t * ex, oy - t * ey, oz - t * ez
                    if dx * dx + dy * dy + dz * dz <= half * half:
                        grid[qx, qy, qz] = True
    out = np.zeros(cells.shape[0], np.bool_)
    for k in range(cells.shape[0]):
        out[k] = grid[cells[k, 0], cells[k, 1], cells[k, 2]]
    return out


def _mask3(xyz: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    m = np.zeros(shape, np.bool_)
    xyz = np.asarray(xyz, dtype=np.int64).reshape(-1, 3)
    if len(xyz):
        m[xyz[:, 0], xyz[:, 1], xyz[:, 2]] = True
    return m


def certify3(traj: Trajectory3, *, detected: np.ndarray, truth: np.ndarray, free: np.ndarray,
             robot_radius: float, turning_radius: float, side: tuple[int, int, int],
             speed: float = 1.0, turn_rate: float | None = None) -> Certificate:
    """The certificate of ``traj``: ``detected``, ``truth`` and ``free`` are (B, 3) voxels
    (the ones the drone detected, the ground truth's, and the ones its grid path covered);
    ``side`` the volume's (width, depth, height) in voxels.  ``turn_rate`` bounds how fast
    the tangent turns (rad/s), at a pivot and along the fillets."""
    if robot_radius < 0:
        raise ValueError(f"robot_radius: {robot_radius} is negative")
    if speed <= 0:
        raise ValueError(f"speed: {speed} must be positive")
    if turn_rate is not None and turn_rate <= 0:
        raise ValueError(f"turn_rate: {turn_rate} must be positive")
    smp = traj.samples
    xyz = np.ascontiguousarray(smp[:, :3])
    s = np.ascontiguousarray(smp[:, 7])
    a = float(robot_radius)
    violations: list[Violation] = []
    kappa = np.abs(smp[:, 6])
    limit = 1.0 / turning_radius
    bad = kappa > limit * (1 + CURVATURE_TOL)
    violations += [Violation(i, "curvature", float(kappa[i]), limit)
                   for i in _runs(bad, kappa, True)]
    mins = []
    for kind, blocked in (("clearance_detected", detected), ("clearance_truth", truth)):
        each, best = clearances3(xyz, s, _mask3(blocked, side), a)
        violations += [Violation(i, kind, float(each[i]), a)
                       for i in _runs(each < a, each, False)]
        mins.append(float(best))
    w, h, dd = side
    edge = np.minimum.reduce([xyz[:, 0], w - xyz[:, 0], xyz[:, 1], h - xyz[:, 1],
                              xyz[:, 2], dd - xyz[:, 2]])
    violations += [Violation(i, "boundary", float(edge[i]), a)
                   for i in _runs(edge < a, edge, False)]
    free = np.asarray(free, dtype=np.int64).reshape(-1, 3)
    covered = covered3(xyz, free, a, w, h, dd) if len(free) else np.zeros(0, bool)
    ds = np.diff(s)
    tang = smp[:, 3:6]
    dang = np.arccos(np.clip(np.sum(tang[:-1] * tang[1:], axis=1), -1.0, 1.0))
    dt = ds / speed
    if turn_rate is not None:
        dt = np.maximum(dt, dang / turn_rate)
    path = traj.path
    grid_length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) \
        if len(path) > 1 else 0.0
    violations.sort(key=lambda v: v.sample)
    return Certificate(
        max_curvature=float(kappa.max()) if len(kappa) else 0.0, curvature_limit=limit,
        min_clearance_detected=mins[0], min_clearance_truth=mins[1],
        min_clearance_boundary=float(edge.min()) if len(edge) else np.inf,
        robot_radius=a, coverage_loss=int(np.count_nonzero(~covered)),
        length=float(s[-1]) if len(s) else 0.0, grid_length=grid_length,
        time=float(np.sum(dt)), fallbacks=len(traj.fallbacks), violations=tuple(violations))

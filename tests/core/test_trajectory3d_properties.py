"""Trajectories of 1,000+ random finished runs on voxels (issue 26: ``smooth`` for drones):
the 3D certificate's curvature and clearances agree with an independent recomputation from
the samples (brute force over every sample and every blocked cube), and ``arc`` at r = d/2
is G1 in 3D (the tangent turns as the curvature says, jumping only at the counted pivots),
each fillet lies in the plane of its turn, and the trajectory stays inside the union of the
visited voxels without losing any of them."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import claim

from sfc_core.grid import graph_for
from sfc_core.run import run_blocked
from sfc_core.trajectory import smooth_run

# (curve, iteration): 2x2x2 up to 4x4x4 voxels, so the brute force stays small
LATTICES = [("hilbert3d", 1), ("hilbert3d", 2), ("gilbert3d", 2), ("boustrophedon3d", 2)]
RUNS = 1000


def random_runs(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for k in range(count):
        curve, it = LATTICES[k % len(LATTICES)]
        n = graph_for(curve, it).n
        blocked = rng.random(n) < rng.uniform(0.0, 0.35)
        start = int(rng.integers(n))
        blocked[start] = False
        yield run_blocked(curve, it, blocked, start)


def cube_distances(xyz: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(S, B) distance from each point to each of the unit cubes at ``cells``."""
    lo = cells[None, :, :].astype(float)
    gap = np.maximum(np.maximum(lo - xyz[:, None, :], 0.0), xyz[:, None, :] - lo - 1.0)
    return np.sqrt((gap ** 2).sum(axis=2))


def nearest(dist: np.ndarray, cols: np.ndarray) -> np.ndarray:
    return dist[:, cols].min(axis=1) if cols.any() else np.full(len(dist), np.inf)


def menger(p: np.ndarray) -> np.ndarray:
    """The curvature of the circle through each three consecutive points (3D)."""
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = (np.linalg.norm(q - r, axis=1) for r, q in ((a, b), (b, c), (c, a)))
    cross = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = 2 * cross / (ab * bc * ca)
    return np.where((ab > 1e-3) & (bc > 1e-3), k, 0.0)


def pivot_steps(traj) -> np.ndarray:
    mask = np.zeros(max(len(traj.samples) - 1, 0), bool)
    for f in traj.fallbacks:
        mask[f.sample:f.stop] = True
    return mask


def test_3d_certificate_and_geometry_on_random_voxel_runs():
    seen = pivots = turning = 0
    for run in random_runs(26, RUNS):
        (traj, cert), = smooth_run(run, robot_radius=0.25)
        smp = traj.samples
        xyz, tan, kappa, s = smp[:, :3], smp[:, 3:6], smp[:, 6], smp[:, 7]
        cells = run.graph.cells.astype(np.int64)
        # clearance: exact, against brute force
        truth = run.planner.blocked
        dist = cube_distances(xyz, cells[truth])  # O is inside the truth on a static map
        d_truth = nearest(dist, np.ones(dist.shape[1], bool))
        d_det = nearest(dist, run.planner.detected[truth])
        assert cert.min_clearance_truth == pytest.approx(d_truth.min(), abs=1e-9)
        assert cert.min_clearance_detected == pytest.approx(d_det.min(), abs=1e-9)
        assert any(v.kind == "clearance_truth" for v in cert.violations) == \
            (d_truth.min() < 0.25)
        # curvature from the positions alone, pivots aside, is the certified one
        still = pivot_steps(traj)
        k = menger(xyz)[~(still[:-1] | still[1:])]
        assert cert.max_curvature <= 2.0 * (1 + 1e-9) and not any(
            v.kind == "curvature" for v in cert.violations)
        if len(k) and k.max() > 1e-6:
            assert k.max() == pytest.approx(cert.max_curvature, rel=1e-6)
            turning += 1
        # G1: between samples the tangent turns by curvature x ds, except at a pivot
        ds = np.diff(s)
        ang = np.arccos(np.clip(np.sum(tan[:-1] * tan[1:], axis=1), -1, 1))
        jump = np.abs(ang - kappa[:-1] * ds) > 1e-6
        assert not np.any(jump & ~still)
        pivots += len(traj.fallbacks)
        assert all(f.kind == "pivot" for f in traj.fallbacks)
        assert np.allclose(np.linalg.norm(tan, axis=1), 1.0)
        # a pivot exactly where the grid path turns back on itself (a dead end)
        legs = np.diff(cells[run.planner.path], axis=0)
        legs = legs[np.any(legs != 0, axis=1)]
        back = int(np.count_nonzero(np.all(legs[1:] == -legs[:-1], axis=1)))
        assert len(traj.fallbacks) == back
        # chords point along the mean tangent, and each step stays in one plane with it
        moving = ds > 1e-9
        chord = np.diff(xyz, axis=0)[moving]
        mean = (tan[:-1] + tan[1:])[moving]
        cos = np.sum(chord * mean, axis=1) / (np.linalg.norm(chord, axis=1) *
                                             np.linalg.norm(mean, axis=1))
        assert np.all(cos > 1 - 1e-9)
        # inside the union of the visited voxels (closed cubes), samples and midpoints
        shape = tuple(cells.max(axis=0) + 1)
        visited = np.zeros(shape, bool)
        vc = cells[run.planner.visited]
        visited[vc[:, 0], vc[:, 1], vc[:, 2]] = True
        pts = np.concatenate([xyz, (xyz[:-1] + xyz[1:]) / 2])
        inside = np.zeros(len(pts), bool)
        for e in np.array(np.meshgrid(*[(-1e-9, 1e-9)] * 3)).T.reshape(-1, 3):
            q = np.floor(pts + e).astype(int)
            ok = (q >= 0).all(1) & (q < np.array(shape)).all(1)
            inside[ok] |= visited[q[ok, 0], q[ok, 1], q[ok, 2]]
        assert inside.all()
        assert cert.coverage_loss == 0  # r = d/2 passes 0.21 from a corner's centre
        assert cert.length == pytest.approx(s[-1]) and np.all(ds <= 0.05 + 1e-12)
        assert cert.length <= cert.grid_length + 1e-9
        seen += 1
    assert seen == RUNS and pivots > 0 and turning > RUNS // 2
    claim(seen)

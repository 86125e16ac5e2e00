"""Trajectories of 1,000+ random finished runs (2D, several curves): the certificate's
curvature and clearance agree with an independent recomputation from the samples, and with
``arc`` at r = d/2 the trajectory is G1 (no heading jump but at the counted fallbacks) and
stays inside the union of the visited cells."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import claim

from sfc_core.run import run_blocked
from sfc_core.trajectory import smooth_run

# (curve, iteration): lattices of 4x4 up to 9x9 cells, so the brute force below stays small
LATTICES = [("hilbert", 2), ("hilbert", 3), ("moore", 2), ("moore", 3), ("peano", 1),
            ("peano", 2), ("boustrophedon", 2), ("boustrophedon", 3), ("gilbert", 3),
            ("zorder", 3)]
RUNS = 1000


def random_runs(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for k in range(count):
        curve, it = LATTICES[k % len(LATTICES)]
        from sfc_core.grid import graph_for

        n = graph_for(curve, it).n
        blocked = rng.random(n) < rng.uniform(0.0, 0.35)
        start = int(rng.integers(n))
        blocked[start] = False
        yield run_blocked(curve, it, blocked, start)


def box_distance(xy: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(S,) distance from each point to the nearest of the unit squares at ``cells``."""
    if not len(cells):
        return np.full(len(xy), np.inf)
    lo = cells[None, :, :].astype(float)
    gap = np.maximum(np.maximum(lo - xy[:, None, :], 0.0), xy[:, None, :] - lo - 1.0)
    return np.sqrt((gap ** 2).sum(axis=2)).min(axis=1)


def menger(xy: np.ndarray) -> np.ndarray:
    """The curvature of the circle through each three consecutive points."""
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    ab, bc, ca = (np.hypot(*(q - p).T) for p, q in ((a, b), (b, c), (c, a)))
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        k = 2 * np.abs(cross) / (ab * bc * ca)
    # a side shorter than 1e-3 (a piece's sliver end) leaves only rounding in the cross
    return np.where((ab > 1e-3) & (bc > 1e-3), k, 0.0)


def fallback_steps(traj) -> np.ndarray:
    """Mask of the steps (sample i to i + 1) inside a counted fallback."""
    mask = np.zeros(max(len(traj.samples) - 1, 0), bool)
    for f in traj.fallbacks:
        mask[f.sample:f.stop] = True
    return mask


def check_certificate(run, traj, cert, a: float) -> None:
    smp = traj.samples
    cells = run.graph.cells.astype(np.int64)
    truth = cells[run.planner.blocked]
    detected = cells[run.planner.detected]
    xy = smp[:, :2]
    # clearance: brute force over every sample and every blocked cell
    d_truth = box_distance(xy, truth)
    d_det = box_distance(xy, detected)
    assert cert.min_clearance_truth == pytest.approx(d_truth.min(), abs=1e-9)
    assert cert.min_clearance_detected == pytest.approx(d_det.min(), abs=1e-9)
    for v in cert.violations:
        if v.kind == "clearance_truth":
            assert d_truth[v.sample] < a and v.value == pytest.approx(d_truth[v.sample])
    assert any(v.kind == "clearance_truth" for v in cert.violations) == (d_truth.min() < a)
    # curvature: from the positions alone, three points at a time, fallbacks aside
    still = fallback_steps(traj)
    gear = traj.gears
    smooth = ~(still[:-1] | still[1:]) & (gear[:-2] == gear[1:-1]) & (gear[1:-1] == gear[2:])
    k = menger(xy)[smooth]
    if len(k):
        assert k.max() <= cert.max_curvature + 1e-6
        if k.max() > 1e-6:  # the trajectory turns: its sharpest arc is the certified one
            assert k.max() == pytest.approx(cert.max_curvature, rel=1e-6)
    assert cert.length == pytest.approx(smp[-1, 4])
    assert np.all(np.diff(smp[:, 4]) <= 0.05 + 1e-12)


@pytest.mark.parametrize("method,radius,fallback", [("arc", 0.5, "pivot"),
                                                    ("arc", 0.3, "three_point"),
                                                    ("dubins", 1.0, "pivot")])
def test_certificate_agrees_with_an_independent_recomputation(method, radius, fallback):
    count = RUNS if method == "arc" and fallback == "pivot" else RUNS // 5
    seen = 0
    for run in random_runs({"arc": 1, "dubins": 2}[method] + int(radius * 10), count):
        (traj, cert), = smooth_run(run, method=method, turning_radius=radius,
                                   robot_radius=0.25, fallback=fallback)
        check_certificate(run, traj, cert, 0.25)
        seen += 1
    assert seen == count
    claim(seen)


def test_arc_at_half_a_cell_is_g1_and_stays_in_the_visited_cells():
    jumps_total = fallbacks_total = 0
    for run in random_runs(7, RUNS):
        for fallback in ("pivot", "three_point"):
            (traj, cert), = smooth_run(run, method="arc", turning_radius=0.5,
                                       fallback=fallback)
            smp, gear = traj.samples, traj.gears
            still = fallback_steps(traj)
            # G1: between samples the heading turns exactly as the curvature says
            dth = np.diff(smp[:, 2])
            ds = np.diff(smp[:, 4])
            turn = smp[:-1, 3] * ds * gear[:-1]
            jump = np.abs(dth - turn) > 1e-6
            assert not np.any(jump & ~still)
            # ... and each chord points along the mean heading (backwards in reverse gear):
            # the positions agree with the headings, not only the headings with themselves
            moving = ds > 1e-9
            chord = np.arctan2(np.diff(smp[:, 1]), np.diff(smp[:, 0]))
            mean = (smp[:-1, 2] + smp[1:, 2]) / 2 + np.where(gear[:-1] < 0, np.pi, 0.0)
            err = np.abs(np.angle(np.exp(1j * (chord - mean))))
            assert np.all(err[moving] < 1e-6)
            jumps_total += int(np.count_nonzero(jump))
            fallbacks_total += sum(f.kind == "pivot" for f in traj.fallbacks)
            # inside the union of the visited cells (closed squares), samples and midpoints
            visited = np.zeros(tuple(run.graph.cells.max(axis=0) + 1), bool)
            vc = run.graph.cells[run.planner.visited]
            visited[vc[:, 0], vc[:, 1]] = True
            pts = np.concatenate([smp[:, :2], (smp[:-1, :2] + smp[1:, :2]) / 2])
            inside = np.zeros(len(pts), bool)
            for ex in (-1e-9, 1e-9):
                for ey in (-1e-9, 1e-9):
                    q = np.floor(pts + (ex, ey)).astype(int)
                    ok = (q >= 0).all(1) & (q[:, 0] < visited.shape[0]) & \
                        (q[:, 1] < visited.shape[1])
                    inside[ok] |= visited[q[ok, 0], q[ok, 1]]
            assert inside.all()
            assert cert.coverage_loss == 0  # r = d/2 passes 0.21 from a corner's centre
    assert jumps_total == fallbacks_total > 0  # every pivot is a counted jump, and some occur

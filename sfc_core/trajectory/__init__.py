"""Trajectories a real robot can drive: the run's grid path smoothed (``arc``, ``dubins``,
``spline``) and certified from its samples (``certify``).

Cell units throughout: cell (x, y) is the square [x, x+1] x [y, y+1], a waypoint's centre
(x + 0.5, y + 0.5), the cell size d = 1."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .certificate import Certificate, Violation, certify
from .model import Fallback, Trajectory, arc_trajectory, from_pieces
from .primitives import end_pose

if TYPE_CHECKING:
    from ..run import RunResult, TeamResult

METHODS = ("arc", "dubins", "spline")
FALLBACKS = ("pivot", "three_point")
MAX_SPACING = 0.05  # d / 20
SPLINE_R = 0.25  # spline's default R: at d/2 no curvature-continuous curve makes a 1-cell U-turn
MAX_SAMPLES = 6_000_000  # samples of one trajectory (240 MB of them): estimated before any is
#                          made (issue 25: dubins at R = 1e4 asked for 3.6 GB, spline at
#                          iteration 10 ran 4.5 minutes)


def _check_samples(length: float, spacing: float, pieces: int, method: str,
                   turning_radius: float | None) -> None:
    """ValueError when a trajectory ``length`` cells long would take more than MAX_SAMPLES
    samples, naming what would help: a smaller turning radius where it is the cause."""
    est = length / spacing + 2 * pieces
    if est <= MAX_SAMPLES:
        return
    if method == "dubins" and turning_radius is not None and turning_radius > 1.0:
        raise ValueError(f"turning_radius: at R = {turning_radius:g} the trajectory is about "
                         f"{length:,.0f} cells long, {est:,.0f} samples, over the limit of "
                         f"{MAX_SAMPLES:,}; a smaller turning radius shortens its loops")
    raise ValueError(f"samples: the path is about {length:,.0f} cells long, {est:,.0f} "
                     f"samples at d/20, over the limit of {MAX_SAMPLES:,}; smooth the run of "
                     "a smaller map (a lower iteration)")


def _check(method: str, turning_radius: float | None, spacing: float, fallback: str) -> None:
    if method not in METHODS:
        raise ValueError(f"method: {method!r} must be one of {', '.join(METHODS)}")
    if fallback not in FALLBACKS:
        raise ValueError(f"fallback: {fallback!r} must be pivot or three_point")
    if not 0 < spacing <= MAX_SPACING:
        raise ValueError(f"spacing: {spacing} must be in (0, {MAX_SPACING}] (d/20)")
    if turning_radius is not None and not np.isfinite(turning_radius):
        raise ValueError(f"turning_radius: {turning_radius} must be finite")
    if turning_radius is not None and turning_radius < 0:
        raise ValueError(f"turning_radius: {turning_radius} is negative")
    if method == "arc" and turning_radius is not None and not 0 < turning_radius <= 0.5:
        raise ValueError(f"turning_radius: {turning_radius} must be in (0, 0.5] for arc "
                         f"(r <= d/2)")
    if method == "dubins" and turning_radius is not None and turning_radius <= 0.5:
        raise ValueError(f"turning_radius: {turning_radius} must be above 0.5 for dubins "
                         f"(R > d/2)")
    if method == "spline" and turning_radius is not None and turning_radius <= 0:
        raise ValueError(f"turning_radius: {turning_radius} must be positive")


def smooth(centres: np.ndarray, *, method: str = "arc", turning_radius: float | None = None,
           spacing: float = MAX_SPACING, reverse: bool = False, fallback: str = "pivot"
           ) -> Trajectory:
    """The trajectory along ``centres`` (P, 2), the run's waypoint centres in cell units
    (revisits included), sampled at most ``spacing`` apart.

    ``arc``: r = ``turning_radius`` (default d/2); ``dubins``: R (default 1, above d/2),
    Reeds-Shepp with ``reverse``; ``spline``: a smoothing spline whose curvature stays below
    1/R (default R = d/4).  Where a corner cannot be smoothed (a reversal), ``fallback``:
    ``pivot`` turns in place, ``three_point`` makes a three-point turn.  ValueError
    "<field>: <what is wrong>" on bad values."""
    _check(method, turning_radius, spacing, fallback)
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    if not len(centres):
        raise ValueError("centres: the path is empty")
    # Every method is at least as long as the path (arc and spline about that): checked
    # before anything is built; dubins again from its pieces' lengths.
    length = float(np.linalg.norm(np.diff(centres, axis=0), axis=1).sum())
    _check_samples(length, spacing, len(centres), "", None)
    if method == "arc":
        return arc_trajectory(centres, 0.5 if turning_radius is None else float(turning_radius),
                              spacing, fallback)
    if method == "dubins":
        from .dubins import dubins_pieces

        big_r = 1.0 if turning_radius is None else float(turning_radius)
        pieces, pts = dubins_pieces(centres, big_r, reverse)
        total = float(np.sum(pieces.length))
        _check_samples(total if np.isfinite(total) else float("inf"), spacing,
                       len(pieces.length), method, turning_radius)
        if not len(pieces.length):
            return Trajectory(method, np.array([[pts[0, 0], pts[0, 1], 0.0, 0.0, 0.0]]), (),
                              pts, np.ones(1, np.int8))
        return from_pieces(method, pieces, pts, np.zeros(0, np.int64), np.zeros(0),
                            spacing, end_pose(pieces))
    from .spline import spline_trajectory

    return spline_trajectory(centres, SPLINE_R if turning_radius is None
                             else float(turning_radius), spacing)


# Why a changing map is refused (docs/guide/map-kinds.md), and what to do instead.
DYNAMIC_REFUSAL = (
    "dynamic: a certificate holds a trajectory to one map, and this one changes with time "
    "(a mover detected at one step stands where the path goes later: false clearance "
    "violations); smooth the map without 'dynamic', or drive the positions of run --json, "
    "which wait for the movers")


def _agents(result: RunResult | TeamResult) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each agent's path (waypoints) and the cells it detected (waypoints)."""
    from ..run import TeamResult

    if isinstance(result, TeamResult):
        team = result.planner
        return [(np.asarray(team.path(i)), np.asarray(team.detections(i)[:, 0]))
                for i in range(team.k)]
    one = result.planner
    return [(np.asarray(one.path), np.flatnonzero(one.detected))]


def smooth_run(result: RunResult | TeamResult, *, method: str = "arc",
               turning_radius: float | None = None, robot_radius: float = 0.25,
               speed: float = 1.0, turn_rate: float | None = None,
               spacing: float = MAX_SPACING, reverse: bool = False, fallback: str = "pivot"
               ) -> list[tuple[Trajectory, Certificate]]:
    """Smooth and certify a finished run: one (trajectory, certificate) per agent.  The
    clearance is to the cells each agent detected and to the ground truth; the coverage loss
    counts the cells its grid path visited that the trajectory's footprint (half-width the
    robot radius) misses."""
    if robot_radius < 0:
        raise ValueError(f"robot_radius: {robot_radius} is negative")
    graph = result.graph
    if graph.areas is not None:
        raise ValueError("scenario: a mosaic's cells differ in size; a trajectory needs one "
                         "lattice of equal cells (drop 'regions' and smooth the map on one "
                         "curve at the finest iteration)")
    cells = np.asarray(graph.cells, dtype=np.int64)
    if getattr(result.planner, "dynamic", False):
        raise ValueError(DYNAMIC_REFUSAL)
    if cells.shape[1] == 3:
        return _smooth_voxels(result, cells, method=method, turning_radius=turning_radius,
                              robot_radius=robot_radius, speed=speed, turn_rate=turn_rate,
                              spacing=spacing, reverse=reverse, fallback=fallback)
    side = (int(cells[:, 0].max()) + 1, int(cells[:, 1].max()) + 1)
    truth = cells[np.asarray(result.planner.blocked, dtype=bool)]
    out = []
    for path, detected in _agents(result):
        traj = smooth(cells[path] + 0.5, method=method, turning_radius=turning_radius,
                      spacing=spacing, reverse=reverse, fallback=fallback)
        limit = turning_radius if turning_radius is not None else (
            {"arc": 0.5, "spline": SPLINE_R}.get(method, 1.0))
        cert = certify(traj, detected_xy=cells[detected], truth_xy=truth,
                       free_xy=cells[np.unique(path)], robot_radius=robot_radius,
                       turning_radius=limit, speed=speed, turn_rate=turn_rate, side=side)
        out.append((traj, cert))
    return out


def smooth3(centres: np.ndarray, *, method: str = "arc", turning_radius: float | None = None,
            spacing: float = MAX_SPACING, reverse: bool = False, fallback: str = "pivot"):
    """A drone's trajectory through the voxel centres ``centres`` (P, 3): ``arc`` fillets in
    the plane of each turn, pivots at reversals (``arc3d``); ValueError naming the field
    for a ground robot's method, fallback or reversing, or an R out of arc's range."""
    from .arc3d import arc3d_trajectory

    if method != "arc":
        raise ValueError(f"method: {method} is a ground robot's (in the plane); on voxels "
                         f"smooth with arc (a fillet in the plane of each turn)")
    if fallback != "pivot":
        raise ValueError(f"fallback: {fallback} is a car's turn; a drone on voxels turns in "
                         f"place, use pivot")
    if reverse:
        raise ValueError("reverse: a drone on voxels flies forwards; leave --reverse out")
    _check(method, turning_radius, spacing, fallback)
    r = 0.5 if turning_radius is None else float(turning_radius)
    centres = np.asarray(centres, np.float64).reshape(-1, 3)
    length = float(np.linalg.norm(np.diff(centres, axis=0), axis=1).sum())
    _check_samples(length, spacing, len(centres), "", None)
    return arc3d_trajectory(centres, r, spacing)


def _smooth_voxels(result: RunResult | TeamResult, cells: np.ndarray, *, method: str,
                   turning_radius: float | None, robot_radius: float, speed: float,
                   turn_rate: float | None, spacing: float, reverse: bool, fallback: str
                   ) -> list[tuple[Any, Certificate]]:
    """``smooth_run`` on voxels (a drone): ``arc`` fillets in the plane of each turn
    (``arc3d``), pivots at reversals, certified against the voxels (``certify3``)."""
    from .certificate3d import certify3

    r = 0.5 if turning_radius is None else float(turning_radius)
    side = tuple(int(cells[:, e].max()) + 1 for e in range(3))
    truth = cells[np.asarray(result.planner.blocked, dtype=bool)]
    out: list[tuple[Any, Certificate]] = []
    for path, detected in _agents(result):
        traj = smooth3(cells[path] + 0.5, method=method, turning_radius=turning_radius,
                       spacing=spacing, reverse=reverse, fallback=fallback)
        cert = certify3(traj, detected=cells[detected], truth=truth,
                        free=cells[np.unique(path)], robot_radius=robot_radius,
                        turning_radius=r, side=side, speed=speed,  # type: ignore[arg-type]
                        turn_rate=turn_rate)
        out.append((traj, cert))
    return out


__all__ = ["Certificate", "Fallback", "METHODS", "Trajectory", "Violation", "certify",
           "smooth", "smooth3", "smooth_run"]

"""Trajectories in the viewer (issue 14): the Trajectory controls' state, and the glue from a
``Snapshot`` to ``sfc_core.trajectory`` (``smooth`` and ``certify``; no smoothing here).

The run shown at the cursor t is smoothed: its path so far (one trajectory per agent with
several), certified against the obstacles detected by t (O) and the ground truth then, its
coverage loss counted over the cells its own grid path covered.  Everything is in cell units
(cell (x, y) is the square [x, x+1] x [y, y+1]).

Smoothing an iteration-8 path (about 100k waypoints) takes about a second, so it is never
done per frame: ``TrajectoryOverlay.due`` says when the view should recompute.  While the run
is paused, finished or stepped, every change of what is smoothed (the path, O, the truth,
the settings) recomputes at the next frame.  While playing, the drawing follows only when
smoothing is cheap (the last one took under PLAY_BUDGET_S), at most every PLAY_REFRESH_S;
otherwise it stays on the step it was computed at until the run stops.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import msgspec
import numpy as np

from .inputs import UserError

METHODS = ("arc", "dubins", "spline")
DEFAULT_METHOD = "arc"
DEFAULT_TURNING_RADIUS = 0.5  # d/2: arc's largest radius, tangent to both legs of a corner
DEFAULT_ROBOT_RADIUS = 0.25
# R when a method is picked whose range the R in force is outside of.  Dubins: just above
# d/2 = 0.5, where its loops are smallest (Example 1, reversing: 2 certificate violations
# at R = 0.6, 3 at 0.51 and 0.75, 5 at 1; forward only: 24 to 36 at any R).
METHOD_DEFAULT_R = {"arc": 0.5, "dubins": 0.6, "spline": 0.25}
# Why Dubins is picked with reversing on (the one line the Trajectory folder shows):
FORWARD_ONLY = ("A forward-only car (Dubins) cannot follow this path: it turns 90° inside a "
                "cell and U-turns between neighbouring cells, tighter than any R > d/2 = 0.5, "
                "so each such corner becomes a loop out of its cells; reversing "
                "(Reeds–Shepp) backs into the turn instead.")
MAX_RADIUS = 1000.0  # cells: beyond this a radius is a typing slip, not a robot
PLAY_BUDGET_S = 0.03  # while playing, recompute only if the last smoothing took less ...
PLAY_REFRESH_S = 1.0  # ... and at most this often


@dataclass(frozen=True)
class TrajectorySettings:
    """The Trajectory controls: method, R (turning radius) and a (robot radius), in cells;
    ``reverse``: Dubins may drive backwards (Reeds–Shepp joins)."""

    method: str = DEFAULT_METHOD
    turning_radius: float = DEFAULT_TURNING_RADIUS
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    reverse: bool = False


def _radius(value: Any, what: str, *, zero_ok: bool) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise UserError(f"{what}: {value!r} is not a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UserError(f"{what}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise UserError(f"{what}: {value!r} is not a finite number")
    if v < 0 or (v == 0 and not zero_ok):
        raise UserError(f"{what}: {v:g} must be {'at least 0' if zero_ok else 'above 0'} "
                        "(cells)")
    if v > MAX_RADIUS:
        raise UserError(f"{what}: {v:g} is more than {MAX_RADIUS:g} cells")
    return v


def check_settings(method: Any, turning_radius: Any, robot_radius: Any,
                   reverse: Any = False) -> TrajectorySettings:
    """The settings, or UserError naming the field that is wrong.  The method's own limits
    (arc: R <= d/2, dubins: R > d/2) are the core's, checked when smoothing."""
    if not isinstance(method, str) or method not in METHODS:
        raise UserError(f"trajectory method: {method!r} is not one of {', '.join(METHODS)}")
    r = _radius(turning_radius, "R (turning radius)", zero_ok=False)
    a = _radius(robot_radius, "a (robot radius)", zero_ok=True)
    if not isinstance(reverse, (bool, np.bool_)):
        raise UserError(f"reverse: {reverse!r} is not true or false")
    return TrajectorySettings(method, r, a, bool(reverse) and method == "dubins")


@dataclass(frozen=True, eq=False)
class AgentTrajectory:
    """One agent's smoothed path and its certificate (``agent`` None: the classic run)."""

    agent: int | None
    trajectory: Any  # sfc_core.trajectory.Trajectory
    certificate: Any  # sfc_core.trajectory.Certificate
    waypoints: int  # grid path waypoints smoothed


@dataclass(frozen=True, eq=False)
class TrajectoryResult:
    """The trajectories of the run shown at step ``t`` with ``settings``; ``note`` says why
    there are none (a one-waypoint path, a mosaic), ``error`` what the core refused."""

    settings: TrajectorySettings
    key: tuple
    t: int
    agents: tuple[AgentTrajectory, ...]
    seconds: float
    note: str = ""
    error: str = ""

    @property
    def fallbacks(self) -> int:
        return sum(len(a.trajectory.fallbacks) for a in self.agents)

    @property
    def violations(self) -> int:
        return sum(len(a.certificate.violations) for a in self.agents)


def _digest(a: np.ndarray) -> bytes:
    return hashlib.blake2b(np.ascontiguousarray(a).tobytes(), digest_size=16).digest()


def _paths(snap) -> list[tuple[int | None, np.ndarray]]:
    """(agent, waypoints) of every path the snapshot shows for run A."""
    if snap.agents:
        return [(a.index, np.asarray(a.path)) for a in snap.agents]
    return [(None, np.asarray(snap.path))]


def content_key(snap, settings: TrajectorySettings) -> tuple:
    """What a trajectory result depends on: the settings, the lattice, every path smoothed,
    O and the ground truth at t."""
    return (settings, snap.grid_version, snap.curve, snap.iteration,
            snap.cell_block is not None,
            tuple((i, len(p), _digest(p)) for i, p in _paths(snap)),
            _digest(np.packbits(np.asarray(snap.detected, bool))),
            _digest(np.packbits(np.asarray(snap.blocked, bool))))


def smooth_snapshot(snap, settings: TrajectorySettings, key: tuple | None = None
                    ) -> TrajectoryResult:
    """Smooth and certify every path of run A at the snapshot's t (``sfc_core.trajectory``).
    The core's refusal of a value (R out of the method's range, ...) is kept as ``error``,
    in the core's words (they start with the field)."""
    if key is None:
        key = content_key(snap, settings)
    t0 = time.perf_counter()

    def done(agents=(), note="", error="") -> TrajectoryResult:
        return TrajectoryResult(settings, key, int(snap.t), tuple(agents),
                                time.perf_counter() - t0, note, error)

    if snap.cell_block is not None:
        return done(note="a mosaic's cells differ in size; trajectories are smoothed on one "
                         "lattice (merge the regions first)")
    from sfc_core.trajectory import certify, smooth

    cells = np.asarray(snap.cells)
    if cells.ndim == 2 and cells.shape[1] == 3:
        return _smooth_voxels(snap, settings, cells, done)
    detected_xy = cells[np.asarray(snap.detected, bool)]
    truth_xy = cells[np.asarray(snap.blocked, bool)]
    out = []
    for agent, path in _paths(snap):
        if len(path) < 2:
            continue
        centres = cells[path].astype(np.float64) + 0.5
        free_xy = np.unique(cells[path], axis=0)  # the cells its grid path covered
        try:
            traj = smooth(centres, method=settings.method,
                          turning_radius=settings.turning_radius, reverse=settings.reverse)
            cert = certify(traj, detected_xy=detected_xy, truth_xy=truth_xy, free_xy=free_xy,
                           robot_radius=settings.robot_radius,
                           turning_radius=settings.turning_radius,
                           side=(int(snap.side), int(snap.side)))
        except ValueError as e:
            return done(error=in_our_words(str(e)))
        except NotImplementedError as e:
            return done(error=f"trajectory method: {settings.method} is not available ({e})")
        out.append(AgentTrajectory(agent, traj, cert, len(path)))
    if not out:
        return done(note="the path has one waypoint so far: step the run to smooth it")
    return done(out)


def _smooth_voxels(snap, settings: TrajectorySettings, cells: np.ndarray, done
                   ) -> TrajectoryResult:
    """``smooth_snapshot`` on voxels: a drone's (``sfc_core.trajectory.smooth3``: arc
    fillets in the plane of each turn, pivots at dead ends), certified against the voxels
    detected by t and the ground truth then (``certify3``), as ``smooth`` does on voxels."""
    from sfc_core.trajectory import smooth3
    from sfc_core.trajectory.certificate3d import certify3

    detected = cells[np.asarray(snap.detected, bool)]
    truth = cells[np.asarray(snap.blocked, bool)]
    side = (int(snap.side),) * 3
    out = []
    for agent, path in _paths(snap):
        if len(path) < 2:
            continue
        try:
            traj = smooth3(cells[path].astype(np.float64) + 0.5, method=settings.method,
                           turning_radius=settings.turning_radius, reverse=settings.reverse)
            cert = certify3(traj, detected=detected, truth=truth,
                            free=np.unique(cells[path], axis=0),
                            robot_radius=settings.robot_radius,
                            turning_radius=settings.turning_radius, side=side)
        except ValueError as e:
            return done(error=in_our_words(str(e)))
        out.append(AgentTrajectory(agent, traj, cert, len(path)))
    if not out:
        return done(note="the path has one waypoint so far: step the run to smooth it")
    return done(out)


FIELD_NAMES = {"turning_radius": "R (turning radius)", "robot_radius": "a (robot radius)",
               "method": "trajectory method", "spacing": "trajectory spacing"}
_PROBE = np.array([[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [2.5, 1.5]])  # two corners


def in_our_words(message: str) -> str:
    """The core's message, its field named as the Trajectory controls name it."""
    field, sep, rest = message.partition(":")
    name = FIELD_NAMES.get(field.strip().replace("--", "").replace("-", "_"))
    return f"{name}:{rest}" if sep and name else message


def check_with_core(settings: TrajectorySettings) -> None:
    """UserError when the core refuses the method's R (arc: R <= d/2, dubins: R > d/2, ...),
    found by smoothing a two-corner path: at once, not a frame later on the real path."""
    from sfc_core.trajectory import smooth

    try:
        smooth(_PROBE, method=settings.method, turning_radius=settings.turning_radius)
    except ValueError as e:
        raise UserError(in_our_words(str(e))) from None
    except NotImplementedError as e:  # a method the core does not offer (yet)
        raise UserError(f"trajectory method: {settings.method} is not available ({e})") \
            from None


class TrajectoryOverlay:
    """The Trajectory controls' shared state (every tab sees one) and the newest result.

    The view calls ``update`` from its loop; the panel's callbacks call the setters and the
    exports (``current``) from viser's thread pool; one lock guards the state, and a result
    is never changed once made."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.enabled = False
        self.settings = TrajectorySettings()
        self.result: TrajectoryResult | None = None
        self.clock = time.perf_counter
        self._computed_at = -math.inf
        self.computations = 0  # smoothings done (tests, benchmarks)

    def set_enabled(self, on: bool) -> None:
        with self.lock:
            self.enabled = bool(on)

    def set_settings(self, method: Any = None, turning_radius: Any = None,
                     robot_radius: Any = None, reverse: Any = None) -> str:
        """Change some settings (None: keep); UserError naming the field, the settings then
        unchanged.  A new method whose range the R in force is outside of (arc's R <= d/2,
        dubins' R > d/2) takes that method's default R; the note returned says so ("" when
        nothing but the change asked for changed).  Picking dubins turns reversing on (a
        forward-only car cannot follow a grid path, ``FORWARD_ONLY``) unless ``reverse``
        says otherwise."""
        with self.lock:
            s = self.settings
            if reverse is None:
                reverse = s.reverse or (method == "dubins" and s.method != "dubins")
            new = check_settings(s.method if method is None else method,
                                 s.turning_radius if turning_radius is None else turning_radius,
                                 s.robot_radius if robot_radius is None else robot_radius,
                                 reverse)
            note = ""
            try:
                check_with_core(new)
            except UserError as e:
                r = METHOD_DEFAULT_R.get(new.method)
                if method is None or turning_radius is not None or r is None:
                    raise
                new = dataclasses.replace(new, turning_radius=r)
                check_with_core(new)
                note = f"R (turning radius) set to {r:g}: {str(e).partition(': ')[2]}"
            self.settings = new
            return note

    def due(self, snap) -> bool:
        """Whether the view should recompute now (see the module docstring)."""
        with self.lock:
            if not self.enabled:
                return False
            res = self.result
            if res is not None and snap.mode.value == "running":
                if res.seconds > PLAY_BUDGET_S or \
                        self.clock() - self._computed_at < PLAY_REFRESH_S:
                    return False
            return res is None or res.key != content_key(snap, self.settings)

    def update(self, snap) -> TrajectoryResult | None:
        """The result to draw for ``snap``: recomputed when ``due``, else the last one (None
        while off)."""
        with self.lock:
            if not self.enabled:
                return None
            if self.due(snap):
                self.result = smooth_snapshot(snap, self.settings)
                self._computed_at = self.clock()
                self.computations += 1
            return self.result

    def current(self, snap) -> TrajectoryResult:
        """The result for exactly this snapshot and the settings (the exports): the drawn
        one when it is, else computed afresh (the drawing is left as it is)."""
        with self.lock:
            settings, res = self.settings, self.result
        key = content_key(snap, settings)
        if res is not None and res.key == key:
            return res
        return smooth_snapshot(snap, settings, key)


# -- documents -----------------------------------------------------------------------------------
def _usable(res: TrajectoryResult, what: str) -> TrajectoryResult:
    if res.error:
        raise UserError(f"{what}: {res.error}")
    if not res.agents:
        raise UserError(f"{what}: {res.note or 'nothing to smooth'}")
    return res


def _pairs(res: TrajectoryResult) -> list[tuple[Any, Any]]:
    return [(a.trajectory, a.certificate) for a in res.agents]


def trajectory_json(res: TrajectoryResult) -> bytes:
    """The CLI's ``smooth --json`` document (``app.pipeline.documents.smooth_document``, in
    cells): samples, gear, certificate and fallbacks; several agents' as ``{"agents": [...]}``."""
    from app.pipeline.documents import smooth_document

    res = _usable(res, "download trajectory JSON")
    return msgspec.json.encode(smooth_document(_pairs(res)), enc_hook=_plain)


def trajectory_csv(res: TrajectoryResult) -> bytes:
    """The samples as the CLI's ``smooth -o traj.csv`` writes them: x, y, heading, curvature,
    s, gear (on voxels x, y, z, tx, ty, tz, curvature, s, gear); with several agents an
    ``agent`` column first."""
    res = _usable(res, "download trajectory CSV")
    several = len(res.agents) > 1
    three = res.agents[0].trajectory.samples.shape[1] == 8  # a drone's, on voxels
    columns = "x,y,z,tx,ty,tz,curvature,s" if three else "x,y,heading,curvature,s"
    out = io.StringIO()
    out.write(("agent," if several else "") + columns + ",gear\n")
    for i, a in enumerate(res.agents):
        traj = a.trajectory
        table = np.column_stack([traj.samples, traj.gears])
        fmt = ["%.9g"] * traj.samples.shape[1] + ["%d"]
        if several:
            table = np.column_stack([np.full(len(table), i), table])
            fmt = ["%d", *fmt]
        np.savetxt(out, table, fmt=fmt, delimiter=",")
    return out.getvalue().encode()


def _plain(obj: Any) -> Any:
    """numpy scalars and arrays in a certificate's dict, as JSON numbers and lists."""
    if isinstance(obj, (np.generic, np.ndarray)):
        return obj.tolist()
    raise NotImplementedError(f"cannot encode {type(obj).__name__}")


"""A scenario's map and run in other tools' formats: a ROS map_server yaml + PGM, a MovingAI
``.map``, and an MCAP file of ``nav_msgs/msg/Path`` and ``nav_msgs/msg/OccupancyGrid``
messages (what Foxglove and ROS 2 tools read), written with ``mcap`` + ``mcap-ros2-support``
(the ``[ros]`` extra), no ROS install.

Cell (x, y) of the grid is the ROS map's pixel x columns from the left and y rows from the
bottom; a pose on it is ``origin + ((x + 0.5) * resolution, (y + 0.5) * resolution)``, with
the resolution and origin of the ROS map the scenario came from, 1.0 and (0, 0) otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..grid import index_grid
from .ros import encode_pgm, read_ros_map, ros_yaml_text

FRAME = "map"
STEP_SECONDS = 0.1  # a pose's stamp: its step on the path times this


def scenario_grid(scenario: Any) -> np.ndarray:
    """``[y, x]`` bool grid (True = blocked) of a 2D single-lattice scenario's ground truth;
    ValueError naming the curve (3D) or the regions (a mosaic) otherwise."""
    if scenario.mosaic is not None:
        raise ValueError("regions: a mosaic has no single lattice to write as one map image")
    cells = scenario.cells()
    if cells.shape[1] != 2:
        raise ValueError(f"curve: {scenario.curve!r} is 3D; the map formats are 2D")
    grid = index_grid(cells)
    return scenario.blocked_mask()[grid]


def ros_frame(scenario: Any) -> tuple[float, tuple[float, float, float]]:
    """(resolution, origin (x, y, yaw)) of the ROS map the scenario names, else (1.0, 0)."""
    ref = scenario.obstacles.ros_map
    if ref is None:
        return 1.0, (0.0, 0.0, 0.0)
    path = Path(ref)
    if not path.is_absolute():
        path = Path(scenario.base_dir) / path
    meta = read_ros_map(path, field="obstacles.ros_map").meta
    return meta.resolution, meta.origin


def movingai_text(grid: np.ndarray) -> str:
    """A MovingAI ``.map`` of a ``[y, x]`` grid: the file's first row is the top (largest y),
    ``@`` blocked and ``.`` free."""
    g = np.asarray(grid, dtype=bool)
    h, w = g.shape
    rows = ["".join("@" if v else "." for v in row) for row in g[::-1]]
    return f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n"


def ros_files(grid: np.ndarray, yaml_path: Path, resolution: float = 1.0,
              origin: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[Path, bytes, bytes]:
    """(image path, yaml bytes, PGM bytes) of a map_server pair: the PGM beside the yaml,
    named after it, and named in the yaml relative to the yaml's folder."""
    image = yaml_path.with_suffix(".pgm")
    text = ros_yaml_text(image.name, resolution, tuple(origin))  # type: ignore[arg-type]
    return image, text.encode(), encode_pgm(grid)


# --------------------------------------------------------------------------- MCAP

_HEADER = """std_msgs/Header header
"""
_DEFS = {
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "nav_msgs/MapMetaData": ("builtin_interfaces/Time map_load_time\nfloat32 resolution\n"
                             "uint32 width\nuint32 height\ngeometry_msgs/Pose origin\n"),
}
_SEP = "=" * 80 + "\n"


def _msgdef(body: str, deps: Sequence[str]) -> str:
    return body + "".join(f"{_SEP}MSG: {d}\n{_DEFS[d]}" for d in deps)


PATH_MSGDEF = _msgdef(_HEADER + "geometry_msgs/PoseStamped[] poses\n", [
    "std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseStamped",
    "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"])
GRID_MSGDEF = _msgdef(_HEADER + "nav_msgs/MapMetaData info\nint8[] data\n", [
    "std_msgs/Header", "builtin_interfaces/Time", "nav_msgs/MapMetaData",
    "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"])


def _stamp(seconds: float) -> tuple[int, int]:
    ns = int(round(seconds * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def _along_moves(pts: np.ndarray, angle) -> np.ndarray:
    """Each pose's ``angle`` (of a move's (dx, dy[, dz])) along the move into it (the first
    pose: out of it), a wait keeping the angle it had."""
    n = len(pts)
    if n < 2:
        return np.zeros(n)
    d = np.diff(pts, axis=0)
    moving = np.any(d != 0, axis=1)
    a_in = angle(d)
    # the last move at or before each pose (forward fill over waits)
    idx = np.where(moving, np.arange(n - 1), -1)
    np.maximum.accumulate(idx, out=idx)
    first = a_in[int(np.argmax(moving))] if moving.any() else 0.0
    out = np.empty(n)
    out[0] = first
    out[1:] = np.where(idx >= 0, a_in[np.maximum(idx, 0)], first)
    return out


def headings(xy: np.ndarray) -> np.ndarray:
    """Yaw of each pose of a path of cells: the direction of the move into it (the first
    pose: of the move out of it); a wait keeps the heading it had."""
    return _along_moves(np.asarray(xy, dtype=float).reshape(-1, 2),
                        lambda d: np.arctan2(d[:, 1], d[:, 0]))


def pitches(xyz: np.ndarray) -> np.ndarray:
    """Pitch of each pose of a path of voxels (positive nose down): along the move into it
    (the first: out of it), a wait keeping the last; a vertical move pitches by -+pi/2 and
    keeps the yaw it had."""
    return _along_moves(np.asarray(xyz, dtype=float).reshape(-1, 3),
                        lambda d: -np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])))


# ROS 2 CDR (little-endian, XCDR1), written here with numpy: a Python dict per pose, as the
# mcap-ros2 writer takes them, costs about 2.5 KB each (500 MB for an iteration-8 maze).  The
# encoding is checked by decoding the file with mcap-ros2-support (tests/cli/test_export.py).
_CDR_LE = b"\x00\x01\x00\x00"
_FRAME_CDR = np.frombuffer(FRAME.encode() + b"\x00", np.uint8)


def _header(sec: int, nsec: int) -> bytes:
    """std_msgs/Header at an offset that is a multiple of 4."""
    return np.array([sec, nsec, len(_FRAME_CDR)], "<u4").tobytes() + _FRAME_CDR.tobytes()


def _pad(buf: bytearray, align: int) -> None:
    buf += b"\x00" * (-len(buf) % align)  # offsets count from after the encapsulation


def path_cdr(xy: np.ndarray, resolution: float, origin: Sequence[float],
             yaw: np.ndarray | None = None, seconds: np.ndarray | None = None,
             centres: bool = True, pitch: np.ndarray | None = None) -> bytes:
    """The CDR bytes of a nav_msgs/msg/Path of a path of cells: one PoseStamped per step,
    stamped step x STEP_SECONDS, at the cell's centre, facing ``headings``.  A trajectory's
    samples give their own ``yaw`` and ``seconds`` and are points already (``centres``
    False: (x, y) in cell units, not a cell whose centre is taken).  ``xy`` may be (n, 3) on
    voxels: z is written too, and ``pitch`` (rad, positive nose down, as ROS's y axis turns)
    tilts each pose (default: along the move into it)."""
    xy = np.asarray(xy, dtype=float)
    xy = xy.reshape(-1, 3 if xy.ndim == 2 and xy.shape[1] == 3 else 2)
    n = len(xy)
    if seconds is None:
        seconds = np.arange(n) * STEP_SECONDS
    ns = np.rint(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64)
    if yaw is None:
        yaw = headings(xy[:, :2])
    if pitch is None:
        pitch = pitches(xy) if xy.shape[1] == 3 else np.zeros(n)
    shift = 0.5 if centres else 0.0
    values = np.zeros((n, 7))
    values[:, 0] = float(origin[0]) + (xy[:, 0] + shift) * resolution
    values[:, 1] = float(origin[1]) + (xy[:, 1] + shift) * resolution
    if xy.shape[1] == 3:
        values[:, 2] = (xy[:, 2] + shift) * resolution
    # yaw about z, then pitch about the new y (no roll)
    cy, sy, cp, sp = np.cos(yaw / 2), np.sin(yaw / 2), np.cos(pitch / 2), np.sin(pitch / 2)
    values[:, 3] = -sy * sp
    values[:, 4] = cy * sp
    values[:, 5] = sy * cp
    values[:, 6] = cy * cp
    t_end = int(ns[-1]) if n else 0
    body = bytearray(_header(t_end // 10**9, t_end % 10**9))
    body += np.uint32(n).astype("<u4").tobytes()
    if n == 0:
        return _CDR_LE + bytes(body)
    hdr = np.zeros((n, 3), "<u4")
    hdr[:, 0] = ns // 10**9
    hdr[:, 1] = ns % 10**9
    hdr[:, 2] = len(_FRAME_CDR)
    frame = np.broadcast_to(_FRAME_CDR, (n, len(_FRAME_CDR)))
    # The first pose may need padding before its doubles; every later one then starts at
    # the same alignment when its own size is a multiple of 8 (so for "map"), and is one
    # row of a byte array.
    head = 12 + len(_FRAME_CDR)
    lead0 = -(len(body) + head) % 8
    after = len(body) + head + lead0 + 56
    lead = -(after + head) % 8
    size = head + lead + 56
    assert size % 8 == 0, "a FRAME whose poses do not repeat at one alignment"
    body += hdr[0].tobytes() + frame[0].tobytes() + bytes(lead0)
    body += values[0].astype("<f8").tobytes()
    rows = np.zeros((n - 1, size), np.uint8)
    rows[:, :12] = hdr[1:].view(np.uint8).reshape(n - 1, 12)
    rows[:, 12:head] = frame[1:]
    rows[:, head + lead:] = values[1:].astype("<f8").view(np.uint8).reshape(n - 1, 56)
    return _CDR_LE + bytes(body) + rows.tobytes()


def grid_cdr(values: np.ndarray, resolution: float, origin: Sequence[float],
             seconds: float = 0.0) -> bytes:
    """The CDR bytes of a nav_msgs/msg/OccupancyGrid of ``[y, x]`` int8 values (row-major
    from the bottom-left cell)."""
    h, w = values.shape
    sec, nsec = _stamp(seconds)
    body = bytearray(_header(sec, nsec))
    _pad(body, 4)
    body += np.array([sec, nsec], "<u4").tobytes()
    body += np.float32(resolution).astype("<f4").tobytes()
    body += np.array([w, h], "<u4").tobytes()
    _pad(body, 8)
    yaw = float(origin[2])
    body += np.array([float(origin[0]), float(origin[1]), 0.0, 0.0, 0.0, math.sin(yaw / 2),
                      math.cos(yaw / 2)], "<f8").tobytes()
    body += np.uint32(h * w).astype("<u4").tobytes()
    body += np.ascontiguousarray(values, dtype=np.int8).tobytes()
    return _CDR_LE + bytes(body)


def path_topics(k: int, name: str = "path") -> list[str]:
    """The Path topic of each of ``k`` agents (``name``: "path", or "trajectory" for the
    smoothed one)."""
    return [f"/sfc/{name}"] if k == 1 else [f"/sfc/agent{i}/{name}" for i in range(k)]


def write_mcap(path: Path, paths_xy: Sequence[np.ndarray], truth: np.ndarray | None,
               detected: np.ndarray, visited: np.ndarray, resolution: float = 1.0,
               origin: Sequence[float] = (0.0, 0.0, 0.0),
               trajectories: Sequence[np.ndarray] = ()) -> dict[str, int]:
    """Write one Path per agent (``path_topics``), the ground truth on ``/sfc/map`` (100
    blocked, 0 free) and the detected map on ``/sfc/detected_map`` (100 detected, 0 visited,
    -1 never known); ``truth``, ``detected`` and ``visited`` are ``[y, x]`` bool grids.
    ``trajectories``: each agent's smoothed samples (``sfc_core.trajectory``: x, y, heading,
    curvature, s, in cell units; on voxels x, y, z, tangent, curvature, s), a second Path
    per agent (``/sfc/trajectory``), stamped by arc length at one cell a second.  On voxels
    (``paths_xy`` of (x, y, z) rows, ``truth`` None or 3D) only the Paths are written, with
    z.  Returns the messages written per topic."""
    try:
        from mcap.writer import Writer
    except ImportError:
        raise ValueError("--mcap: needs the mcap package (pip install 'sfc-viewer[ros]')"
                         ) from None
    end = max((len(p) for p in paths_xy), default=1)
    t_end = int(round(max(end - 1, 0) * STEP_SECONDS * 1e9))
    known = np.where(detected, 100, np.where(visited, 0, -1)).astype(np.int8)
    counts: dict[str, int] = {}
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="sfc-viewer")
        path_schema = writer.register_schema("nav_msgs/msg/Path", "ros2msg",
                                             PATH_MSGDEF.encode())
        grid_schema = writer.register_schema("nav_msgs/msg/OccupancyGrid", "ros2msg",
                                             GRID_MSGDEF.encode())

        def put(topic: str, schema: int, data: bytes, t: int) -> None:
            channel = writer.register_channel(topic, "cdr", schema)
            writer.add_message(channel, t, data, t)
            counts[topic] = counts.get(topic, 0) + 1

        if truth is not None and truth.ndim == 2:  # an OccupancyGrid is 2D: voxels, Paths only
            put("/sfc/map", grid_schema,
                grid_cdr(np.where(truth, 100, 0).astype(np.int8), resolution, origin), 0)
        for topic, xy in zip(path_topics(len(paths_xy)), paths_xy):
            put(topic, path_schema, path_cdr(xy, resolution, origin), t_end)
        for topic, samples in zip(path_topics(len(trajectories), "trajectory"), trajectories):
            if samples.shape[1] == 8:  # voxels (``arc3d``): x, y, z, tangent, curvature, s
                tx, ty, tz = samples[:, 3], samples[:, 4], samples[:, 5]
                put(topic, path_schema,
                    path_cdr(samples[:, :3], resolution, origin, yaw=np.arctan2(ty, tx),
                             pitch=-np.arctan2(tz, np.hypot(tx, ty)), seconds=samples[:, 7],
                             centres=False), t_end)
                continue
            put(topic, path_schema,
                path_cdr(samples[:, :2], resolution, origin, yaw=samples[:, 2],
                         seconds=samples[:, 4], centres=False), t_end)
        if truth is not None and truth.ndim == 2:
            put("/sfc/detected_map", grid_schema,
                grid_cdr(known, resolution, origin, t_end / 1e9), t_end)
        writer.finish()
    return counts

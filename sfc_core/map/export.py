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


def _stamp(seconds: float) -> dict[str, int]:
    ns = int(round(seconds * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _quaternion(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def headings(xy: np.ndarray) -> np.ndarray:
    """Yaw of each pose of a path of cells: the direction of the move into it (the first
    pose: of the move out of it); a wait keeps the heading it had."""
    n = len(xy)
    yaw = np.zeros(n)
    d = np.diff(np.asarray(xy, dtype=float), axis=0)
    moving = np.any(d != 0, axis=1)
    last = 0.0
    if n > 1 and moving.any():
        first = d[int(np.argmax(moving))]
        last = math.atan2(first[1], first[0])
    yaw[0] = last
    for i in range(1, n):
        if moving[i - 1]:
            last = math.atan2(d[i - 1, 1], d[i - 1, 0])
        yaw[i] = last
    return yaw


def path_poses(xy: np.ndarray, resolution: float, origin: Sequence[float]) -> list[dict]:
    """PoseStamped dicts of a path of cells (one per step, stamped step x STEP_SECONDS)."""
    ox, oy = float(origin[0]), float(origin[1])
    out = []
    for step, ((x, y), yaw) in enumerate(zip(np.asarray(xy).tolist(), headings(xy))):
        out.append({
            "header": {"stamp": _stamp(step * STEP_SECONDS), "frame_id": FRAME},
            "pose": {"position": {"x": ox + (x + 0.5) * resolution,
                                  "y": oy + (y + 0.5) * resolution, "z": 0.0},
                     "orientation": _quaternion(float(yaw))},
        })
    return out


def _grid_msg(values: np.ndarray, resolution: float, origin: Sequence[float]) -> dict:
    """An OccupancyGrid of ``[y, x]`` int8 values (row-major from the bottom-left cell)."""
    h, w = values.shape
    return {
        "header": {"stamp": _stamp(0.0), "frame_id": FRAME},
        "info": {"map_load_time": _stamp(0.0), "resolution": float(resolution),
                 "width": int(w), "height": int(h),
                 "origin": {"position": {"x": float(origin[0]), "y": float(origin[1]),
                                         "z": 0.0},
                            "orientation": _quaternion(float(origin[2]))}},
        "data": np.ascontiguousarray(values, dtype=np.int8).ravel().tolist(),
    }


def path_topics(k: int) -> list[str]:
    """The Path topic of each of ``k`` agents."""
    return ["/sfc/path"] if k == 1 else [f"/sfc/agent{i}/path" for i in range(k)]


def write_mcap(path: Path, paths_xy: Sequence[np.ndarray], truth: np.ndarray,
               detected: np.ndarray, visited: np.ndarray, resolution: float = 1.0,
               origin: Sequence[float] = (0.0, 0.0, 0.0)) -> dict[str, int]:
    """Write one Path per agent (``path_topics``), the ground truth on ``/sfc/map`` (100
    blocked, 0 free) and the detected map on ``/sfc/detected_map`` (100 detected, 0 visited,
    -1 never known); ``truth``, ``detected`` and ``visited`` are ``[y, x]`` bool grids.
    Returns the messages written per topic."""
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise ValueError("--mcap: needs the mcap and mcap-ros2-support packages (pip install "
                         "'sfc-viewer[ros]')") from None
    counts: dict[str, int] = {}
    end = max((len(p) for p in paths_xy), default=1)
    t_end = int(round(max(end - 1, 0) * STEP_SECONDS * 1e9))
    known = np.where(detected, 100, np.where(visited, 0, -1)).astype(np.int8)
    with open(path, "wb") as f:
        writer = Writer(f)
        path_schema = writer.register_msgdef("nav_msgs/msg/Path", PATH_MSGDEF)
        grid_schema = writer.register_msgdef("nav_msgs/msg/OccupancyGrid", GRID_MSGDEF)
        writer.write_message("/sfc/map", grid_schema,
                             _grid_msg(np.where(truth, 100, 0), resolution, origin), 0, 0)
        for topic, xy in zip(path_topics(len(paths_xy)), paths_xy):
            msg = {"header": {"stamp": _stamp(t_end / 1e9), "frame_id": FRAME},
                   "poses": path_poses(xy, resolution, origin)}
            writer.write_message(topic, path_schema, msg, t_end, t_end)
            counts[topic] = 1
        writer.write_message("/sfc/detected_map", grid_schema,
                             _grid_msg(known, resolution, origin), t_end, t_end)
        writer.finish()
    counts["/sfc/map"] = counts["/sfc/detected_map"] = 1
    return counts

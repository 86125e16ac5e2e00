"""``sfc-viewer export SCN --ros out.yaml --movingai out.map --mcap run.mcap``: a scenario's
map (and, for MCAP, its run) in the formats ROS, Foxglove and the MovingAI benchmarks use
(``sfc_core.map.export``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def add_parser(sub) -> None:
    """The ``export`` sub-command's options."""
    from sfc_core.strategies import STRATEGIES

    p = sub.add_parser("export", help="write a scenario's map as a ROS yaml + PGM or a "
                       "MovingAI .map, and its run as MCAP (nav_msgs/Path)")
    p.add_argument("scenario", help="scenario JSON, MovingAI .map or ROS map .yaml")
    p.add_argument("--ros", metavar="OUT.yaml",
                   help="ROS map_server yaml; the PGM goes beside it (OUT.pgm)")
    p.add_argument("--movingai", metavar="OUT.map", help="MovingAI .map")
    p.add_argument("--mcap", metavar="RUN.mcap",
                   help="the run: each agent's nav_msgs/msg/Path, and OccupancyGrids of the "
                   "ground truth and the detected map (needs the [ros] extra)")
    p.add_argument("--strategy", choices=list(STRATEGIES), default="paper",
                   help="the next-waypoint rule of the run written to --mcap")
    p.add_argument("--trajectory", choices=["arc", "dubins", "spline", "none"], default="arc",
                   help="the smoothed trajectory written to --mcap as a second Path per agent "
                   "(/sfc/trajectory; default arc at r = d/2; none: leave it out; a mosaic "
                   "has none; on voxels arc only, with z)")


def _scenario(text: str):
    from sfc_core.scenario import load_scenario, scenario_from_movingai

    path = Path(text)
    if path.suffix.lower() == ".map":
        from sfc_core.map import read_movingai

        from sfc_core.map.files import read_text
        from sfc_core.map.movingai import MAX_MAP_BYTES

        read_movingai(path, field="scenario")  # the file's own errors, named
        return scenario_from_movingai(read_text(path, "scenario", MAX_MAP_BYTES), path.stem)
    return load_scenario(path)


def cmd_export(args: argparse.Namespace) -> int:
    from app.cli.commands import fail
    from app.outputs import OutputError, check_output, write_atomic
    from sfc_core.map.export import ros_files, ros_frame, scenario_grid
    from sfc_core.scenario import ScenarioError

    outs = [(opt, getattr(args, opt)) for opt in ("ros", "movingai", "mcap")
            if getattr(args, opt)]
    if not outs:
        return fail("export: give at least one of --ros OUT.yaml, --movingai OUT.map, "
                    "--mcap RUN.mcap")
    try:
        for opt, out in outs:
            check_output(Path(out), f"--{opt}")
        if args.ros:
            check_output(Path(args.ros).with_suffix(".pgm"), "--ros")
        scenario = _scenario(args.scenario)
        voxels = scenario.mosaic is None and scenario.cells().shape[1] == 3
        # voxels: --mcap writes their Paths (with z); the map formats are 2D and say so
        grid = None if voxels and not (args.ros or args.movingai) else scenario_grid(scenario)
        resolution, origin = ros_frame(scenario)
        written: list[Path] = []
        if args.ros:
            yaml_path = Path(args.ros)
            assert grid is not None  # (scenario_grid refused voxels above)
            image, text, pgm = ros_files(grid, yaml_path, resolution, origin)
            write_atomic(image, _writer(pgm), "--ros")
            write_atomic(yaml_path, _writer(text), "--ros")
            written += [yaml_path, image]
        if args.movingai:
            from sfc_core.map.export import movingai_text

            assert grid is not None
            body = movingai_text(grid).encode()
            write_atomic(Path(args.movingai), _writer(body), "--movingai")
            written.append(Path(args.movingai))
        if args.mcap:
            written.append(_write_mcap(scenario, grid, Path(args.mcap), args.strategy,
                                       resolution, origin, args.trajectory))
    except OutputError as exc:
        return fail(str(exc), 1)
    except (ScenarioError, ValueError) as exc:
        return fail(str(exc))
    for w in scenario.warnings:
        print(f"sfc-viewer: warning: {w}", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    return 0


def _write_mcap(scenario, grid, out: Path, strategy: str, resolution: float, origin,
                trajectory: str = "arc") -> Path:
    import numpy as np

    from app.outputs import write_atomic
    from sfc_core.grid import index_grid
    from sfc_core.map.export import write_mcap
    from sfc_core.run import run_scenario

    if scenario.agents > 1 and strategy != "paper":
        raise ValueError(f"--strategy: several agents run the paper's rule only, not "
                         f"{strategy!r}")
    result = run_scenario(scenario, strategy=strategy)
    p: Any = result.planner
    cells = scenario.cells()
    k = getattr(p, "k", None)  # a team's planner: one path per agent, a method
    paths = [p.path(i) for i in range(k)] if k is not None else [p.path]
    if cells.shape[1] == 3:  # voxels: no OccupancyGrid (2D), the Paths carry z
        detected = np.asarray(p.detected, dtype=bool)
        visited = np.asarray(p.visited, dtype=bool)
    else:
        where = index_grid(cells)
        detected = np.asarray(p.detected, dtype=bool)[where]
        visited = np.asarray(p.visited, dtype=bool)[where]

    trajectories = []
    if trajectory != "none" and result.graph.areas is None:
        from sfc_core.trajectory import smooth_run

        trajectories = [traj.samples for traj, _ in smooth_run(result, method=trajectory)]

    def write(tmp: Path) -> None:
        write_mcap(tmp, [cells[np.asarray(q)] for q in paths], grid, detected, visited,
                   resolution, origin, trajectories)

    write_atomic(out, write, "--mcap")
    return out


def _writer(data: bytes):
    def write(tmp: Path) -> None:
        tmp.write_bytes(data)

    return write

"""``sfc-viewer share SCENARIO -o run.html``: the command line's front of the replay pipeline
(``app.pipeline.replay``), which the viewer's Share button and the notebook's ``app.share``
call too.  Every failure is one line and exit code 2, as issue 23 asks of this command: bad
options, a missing scenario, an unwritable ``-o`` and a disk that fills alike.

``--json`` prints one object: ``output`` (the file), ``bytes``, ``frames``,
``steps_per_frame``, ``steps`` (the run's events, or clock steps with several agents or
movers), ``thinned`` (frames were dropped to stay under ``max_mb``), ``max_mb``, ``seconds``
(plan, draw and serialize) and ``notes``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from app.pipeline.replay import DEFAULT_FPS, DEFAULT_MAX_MB, FPS_RANGE, ShareOptions, build_replay

SUFFIXES = (".html", ".htm")


def add_parser(sub) -> None:
    from sfc_core.strategies import STRATEGIES

    # smooth's methods, written out as smooth's --method is: importing the trajectory package
    # here would load numpy and numba before the start-up peek sets the kernels' mode
    # (tests/cli/test_startup.py)
    methods = ("arc", "dubins", "spline")

    p = sub.add_parser("share", help="one self-contained HTML file that replays a run with no "
                       "server (docs/guide/share.md)")
    p.add_argument("scenario", help="scenario file, or a static scenario's name (example1)")
    p.add_argument("-o", "--output", required=True, help="run.html")
    p.add_argument("--strategy", choices=list(STRATEGIES), default=None,
                   help="the next-waypoint rule (default paper)")
    p.add_argument("--agents", type=int, metavar="K", default=None,
                   help="agents sharing the curve (default: the scenario's, or 1)")
    p.add_argument("--split", choices=["balanced", "equal"], default=None,
                   help="how the curve is cut among the agents (default: the scenario's)")
    p.add_argument("--trajectory", nargs="?", const="arc", default=None, choices=list(methods),
                   metavar="METHOD", help="draw the smoothed trajectory over the path (arc, "
                   "the default, dubins or spline)")
    p.add_argument("--steps-per-frame", type=int, default=None, metavar="N",
                   help="steps a frame (default: enough for at most 300 frames)")
    p.add_argument("--fps", type=int, default=DEFAULT_FPS,
                   help=f"frames per second, {FPS_RANGE[0]}..{FPS_RANGE[1]} (default "
                   f"{DEFAULT_FPS})")
    p.add_argument("--max-mb", type=float, default=DEFAULT_MAX_MB, metavar="MB",
                   help="the file's cap in MB (10^6 bytes); a larger run is drawn with fewer "
                   f"frames, and its page says so (default {DEFAULT_MAX_MB:g})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def fail(message: str) -> int:
    print(f"sfc-viewer: error: {message}", file=sys.stderr)
    return 2


def cmd_share(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from app.outputs import OutputError
    from app.outputs import check_output as check_folder
    from app.pipeline.replay import planned_controller

    t0 = time.perf_counter()

    out = Path(args.output)
    options = ShareOptions(strategy=args.strategy, agents=args.agents, split=args.split,
                           trajectory=args.trajectory, steps_per_frame=args.steps_per_frame,
                           fps=args.fps, max_mb=args.max_mb)
    progress = Progress(TextColumn("share"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("frames"), TimeElapsedColumn(),
                        console=Console(stderr=True),
                        disable=args.quiet or args.json or not sys.stderr.isatty(),
                        transient=True)
    try:
        if out.suffix.lower() not in SUFFIXES:
            raise ValueError(f"-o: {out.name} must end in .html")
        check_folder(out)
        options.checked()  # before any work
        ctl = planned_controller(args.scenario, options)  # a bad scenario fails here
        with progress:
            bar = progress.add_task("share", total=None)
            replay = build_replay(args.scenario, options, controller=ctl,
                                  progress=lambda i, n: progress.update(bar, completed=i,
                                                                        total=n))
        replay.save(out)
    except (OutputError, OSError) as exc:  # an unwritable folder, a full disk
        return fail(str(exc))
    except ValueError as exc:  # ShareError, UserError, ScenarioError
        return fail(str(exc))
    replay.seconds = time.perf_counter() - t0  # the plan too
    summary = {"output": str(out), "bytes": replay.bytes, "frames": replay.frames,
               "steps_per_frame": replay.steps_per_frame, "steps": replay.total,
               "thinned": replay.thinned, "max_mb": replay.max_mb,
               "seconds": round(replay.seconds, 3), "notes": replay.notes}
    if args.json:
        json.dump(summary, sys.stdout)
        print()
    else:
        print(f"wrote {out}: {replay.frames} frames of {replay.total:,} steps (a frame every "
              f"{replay.steps_per_frame:,}), {replay.bytes / 1e6:.2f} MB, in "
              f"{replay.seconds:.2f} s", file=sys.stderr)
        for note in replay.notes:
            print(f"sfc-viewer: note: {note}", file=sys.stderr)
    return 0

"""The parser of ``sfc-viewer`` and its ``main``: parse, dispatch to a sub-command, turn
Ctrl-C and a closed pipe into exit codes."""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import sys
from collections.abc import Iterator

from app.cli.commands import HANDLERS, cmd_serve, skip_blas_probe
from app.cli.startup import choose_kernels


class _CurveNames:
    """The curve registry's names as argparse choices, read only when a value is checked or
    a command's help is shown (hence each --curve's metavar): the registry imports numpy,
    which ``sfc-viewer --help`` has no use for."""

    def _names(self) -> list[str]:
        from sfc_core.curves import CURVES

        return sorted(CURVES)

    def __contains__(self, name: object) -> bool:
        return name in self._names()

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())


CURVE_NAMES = _CurveNames()


def subcommands(parser: argparse.ArgumentParser) -> dict[str, tuple[str, argparse.ArgumentParser]]:
    """Each command's name, its one-line help and its parser (the docs and their tests read
    them; argparse keeps them in a private action)."""
    out: dict[str, tuple[str, argparse.ArgumentParser]] = {}
    for action in parser._actions:  # argparse lists sub-commands only in private actions
        if isinstance(action, argparse._SubParsersAction):  # (no public accessor)
            helps = {a.dest: a.help or "" for a in action._choices_actions}  # their helps
            out.update({name: (helps.get(name, ""), sub) for name, sub in action.choices.items()})
    return out


def build_parser() -> argparse.ArgumentParser:
    from sfc_core.strategies import STRATEGIES

    parser = argparse.ArgumentParser(
        prog="sfc-viewer",
        description="Online obstacle evasion on space-filling curves (Wakode & Sinha).",
    )
    sub = parser.add_subparsers(dest="command")

    def serve_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
        p.add_argument("--port", type=int, default=8080, help="port (default 8080)")
        p.add_argument("--scenario", help="scenario JSON, MovingAI .map or ROS map .yaml "
                       "to open")
        p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                       help="another page origin (scheme://host:port) whose pages may use "
                       "the viewer, e.g. a reverse proxy's; repeatable.  By default only "
                       "the viewer's own page may (docs/security.md)")
        p.add_argument("--token", metavar="TOKEN",
                       help="the students' join token (default: a random one whenever "
                       "--host is not loopback; given on loopback, it is asked for there "
                       "too).  The presenter's link has its own random token "
                       "(docs/guide/class.md)")
        p.add_argument("--no-token", action="store_true",
                       help="no join token beyond loopback: anyone who reaches the port may "
                       "use the viewer (warned loudly)")
        p.add_argument("--sessions", choices=["per-tab", "follow", "shared"],
                       default="per-tab",
                       help="per-tab (default): the first tab presents and every other tab "
                       "has its own map and run; follow: the other tabs follow the "
                       "presenter read-only until they press 'My own session'; shared: one "
                       "map for every tab, as for a projector (docs/guide/class.md)")
        p.add_argument("--max-sessions", type=int, default=30, metavar="N",
                       help="student tabs served at once (default 30); the next is told the "
                       "class is full")
        p.add_argument("--cases", metavar="DIR",
                       help="the folder Files > Test cases saves to and shows (default "
                       "$SFC_VIEWER_CASES, else ~/.sfc-viewer/cases)")

    serve_options(parser)
    serve_options(sub.add_parser("serve", help="start the live viewer (the default)"))

    run = sub.add_parser("run", help="run the planner headless on a scenario")
    run.add_argument("scenario", help="scenario JSON file")
    run.add_argument("--curve", choices=CURVE_NAMES, metavar="CURVE",
                     help="override the scenario's curve: %(choices)s")
    run.add_argument("--iteration", type=int, help="override the scenario's iteration")
    run.add_argument("--start", type=int, help="override the start waypoint")
    run.add_argument("--strategy", choices=list(STRATEGIES), default="paper")
    run.add_argument("--crossing", choices=["unified", "handover"], default="unified",
                     help="how a mosaic's regions are crossed (default unified)")
    run.add_argument("--agents", type=int, metavar="K",
                     help="agents sharing the curve, 1..64 (default: the scenario's, or 1)")
    run.add_argument("--split", choices=["balanced", "equal"],
                     help="how the curve is cut among the agents (default: the scenario's, "
                     "or balanced)")
    run.add_argument("--fail", action="append", default=[], metavar="I@T",
                     help="agent I stops at step T; repeatable")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--json-compact", action="store_true",
                     help="with --json (implied): leave out `cells`, which the curve and "
                     "iteration give (kept on a mosaic)")
    run.add_argument("--fields", metavar="KEY,...",
                     help="with --json (implied): only these top-level keys, in this order,"
                     " e.g. path,metrics")

    bench = sub.add_parser("bench", help="time curve generation and full planner runs")
    bench.add_argument("--iterations", default=None, help="default 6,8,10; 10 with --floor")
    bench.add_argument("--fractions", default="0,0.3")
    bench.add_argument("--repeat", type=int, default=None,
                       help="rounds: best of 3 by default; with --startup, median of 7")
    bench.add_argument("--startup", action="store_true",
                       help="time `sfc-viewer run` on Example 1 against `import numpy, numba`"
                       " and `sfc-viewer --help`, each a fresh process")
    bench.add_argument("--end-to-end", action="store_true",
                       help="time the whole `sfc-viewer run` process (with and without "
                       "--json) on iteration 10 with 30%% random obstacles, against the "
                       "planner's own seconds; best of 3 rounds")
    bench.add_argument("--floor", action="store_true",
                       help="time the planner against one compiled BFS over the same grid"
                       " (the floor), in the same run; default iteration 10 at 0 and 30%%"
                       " obstacles, best of 3 interleaved rounds")
    bench.add_argument("--strategy", default="paper", metavar="S,...",
                       help="with --floor: comma-separated strategies (default paper)")
    bench.add_argument("--out-dir", default=None,
                       help="with --end-to-end: where out.json is written (default /dev/shm"
                       " where it exists: the disk's own write times vary tenfold here)")
    bench.add_argument("--curve", metavar="CURVE[,...]", default="hilbert",
                       help="a curve, as `run --curve` (default %(default)s); with --floor,"
                       " comma-separated, or `2d` for every 2D curve (each at its size"
                       " nearest 2^k: peano 6 for 10)")

    figure = sub.add_parser("figure", help="a static figure of a run, in the paper's style")
    figure.add_argument("scenario")
    figure.add_argument("-o", "--output", required=True, help="out.svg, out.png or out.pdf")
    figure.add_argument("--strategy", choices=list(STRATEGIES), default="paper")
    figure.add_argument("--numbers", action=argparse.BooleanOptionalAction, default=None,
                        help="waypoint numbers (default: on up to 8 x 8, and on voxels up to "
                        "4 x 4 layers)")

    figure.add_argument("--trajectory", nargs="?", const="arc", default=None,
                        choices=["arc", "dubins", "spline"], metavar="METHOD",
                        help="draw the smoothed trajectory over the path (arc, the default,"
                        " dubins or spline)")

    smooth = sub.add_parser("smooth", help="a trajectory a robot can drive, and its "
                            "certificate (docs/guide/trajectories.md)")
    smooth.add_argument("scenario", help="scenario JSON file")
    smooth.add_argument("--method", choices=["arc", "dubins", "spline"], default="arc")
    smooth.add_argument("--turning-radius", type=float, metavar="R",
                        help="cells: arc's r <= 0.5 (default 0.5), dubins' R > 0.5 (default "
                        "1), spline's bound (default 0.25)")
    smooth.add_argument("--robot-radius", type=float, default=0.25, metavar="A",
                        help="cells (default 0.25)")
    smooth.add_argument("--speed", type=float, default=1.0, metavar="V",
                        help="cells per second (default 1)")
    smooth.add_argument("--turn-rate", type=float, default=None, metavar="W",
                        help="rad per second (default: no limit)")
    smooth.add_argument("--cell-size", type=float, default=1.0, metavar="D",
                        help="metres per cell: the output's lengths in metres (default 1)")
    smooth.add_argument("--reverse", action="store_true",
                        help="dubins may drive backwards (Reeds-Shepp)")
    smooth.add_argument("--fallback", choices=["pivot", "three_point"], default="pivot",
                        help="where a corner cannot be smoothed (a reversal): turn in place "
                        "or make a three-point turn (default pivot)")
    smooth.add_argument("--json", action="store_true", help="print one JSON object")
    smooth.add_argument("-o", "--output", help="write the samples as CSV")

    plot = sub.add_parser("plot", help="plot a sweep: metric against density")
    plot.add_argument("results", help="the sweep's CSV")
    plot.add_argument("-o", "--output", required=True)
    plot.add_argument("--metric", default="length",
                      help="a metric column, e.g. length, moves, revisits, turns")
    plot.add_argument("--x", choices=["fraction", "count", "agents"], default=None,
                      help="density as the blocked fraction or the number of blocked cells,"
                      " or makespan and speed-up against the agents K (the default when the"
                      " sweep has an agents axis; else fraction)")

    rec = sub.add_parser("record", help="a GIF or MP4 of a run, drawn as the viewer draws it")
    rec.add_argument("scenario")
    rec.add_argument("-o", "--output", required=True, help="run.gif, or run.mp4 (imageio-ffmpeg)")
    rec.add_argument("--fps", type=int, default=20, help="frames per second, 1..50 (default 20)")
    rec.add_argument("--steps-per-frame", type=int, default=None, metavar="N",
                     help="planner events a frame (default: enough for at most 300 frames)")
    rec.add_argument("--size", type=int, default=800, help="the grid's side in pixels "
                     "(default 800)")
    rec.add_argument("--numbers", action="store_true", help="waypoint numbers (small grids)")
    rec.add_argument("--strategy", choices=list(STRATEGIES), default="paper")
    rec.add_argument("--quiet", action="store_true", help="no progress bar")

    ref = sub.add_parser("refine", help="raise the iteration until sealed pockets open")
    ref.add_argument("scenario")
    ref.add_argument("--max-iteration", type=int, default=None,
                     help="highest iteration to try (default: the curve's limit)")
    ref.add_argument("--strategy", choices=list(STRATEGIES), default="paper",
                     help="the next-waypoint rule of the runs in the table")
    ref.add_argument("--crossing", choices=["unified", "handover"], default="unified",
                     help="how a mosaic's runs cross between regions")
    ref.add_argument("--json", action="store_true")

    it = sub.add_parser("iteration", help="least iteration for a sensing radius (Eq. 1)")
    it.add_argument("--side", type=float, required=True,
                    help="side L of the square region (of the cube, with --dim 3)")
    it.add_argument("--radius", type=float, required=True, help="sensing radius s")
    it.add_argument("--curve", choices=CURVE_NAMES, metavar="CURVE", default=None,
                    help="%(choices)s (default hilbert, or hilbert3d with --dim 3)")
    it.add_argument("--dim", type=int, choices=[2, 3], default=None,
                    help="2 for cells, 3 for voxels (default: the curve's, else 2)")
    it.add_argument("--json", action="store_true",
                    help="one JSON object: the least iteration and the other forms beside it")

    sweep = sub.add_parser("sweep", help="paired sweep over curves, strategies and density")
    sweep.add_argument("--curve", default="hilbert,boustrophedon", help="comma-separated")
    sweep.add_argument("--strategy", default="paper", help="comma-separated")
    sweep.add_argument("--iteration", default="5", help="list or start:stop:step")
    sweep.add_argument("--blocked", default=None,
                       help="fractions: list or range (default 0:0.4:0.1; 0 on a --map-kind "
                       "maze, where it is random clutter added to the maze)")
    sweep.add_argument("--map-kind", default="random",
                       choices=["random", "maze", "rooms", "recursive_division"],
                       help="the map of each run: seeded random clutter (default), or a "
                       "seeded maze or floor of rooms (corridors 1 cell wide)")
    sweep.add_argument("--clustering", default="0", help="list or range, each in [0, 1)")
    sweep.add_argument("--agents", default="1",
                       help="agents sharing the curve, an axis: list or range, e.g. 1,2,4,8 "
                       "(several run the paper's rule only)")
    sweep.add_argument("--split", default="balanced",
                       help="how several agents cut the curve: balanced, equal or both, "
                       "comma-separated")
    sweep.add_argument("--runs", type=int, default=10, help="maps per setting")
    sweep.add_argument("--seed", type=int, default=0)
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="processes (default: every core)")
    where.add_argument("--scheduler", help="Dask scheduler address, tcp://HOST:PORT")
    sweep.add_argument("-o", "--output", required=True, help="CSV file to write")
    sweep.add_argument("--force", action="store_true", help="overwrite existing output")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    from app.cli.check import add_parser as add_check
    from app.cli.export import add_parser as add_export
    from app.cli.share import add_parser as add_share

    add_export(sub)
    add_share(sub)
    add_check(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """The program; ``argv`` None reads this process's own command line, and only then may a
    small ``run`` choose to interpret the kernels (a caller's process keeps its numba)."""
    args = build_parser().parse_args(argv)
    if argv is None:
        choose_kernels(args.command, getattr(args, "scenario", None),
                       getattr(args, "curve", None), getattr(args, "iteration", None))
        if args.command == "run":
            skip_blas_probe()
    handler = HANDLERS.get(args.command, cmd_serve)
    from app.cli.stdout import StdoutError, guarded, silence

    try:
        # The viewer keeps serving with a broken stdout; every other command's output
        # is its result, and failing to write it is an error.
        with guarded() if handler is not cmd_serve else contextlib.nullcontext():
            code = handler(args)
        if argv is None and args.command == "run":
            # The process ends next: its last garbage collection would walk every object
            # numba's compiler made (0.3 s after a big run, which the user waits for);
            # frozen, they are left to the exit, which frees them anyway.
            gc.freeze()
        return code
    except KeyboardInterrupt:
        return 130
    except StdoutError as exc:  # `run --json > /dev/full`: one line, not a traceback
        silence()
        print(f"sfc-viewer: error: cannot write to standard output: {exc.strerror}",
              file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `sfc-viewer run ... | head`: the reader has had enough
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


"""The ``sfc-viewer`` command.

    sfc-viewer [serve] [--host H] [--port P] [--scenario FILE]   the live viewer
    sfc-viewer run SCENARIO [--curve C] [--iteration K] [--start S] [--json]
    sfc-viewer bench [--iterations 6,8,10] [--fractions 0,0.3] [--repeat 3]
    sfc-viewer iteration --side L --radius S
    sfc-viewer refine SCENARIO [--max-iteration K] [--strategy S] [--crossing C] [--json]
    sfc-viewer figure SCENARIO -o out.svg|out.png [--strategy S] [--numbers]
    sfc-viewer plot results.csv -o plot.png [--metric M] [--x fraction|count]
    sfc-viewer sweep --curve C,... --strategy S,... --iteration 5 --blocked 0:0.4:0.05
                     --clustering 0,0.5 --runs 50 --seed 1 [--workers N | --scheduler URL] -o F

Bad input gets one line on stderr that names the field, and exit code 2; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from sfc_core.curves import CURVES

DEFAULT_SCENARIO = Path(__file__).resolve().parent.parent / "static_scenarios" / "example1.json"


def _fail(message: str, code: int = 2) -> int:
    """One line on stderr; 2 for bad input, 1 for an I/O failure (a file not written)."""
    print(f"sfc-viewer: error: {message}", file=sys.stderr)
    return code


def _cmd_run(args: argparse.Namespace) -> int:
    from sfc_core.run import run_scenario
    from sfc_core.scenario import ScenarioError, load_scenario, with_overrides

    try:
        scenario = load_scenario(Path(args.scenario))
        scenario = with_overrides(scenario, curve=args.curve, iteration=args.iteration,
                                  start=args.start)
    except ScenarioError as exc:
        return _fail(str(exc))
    for warning in scenario.warnings:  # a map padded or cropped to the grid, for one
        print(f"sfc-viewer: warning: {warning}", file=sys.stderr)
    result = run_scenario(scenario, strategy=args.strategy, crossing=args.crossing)
    if args.json:
        json.dump(result.to_json_dict(), sys.stdout, separators=(",", ":"))
        sys.stdout.write("\n")
    else:
        print(result.summary())
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from sfc_core.experiments.bench import run_bench

    try:
        iterations = [int(v) for v in args.iterations.split(",")]
        fractions = [float(v) for v in args.fractions.split(",")]
    except ValueError:
        return _fail("--iterations and --fractions take comma-separated numbers")
    c = CURVES[args.curve]
    if any(not c.min_iteration <= k <= c.max_iteration for k in iterations):
        return _fail(f"--iterations: each must be within {c.min_iteration}..{c.max_iteration}"
                     f" for curve {args.curve!r}")
    if any(not 0 <= f < 1 for f in fractions):
        return _fail("--fractions: each must be within [0, 1)")
    if args.repeat < 1:
        return _fail("--repeat: must be at least 1")
    json.dump(run_bench(iterations, fractions, args.repeat, args.curve), sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from app.outputs import OutputError
    from app.sweep_cli import parse_ints, parse_range, run_cli
    from sfc_core.experiments.sweep import parse_names
    from sfc_core.strategies import STRATEGIES
    from sfc_core.experiments.sweep import MAX_WORKERS, SweepSpec

    try:
        spec = SweepSpec(
            curves=parse_names(args.curve, "--curve", list(CURVES)),
            strategies=parse_names(args.strategy, "--strategy", list(STRATEGIES)),
            iterations=parse_ints(args.iteration, "--iteration"),
            blocked=parse_range(args.blocked, "--blocked"),
            clusterings=parse_range(args.clustering, "--clustering"),
            runs=args.runs, seed=args.seed)
        if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
            raise ValueError(f"--workers: {args.workers} must be within 1..{MAX_WORKERS}")
        return run_cli(spec, Path(args.output), workers=args.workers,
                       scheduler=args.scheduler, force=args.force, quiet=args.quiet)
    except OutputError as exc:
        return _fail(str(exc), 1)
    except ValueError as exc:
        message = str(exc)
        for field in ("blocked", "clustering", "runs", "seed", "iteration", "curve",
                      "strategy", "scheduler", "workers"):
            if message.startswith(field + ":"):
                message = "--" + message
        return _fail(message)


def _cmd_figure(args: argparse.Namespace) -> int:
    from app.figures import _check_output, draw_run
    from app.outputs import OutputError
    from sfc_core.run import run_scenario
    from sfc_core.scenario import ScenarioError, load_scenario

    try:
        _check_output(Path(args.output))  # before the run: a bad -o wastes no time
        result = run_scenario(load_scenario(Path(args.scenario)), strategy=args.strategy)
        out = draw_run(result, Path(args.output), numbers=args.numbers)
    except OutputError as exc:
        return _fail(str(exc), 1)
    except (ScenarioError, ValueError) as exc:
        return _fail(str(exc))
    print(f"wrote {out}", file=sys.stderr)
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from app.figures import plot_sweep
    from app.outputs import OutputError

    try:
        out = plot_sweep(Path(args.results), Path(args.output), metric=args.metric, x=args.x)
    except OutputError as exc:
        return _fail(str(exc), 1)
    except ValueError as exc:
        return _fail(str(exc))
    print(f"wrote {out}", file=sys.stderr)
    return 0


def _cmd_refine(args: argparse.Namespace) -> int:
    from sfc_core.experiments.refine import refine
    from sfc_core.scenario import ScenarioError, load_scenario

    try:
        rows = refine(load_scenario(Path(args.scenario)), args.max_iteration, args.strategy,
                      args.crossing)
    except (ScenarioError, ValueError) as exc:
        message = str(exc)
        return _fail("--max-iteration" + message[len("max_iteration"):]
                     if message.startswith("max_iteration") else message)
    if args.json:
        json.dump([r.as_dict() for r in rows], sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(f"{'iteration':>9} {'cells':>9} {'sealed area':>12} {'moves':>9} {'coverage':>9}")
    for r in rows:
        print(f"{str(r.iteration):>9} {r.cells:>9} {r.sealed_area:>12.6f} {r.moves:>9} "
              f"{r.coverage:>8.1f}%")
    last = rows[-1]
    verdict = ("no sealed area left" if last.sealed_area == 0 else
               "sealed area stopped falling: a finer grid does not open what is left"
               if len(rows) > 1 and last.sealed_area >= rows[-2].sealed_area else
               "reached the iteration limit")
    print(verdict)
    return 0


def _cmd_iteration(args: argparse.Namespace) -> int:
    from sfc_core.sensing import half_diagonal, min_iteration, paper_iteration

    try:
        k = min_iteration(args.side, args.radius, base=3 if args.curve == "peano" else 2)
        printed = paper_iteration(args.side, args.radius)
    except ValueError as exc:
        return _fail("--" + str(exc))
    base = 3 if args.curve == "peano" else 2
    print(f"least iteration: {k} (cell half-diagonal "
          f"{half_diagonal(args.side, k, base):.6g} <= radius {args.radius:g})")
    if base == 2:
        if printed is None:
            print("the paper's Eq. (1) as printed: undefined (L / (s sqrt 2) <= 1)")
        else:
            note = "" if printed == k else (
                f"; too coarse: half-diagonal {half_diagonal(args.side, printed):.6g} > "
                f"{args.radius:g}" if printed < k else "")
            print(f"the paper's Eq. (1) as printed: {printed}{note}")
    top = CURVES[args.curve].max_iteration
    if k > top:
        print(f"note: {args.curve} supports iterations up to {top}; a run cannot reach "
              f"{k} (a larger radius or a smaller region would)")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    try:
        from app.viewer import serve
    except ImportError:
        # Until the viewer lands, show the default scenario headless.
        args.scenario = args.scenario or str(DEFAULT_SCENARIO)
        args.curve = args.iteration = args.start = None
        args.strategy, args.crossing = "paper", "unified"
        args.json = False
        return _cmd_run(args)
    from app.origin import normal_origin

    for o in args.allow_origin:
        try:
            normal_origin(o)
        except ValueError as e:
            print(f"sfc-viewer: error: --allow-origin: {e}", file=sys.stderr)
            return 2
    return serve(host=args.host, port=args.port, scenario=args.scenario,
                 allow_origins=tuple(args.allow_origin))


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
        p.add_argument("--scenario", help="scenario JSON or MovingAI .map to open")
        p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                       help="another page origin (scheme://host:port) whose pages may use "
                       "the viewer, e.g. a reverse proxy's; repeatable.  By default only "
                       "the viewer's own page may (README: Security and limits)")

    serve_options(parser)
    serve_options(sub.add_parser("serve", help="start the live viewer (the default)"))

    run = sub.add_parser("run", help="run the planner headless on a scenario")
    run.add_argument("scenario", help="scenario JSON file")
    run.add_argument("--curve", choices=sorted(CURVES), help="override the scenario's curve")
    run.add_argument("--iteration", type=int, help="override the scenario's iteration")
    run.add_argument("--start", type=int, help="override the start waypoint")
    run.add_argument("--strategy", choices=list(STRATEGIES), default="paper")
    run.add_argument("--crossing", choices=["unified", "handover"], default="unified",
                     help="how a mosaic's regions are crossed (default unified)")
    run.add_argument("--json", action="store_true", help="print one JSON object")

    bench = sub.add_parser("bench", help="time curve generation and full planner runs")
    bench.add_argument("--iterations", default="6,8,10")
    bench.add_argument("--fractions", default="0,0.3")
    bench.add_argument("--repeat", type=int, default=3)
    bench.add_argument("--curve", choices=sorted(CURVES), default="hilbert")

    figure = sub.add_parser("figure", help="a static figure of a run, in the paper's style")
    figure.add_argument("scenario")
    figure.add_argument("-o", "--output", required=True, help="out.svg, out.png or out.pdf")
    figure.add_argument("--strategy", choices=list(STRATEGIES), default="paper")
    figure.add_argument("--numbers", action=argparse.BooleanOptionalAction, default=None,
                        help="waypoint numbers (default: on up to 8 x 8)")

    plot = sub.add_parser("plot", help="plot a sweep: metric against density")
    plot.add_argument("results", help="the sweep's CSV")
    plot.add_argument("-o", "--output", required=True)
    plot.add_argument("--metric", default="length",
                      help="a metric column, e.g. length, moves, revisits, turns")
    plot.add_argument("--x", choices=["fraction", "count"], default="fraction",
                      help="density as the blocked fraction or the number of blocked cells")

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
    it.add_argument("--side", type=float, required=True, help="side L of the square region")
    it.add_argument("--radius", type=float, required=True, help="sensing radius s")
    it.add_argument("--curve", choices=sorted(CURVES), default="hilbert")

    sweep = sub.add_parser("sweep", help="paired sweep over curves, strategies and density")
    sweep.add_argument("--curve", default="hilbert,boustrophedon", help="comma-separated")
    sweep.add_argument("--strategy", default="paper", help="comma-separated")
    sweep.add_argument("--iteration", default="5", help="list or start:stop:step")
    sweep.add_argument("--blocked", default="0:0.4:0.1", help="fractions: list or range")
    sweep.add_argument("--clustering", default="0", help="list or range, each in [0, 1)")
    sweep.add_argument("--runs", type=int, default=10, help="maps per setting")
    sweep.add_argument("--seed", type=int, default=0)
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="processes (default: every core)")
    where.add_argument("--scheduler", help="Dask scheduler address, tcp://HOST:PORT")
    sweep.add_argument("-o", "--output", required=True, help="CSV file to write")
    sweep.add_argument("--force", action="store_true", help="overwrite existing output")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = {"run": _cmd_run, "bench": _cmd_bench, "sweep": _cmd_sweep,
               "figure": _cmd_figure, "plot": _cmd_plot,
               "iteration": _cmd_iteration, "refine": _cmd_refine}.get(args.command, _cmd_serve)
    try:
        return handler(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `sfc-viewer run ... | head`: the reader has had enough
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())

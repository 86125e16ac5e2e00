"""The sub-commands of ``sfc-viewer``: each takes the parsed arguments and returns the exit
code.  Heavy imports happen inside each one, so a command pays only for what it uses."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "static_scenarios" / "example1.json"


def fail(message: str, code: int = 2) -> int:
    """One line on stderr; 2 for bad input, 1 for an I/O failure (a file not written)."""
    print(f"sfc-viewer: error: {message}", file=sys.stderr)
    return code


def refuse_3d(scenario, command: str, instead: str) -> None:
    """ValueError naming the curve when a 2D-only command is given a 3D scenario."""
    from sfc_core.map.build import curve_dim

    if scenario.mosaic is None and curve_dim(scenario.curve) == 3:
        raise ValueError(f"curve: {scenario.curve!r} is 3D; {command} works on 2D curves only "
                         f"({instead})")


MAX_FAIL_STEP = 1 << 62  # as a dynamic entry's times: past it, nothing a run reaches


def parse_failures(texts: list[str], agents: int) -> dict[int, int]:
    """``--fail I@T`` values as {agent: step}; ValueError naming ``--fail``."""
    out: dict[int, int] = {}
    for text in texts:
        i, sep, t = text.partition("@")
        try:
            agent, step = int(i), int(t)
        except ValueError:
            agent = step = -1
        if not sep or agent < 0 or step < 0 or not i.strip().isdigit():
            raise ValueError(f"--fail: {text[:40]!r} must be AGENT@STEP with whole numbers, "
                             "e.g. 1@40")
        if step > MAX_FAIL_STEP:  # the kernel keeps steps in int64 (it raised OverflowError)
            raise ValueError(f"--fail: step {t.strip()[:40]} is past any run (at most "
                             f"{MAX_FAIL_STEP:,})")
        if agent >= agents:
            raise ValueError(f"--fail: agent {agent} is outside 0..{agents - 1} "
                             f"({agents} agent{'s' * (agents > 1)})")
        if agent in out:
            raise ValueError(f"--fail: agent {agent} is given twice ({out[agent]} and {step})")
        out[agent] = step
    return out


def skip_blas_probe() -> None:
    """Load numba's array maths without its BLAS probe.  The first compiled kernel makes
    numba import ``numba.np.arraymath``, which imports ``scipy.linalg`` (where scipy is
    installed) only to learn whether ``np.dot`` could be compiled: 0.2 s here, a fifth of a
    million-cell plan, for kernels that use no BLAS.  The probe is answered "no" for this
    process (a kernel that used BLAS would fail to compile, loudly); nothing else changes,
    and scipy itself stays importable.  Only for the program's own ``run`` (``main``): a
    caller's process keeps its numba as it was."""
    probe = "scipy.linalg.cython_blas"
    if (os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")  # interpreted: no probe
            or "numba.np.arraymath" in sys.modules or probe in sys.modules):
        return
    sys.modules[probe] = None  # type: ignore[assignment]  # an import of it fails at once
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get(probe, 0) is None:
            del sys.modules[probe]


def cmd_run(args: argparse.Namespace) -> int:
    from sfc_core.run import run_scenario
    from sfc_core.scenario import ScenarioError, load_scenario, with_overrides

    agents = getattr(args, "agents", None)
    try:
        scenario = load_scenario(Path(args.scenario))
        scenario = with_overrides(scenario, curve=args.curve, iteration=args.iteration,
                                  start=args.start)
        if agents is not None or getattr(args, "split", None) is not None:
            try:
                scenario = with_overrides(scenario, agents=agents, split=args.split)
            except ScenarioError as exc:
                message = str(exc)
                return fail("--" + message if message.startswith("agents:") else message)
        failures = parse_failures(getattr(args, "fail", []), scenario.agents)
        if (scenario.agents > 1 or failures) and args.strategy != "paper":
            raise ValueError(f"--strategy: several agents (or --fail) run the paper's rule "
                             f"only, not {args.strategy!r}")
        if scenario.dynamic and args.strategy != "paper":
            raise ValueError(f"--strategy: a changing map (dynamic) runs the paper's rule "
                             f"only, not {args.strategy!r}")
        if failures and scenario.mosaic is not None:
            raise ValueError("--fail: a mosaic runs one agent, which --fail would stop; "
                             "several agents run on one curve only")
    except (ScenarioError, ValueError) as exc:
        return fail(str(exc))
    for warning in scenario.warnings:  # a map padded or cropped to the grid, for one
        print(f"sfc-viewer: warning: {warning}", file=sys.stderr)
    fields = getattr(args, "fields", None)
    compact = getattr(args, "json_compact", False)
    wanted = [f.strip() for f in fields.split(",")] if fields is not None else None
    if wanted is not None and (not all(wanted) or len(set(wanted)) != len(wanted)):
        return fail(f"--fields: {fields!r} must be distinct key names, comma-separated, "
                    "e.g. path,metrics")
    result = run_scenario(scenario, strategy=args.strategy, crossing=args.crossing,
                          failures=failures)
    if args.json or compact or wanted is not None:
        from sfc_core.jsonout import write_json

        doc = result.to_json_dict(arrays=True, compact=compact)
        if wanted is not None:
            unknown = [f for f in wanted if f not in doc]
            if unknown:
                return fail(f"--fields: {', '.join(map(repr, unknown))} "
                            f"{'is' if len(unknown) == 1 else 'are'} not in this run's "
                            f"document; its keys: {', '.join(doc)}")
            doc = {f: doc[f] for f in wanted}
        binary = getattr(sys.stdout, "buffer", None)
        if binary is None:  # a text-only stdout (a caller's StringIO): the same text
            import io

            binary = io.BytesIO()
            write_json(doc, binary)
            sys.stdout.write(binary.getvalue().decode() + "\n")
        else:
            sys.stdout.flush()
            write_json(doc, binary)
            binary.write(b"\n")
            binary.flush()
    else:
        print(result.summary())
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.startup:
        return _bench_startup(args)
    if getattr(args, "end_to_end", False):
        return _bench_end_to_end(args)
    if getattr(args, "floor", False):
        return _bench_floor(args)
    from sfc_core.curves import CURVES
    from sfc_core.experiments.bench import run_bench

    args.repeat = 3 if args.repeat is None else args.repeat
    try:
        iterations = [int(v) for v in (args.iterations or "6,8,10").split(",")]
        fractions = [float(v) for v in args.fractions.split(",")]
    except ValueError:
        return fail("--iterations and --fractions take comma-separated numbers")
    if args.curve not in CURVES:
        return fail(f"--curve: {args.curve!r} is not one of {', '.join(CURVES)}")
    c = CURVES[args.curve]
    if any(not c.min_iteration <= k <= c.max_iteration for k in iterations):
        return fail(f"--iterations: each must be within {c.min_iteration}..{c.max_iteration}"
                     f" for curve {args.curve!r}")
    if any(not 0 <= f < 1 for f in fractions):
        return fail("--fractions: each must be within [0, 1)")
    if args.repeat < 1:
        return fail("--repeat: must be at least 1")
    json.dump(run_bench(iterations, fractions, args.repeat, args.curve), sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


def _bench_floor(args: argparse.Namespace) -> int:
    from sfc_core.curves import CURVES
    from sfc_core.experiments.floor import curve_iteration, run_floor
    from sfc_core.strategies import STRATEGIES

    repeat = 3 if args.repeat is None else args.repeat
    if repeat < 1:
        return fail("--repeat: must be at least 1")
    try:
        iterations = [int(v) for v in (args.iterations or "10").split(",")]
        fractions = [float(v) for v in args.fractions.split(",")]
    except ValueError:
        return fail("--iterations and --fractions take comma-separated numbers")
    strategies = args.strategy.split(",")
    bad = [s for s in strategies if s not in STRATEGIES]
    if bad:
        return fail(f"--strategy: {bad[0]!r} is not one of {', '.join(STRATEGIES)}")
    curves = ([n for n, c in CURVES.items() if c.dim == 2] if args.curve == "2d"
              else args.curve.split(","))
    bad = [n for n in curves if n not in CURVES]
    if bad:
        return fail(f"--curve: {bad[0]!r} is not one of 2d, {', '.join(CURVES)}")
    for name in curves:
        c = CURVES[name]
        if any(not c.min_iteration <= curve_iteration(name, k) <= c.max_iteration
               for k in iterations):
            return fail(f"--iterations: each must be within {c.min_iteration}..{c.max_iteration}"
                        f" for curve {name!r} (as 2^k: {c.base}^i nearest it)")
    if any(not 0 <= f < 1 for f in fractions):
        return fail("--fractions: each must be within [0, 1)")
    table = run_floor(curves, strategies, iterations, fractions, repeat)
    json.dump(table, sys.stdout, indent=1)
    sys.stdout.write("\n")
    for r in table["rows"]:
        bar = ("" if r["bar"] is None else
               f" (bar {r['bar']:g}x: {'met' if r['within_bar'] else 'NOT met'})")
        print(f"{r['curve']} {r['iteration']}, {r['blocked_fraction']:.0%}, {r['strategy']}: "
              f"planner {r['planner_seconds'] * 1e3:.1f} ms ({r['moves']:,} moves, "
              f"{r['planner_ns_per_move']:.0f} ns a move), floor {r['floor_seconds'] * 1e3:.1f}"
              f" ms, ratio {r['ratio']:.2f}x{bar}; CPU time {r['planner_cpu_seconds'] * 1e3:.1f}"
              f" / {r['floor_cpu_seconds'] * 1e3:.1f} ms, {r['cpu_ratio']:.2f}x", file=sys.stderr)
    print(f"best of {repeat}; load average {table['load_average'][0]:.2f}", file=sys.stderr)
    return 0


def _bench_end_to_end(args: argparse.Namespace) -> int:
    from app.cli.endtoend import bench_end_to_end
    from app.cli.stdout import StdoutError

    repeat = 3 if args.repeat is None else args.repeat
    if repeat < 1:
        return fail("--repeat: must be at least 1")
    out_dir = getattr(args, "out_dir", None)
    try:
        table = bench_end_to_end(repeat, curve=args.curve, out_dir=out_dir)
    except OSError as exc:  # the folder for its files (a read-only one, a file, none)
        if isinstance(exc, StdoutError):
            raise
        where = out_dir if out_dir is not None else "the temporary folder"
        return fail(f"--out-dir: cannot write in {where}: {exc.strerror or exc}", 1)
    json.dump(table, sys.stdout, indent=1)
    sys.stdout.write("\n")
    gb = table["max_json_peak_rss_bytes"] / 1e9
    print(f"best of {repeat}: --json {table['best_json_ratio']:.2f}x the planner (bar 2.5), "
          f"without {table['best_plain_ratio']:.2f}x (bar 1.5), peak RSS {gb:.2f} GB (bar "
          f"1.5); load average {table['load_average'][0]:.2f} on {table['cpus']} cpus",
          file=sys.stderr)
    return 0


def _bench_startup(args: argparse.Namespace) -> int:
    from app.cli.startup import bench_startup

    repeat = 7 if args.repeat is None else args.repeat
    if repeat < 1:
        return fail("--repeat: must be at least 1")
    table = bench_startup(repeat)
    json.dump(table, sys.stdout, indent=1)
    sys.stdout.write("\n")
    m = table["median_seconds"]
    print(f"run {m['run']:.3f} s / import numpy, numba {m['import_numpy_numba']:.3f} s = "
          f"{table['ratio']:.2f} (bar 1.5); --help {m['help']:.3f} s (bar 0.3 s); median of "
          f"{repeat}, load average {table['load_average'][0]:.2f}", file=sys.stderr)
    return 0


def blocked_option(args: argparse.Namespace) -> str:
    """``--blocked`` as given, else its default: no clutter on a generated map."""
    if getattr(args, "blocked", None) is not None:
        return args.blocked
    return "0:0.4:0.1" if getattr(args, "map_kind", "random") == "random" else "0"


def cmd_sweep(args: argparse.Namespace) -> int:
    from app.cli.sweep import parse_ints, parse_range, run_cli
    from app.outputs import OutputError
    from sfc_core.curves import CURVES
    from sfc_core.experiments.sweep import MAX_WORKERS, SPLITS, SweepSpec, parse_names
    from sfc_core.strategies import STRATEGIES

    try:
        spec = SweepSpec(
            curves=parse_names(args.curve, "--curve", list(CURVES)),
            strategies=parse_names(args.strategy, "--strategy", list(STRATEGIES)),
            iterations=parse_ints(args.iteration, "--iteration"),
            blocked=parse_range(blocked_option(args), "--blocked"),
            clusterings=parse_range(args.clustering, "--clustering"),
            runs=args.runs, seed=args.seed,
            agents=parse_ints(args.agents, "--agents"),
            splits=parse_names(args.split, "--split", SPLITS),
            map_kind=getattr(args, "map_kind", "random"))
        if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
            raise ValueError(f"--workers: {args.workers} must be within 1..{MAX_WORKERS}")
        return run_cli(spec, Path(args.output), workers=args.workers,
                       scheduler=args.scheduler, force=args.force, quiet=args.quiet)
    except OutputError as exc:
        return fail(str(exc), 1)
    except ValueError as exc:
        message = str(exc)
        for field in ("blocked", "clustering", "runs", "seed", "iteration", "curve",
                      "strategy", "scheduler", "workers", "agents", "split"):
            if message.startswith(field + ":"):
                message = "--" + message
        if message.startswith("map_kind:"):
            message = "--map-kind" + message[len("map_kind"):]
        return fail(message)


def cmd_figure(args: argparse.Namespace) -> int:
    from app.cli.figures import check_figure_output, draw_run
    from app.outputs import OutputError
    from sfc_core.run import run_scenario
    from sfc_core.scenario import ScenarioError, load_scenario

    try:
        check_figure_output(Path(args.output))  # before the run: a bad -o wastes no time
        scenario = load_scenario(Path(args.scenario))
        result = run_scenario(scenario, strategy=args.strategy)
        trajectories = None
        if getattr(args, "trajectory", None):
            from sfc_core.trajectory import smooth_run

            trajectories = smooth_run(result, method=args.trajectory)
        out = draw_run(result, Path(args.output), numbers=args.numbers,
                       trajectories=trajectories)
    except OutputError as exc:
        return fail(str(exc), 1)
    except (ScenarioError, ValueError) as exc:
        return fail(str(exc))
    print(f"wrote {out}", file=sys.stderr)
    return 0


SMOOTH_RANGE = (1e-9, 1e9)  # --speed, --turn-rate and --cell-size


def _smooth_check(args: argparse.Namespace) -> None:
    """The smooth command's numbers, each named by its option; ValueError on a bad one."""
    import math

    for name, value in (("--turning-radius", args.turning_radius),
                        ("--robot-radius", args.robot_radius), ("--speed", args.speed),
                        ("--turn-rate", args.turn_rate), ("--cell-size", args.cell_size)):
        if value is not None and not math.isfinite(value):
            raise ValueError(f"{name}: {value} is not a finite number")
    if args.turning_radius is not None and args.turning_radius < 0:
        raise ValueError(f"--turning-radius: {args.turning_radius} is negative")
    if args.robot_radius < 0:
        raise ValueError(f"--robot-radius: {args.robot_radius} is negative")
    for name, value in (("--speed", args.speed), ("--turn-rate", args.turn_rate),
                        ("--cell-size", args.cell_size)):
        if value is not None and value <= 0:
            raise ValueError(f"{name}: {value} must be positive")
        # Past these the times and lengths overflow or vanish in float64 (numpy warned).
        if value is not None and not SMOOTH_RANGE[0] <= value <= SMOOTH_RANGE[1]:
            raise ValueError(f"{name}: {value:g} must be within {SMOOTH_RANGE[0]:g}.."
                             f"{SMOOTH_RANGE[1]:g}")
    if args.reverse and args.method != "dubins":
        raise ValueError(f"--reverse: only dubins drives backwards, not {args.method}")


def cmd_smooth(args: argparse.Namespace) -> int:
    from app.pipeline.documents import smooth_document, write_samples_csv
    from app.outputs import OutputError, check_output
    from sfc_core.run import run_scenario
    from sfc_core.scenario import ScenarioError, load_scenario
    from sfc_core.trajectory import smooth_run

    try:
        _smooth_check(args)
        if args.output:
            check_output(Path(args.output))
        result = run_scenario(load_scenario(Path(args.scenario)))
        try:
            pairs = smooth_run(result, method=args.method, turning_radius=args.turning_radius,
                               robot_radius=args.robot_radius, speed=args.speed,
                               turn_rate=args.turn_rate, reverse=args.reverse,
                               fallback=args.fallback)
        except ValueError as exc:
            message = str(exc)
            field, sep, rest = message.partition(":")
            option = {"turning_radius": "--turning-radius", "robot_radius": "--robot-radius",
                      "method": "--method", "fallback": "--fallback"}.get(field)
            raise ValueError(f"{option}:{rest}" if sep and option else message) from None
        a = args.robot_radius
        if a >= 0.5 and any(c.min_clearance_truth < a for _, c in pairs):
            raise ValueError(f"--robot-radius: {a} is at least half a cell (d/2) and the path "
                             f"has no corridor that wide: the robot would touch the blocked "
                             f"cells")
        if args.output:
            write_samples_csv(pairs, Path(args.output), args.cell_size)
    except OutputError as exc:
        return fail(str(exc), 1)
    except (ScenarioError, ValueError) as exc:
        return fail(str(exc))
    if args.json:
        json.dump(smooth_document(pairs, args.cell_size), sys.stdout)
        sys.stdout.write("\n")
        return 0
    d = args.cell_size
    unit = "m" if d != 1.0 else "cells"
    for i, (traj, cert) in enumerate(pairs):
        c = cert.scaled(d)
        who = f"agent {i}: " if len(pairs) > 1 else ""

        def num(v: float) -> str:
            return f"{v:.4f}" if v != float("inf") else "none"
        print(f"{who}{traj.method}: {len(traj.samples)} samples, length {c.length:.3f} {unit} "
              f"(grid path {c.grid_length:.3f}), time {c.time:.2f} s")
        print(f"  max curvature {c.max_curvature:.4f} (limit {num(c.curvature_limit)}), "
              f"min clearance detected {num(c.min_clearance_detected)}, truth "
              f"{num(c.min_clearance_truth)}, robot radius {c.robot_radius:.4f}")
        print(f"  coverage loss {c.coverage_loss} cells, {c.fallbacks} fallbacks "
              f"({', '.join(sorted({f.kind for f in traj.fallbacks})) or 'none'}), "
              f"{len(c.violations)} violations")
    if args.output:
        print(f"wrote {args.output}", file=sys.stderr)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from app.cli.figures import plot_sweep
    from app.outputs import OutputError

    try:
        out = plot_sweep(Path(args.results), Path(args.output), metric=args.metric, x=args.x)
    except OutputError as exc:
        return fail(str(exc), 1)
    except ValueError as exc:
        return fail(str(exc))
    print(f"wrote {out}", file=sys.stderr)
    return 0


def cmd_refine(args: argparse.Namespace) -> int:
    from sfc_core.experiments.refine import refine
    from sfc_core.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(Path(args.scenario))
        refuse_3d(scenario, "refine", "the map layers it re-grids are 2D; run the voxels at "
                  "a higher --iteration instead, which rasterises their shapes again")
        rows = refine(scenario, args.max_iteration, args.strategy, args.crossing)
    except (ScenarioError, ValueError) as exc:
        message = str(exc)
        return fail("--max-iteration" + message[len("max_iteration"):]
                     if message.startswith("max_iteration") else message)
    if args.json:
        json.dump([r.as_dict() for r in rows], sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(f"{'iteration':>9} {'cells':>9} {'sealed area':>12} {'moves':>9} {'coverage':>9}")
    for r in rows:
        print(f"{r.iteration!s:>9} {r.cells:>9} {r.sealed_area:>12.6f} {r.moves:>9} "
              f"{r.coverage:>8.1f}%")
    last = rows[-1]
    verdict = ("no sealed area left" if last.sealed_area == 0 else
               "sealed area stopped falling: a finer grid does not open what is left"
               if len(rows) > 1 and last.sealed_area >= rows[-2].sealed_area else
               "reached the iteration limit")
    print(verdict)
    return 0


def cmd_iteration(args: argparse.Namespace) -> int:
    from sfc_core.curves import CURVES
    from sfc_core.sensing import half_diagonal, min_iteration, naive_iteration, paper_iteration

    dim = args.dim or (CURVES[args.curve].dim if args.curve else 2)
    curve = args.curve or ("hilbert3d" if dim == 3 else "hilbert")
    if CURVES[curve].dim != dim:
        return fail(f"--dim: {dim}, but curve {curve!r} is {CURVES[curve].dim}D")
    base = CURVES[curve].base
    try:
        k = min_iteration(args.side, args.radius, base=base, dim=dim)
        printed = paper_iteration(args.side, args.radius)
    except ValueError as exc:
        return fail("--" + str(exc))
    part = "cell" if dim == 2 else "voxel"
    top = CURVES[curve].max_iteration
    if getattr(args, "json", False):
        # The corner rule's k, and beside it the form the issue (3D) or the paper (2D) prints.
        doc: dict = {"curve": curve, "dim": dim, "side": args.side, "radius": args.radius,
                     "iteration": k, "half_diagonal": half_diagonal(args.side, k, base, dim),
                     "max_iteration": top}
        if dim == 3:
            sqrt3 = naive_iteration(args.side, args.radius, 3)
            doc["sqrt3_form"] = {"iteration": sqrt3, "too_coarse": sqrt3 < k,
                                 "half_diagonal": half_diagonal(args.side, sqrt3, 2, 3)}
        elif base == 2:
            doc["paper_printed"] = None if printed is None else {
                "iteration": printed, "too_coarse": printed < k}
        json.dump(doc, sys.stdout, separators=(",", ":"))
        sys.stdout.write("\n")
        return 0
    print(f"least iteration: {k} ({part} half-diagonal "
          f"{half_diagonal(args.side, k, base, dim):.6g} <= radius {args.radius:g})")
    if dim == 3:
        sqrt3 = naive_iteration(args.side, args.radius, 3)
        note = "" if sqrt3 == k else (
            f"; too coarse: the voxel's corner is {half_diagonal(args.side, sqrt3, 2, 3):.6g}"
            f" > {args.radius:g} from its centre")
        print(f"Eq. (1) with sqrt 3 for sqrt 2, L / (2^k sqrt 3) <= s: {sqrt3}{note}")
    elif base == 2:
        if printed is None:
            print("the paper's Eq. (1) as printed: undefined (L / (s sqrt 2) <= 1)")
        else:
            note = "" if printed == k else (
                f"; too coarse: half-diagonal {half_diagonal(args.side, printed):.6g} > "
                f"{args.radius:g}" if printed < k else "")
            print(f"the paper's Eq. (1) as printed: {printed}{note}")
    if k > top:
        print(f"note: {curve} supports iterations up to {top}; a run cannot reach "
              f"{k} (a larger radius or a smaller region would)")
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    try:
        from app.viewer import serve
    except ImportError:
        # Until the viewer lands, show the default scenario headless.
        args.scenario = args.scenario or str(DEFAULT_SCENARIO)
        args.curve = args.iteration = args.start = None
        args.strategy, args.crossing = "paper", "unified"
        args.json, args.agents, args.split, args.fail = False, None, None, []
        return cmd_run(args)
    from app.origin import normal_origin

    for o in args.allow_origin:
        try:
            normal_origin(o)
        except ValueError as e:
            print(f"sfc-viewer: error: --allow-origin: {e}", file=sys.stderr)
            return 2
    cases = getattr(args, "cases", None)
    if cases:  # read by app.session.cases; the server's own folder, never a browser's
        if Path(cases).exists() and not Path(cases).is_dir():
            return fail(f"--cases: {cases} is not a folder")
        os.environ["SFC_VIEWER_CASES"] = str(Path(cases).expanduser().resolve())
    if args.token is not None and args.no_token:
        return fail("--token and --no-token contradict each other; pass one")
    if not 1 <= args.max_sessions <= 1000:
        return fail(f"--max-sessions: {args.max_sessions} is not between 1 and 1000")
    return serve(host=args.host, port=args.port, scenario=args.scenario,
                 allow_origins=tuple(args.allow_origin), token=args.token,
                 no_token=args.no_token, sessions=args.sessions,
                 max_sessions=args.max_sessions)



def cmd_export(args: argparse.Namespace) -> int:
    from app.cli.export import cmd_export as export

    return export(args)


HANDLERS = {"run": cmd_run, "bench": cmd_bench, "sweep": cmd_sweep, "figure": cmd_figure,
            "export": cmd_export,
            "plot": cmd_plot, "iteration": cmd_iteration, "refine": cmd_refine,
            "smooth": cmd_smooth}


def cmd_record(args: argparse.Namespace) -> int:
    from app.cli.record import cmd_record as record

    return record(args)


HANDLERS["record"] = cmd_record


def cmd_share(args: argparse.Namespace) -> int:
    from app.cli.share import cmd_share as share

    return share(args)


HANDLERS["share"] = cmd_share


def cmd_check(args: argparse.Namespace) -> int:
    from app.cli.check import cmd_check as check

    return check(args)


HANDLERS["check"] = cmd_check

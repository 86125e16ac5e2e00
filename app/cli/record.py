"""``sfc-viewer record SCN -o run.gif|run.mp4``: the command line's front of the recording
pipeline (``app.pipeline.record``), which the viewer's Record button calls too."""

from __future__ import annotations

import sys
from pathlib import Path

from app.pipeline.record import RecordOptions, check_output, record_run, scenario_run


def cmd_record(args) -> int:
    """``sfc-viewer record SCN -o run.gif|run.mp4``: exit 0, 2 on bad input, 1 when the
    file cannot be written."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from app.cli.commands import fail
    from app.outputs import OutputError
    from app.outputs import check_output as check_folder
    from sfc_core.scenario import ScenarioError, load_scenario

    out = Path(args.output)
    options = RecordOptions(fps=args.fps, steps_per_frame=args.steps_per_frame,
                            size=args.size, numbers=args.numbers)
    try:
        check_output(out)
        check_folder(out)
        options.checked(1)  # the options the grid does not decide, before any work
        scenario = load_scenario(Path(args.scenario))
        run = scenario_run(scenario, args.strategy)
        options.checked(run.layout.side)
    except OutputError as exc:
        return fail(str(exc), 1)
    except (ScenarioError, ValueError) as exc:
        return fail(str(exc))
    progress = Progress(TextColumn("record"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("frames"), TimeElapsedColumn(),
                        console=Console(stderr=True), disable=args.quiet, transient=False)
    try:
        with progress:
            bar = progress.add_task("record", total=None)

            def tick(i: int, n: int) -> None:
                progress.update(bar, completed=i, total=n)

            result = record_run(run, out, options, title=scenario.name, progress=tick)
    except OutputError as exc:
        return fail(str(exc), 1)
    print(f"wrote {result.path}: {result.frames} frames of {result.events} events, "
          f"{result.bytes / 1024:.0f} KiB, in {result.seconds:.2f} s", file=sys.stderr)
    return 0

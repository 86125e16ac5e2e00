"""``sfc-viewer check PATH...``: run every scenario with an ``expect`` (files, or folders walked
recursively) and hold it to its bounds; a table, ``--junit`` XML for CI, ``--json``.

Exit codes: 0 when every case passes, 1 when any fails (or its run raised), 2 on bad input
(a path that does not exist, a file that does not load, nothing to check, a bad option)."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

PROGRESS_FROM = 8  # cases: fewer finish before a bar would be worth drawing


def add_parser(sub) -> None:
    """The ``check`` sub-command's options."""
    p = sub.add_parser("check", help="run a folder of test cases (scenarios with an "
                       "`expect`) and check their bounds; JUnit XML for CI",
                       description="Run every scenario with an `expect` and hold it to its "
                       "bounds.  Exit codes: 0 every case passed, 1 a case failed (or its run "
                       "raised), 2 bad input (docs/guide/test-cases.md).")
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="scenario files or folders (walked recursively for *.json)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="processes (default: every core)")
    where.add_argument("--scheduler", help="Dask scheduler address, tcp://HOST:PORT")
    p.add_argument("--junit", metavar="OUT.xml",
                   help="write JUnit XML: one testcase per scenario, a failure naming the "
                   "bound and the value got")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of "
                   "the table (its keys: docs/guide/test-cases.md)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _shown(path: str) -> str:
    """A path as the table shows it: relative to the working folder when inside it."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return path
    return path if rel.startswith("..") else rel


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return "none" if v is None else str(v)


def bound_cells(row: dict[str, Any]) -> str:
    """A case's bounds as one cell: ``moves 56 (<= 56)``, a failed one marked ``FAIL``."""
    return ", ".join(("" if b["passed"] else "FAIL ") + f"{b['key']} {_value(b['value'])} "
                     f"({b['text']})" for b in row["bounds"])


def table(rows: list[dict[str, Any]]) -> str:
    """One line per case: result, file, scenario name, then each bound and the value got."""
    lines = []
    width = max((len(_shown(r["file"])) for r in rows), default=4)
    for r in rows:
        what = r["error"] if r["status"] == "error" else bound_cells(r)
        name = f"  [{r['name']}]" if r["name"] != Path(r["file"]).stem else ""
        lines.append(f"{r['status'].upper():<5} {_shown(r['file']):<{width}}  {what}{name}")
    return "\n".join(lines)


def exit_code(rows: list[dict[str, Any]], problems: list[str]) -> int:
    if problems or any(r.get("bad_input") for r in rows):
        return 2
    return 1 if any(r["status"] != "pass" for r in rows) else 0


def _progress(total: int, quiet: bool):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("check"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[failed]} failed"), TimeElapsedColumn(),
                    disable=quiet or total < PROGRESS_FROM, transient=True,
                    console=Console(stderr=True))


def document(rows: list[dict[str, Any]], skipped: list[Path], problems: list[str],
             workers: int | str, seconds: float) -> dict[str, Any]:
    """``check --json``: every case's row and the totals (keys in docs/guide/test-cases.md)."""
    status = [r["status"] for r in rows]
    return {
        "cases": [{k: v for k, v in r.items() if k != "bad_input"} for r in rows],
        "summary": {"cases": len(rows), "passed": status.count("pass"),
                    "failed": status.count("fail"), "errors": status.count("error"),
                    "skipped": [str(p) for p in skipped], "problems": problems,
                    "workers": workers, "seconds": seconds},
        "exit": exit_code(rows, problems),
    }


def cmd_check(args: argparse.Namespace) -> int:
    from app.cli.commands import fail
    from app.cli.junit import write_junit
    from app.outputs import OutputError, check_output
    from sfc_core.experiments.check import MAX_CASES, find_cases, run_check
    from sfc_core.experiments.sweep import MAX_WORKERS, check_scheduler

    try:
        if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
            raise ValueError(f"--workers: {args.workers} must be within 1..{MAX_WORKERS}")
        if args.scheduler:
            check_scheduler(args.scheduler)
        junit = Path(args.junit) if args.junit else None
        if junit is not None:
            check_output(junit, "--junit")
    except OutputError as exc:
        return fail(str(exc))
    except ValueError as exc:
        message = str(exc)
        return fail("--" + message if message.startswith("scheduler:") else message)
    found = find_cases(args.paths)
    problems = [f"{p}: no such file or folder" for p in found.missing]
    for p in problems:
        print(f"sfc-viewer: error: {p}", file=sys.stderr)
    if not found.cases:
        if not problems:
            return fail(f"check: no scenario with an `expect` under {', '.join(args.paths)}"
                        + (f" ({len(found.skipped)} without one)" if found.skipped else ""))
        return 2
    if len(found.cases) > MAX_CASES:
        return fail(f"check: {len(found.cases):,} cases, over the limit of {MAX_CASES:,}")
    workers: int | str = args.scheduler or min(args.workers or os.cpu_count() or 1,
                                               len(found.cases))
    t0 = time.perf_counter()
    failed = 0
    progress = _progress(len(found.cases), args.quiet)
    try:
        with progress:
            bar = progress.add_task("check", total=len(found.cases), failed=0)

            def on_row(row: dict[str, Any]) -> None:
                nonlocal failed
                failed += row["status"] != "pass"
                progress.update(bar, advance=1, failed=failed)

            rows = run_check(found.cases, workers=args.workers, scheduler=args.scheduler,
                             on_row=on_row)
    except ValueError as exc:  # a scheduler that cannot be reached
        message = str(exc)
        return fail("--" + message if message.startswith("scheduler:") else message)
    seconds = time.perf_counter() - t0
    for row in rows:
        row["label"] = found.labels.get(Path(row["file"]), Path(row["file"]).name)
    code = exit_code(rows, problems)
    if junit is not None:
        try:
            write_junit(rows, junit, seconds)
        except OutputError as exc:
            return fail(str(exc))
    if args.json:
        json.dump(document(rows, found.skipped, problems, workers, seconds), sys.stdout,
                  indent=1)
        sys.stdout.write("\n")
        return code
    print(table(rows))
    status = [r["status"] for r in rows]
    left = f"; {len(found.skipped)} JSON files without `expect` left out" if found.skipped else ""
    print(f"{len(rows)} cases: {status.count('pass')} passed, {status.count('fail')} failed, "
          f"{status.count('error')} errors{left}; {seconds:.2f} s on "
          f"{workers if isinstance(workers, str) else f'{workers} worker' + 's' * (workers > 1)}"
          + (f"; JUnit XML in {junit}" if junit is not None else ""))
    return code

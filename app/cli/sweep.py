"""``sfc-viewer sweep``: a paired sweep written as CSV rows, with a rich progress bar, plus a
JSON summary beside the CSV.  Ctrl-C stops cleanly and keeps the rows already written."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

from app.outputs import OutputError, check_output, describe, write_atomic
from sfc_core.experiments.sweep import (
    COLUMNS,
    MAX_VALUES,
    SweepSpec,
    check_scheduler,
    run_sweep,
    summarise,
)


def parse_range(text: str, option: str) -> tuple[float, ...]:
    """``0:0.4:0.05`` (start:stop:step, stop included) or ``0,0.5`` or ``0.1``; at most
    MAX_VALUES values, counted before any is made."""
    try:
        if ":" in text:
            start, stop, step = (float(v) for v in text.split(":"))
            if step <= 0 or not all(map(math.isfinite, (start, stop, step))):
                raise ValueError
            count = math.floor((stop - start) / step + 0.5) + 1
            if count < 1:
                raise ValueError
            if count > MAX_VALUES:
                raise OverflowError(count)
            return tuple(round(start + i * step, 10) for i in range(count))
        values = text.split(",")
        if len(values) > MAX_VALUES:
            raise OverflowError(len(values))
        return tuple(float(v) for v in values)
    except OverflowError as e:
        raise ValueError(f"{option}: {text!r} gives {e.args[0]:,} values, over the limit of "
                         f"{MAX_VALUES:,}") from None
    except ValueError:
        raise ValueError(f"{option}: {text!r} is not a list (a,b,c) or a range "
                         f"(start:stop:step)") from None


def parse_ints(text: str, option: str) -> tuple[int, ...]:
    """As parse_range, every value a whole number (``5.5`` is refused, not run as 5)."""
    values = parse_range(text, option)
    for v in values:
        if not (math.isfinite(v) and v == int(v)):
            raise ValueError(f"{option}: {v:g} is not a whole number")
    return tuple(int(v) for v in values)


@contextlib.contextmanager
def _ctrl_c_after():
    """Hold a Ctrl-C until the block is done, then raise it: rows go to the CSV and to the
    summary's count together, or not at all."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda *_: caught.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def summary_path(csv_path: Path) -> Path:
    return csv_path.with_name(csv_path.stem + ".summary.json")


def _write_all(fd: int, data: bytes) -> None:
    """Every byte, or OSError (a full disk may take part of it first)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _csv_bytes(rows: list[dict] | None) -> bytes:
    buf = io.StringIO(newline="")
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    if rows is None:
        writer.writeheader()
    else:
        writer.writerows(rows)
    return buf.getvalue().encode()


def run_cli(spec: SweepSpec, out: Path, *, workers: int | None, scheduler: str | None,
            force: bool, quiet: bool = False) -> int:
    """Run the sweep into ``out`` and its summary.  The output is checked before the first
    run; a write that fails mid-run (a full disk) stops the sweep with OutputError, the CSV
    cut back to its last whole row and the summary saying how many rows those are."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    spec.validate()
    if scheduler:
        check_scheduler(scheduler)
    side = summary_path(out)
    for path in (out, side):
        check_output(path)
    for path in (out, side):
        if path.exists() and not force:
            raise ValueError(f"-o: {path} exists; pass --force to overwrite it")
    total = (len(spec.iterations) * len(spec.blocked) * len(spec.clusterings) * spec.runs
             * len(spec.curves) * len(spec.combos()))
    try:
        fd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0),
                     0o644)
    except OSError as e:
        raise OutputError(f"-o: cannot write {out}: {describe(e)}") from None
    written: list[dict] = []
    kept = 0  # bytes of whole rows on disk
    failure: OutputError | None = None
    interrupted = False

    def append(data: bytes) -> None:
        nonlocal kept
        try:
            _write_all(fd, data)
        except OSError as e:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, kept)  # no half row: the file ends on a whole one
            raise OutputError(f"-o: cannot write {out}: {describe(e)}") from None
        kept += len(data)

    t0 = time.perf_counter()
    progress = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[rate]:.0f} runs/s"), TimeElapsedColumn(),
                        TextColumn("eta"), TimeRemainingColumn(), disable=quiet,
                        transient=False, console=None)
    try:
        with contextlib.suppress(FileNotFoundError):
            side.unlink()  # an old summary must not vouch for this CSV until it is done
        with progress:
            bar = progress.add_task("sweep", total=total, rate=0.0)

            def on_rows(rows: list[dict]) -> None:
                with _ctrl_c_after():
                    append(_csv_bytes(rows))
                    written.extend(rows)
                rate = len(written) / max(time.perf_counter() - t0, 1e-9)
                progress.update(bar, advance=len(rows), rate=rate)

            try:
                append(_csv_bytes(None))
                run_sweep(spec, workers=workers, scheduler=scheduler, on_rows=on_rows)
            except KeyboardInterrupt:
                interrupted = True
            except OutputError as e:
                failure = e
    except OSError as e:
        failure = OutputError(f"-o: cannot write {side}: {describe(e)}")
    finally:
        os.close(fd)
    summary = json.dumps({"spec": spec.__dict__, "rows": len(written),
                          "complete": not (interrupted or failure),
                          "groups": summarise(written)}, indent=1)

    def write_summary(tmp: Path) -> None:
        tmp.write_text(summary)

    summary_failed = False
    try:
        write_atomic(side, write_summary)
        where = f"summary in {side}"
    except OutputError as e:
        summary_failed = True  # the user asked for it: an error, exit 1 (issue 25, item 9)
        reason = str(e).rpartition(": ")[2] or "could not be written"
        where = f"no summary ({side} could not be written: {reason})"
    if failure is not None:
        raise OutputError(f"{failure}; stopped: {len(written)} of {total} runs kept in {out}, "
                          f"{where}")
    errors = sum(1 for r in written if r.get("error"))
    print(f"{len(written)} of {total} runs written to {out} ({errors} errors); "
          f"{where}" + ("; interrupted" if interrupted else ""), file=sys.stderr)
    if interrupted:
        return 130
    if summary_failed:
        print(f"sfc-viewer: error: -o: cannot write the summary {side}", file=sys.stderr)
        return 1
    return 0

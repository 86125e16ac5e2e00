"""``sfc-viewer sweep``: a paired sweep written as CSV rows, with a rich progress bar, plus a
JSON summary beside the CSV.  Ctrl-C stops cleanly and keeps the rows already written."""

from __future__ import annotations

import contextlib
import csv
import json
import signal
import sys
import threading
import time
from pathlib import Path

from sfc_core.sweep import COLUMNS, SweepSpec, run_sweep, summarise, tasks


def parse_range(text: str, option: str) -> tuple[float, ...]:
    """``0:0.4:0.05`` (start:stop:step, stop included) or ``0,0.5`` or ``0.1``."""
    try:
        if ":" in text:
            start, stop, step = (float(v) for v in text.split(":"))
            if step <= 0:
                raise ValueError
            n = int(round((stop - start) / step))
            if n < 0:
                raise ValueError
            return tuple(round(start + i * step, 10) for i in range(n + 1))
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{option}: {text!r} is not a list (a,b,c) or a range "
                         f"(start:stop:step)") from None


def parse_names(text: str, option: str, known) -> tuple[str, ...]:
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    for n in names:
        if n not in known:
            raise ValueError(f"{option}: {n!r} is not one of {', '.join(known)}")
    return names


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


def run_cli(spec: SweepSpec, out: Path, *, workers: int | None, scheduler: str | None,
            force: bool, quiet: bool = False) -> int:
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    spec.validate()
    side = summary_path(out)
    for path in (out, side):
        if path.exists() and not force:
            raise ValueError(f"-o: {path} exists; pass --force to overwrite it")
    total = len(tasks(spec)) * len(spec.curves) * len(spec.strategies)
    written: list[dict] = []
    t0 = time.perf_counter()
    progress = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[rate]:.0f} runs/s"), TimeElapsedColumn(),
                        TextColumn("eta"), TimeRemainingColumn(), disable=quiet,
                        transient=False, console=None)
    interrupted = False
    with open(out, "w", newline="") as f, progress:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        bar = progress.add_task("sweep", total=total, rate=0.0)

        def on_rows(rows: list[dict]) -> None:
            with _ctrl_c_after():
                writer.writerows(rows)
                f.flush()
                written.extend(rows)
            rate = len(written) / max(time.perf_counter() - t0, 1e-9)
            progress.update(bar, advance=len(rows), rate=rate)

        try:
            run_sweep(spec, workers=workers, scheduler=scheduler, on_rows=on_rows)
        except KeyboardInterrupt:
            interrupted = True
    side.write_text(json.dumps({"spec": spec.__dict__, "rows": len(written),
                                "complete": not interrupted,
                                "groups": summarise(written)}, indent=1))
    errors = sum(1 for r in written if r.get("error"))
    print(f"{len(written)} of {total} runs written to {out} ({errors} errors); "
          f"summary in {side}" + ("; interrupted" if interrupted else ""), file=sys.stderr)
    return 130 if interrupted else 0

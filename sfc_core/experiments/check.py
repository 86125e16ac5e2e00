"""A folder of test cases: every scenario file with an ``expect`` run and held to its bounds
(``sfc_core.expect``), on every core through the sweep's pool or on a Dask cluster.

One task is one file.  Its row is plain data (it crosses a process boundary): the file, the
scenario's name, ``status`` (``pass``, ``fail`` or ``error``: a file that does not load, or a
run that raised), each bound against the value got, the run's settings and its seconds.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

from .sweep import check_scheduler, run_dask, run_local

MAX_CASES = 100_000  # files in one check, as a sweep's maps


@dataclass(frozen=True)
class Found:
    """What a walk of the paths gave: the case files in order, the JSON files without an
    ``expect`` (left out), and the paths that do not exist."""

    cases: list[Path]
    skipped: list[Path]
    missing: list[Path]
    labels: dict[Path, str]  # each case's path from the folder given (with it), for reports


class _Probe(msgspec.Struct):
    """A file's ``expect`` left unparsed; every other key skipped without being built (a
    big run document in the folder costs a scan, not millions of Python objects)."""

    expect: msgspec.Raw = msgspec.Raw(b"")


def _has_expect(path: Path) -> bool:
    """Whether the file is a JSON object with an ``expect`` key (read, not validated: a bad
    file with one is the worker's to report).  Bigger than any scenario may be: not a case
    (a run's JSON, say).  Unreadable, not JSON, or not a regular file: counted as a case, so
    its error is reported rather than the file quietly left out."""
    from ..map.files import MAX_SCENARIO_BYTES, read_file

    try:
        if os.stat(path).st_size > MAX_SCENARIO_BYTES:
            return False
        data = read_file(path, "scenario")
    except (OSError, ValueError):
        return True
    try:
        return len(msgspec.json.decode(data, type=_Probe).expect) > 0
    except msgspec.ValidationError:  # JSON, but no object: no scenario
        return False
    except msgspec.DecodeError:
        return True


def find_cases(paths: Iterable[str | os.PathLike[str]]) -> Found:
    """Every ``*.json`` file under the paths (folders walked recursively, in sorted order, hidden
    folders and symlinked folders left out), split into cases and the rest.  A file named
    on its own is a case even without ``expect`` (its row says it has none)."""
    cases: list[Path] = []
    skipped: list[Path] = []
    missing: list[Path] = []
    seen: set[Path] = set()
    labels: dict[Path, str] = {}

    def add(p: Path, named: bool, label: str) -> None:
        key = p.resolve()
        if key in seen:
            return
        seen.add(key)
        (cases if named or _has_expect(p) else skipped).append(p)
        labels[p] = label

    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            for root, dirs, files in os.walk(p):
                dirs[:] = sorted(d for d in dirs if not d.startswith("."))
                for name in sorted(files):
                    if name.lower().endswith(".json") and not name.startswith("."):
                        f = Path(root) / name
                        add(f, False, (Path(p.resolve().name) / f.relative_to(p)).as_posix())
        elif p.is_file():
            add(p, True, p.name if p.is_absolute() else p.as_posix())
        else:
            missing.append(p)
    return Found(cases, skipped, missing, labels)


def _finite(v: Any) -> Any:
    """JSON has no infinity: a clearance with no obstacle in reach is written null."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def run_case(path: str) -> dict[str, Any]:
    """One file checked: its row (never raises; a bad file or a failed run is the row's
    ``error``)."""
    from ..case import evaluate
    from ..scenario import ScenarioError, load_scenario

    row: dict[str, Any] = {"file": str(path), "name": Path(path).stem, "status": "error",
                           "error": None, "bounds": [], "run": {}, "seconds": 0.0}
    t0 = time.perf_counter()
    try:
        sc = load_scenario(Path(path))
    except ScenarioError as e:
        row["error"] = str(e)
        row["bad_input"] = True
        return row
    row["name"] = sc.name
    if sc.spec.expect is None:
        row["error"] = "expect: the scenario has none; nothing to check"
        row["bad_input"] = True
        return row
    try:
        result = evaluate(sc)
    except Exception as e:  # noqa: BLE001 - one case's crash is its row, not the check's end
        row["error"] = f"run: {type(e).__name__}: {e}"
        row["seconds"] = time.perf_counter() - t0
        return row
    row.update(status="pass" if result.passed else "fail", run=result.run,
               bounds=[{**o.as_dict(), "value": _finite(o.value)} for o in result.outcomes],
               seconds=time.perf_counter() - t0)
    return row


def crash_row(path: str, reason: str) -> dict[str, Any]:
    return {"file": str(path), "name": Path(path).stem, "status": "error",
            "error": reason.replace("this map", "this case"), "bounds": [], "run": {},
            "seconds": 0.0}


def run_check(cases: list[Path], *, workers: int | None = None, scheduler: str | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Every case's row, in the order given (also handed to ``on_row`` as each is done)."""
    if len(cases) > MAX_CASES:
        raise ValueError(f"check: {len(cases):,} cases, over the limit of {MAX_CASES:,}")
    todo = [str(p) for p in cases]
    rows: list[dict[str, Any]] = []
    if scheduler:
        check_scheduler(scheduler)
        source = run_dask(todo, scheduler, work=run_case, crashed=crash_row)
    else:
        if todo and min(workers or os.cpu_count() or 1, len(todo)) > 1:
            # The first case here, before the pool forks: its workers inherit the loaded
            # kernels instead of each loading them again (a second or more apiece, against
            # a few milliseconds a case at iteration 6).
            rows.append(run_case(todo[0]))
            if on_row:
                on_row(rows[0])
            todo = todo[1:]
        source = run_local(todo, workers, work=run_case, crashed=crash_row)
    try:
        for row in source:
            rows.append(row)
            if on_row:
                on_row(row)
    finally:
        source.close()  # stops the workers at once if on_row raises (or on Ctrl-C)
    return rows

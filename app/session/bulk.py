"""Run to end: plan the rest of the run(s) headless, then load the events into the timeline.

The planner runs to its end on a private copy (``Run.detached_planner``), in the caller's
thread and off the lock, in chunks of about BULK_CHUNK_SECONDS, with no per-chunk
bookkeeping or snapshots: the lock is held only to copy the planner and to swap its log in
(``Run.adopt``), so other tabs and GUI callbacks are served throughout.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from sfc_core.planner import EventKind
from sfc_core.planner.events import EventLog
from sfc_core.run import EVENTS_PER_CELL

from .inputs import UserError
from .mode import Mode

if TYPE_CHECKING:
    from .controller import Controller

log = logging.getLogger(__name__)

# Chunks of events sized to take about BULK_CHUNK_SECONDS each (the planner holds the GIL
# while it runs): short enough for Cancel and the server's threads to get in between, long
# enough that the chunking costs next to nothing.
BULK_CHUNK_SECONDS = 0.02
BULK_CHUNK_MIN = 4096
BULK_CHUNK_MAX = 1 << 18

VISIT = int(EventKind.VISIT)


def run_to_end(ctl: Controller, progress: Callable[[float], None] | None = None,
               cancel: threading.Event | None = None) -> str:
    """See ``Controller.run_to_end``."""
    token = object()
    try:
        with ctl.lock:
            run, run_b = ctl.run, ctl.comparison.run_b
            runs = ctl.runs()
            ctl.set_cursor(ctl.clock_total())
            if all(r.finished for r in runs):
                ctl.settle()
                ctl.changed()
                work = None
            else:
                ctl.bulk = token
                ctl.set_mode(Mode.RUNNING)
                ctl.changed()
                # (run, its ground truth, its total, the copy to plan on) per run.
                work = [(r, r.head, r.total, None if r.finished else r.detached_planner())
                        for r in runs]
                reach = [max(1, r.reachable(r.stamp_at(r.total), r.head)) for r in runs]
                unique = [r.unique_at(r.total) for r in runs]
        ctl.notify()
        if work is None:
            return "finished"
        outcome = _plan_headless(ctl, work, reach, unique, token, progress, cancel)

        # The new events' bookkeeping, off the lock too; a run changed meanwhile (an edit,
        # a reset) is caught below and the plan dropped.
        def prepare() -> list:
            return [None if p is None else r.prepare_adopt(p, n) for r, _, n, p in work]

        try:
            loaded = prepare()
        except Exception:  # a run changed under us (see below), or a real error
            loaded = None
        with ctl.lock:
            ours = ctl.bulk is token
            same = (ctl.run is run and ctl.comparison.run_b is run_b
                    and all(r.total == n and r.head is head for r, head, n, _ in work))
            if same:
                if loaded is None:
                    loaded = prepare()  # unchanged after all: an error here is real
                for (r, *_), prepared in zip(work, loaded):
                    if prepared is not None:
                        r.adopt(prepared)
            if ours:
                ctl.bulk = None
                ctl.set_cursor(ctl.clock_total())
                ctl.settle()
            ctl.changed()
        ctl.notify()
        return outcome if ours else "stopped"
    except UserError:
        raise
    except Exception as e:
        log.exception("run_to_end failed")
        with ctl.lock:
            if ctl.bulk is token:
                ctl.bulk = None
                ctl.settle()
                ctl.changed()
        raise UserError(f"run to end: internal error ({type(e).__name__}: {e})") from e
    finally:
        with ctl.lock:
            if ctl.bulk is token:
                ctl.bulk = None


def _plan_headless(ctl: Controller, work: list, reach: list[int], unique: list[int],
                   token: object, progress: Callable[[float], None] | None,
                   cancel: threading.Event | None) -> str:
    """Advance the detached planners to their end; never takes the lock.  Returns
    "finished", "cancelled" or "stopped"."""
    planners = [w[3] for w in work]
    for p in planners:  # the log sized for the whole run, as `sfc-viewer run` does: never
        log_ = getattr(p, "log", None)  # copied as it grows (sfc_core.run.EVENTS_PER_CELL)
        if isinstance(log_, EventLog):
            log_.reserve(max(0, EVENTS_PER_CELL * p.graph.n - len(log_)))
    unique = list(unique)
    goal = max(len(p.log) for p in planners if p is not None)
    chunk, last_note = BULK_CHUNK_MIN, 0.0
    while True:
        live = [i for i, p in enumerate(planners) if p is not None and not p.finished]
        if not live:
            outcome = "finished"
            break
        if cancel is not None and cancel.is_set():
            outcome = "cancelled"
            break
        if ctl.bulk is not token:  # an atomic read: pause, edit, reset, ...
            outcome = "stopped"
            break
        goal += chunk
        t0 = time.perf_counter()
        for i in live:
            p = planners[i]
            a = len(p.log)
            while len(p.log) < goal and not p.finished:
                if p.advance(goal - len(p.log)) == 0:
                    break
            unique[i] += int(np.count_nonzero(p.log.kind[a:] == VISIT))
        spent = time.perf_counter() - t0
        chunk = int(min(BULK_CHUNK_MAX, max(BULK_CHUNK_MIN,
                                            chunk * BULK_CHUNK_SECONDS / max(spent, 1e-4))))
        now = time.monotonic()
        if progress is not None and now - last_note >= 0.1:
            last_note = now
            frac = sum(1.0 if p is None or p.finished else min(1.0, u / rc)
                       for p, u, rc in zip(planners, unique, reach)) / len(planners)
            try:
                progress(frac)
            except Exception:
                log.exception("run_to_end: progress callback failed")
        time.sleep(0)  # let the server's threads in between chunks
    if outcome == "finished" and progress is not None:
        try:
            progress(1.0)
        except Exception:
            log.exception("run_to_end: progress callback failed")
    return outcome

"""The run's mode and the transitions between modes, declared in one table.

READY: a planner at t = 0, nothing stepped.  RUNNING: the viewer loop calls ``tick`` (or a
run to end plans headless).  PAUSED: stopped somewhere before the end.  FINISHED: the cursor
is on the last FINISH event.  A map edit while RUNNING pauses first; while PAUSED it takes
effect online; otherwise it starts a fresh run at READY.

There is no EDITING mode: an edit builds the new run at once (a planner at t = 0 costs next
to nothing), so "edited, no run yet" never lasts long enough for the view to see it.
"""

from __future__ import annotations

from enum import Enum


class Mode(str, Enum):
    READY = "ready"
    RUNNING = "running"
    PAUSED = "paused"
    FINISHED = "finished"


# Every change of mode the controller makes; ``check`` refuses any other.  A fresh run
# (an edit, a load, a reset) goes to READY from anywhere.
TRANSITIONS: dict[Mode, frozenset[Mode]] = {
    Mode.READY: frozenset({Mode.READY, Mode.RUNNING, Mode.PAUSED, Mode.FINISHED}),
    Mode.RUNNING: frozenset({Mode.READY, Mode.RUNNING, Mode.PAUSED, Mode.FINISHED}),
    Mode.PAUSED: frozenset({Mode.READY, Mode.RUNNING, Mode.PAUSED, Mode.FINISHED}),
    Mode.FINISHED: frozenset({Mode.READY, Mode.PAUSED, Mode.FINISHED}),
}


def check(old: Mode, new: Mode) -> Mode:
    """``new``, if the table allows going there from ``old``; else a bug (RuntimeError)."""
    if new not in TRANSITIONS[old]:
        raise RuntimeError(f"mode: no transition from {old.value} to {new.value}")
    return new

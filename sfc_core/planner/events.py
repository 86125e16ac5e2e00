"""The planner's events: what one step of Algorithm 1 (Wakode & Sinha, Sec. IV-A) did, the
run's log of them, and the one narration of an event in the paper's words (Sec. V's
walk-through of Example 1), which the viewer's log lines extend."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.arrays import Events
from ..kernels.codes import STANDOFF, EventKind

__all__ = ["Event", "EventKind", "EventLog", "narrate"]


def narrate(kind: int, cell: int, source: int, target: int) -> str:
    """One event in the paper's words.  Cells are named "from 19: 20 is free", never
    "at 19:", which reads like a step number."""
    if kind == EventKind.DETECT:
        return f"from {source}: {cell} is blocked"
    if kind == EventKind.VISIT:
        return f"from {source}: {cell} is free; moved to {cell}"
    if kind == EventKind.MOVE:
        return f"{source} -> {cell} on the route to {target}"
    if kind == EventKind.WAIT:
        return f"from {source}: {cell} is blocked now; waiting"
    if kind == EventKind.REROUTE:
        return (f"from {source}: a new route to {target} round the blocked cells" if cell >= 0
                else f"from {source}: no route to {target} now; it waits its retry")
    if kind == EventKind.RETRY:
        return f"{cell} goes back into the frontier, to be sensed again"
    if target == STANDOFF:
        return (f"at cell {cell}: each way out is an obstacle or a mover that waits for it; "
                "it can never move again; finished")
    return f"at cell {cell}: A(V, G) - O is empty; finished"


@dataclass(frozen=True)
class Event:
    index: int  # position in the run's event log
    kind: EventKind
    cell: int  # the cell moved onto, the cell detected, or where the agent finished
    source: int  # where the agent was when it moved or sensed
    target: int  # the target p being pursued (-1 at FINISH; -2, STANDOFF, in a standoff)

    def describe(self) -> str:
        return narrate(self.kind, self.cell, self.source, self.target)


class EventLog:
    """The run's events as growing parallel numpy arrays (kind, cell, source, target)."""

    def __init__(self, capacity: int = 1024) -> None:
        self.size = 0
        self._kind = np.empty(capacity, np.int8)
        self._cell = np.empty(capacity, np.int32)
        self._src = np.empty(capacity, np.int32)
        self._tgt = np.empty(capacity, np.int32)

    def reserve(self, extra: int) -> None:
        need = self.size + extra
        if need <= len(self._kind):
            return
        cap = max(need, 2 * len(self._kind))
        for name in ("_kind", "_cell", "_src", "_tgt"):
            old = getattr(self, name)
            new = np.empty(cap, old.dtype)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)

    def buffers(self) -> Events:
        """The free space after the last event (``reserve`` it first); a writer then adds
        what it wrote to ``size``."""
        s = self.size
        return Events(self._kind[s:], self._cell[s:], self._src[s:], self._tgt[s:])

    @property
    def kind(self) -> np.ndarray:
        return self._kind[: self.size]

    @property
    def cell(self) -> np.ndarray:
        return self._cell[: self.size]

    @property
    def source(self) -> np.ndarray:
        return self._src[: self.size]

    @property
    def target(self) -> np.ndarray:
        return self._tgt[: self.size]

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, i: int) -> Event:
        if i < 0:
            i += self.size
        if not 0 <= i < self.size:
            raise IndexError(i)
        return Event(i, EventKind(int(self._kind[i])), int(self._cell[i]), int(self._src[i]),
                     int(self._tgt[i]))

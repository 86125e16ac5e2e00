"""The ground truth along a run's timeline, shared by the classic run (``timeline.Run``) and a
team's (``agents.AgentsRun``): the map at the start, the edits made while paused (each after
step t), the map in effect at any t, and the reachable set and sealed area of each version,
cached by its stamp.  A run keeps the planner; this keeps what the planner was told."""

from __future__ import annotations

import bisect
import itertools
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

_stamps = itertools.count(1)  # one count for every run, so a stamp names one map


@dataclass(frozen=True)
class TruthEdit:
    t: int  # applied after step (or event) t
    idx: np.ndarray  # waypoints whose ground truth changed
    vals: np.ndarray  # their new value
    stamp: int


class TruthTimeline:
    """The maps a run was given, by time.  A subclass sets ``_reach_of(stamp, mask)``."""

    def __init__(self, blocked: np.ndarray) -> None:
        init = np.array(blocked, dtype=bool)
        init.setflags(write=False)
        self.init_mask = init
        self.init_stamp = next(_stamps)
        self.head = init  # ground truth after the last edit
        self.edits: list[TruthEdit] = []
        self._masks: dict[int, np.ndarray] = {}  # stamp -> mask, small cache
        self._reach: dict[int, tuple[int, float]] = {}  # stamp -> (reachable, sealed area)
        # The snapshots' fields not yet computed that read this run's past (snapshot.Later)
        self._readers: weakref.WeakSet[Any] = weakref.WeakSet()

    @property
    def readers(self) -> weakref.WeakSet[Any]:
        """The snapshot fields still waiting to read this run's past (``keep_reading``):
        a copy of the run for a recording leaves them behind (they hold the controller's
        lock)."""
        return self._readers

    def keep_reading(self, lazy: Any) -> None:
        """``lazy`` (a ``snapshot.Later``) reads this run's past when it is first read."""
        self._readers.add(lazy)

    def settle_readers(self) -> None:
        """The run's past is about to change (an edit, a truncation, a stopped agent): every
        snapshot field still waiting to read it is computed now, as it would have been when
        its snapshot was built.  Stepping on only appends, and needs none of this."""
        readers = list(self._readers)
        self._readers.clear()
        for lazy in readers:
            lazy.resolve()

    def _version_at(self, t: int) -> int:
        """How many edits are in effect after t."""
        return bisect.bisect_right([e.t for e in self.edits], t)

    def stamp_at(self, t: int) -> int:
        j = self._version_at(t)
        return self.edits[j - 1].stamp if j else self.init_stamp

    def mask_at(self, t: int) -> np.ndarray:
        j = self._version_at(t)
        if j == len(self.edits):
            return self.head
        if j == 0:
            return self.init_mask
        stamp = self.edits[j - 1].stamp
        if stamp not in self._masks:
            m = self.init_mask.copy()
            for e in self.edits[:j]:
                m[e.idx] = e.vals
            m.setflags(write=False)
            if len(self._masks) >= 4:
                self._masks.pop(next(iter(self._masks)))
            self._masks[stamp] = m
        return self._masks[stamp]

    def _reach_of(self, stamp: int, mask: np.ndarray) -> tuple[int, float]:
        raise NotImplementedError

    def reachable(self, stamp: int, mask: np.ndarray) -> int:
        """How many free cells the start (or the starts) reach under ground truth ``stamp``."""
        return self._reach_of(stamp, mask)[0]

    def sealed_area(self, stamp: int, mask: np.ndarray) -> float:
        """``sfc_core.metrics.sealed_area`` under ground truth ``stamp``."""
        return self._reach_of(stamp, mask)[1]

    def new_head(self, t: int, new_mask: np.ndarray) -> np.ndarray:
        """Record that the truth is ``new_mask`` after t (edits at one pause merge into one
        entry); returns the new head, read-only, for the planner's ``set_blocked``."""
        self.settle_readers()
        base = self.head
        if self.edits and self.edits[-1].t == t:
            last = self.edits.pop()
            self._masks.pop(last.stamp, None)
            base = self.head.copy()
            base[last.idx] = ~last.vals  # the mask before that edit
        idx = np.flatnonzero(base != new_mask).astype(np.int32)
        head = np.array(new_mask, dtype=bool)
        head.setflags(write=False)
        if idx.size:
            self.edits.append(TruthEdit(t, idx, head[idx].copy(), next(_stamps)))
        self.head = head
        return head

"""Foreground work first: a user's action, from its click to its frame, goes before bulk work.

A class server (``app.classroom``) builds a tab's whole panel and scene when the tab joins,
follows the presenter or takes an own session: hundreds of GUI elements, tens of
milliseconds of Python each.  Fifteen Follow presses build fifteen panels, and every other
tab's Step, click or slider waits for the interpreter lock behind them
(``benchmarks/bench_class.py``: most of the class's slowest actions were in the second the
followers' panels were built).  So the actions say when they start and when their frame is
drawn, and a build pauses between its elements while any action is in flight.

``Foreground`` is written here, not taken from a library: it is a few timestamps the panel,
the draw loop and the builder share, and no scheduler library sees Python's lock.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

HOLD_S = 0.5  # an action whose frame never comes (refused, nothing changed) stops counting
BUILD_YIELD_S = 2.0  # a build waits at most this long in all: a busy class still gets it
POLL_S = 0.005


class Foreground:
    """The actions in flight: each from its callback's start until a frame of its session
    begins after the callback ended (or HOLD_S)."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self._lock = threading.Lock()
        # session key -> [actions working, the last one's end (None: working), deadline]
        self._in_flight: dict[int, list] = {}
        self.yielded_s = 0.0  # what builds waited in all (for the benchmark's report)

    def begin(self, key: Any) -> None:
        now = self.clock()
        with self._lock:
            a = self._in_flight.setdefault(id(key), [0, None, 0.0])
            a[0] += 1
            a[1] = None
            a[2] = now + HOLD_S

    def end(self, key: Any) -> None:
        now = self.clock()
        with self._lock:
            a = self._in_flight.get(id(key))
            if a is not None:
                a[0] = max(0, a[0] - 1)
                if a[0] == 0:
                    a[1] = now
                a[2] = max(a[2], now + HOLD_S)

    def drawn(self, key: Any, started: float) -> None:
        """A frame of ``key``'s session that began at ``started`` is out: the actions that
        had ended before it are shown."""
        with self._lock:
            a = self._in_flight.get(id(key))
            if a is not None and a[0] == 0 and a[1] is not None and started >= a[1]:
                del self._in_flight[id(key)]

    def busy(self) -> bool:
        now = self.clock()
        with self._lock:
            for k in [k for k, a in self._in_flight.items() if a[2] <= now]:
                del self._in_flight[k]
            return bool(self._in_flight)

    def wait_idle(self, budget: list[float]) -> None:
        """Wait while an action is in flight, out of ``budget`` (seconds left, spent here)."""
        if budget[0] <= 0 or not self.busy():
            return
        t0 = self.clock()
        while self.busy() and self.clock() - t0 < budget[0]:
            time.sleep(POLL_S)
        spent = self.clock() - t0
        budget[0] -= spent
        with self._lock:
            self.yielded_s += spent


FOREGROUND = Foreground()


class Yielding:
    """A GUI or scene API whose every call, while ``building``, first lets the actions in
    flight go (``Foreground.wait_idle``); otherwise a plain pass-through."""

    def __init__(self, api: Any, gate: Foreground = FOREGROUND) -> None:
        object.__setattr__(self, "_api", api)
        object.__setattr__(self, "_gate", gate)
        object.__setattr__(self, "_budget", None)

    @property
    def wrapped(self) -> Any:
        return self._api

    def building(self, on: bool) -> None:
        object.__setattr__(self, "_budget", [BUILD_YIELD_S] if on else None)

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._api, name)
        budget = self._budget
        if budget is None or not callable(value) or not name.startswith(("add_", "on_")):
            return value
        gate = self._gate

        def call(*args: Any, **kwargs: Any) -> Any:
            gate.wait_idle(budget)
            return value(*args, **kwargs)

        return call

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._api, name, value)

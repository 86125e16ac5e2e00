"""Telling the subscribers (the view, the panels) about a change, without ever blocking one
thread on another's delivery."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class Subscribers:
    """Callbacks that get the newest snapshot after each change, each version once."""

    def __init__(self, lock: threading.RLock, build: Callable[[], Any]) -> None:
        self._lock = lock  # the controller's: a snapshot is built under it
        self._build = build
        self._fns: list[Callable[[Any], None]] = []
        self._deliver_lock = threading.Lock()
        self._want_delivery = False
        self._delivered = -1

    def add(self, fn: Callable[[Any], None]) -> None:
        with self._lock:
            self._fns.append(fn)

    def remove(self, fn: Callable[[Any], None]) -> None:
        with self._lock:
            if fn in self._fns:
                self._fns.remove(fn)

    def deliver(self) -> None:
        """Deliver the newest snapshot.  If a delivery is in progress (another thread, or
        a subscriber that edits), it picks the change up before it finishes."""
        if not self._fns:
            return
        self._want_delivery = True
        while True:
            if not self._deliver_lock.acquire(blocking=False):
                return
            try:
                while self._want_delivery:
                    self._want_delivery = False
                    try:
                        with self._lock:
                            snap = self._build()
                            subs = list(self._fns)
                    except Exception:
                        log.exception("snapshot for the subscribers failed")
                        return
                    if snap.version <= self._delivered:
                        continue
                    self._delivered = snap.version
                    for fn in subs:
                        try:
                            fn(snap)
                        except Exception:
                            log.exception("snapshot subscriber failed")
            finally:
                self._deliver_lock.release()
            if not self._want_delivery:
                return

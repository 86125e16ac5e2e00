"""Autosave: the current scenario is written to a local file after every edit.

Writes are debounced but bounded: the first edit after a save starts a 0.3 s timer and every
edit until it fires rides along, so no edit waits more than ``delay`` seconds for its write
and a killed server never loses an edit older than about a second.  Each write goes to a temp
file in the same folder, is fsynced and then renamed over the old one, so a reader (or the
next start-up) sees the old file or the new one, never half of one.

The payload is produced lazily, on the writer thread, by a callback (the controller takes
its lock only to copy the state), so a flood of edits costs one write, not one per edit.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

from sfc_core.map import read_file
from sfc_core.scenario import atomic_write

log = logging.getLogger(__name__)

ENV_VAR = "SFC_VIEWER_AUTOSAVE"  # a path, or "" / "off" to disable autosave


def default_autosave_path() -> Path | None:
    """``$SFC_VIEWER_AUTOSAVE`` if set ("" or "off" disables), else ``~/.sfc-viewer/last.json``."""
    env = os.environ.get(ENV_VAR)
    if env is not None:
        return None if env.strip().lower() in ("", "off", "none", "0") else Path(env)
    return Path.home() / ".sfc-viewer" / "last.json"


class Autosaver:
    """Writes ``produce()`` to ``path`` at most ``delay`` seconds after ``schedule()``.

    ``produce`` returns the bytes to write, or a list of (path, bytes) to write in turn (or
    None to skip).  A failing write is logged and
    kept in ``last_error``; it never raises into the caller of ``schedule``.
    """

    def __init__(self, path: Path, produce: Callable[[], bytes | None], delay: float = 0.3):
        self.path = Path(path)
        self.delay = float(delay)
        self._produce = produce
        self._cond = threading.Condition()
        self._due: float | None = None  # monotonic time of the pending write
        self._closed = False
        self._io_lock = threading.Lock()  # one write at a time (thread or flush())
        self.writes = 0
        self.last_error: str | None = None
        self.on_change: Callable[[], None] | None = None  # last_error changed
        self._thread = threading.Thread(target=self._loop, name="sfc-autosave", daemon=True)
        self._thread.start()

    def schedule(self) -> None:
        with self._cond:
            if self._closed:
                return
            if self._due is None:  # later edits ride along: the first one bounds the wait
                self._due = time.monotonic() + self.delay
                self._cond.notify()

    @property
    def pending(self) -> bool:
        with self._cond:
            return self._due is not None

    def flush(self) -> None:
        """Write now if anything is pending (and wait for it)."""
        with self._cond:
            due, self._due = self._due, None
        if due is not None:
            self._write()

    def close(self) -> None:
        self.flush()
        with self._cond:
            self._closed = True
            self._cond.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._closed and self._due is None:
                    self._cond.wait()
                if self._closed:
                    return
                wait = self._due - time.monotonic()
                if wait > 0:
                    self._cond.wait(wait)
                    continue  # re-check: flushed, closed or still early
                self._due = None
            self._write()

    def _write(self) -> None:
        changed = False
        with self._io_lock:
            try:
                data = self._produce()
                if data is None:
                    return
                # bytes for the file, or (path, bytes) pairs written in turn
                for path, payload in ([(self.path, data)] if isinstance(data, bytes) else data):
                    atomic_write(path, payload)
                self.writes += 1
                changed, self.last_error = self.last_error is not None, None
            except Exception as e:  # a full disk must not take the viewer down
                reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
                msg = (f"autosave: cannot write {str(self.path)!r} ({reason}); your edits "
                       "are not being saved (download the scenario to keep them)")
                changed, self.last_error = msg != self.last_error, msg
                log.warning(self.last_error)
        if changed and self.on_change is not None:  # outside the write lock
            try:
                self.on_change()
            except Exception:
                log.exception("autosave: the change callback failed")


def keep_backup(path: Path) -> str:
    """Copy a damaged autosave aside before the next edit overwrites it; says where (or
    why not), for the warning."""
    path = Path(path)
    backup = path.with_name(path.name + time.strftime(".corrupt-%Y%m%d-%H%M%S"))
    try:
        data = read_file(path, "autosave", OSError)
        atomic_write(backup, data)
    except OSError as e:
        return f"it could not be kept as a backup ({e})"
    return f"kept it as {str(backup)!r}"


def session_path(path: Path) -> Path:
    """The file beside the autosave that holds its session (the Undo history), so the
    autosave itself stays a plain scenario that ``sfc-viewer run`` reads."""
    path = Path(path)
    return path.with_name(path.stem + ".session" + (path.suffix or ".json"))


def read_autosave(path: Path) -> bytes | None:
    """The autosave file's bytes, or None if there is none (or it cannot be read)."""
    if not Path(path).exists():
        return None
    try:  # a regular file only: a FIFO there must not stop the server from starting
        return read_file(Path(path), "autosave", OSError)
    except OSError as e:
        log.warning("%s", e)
        return None

"""Standard output that says when it cannot be written: ``run --json > /dev/full`` gave a
traceback (issue 25, item 6).  ``guarded`` wraps ``sys.stdout`` (and its binary buffer) for
a command; a failed write raises ``StdoutError``, which ``main`` turns into one line."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Any


class StdoutError(OSError):
    """Standard output could not be written (a full disk, a closed terminal)."""


class _Guarded:
    def __init__(self, raw: Any) -> None:
        self._raw = raw

    def _call(self, name: str, *args: Any) -> Any:
        try:
            return getattr(self._raw, name)(*args)
        except BrokenPipeError:
            raise  # the reader has had enough (`| head`): main's own quiet exit
        except OSError as e:
            raise StdoutError(e.errno, e.strerror) from None

    def write(self, data: Any) -> Any:
        return self._call("write", data)

    def writelines(self, lines: Any) -> Any:
        return self._call("writelines", lines)

    def flush(self) -> Any:
        return self._call("flush")

    @property
    def buffer(self) -> Any:
        return _Guarded(self._raw.buffer)  # AttributeError for a text-only stream, as before

    def __getattr__(self, name: str) -> Any:
        return getattr(self._raw, name)


@contextlib.contextmanager
def guarded() -> Iterator[None]:
    """``sys.stdout`` guarded for the block; the last of its text flushed inside it."""
    raw = sys.stdout
    sys.stdout = _Guarded(raw)
    try:
        yield
        sys.stdout.flush()
    finally:
        sys.stdout = raw


def silence() -> None:
    """After a failed write: the rest goes nowhere, so the exit's own flush cannot fail."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return  # a caller's stream, not the process's
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)

"""A malformed websocket message is one line in the server's log, not a traceback.

viser closes a tab whose message does not decode; websockets logs that as "connection
handler failed" with the whole traceback (about 14 lines a message).  A script that sends
junk in a loop could fill the log: the line is rate-limited too, the lines held back
counted in the next one (issue 25, item 9)."""

from __future__ import annotations

import logging
import threading
import time

EVERY_S = 10.0  # at most one such line in this many seconds


class OneLineHandlerErrors(logging.Filter):
    """On websockets' server logger: a failed connection handler's record becomes one line,
    at most one every ``every_s`` seconds."""

    def __init__(self, every_s: float = EVERY_S) -> None:
        super().__init__()
        self.every_s = every_s
        self.held = 0  # lines held back since the last one written
        self.lines = 0  # lines written (the tests read both)
        self._last = -float("inf")
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        info = record.exc_info
        if not isinstance(info, tuple) or record.getMessage() != "connection handler failed":
            return True
        exc = info[1]
        with self._lock:
            now = time.monotonic()
            if now - self._last < self.every_s:
                self.held += 1
                return False
            held, self.held, self._last = self.held, 0, now
            self.lines += 1
        more = f" ({held} more since the last such line)" if held else ""
        record.msg = "a tab's message did not decode (%s: %s); viser closed it%s"
        record.args = (type(exc).__name__, str(exc)[:80], more)
        record.exc_info = record.exc_text = None
        record.levelno, record.levelname = logging.WARNING, "WARNING"
        return True


def install(every_s: float = EVERY_S) -> OneLineHandlerErrors:
    """Put the filter on websockets' server logger (once), and return it."""
    logger = logging.getLogger("websockets.server")
    for f in logger.filters:
        if isinstance(f, OneLineHandlerErrors):
            return f
    f = OneLineHandlerErrors(every_s)
    logger.addFilter(f)
    return f

"""Guarded GUI callbacks, shared by the panels: a callback never raises into viser's thread
pool.  A user's mistake becomes a notification to the tab that made it; anything else is
logged and notified as an internal error, and the server keeps serving."""

from __future__ import annotations

import logging
from collections.abc import Callable

log = logging.getLogger("sfc_viewer")


class GuardedCallbacks:
    user_errors: tuple[type[Exception], ...] = (ValueError,)

    def __init__(self) -> None:
        self.errors: list[str] = []  # every error message shown, newest last (for tests)
        self.notices: list[str] = []  # every other notification, newest last (for tests)

    def after_callback(self) -> None:
        """Hook run after every guarded callback, error or not."""

    def notify(self, client, title: str, body: str, color: str = "red",
               error: bool = True) -> None:
        """Tell one client (None: the log); kept in ``errors`` or ``notices``."""
        kept = self.errors if error else self.notices
        kept.append(f"{title}: {body}")
        del kept[:-50]
        if client is None:
            (log.warning if error else log.info)("%s: %s", title, body)
            return
        try:
            # Short-lived: an information notice 4 s, an error 6 s, to read it.
            client.add_notification(title, body, color=color,
                                    auto_close_seconds=6.0 if error else 4.0)
        except Exception:  # the client may have gone away
            log.exception("notification to a client failed")

    def guard(self, title: str, fn: Callable[[], None], client) -> None:
        """Run ``fn``: a user's mistake is told to ``client``, any other error logged too."""
        try:
            fn()
        except self.user_errors as exc:
            self.notify(client, title, str(exc))
        except Exception as exc:  # never let a callback kill the server
            log.exception("%s failed", title)
            self.notify(client, title, f"internal error: {type(exc).__name__}: {exc}")
        finally:
            self.after_callback()

    def on(self, handle, title: str, fn: Callable, *, button: bool = False) -> None:
        """Wire a control: ``fn(event)`` runs guarded, only for real user input."""
        def cb(event) -> None:
            if event.client is None:  # our own programmatic update
                return
            self.guard(title, lambda: fn(event), event.client)
        (handle.on_click if button else handle.on_update)(cb)

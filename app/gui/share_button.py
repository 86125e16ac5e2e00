"""The Files tab's Share button: the current map and run as one self-contained HTML replay
(``app.pipeline.replay``, the same file as ``sfc-viewer share``), made in a background thread
(the server keeps serving every tab), then downloaded by the client that asked."""

from __future__ import annotations

import logging
import re
import threading
from typing import TYPE_CHECKING

from ..pipeline.replay import ShareOptions, share_controller
from ..session import UserError
from .common import TabContext

if TYPE_CHECKING:
    from viser import GuiButtonHandle

log = logging.getLogger("sfc_viewer")

LABEL = "Share as HTML"
MAX_CELLS = 256 * 256  # planning and drawing more in the viewer's process is too slow
VIEWER_MAX_MB = 25.0  # a download a tab receives in one message


def file_name(name: str) -> str:
    """``Example 1: normal obstacles`` -> ``sfc-viewer-example-1-normal-obstacles.html``."""
    slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:60] or "run"
    return f"sfc-viewer-{slug}.html"


class ShareButton:
    btn: GuiButtonHandle

    def __init__(self, ctx: TabContext) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self.thread: threading.Thread | None = None
        self.last: bytes | None = None  # the last page sent (tests read it)
        self.last_name = ""
        self.btn = ctx.gui.add_button(LABEL, hint="The whole run as one HTML file that plays "
                                      "in any browser with no server (or in an LMS page, "
                                      "as an iframe), drawn as the viewer draws it, with "
                                      "the narration and a legend; made in the background,"
                                      " then downloaded")
        ctx.on(self.btn, "Share", lambda e: self.share(e.client), button=True)

    @property
    def busy(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def share(self, client) -> None:
        if self.busy:
            raise UserError("share: a page is already being made")
        c = self.controller
        with c.lock:
            n = len(c.snapshot().cells)
        if n > MAX_CELLS:
            raise UserError(f"share: {n:,} cells are too many to share from the viewer (up "
                            f"to {MAX_CELLS:,}); use sfc-viewer share")
        self.btn.disabled = True
        self.btn.label = "Sharing…"
        self.ctx.notify(client, "Share", "making the replay page; it downloads when it is "
                        "ready", color="blue", error=False)

        def work() -> None:
            try:
                replay = share_controller(c, ShareOptions(max_mb=VIEWER_MAX_MB),
                                          progress=self._progress)
                data = replay.html.encode("utf-8")
                self.last, self.last_name = data, file_name(replay.name)
                if client is not None:
                    client.send_file_download(self.last_name, data, save_immediately=True)
                for note in replay.notes:
                    self.ctx.notify(client, "Share", note, color="blue", error=False)
            except ValueError as exc:  # a run too big for the cap: the user is told why
                self.ctx.notify(client, "Share", str(exc))
            except Exception as exc:  # the server goes on; the user is told
                log.exception("share failed")
                self.ctx.notify(client, "Share", f"sharing failed: {exc}")
            finally:
                self.btn.disabled = False
                self.btn.label = LABEL

        self.thread = threading.Thread(target=work, name="share", daemon=True)
        self.thread.start()

    def _progress(self, i: int, n: int) -> None:
        """The label counts the frames drawn, in tenths (each change is a message to every
        tab)."""
        label = f"Sharing… {10 * ((10 * i) // max(n, 1))} %"
        if self.btn.label != label:
            self.btn.label = label

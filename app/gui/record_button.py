"""The Files tab's Record button: the current run recorded as a GIF in a background thread
(the server keeps serving every tab), then offered as a download to the client that asked."""

from __future__ import annotations

import logging
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from ..pipeline.record import RecordOptions, private_copy, record_run
from ..session import UserError
from ..session.timeline import Run
from .common import TabContext

if TYPE_CHECKING:
    from viser import GuiButtonHandle

log = logging.getLogger("sfc_viewer")

VIEWER_SIZE = 640  # px: a recording for slides, small enough to send at once
MAX_CELLS = 256 * 256  # planning and drawing more in the viewer's process is too slow


class RecordButton:
    btn: GuiButtonHandle

    def __init__(self, ctx: TabContext) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self.thread: threading.Thread | None = None
        self.last: bytes | None = None  # the last recording sent (tests read it)
        self.btn = ctx.gui.add_button("Record run (GIF)", hint="The whole run as an animated "
                                      "GIF, drawn as the viewer draws it, made in the "
                                      "background, then downloaded")
        ctx.on(self.btn, "Record", lambda e: self.record(e.client), button=True)

    @property
    def busy(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def record(self, client) -> None:
        if self.busy:
            raise UserError("record: a recording is already being made")
        c = self.controller
        with c.lock:
            run = c.run
            if not isinstance(run, Run):
                raise UserError("record: a recording shows one agent's run on a static map")
            if run.layout.cells.shape[1] != 2:
                raise UserError("record: a recording draws 2D curves, not voxels")
            if run.layout.n > MAX_CELLS:
                raise UserError(f"record: {run.layout.n:,} cells are too many to record in "
                                f"the viewer (up to {MAX_CELLS:,}); use sfc-viewer record")
            copy = private_copy(run)
            title = c.maps.name or "run"
        self.btn.disabled = True
        self.btn.label = "Recording…"
        self.ctx.notify(client, "Record", "recording the run; the GIF downloads when it is "
                        "ready", color="blue", error=False)

        def work() -> None:
            try:
                while copy.advance(1 << 20):  # the whole run, on the copy only
                    pass
                with tempfile.TemporaryDirectory(prefix="sfc-record-") as d:
                    out = Path(d) / "run.gif"
                    record_run(copy, out, RecordOptions(size=VIEWER_SIZE), title=title,
                               progress=self._progress)
                    data = out.read_bytes()
                self.last = data
                if client is not None:
                    client.send_file_download("sfc-viewer-run.gif", data, save_immediately=True)
            except Exception as exc:  # the server goes on; the user is told
                log.exception("record failed")
                self.ctx.notify(client, "Record", f"recording failed: {exc}")
            finally:
                self.btn.disabled = False
                self.btn.label = "Record run (GIF)"

        self.thread = threading.Thread(target=work, name="record", daemon=True)
        self.thread.start()

    def _progress(self, i: int, n: int) -> None:
        """The button's label counts the frames drawn, in tenths (each change is a
        message to every tab)."""
        tenth = (10 * i) // max(n, 1)
        label = f"Recording… {10 * tenth} %"
        if self.btn.label != label:
            self.btn.label = label

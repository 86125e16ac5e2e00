"""Bounded uploads: no client can make the server buffer more than the upload limit.

viser (1.1.1) buffers an upload's parts in memory until every part it was promised has
arrived, and trusts the client's own part count: a raw websocket client that announces
100,000 parts can send 800 MB before the viewer's size check ever sees the file.  The
handlers viser registers for the two upload messages are wrapped here, without forking it:

- a transfer that announces more than ``max_bytes``, or more parts than that many bytes
  could need, is refused at its start: nothing is buffered, and the tab is told;
- a part that would take the transfer past the size it announced ends the transfer and
  drops what it had buffered;
- one client has at most ``max_transfers`` uploads in flight.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

log = logging.getLogger("sfc_viewer")

MAX_TRANSFERS = 2  # uploads in flight per client
MIN_PART_BYTES = 1024  # the browser client sends parts of about 512 KB; fewer bytes per
#                        part than this, on average, is no browser


class UploadLimits:
    """The guard; ``refused`` lists (client id, reason) for the tests and the log."""

    def __init__(self, max_bytes: int, on_refused: Callable[[int, str], None] | None = None,
                 max_transfers: int = MAX_TRANSFERS) -> None:
        self.max_bytes = int(max_bytes)
        self.max_transfers = max_transfers
        self.on_refused = on_refused
        self.refused: list[tuple[int, str]] = []
        self._lock = threading.Lock()
        self._live: dict[str, list] = {}  # transfer uuid -> [client id, announced, received]

    def install(self, server) -> None:
        from viser import _messages  # the upload messages' types (viser exports none)

        ws = server._websock_server  # viser's own interface: the one place handlers live
        gui = server.gui
        handlers = ws._incoming_handlers  # viser's handlers by message type, wrapped below
        # viser's record of each upload in progress: the limits end a refused one there.
        self._states = gui._current_file_upload_states
        for cls, wrap in ((_messages.FileTransferStartUpload, self._wrap_start),
                          (_messages.FileTransferPart, self._wrap_part)):
            found = handlers.get(cls, [])
            if not found:
                raise RuntimeError(f"viser registers no handler for {cls.__name__}; the upload "
                                   "limit cannot be put in place")
            handlers[cls] = [wrap(h) for h in found]

    def _refuse(self, client_id: int, reason: str) -> None:
        self.refused.append((client_id, reason))
        del self.refused[:-100]
        log.warning("upload refused: %s", reason)
        if self.on_refused is not None:
            try:
                self.on_refused(client_id, reason)
            except Exception:
                log.exception("telling the client about a refused upload failed")

    def _wrap_start(self, handler):
        def start(client_id, message) -> None:
            size, parts = int(message.size_bytes), int(message.part_count)
            name = str(message.filename)[:200]
            with self._lock:
                mine = sum(1 for v in self._live.values() if v[0] == client_id)
            if size > self.max_bytes:
                return self._refuse(client_id, f"upload: {name} is {size:,} bytes, over the "
                                    f"{self.max_bytes >> 20} MB limit")
            if size < 0 or parts < 0 or parts > max(1, size // MIN_PART_BYTES) + 1:
                return self._refuse(client_id, f"upload: {name} announced {parts:,} parts "
                                    f"for {size:,} bytes; refused")
            if mine >= self.max_transfers:
                return self._refuse(client_id, f"upload: {name}: {mine} uploads are already "
                                    "in progress from this tab; wait for them")
            with self._lock:
                self._live[message.transfer_uuid] = [client_id, size, 0]
            out = handler(client_id, message)
            if parts == 0:
                with self._lock:
                    self._live.pop(message.transfer_uuid, None)
            return out

        return start

    def _wrap_part(self, handler):
        def part(client_id, message) -> None:
            uuid = message.transfer_uuid
            with self._lock:
                live = self._live.get(uuid)
                if live is None or live[0] != client_id:
                    return  # never started (refused), or another client's transfer
                live[2] += len(message.content)
                over = live[2] > live[1]
            if over:
                with self._lock:
                    self._live.pop(uuid, None)
                self._states.pop(uuid, None)  # what viser buffered goes too
                return self._refuse(client_id, f"upload: more bytes arrived than the "
                                    f"{live[1]:,} announced; the upload was dropped")
            out = handler(client_id, message)
            if uuid not in self._states:  # complete (or dropped by viser)
                with self._lock:
                    self._live.pop(uuid, None)
            return out

        return part

    def forget_client(self, client_id) -> None:
        """A tab went away: its transfers (viser drops their buffers itself)."""
        with self._lock:
            for uuid in [u for u, v in self._live.items() if v[0] == client_id]:
                self._live.pop(uuid, None)

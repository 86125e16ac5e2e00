"""Bounded uploads: no client can make the server buffer more than the upload limit.

viser (1.1.1) buffers an upload's parts in memory until every part it was promised has
arrived, and trusts the client's own part count: a raw websocket client that announces
100,000 parts can send 800 MB before the viewer's size check ever sees the file.  The
handlers viser registers for the two upload messages are wrapped here, without forking it:

- a transfer that announces more than ``max_bytes``, or more parts than that many bytes
  could need, is refused at its start: nothing is buffered, and the tab is told;
- a part that would take the transfer past the size it announced ends the transfer and
  drops what it had buffered;
- one client has at most ``max_transfers`` uploads in flight, and all clients together at
  most ``max_total`` announced bytes (10 tabs x 2 x 63.5 MB held unfinished reached 1.53 GB
  before this cap; issue 25, item 3).

Two more things viser does are replaced (issue 25, items 2 and 7):

- a finished upload's file goes to its callback in the event (``UploadEvent.file``, read
  with ``uploaded_file``), not through the upload button's one shared ``value``: with two
  tabs uploading at once, a callback read the other tab's file;
- the acknowledgement of each part goes to the tab that sent it only, instead of being
  broadcast into viser's persistent buffer, where every ack of every upload stayed for good
  and was replayed to each new tab.
"""

from __future__ import annotations

import dataclasses
import inspect
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from viser import GuiEvent, UploadedFile

log = logging.getLogger("sfc_viewer")

MAX_TRANSFERS = 2  # uploads in flight per client
MAX_TOTAL_BYTES = 160 << 20  # announced bytes of all clients' uploads in flight, together
MIN_PART_BYTES = 1024  # the browser client sends parts of about 512 KB; fewer bytes per
#                        part than this, on average, is no browser


class UploadLimits:
    """The guard; ``refused`` lists (client id, reason) for the tests and the log."""

    def __init__(self, max_bytes: int, on_refused: Callable[[int, str], None] | None = None,
                 max_transfers: int = MAX_TRANSFERS,
                 max_total: int = MAX_TOTAL_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self.max_transfers = max_transfers
        self.max_total = int(max_total)
        self.on_refused = on_refused
        self.refused: list[tuple[int, str]] = []
        self._lock = threading.Lock()
        self._live: dict[str, list] = {}  # transfer uuid -> [client id, announced, received]

    def install(self, server) -> None:
        # viser's own interface: the one place handlers live
        self._install_on(server._websock_server, server.gui)

    def for_client(self, client) -> UploadLimits:
        """The same limits on one tab's own GUI (``client.gui``, app.classroom): its
        uploads arrive through its connection's handlers, not the server's.  The
        transfers in flight (and so the cap over all tabs) are shared with this one."""
        child = UploadLimits(self.max_bytes, self.on_refused, self.max_transfers,
                             self.max_total)
        child._live, child._lock, child.refused = self._live, self._lock, self.refused
        conn = client._websock_connection  # viser 1.1: a tab's uploads' handlers live here
        child._to_client = conn.queue_message
        child._install_on(conn, client.gui)
        return child

    _to_client: Callable[[Any], None] | None = None

    def _install_on(self, ws, gui) -> None:
        from viser import _messages  # the upload messages' types (viser exports none)

        self._ws = ws
        self._gui = gui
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
        # viser's parts handler calls self._finish_file_upload and queues each ack on the
        # broadcast interface: both are replaced on these instances (viser is not forked).
        gui._finish_file_upload = self._finish
        broadcast = ws.queue_message

        def queue_message(message) -> None:
            if isinstance(message, _messages.FileTransferPartAck):
                return self._ack(message)
            return broadcast(message)

        ws.queue_message = queue_message
        if gui._websock_interface is not ws:  # viser's upload internals: no public hook
            raise RuntimeError("viser's GUI sends through another interface; the upload "
                               "acknowledgements cannot be kept to their tab")

    def _ack(self, message) -> None:
        """An upload part's acknowledgement, to the tab that sent the part only (never into
        the persistent buffer every new tab is sent)."""
        with self._lock:
            live = self._live.get(message.transfer_uuid)
        if live is None:
            return  # refused or dropped: nobody waits for it
        if self._to_client is not None:  # a tab's own GUI: its connection is its own
            self._to_client(message)
            return
        # viser's upload internals (no public hook)
        state = self._ws._client_state_from_id.get(live[0])
        if state is not None:
            state.message_buffer.push(message)

    def _finish(self, client_id, transfer_uuid: str, source_component_uuid) -> None:
        """viser's ``_finish_file_upload``, with the file handed to the callbacks in their
        event: the upload button's ``value`` is one for all tabs."""
        gui = self._gui
        state = self._states.pop(transfer_uuid, None)
        with self._lock:
            self._live.pop(transfer_uuid, None)
        if state is None or source_component_uuid is None:
            return
        # viser's upload internals (no public hook)
        handle = gui._gui_input_handle_from_uuid.get(source_component_uuid, None)
        if handle is None or handle._impl.removed:  # viser's upload internals: no public hook
            return
        parts = state["parts"]
        if len(parts) != state["part_count"]:
            return
        content = b"".join(parts[i] for i in range(state["part_count"]))
        parts.clear()  # the parts go as the file is made: one copy, not two
        if len(content) != state["total_bytes"]:
            self._refuse(client_id, f"upload: {str(state['filename'])[:80]}: "
                         f"{len(content):,} bytes arrived of {state['total_bytes']:,} "
                         "announced; dropped")
            return
        file = UploadedFile(name=state["filename"], content=content)
        impl = handle._impl  # viser's upload internals: no public hook
        impl.value = file
        impl.update_timestamp = time.time()
        client = gui._resolve_client(client_id)  # viser's upload internals: no public hook
        if client is None:
            return
        # viser's upload internals (no public hook)
        from viser._threadpool_exceptions import print_threadpool_errors

        for cb in impl.update_cb:
            event = UploadEvent(client, client_id, handle, file)
            if inspect.iscoroutinefunction(cb):
                gui._event_loop.create_task(cb(event))  # viser's upload internals: no public hook
            else:
                # viser's upload internals (no public hook)
                gui._thread_executor.submit(cb, event).add_done_callback(
                    print_threadpool_errors)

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
            name = str(message.filename)[:60]
            with self._lock:
                mine = sum(1 for v in self._live.values() if v[0] == client_id)
                total = sum(v[1] for v in self._live.values())
            if size > self.max_bytes:
                return self._refuse(client_id, f"upload: {name} is {size:,} bytes, over the "
                                    f"{self.max_bytes >> 20} MB limit")
            if size < 0 or parts < 0 or parts > max(1, size // MIN_PART_BYTES) + 1:
                return self._refuse(client_id, f"upload: {name} announced {parts:,} parts "
                                    f"for {size:,} bytes; refused")
            if mine >= self.max_transfers:
                return self._refuse(client_id, f"upload: {name}: {mine} uploads are already "
                                    "in progress from this tab; wait for them")
            if total + size > self.max_total:
                return self._refuse(client_id, f"upload: {name}: the viewer is receiving "
                                    f"{total >> 20} MB of other uploads, and takes at most "
                                    f"{self.max_total >> 20} MB at once; try again in a "
                                    "moment")
            with self._lock:
                if message.transfer_uuid in self._live:
                    return None  # a repeated start: the first one stands
                self._live[message.transfer_uuid] = [client_id, size, 0]
            out = handler(client_id, message)
            if parts == 0 or message.transfer_uuid not in self._states:
                with self._lock:  # finished at once, or viser did not take it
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


@dataclasses.dataclass(frozen=True)
class UploadEvent(GuiEvent):
    """viser's event of a finished upload, with the file that finished (the button's
    ``value`` is shared by every tab, and another tab's upload may have replaced it)."""

    file: UploadedFile | None = None


def uploaded_file(event: Any) -> UploadedFile:
    """The file of an upload event: its own (``UploadEvent``), else the button's value."""
    file = getattr(event, "file", None)
    return file if file is not None else event.target.value

"""What the panel's tabs share: the context each tab is built with (the server, the one
Controller, the scene, and the panel's guarded wiring and notices) and the page styles."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from viser import GuiApi, ViserServer

    from ..scene import SceneView
    from ..session import Controller

LOG_STYLE = (
    "<style>.sfc-log{padding:2px 8px}.sfc-log b{font-size:13px}"
    ".sfc-log span{font-size:11px;color:#777}.sfc-log p{font-size:12px;margin:0}"
    ".sfc-lines{font-family:monospace;font-size:11px;line-height:1.35;white-space:pre-wrap;"
    "word-break:break-word;background:#f6f6f4;border-radius:4px;padding:4px 6px;"
    "margin-top:2px}</style>")
# Notifications: viser stacks them over the canvas' top left, on the grid's top-left cells;
# here they sit at the bottom right, over the panel's foot (the Legend) instead.  And
# viser's own "File uploaded successfully." (its upload button's notification, id
# "upload-<uuid>", once done it has a close button) is hidden: the panel's own notice says
# how the upload went, the red error when it failed (FilesTab.upload).
NOTICE_STYLE = (
    "<style>.mantine-Notifications-root{position:fixed!important;top:auto!important;"
    "left:auto!important;right:12px!important;bottom:12px!important;transform:none!important;"
    "width:min(20em,calc(100vw - 24px))!important}"
    ".mantine-Notification-root[id^='upload-']:has(.mantine-Notification-closeButton)"
    "{display:none!important}</style>")


def mode_of(snap) -> str:
    """The snapshot's mode as its string value ("running", "finished", ...)."""
    return snap.mode.value


Notify = Callable[..., None]  # (client, title, body, color="red", error=True)


@dataclass
class TabContext:
    """What a tab is built with.  ``on`` wires a control so that its callback runs guarded
    and only for real user input; ``notify`` tells one client (None: the log) and keeps the
    message in the panel's ``errors`` or ``notices``; ``stop_run`` stops a run to end in
    progress (a load, a reset or a compare change restarts the run)."""

    server: ViserServer
    controller: Controller
    view: SceneView
    on: Callable[..., None]
    guard: Callable[[str, Callable[[], Any], Any], None]
    notify: Notify
    request_redraw: Callable[[], None]
    stop_run: Callable[[], None]

    @property
    def gui(self) -> GuiApi:
        return self.server.gui

"""What the panel's tabs share: the context each tab is built with (the server, the one
Controller, the scene, and the panel's guarded wiring and notices) and the page styles."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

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
# Notifications: viser stacks them over the canvas' top left, on the grid's first cells, and
# a stack at the panel's foot covered the controls a user needs next (three at once hid Seed
# and Generate).  Here they sit over the canvas' top right, beside the panel and never on
# it: newest first, compact, at most NOTICE_BAND of the window's height (the band scrolls
# when more arrive at once, so none is lost), and clicks other than on a notice's close
# button go through to the grid beneath.  The curve's top-right cells are the ones a
# Hilbert run visits last.  And viser's own "File uploaded successfully." (its upload
# button's notification, id "upload-<uuid>", once done it has a close button) is hidden:
# the panel's own notice says how the upload went, the red error when it failed
# (FilesTab.upload).
NOTICE_RIGHT_PX = 24 * 16 + 12  # the docked panel's width (Panel: PANEL_WIDTH_PX) and a gap
NOTICE_STYLE = (
    "<style>.mantine-Notifications-root:has(.mantine-Notification-root){position:fixed"
    f"!important;top:8px!important;left:auto!important;right:{NOTICE_RIGHT_PX}px!important;"
    "bottom:auto!important;transform:none!important;"
    "width:min(300px,calc(100vw - 420px))!important;z-index:400!important;"
    "max-height:45vh;overflow-y:auto;overflow-anchor:none;pointer-events:none!important;"
    "--notifications-container-width:100%!important}"
    ".mantine-Notifications-root>div:has(.mantine-Notification-root){display:flex;"
    "flex-direction:column-reverse;gap:3px}"
    ".mantine-Notifications-root .mantine-Notification-root{flex:none;margin:0!important;"
    "max-width:none!important;width:100%!important;pointer-events:none!important;"
    "padding:4px 28px 4px 12px!important;min-height:0!important;box-shadow:0 1px 4px"
    " rgba(0,0,0,.3)}"
    ".mantine-Notifications-root .mantine-Notification-closeButton{pointer-events:auto}"
    ".mantine-Notifications-root .mantine-Notification-title{font-size:12px;margin:0}"
    ".mantine-Notifications-root .mantine-Notification-description{font-size:11px;"
    "line-height:1.3}"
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
    guard: Callable[..., None]  # (title, fn, client, wait=False): Panel.guard
    notify: Notify
    request_redraw: Callable[[], None]
    stop_run: Callable[[], None]

    @property
    def gui(self) -> GuiApi:
        return self.server.gui

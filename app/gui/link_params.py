"""Links to a demo (issue 23): the viewer's URL takes ``?scenario=NAME`` (a static scenario,
e.g. ``example1``) and ``&speed=S`` (steps per second), so a slide can link to a given demo
on a class server: ``http://HOST:8080/?scenario=crossing_movers&speed=20``.

viser 1.1.1 gives the server no client's URL (a ``ClientHandle`` has no address or query).
The nearest thing: each new tab is sent one line of JavaScript (viser's own
``RunJavascriptMessage``, to that tab only) that answers with its ``location.search`` as a
message of ours, the way the frame probes answer (``app.viewer.FrameSync``).  The session is
shared by every tab, so a link sets the shared scenario and speed; a link to the scenario
already shown does not reload it (a class opening one link does not restart the run for each
student)."""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Callable
from urllib.parse import parse_qs

from viser import _messages as _m  # viser's own message base: a tab's message to us

log = logging.getLogger("sfc_viewer")

MAX_SEARCH = 2048  # characters of a query read at all


@dataclasses.dataclass
class SfcLinkParams(_m.Message, include_in_scene_serialization=False):
    """Tab -> server: the query string of the tab's address."""

    search: str


_m.Message._subclass_from_type_string.cache_clear()  # so viser decodes SfcLinkParams

_ASK_JS = ("const m = window.__viserMutable; if (m && m.sendMessage) "
           "m.sendMessage({type: 'SfcLinkParams', search: String(window.location.search)});")


def parse(search: str) -> dict[str, str]:
    """``?scenario=example1&speed=20`` -> {"scenario": "example1", "speed": "20"}: the last
    value of each key we read; other keys are left alone."""
    q = parse_qs(str(search)[:MAX_SEARCH].lstrip("?"), keep_blank_values=False)
    return {k: v[-1].strip() for k, v in q.items() if k in ("scenario", "speed") and v}


class LinkParams:
    """Asks each new tab for its query and applies ``scenario`` and ``speed``."""

    def __init__(self, server, controller, notify: Callable[..., None]) -> None:
        self.server = server
        self.controller = controller
        self.notify = notify
        self.applied: list[tuple[int, dict]] = []  # (client id, params) applied, for tests
        # viser has no public hook for a custom message from a tab
        server._websock_server.register_handler(SfcLinkParams, self._answer)

    def greet(self, client) -> None:
        # one tab only: viser's public run-JavaScript goes to every tab
        client._websock_connection.queue_message(_m.RunJavascriptMessage(source=_ASK_JS))

    def _answer(self, client_id: int, message: SfcLinkParams) -> None:
        # On viser's event loop: a load can take a while, so apply it in a thread.
        try:
            params = parse(message.search)
        except (TypeError, ValueError):
            return
        if params:
            threading.Thread(target=self.apply, args=(client_id, params), name="link",
                             daemon=True).start()

    def apply(self, client_id: int, params: dict[str, str]) -> None:
        client = self.server.get_clients().get(client_id)
        c = self.controller
        try:
            name = params.get("scenario")
            if name is not None:
                names = c.static_names()
                if name not in names:
                    raise ValueError(f"link: scenario={name!r} is not a static scenario "
                                     f"(one of {', '.join(names)})")
                if c.snapshot().static_name != name:
                    c.load_static(name)
            speed = params.get("speed")
            if speed is not None:
                try:
                    v = float(speed)
                except ValueError:
                    raise ValueError(f"link: speed={speed!r} is not a number of steps per "
                                     "second") from None
                c.set_speed(v)
            self.applied.append((client_id, params))
        except ValueError as exc:  # UserError too: the tab that followed the link is told
            self.notify(client, "Link", str(exc))
        except Exception:  # never the server's end
            log.exception("applying a link's parameters failed")

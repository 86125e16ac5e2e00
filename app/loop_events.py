"""viser's message wake-up made safe to call from any thread (a shim for viser 1.1.1).

Why: ``AsyncMessageBuffer.push`` (``viser/infra/_async_message_buffer.py``) is called from
whichever thread changes a handle (our animation loop, the GUI callbacks in viser's thread
pool), and it calls ``message_event.set()`` directly on an ``asyncio.Event`` that belongs
to the server's event loop thread.  ``asyncio.Event.set`` walks the event's deque of
waiters while the loop thread adds and removes waiters in ``Event.wait``: under load the
pushing thread raised ``RuntimeError: deque mutated during iteration`` out of ``push``,
cutting the frame it was drawing short (twice in the first 10-minute soak, issue 25).
asyncio objects may only be touched on their loop's thread; ``push`` already wakes the loop
a second time with ``call_soon_threadsafe``, so the direct call only has to be kept off
other threads.

How: every ``AsyncMessageBuffer`` gets a ``LoopEvent`` as its ``message_event``.  On the
loop's own thread ``set`` is asyncio's; from any other thread it is handed to the loop with
``call_soon_threadsafe``.  viser reads the event only on the loop thread (its window
generator), so nothing waits on the direct call.  viser itself is not forked: the buffer's
constructor is wrapped once, before the server starts, by ``install``.
"""

from __future__ import annotations

import asyncio
import functools
from asyncio import AbstractEventLoop
from typing import Any

from viser.infra import _async_message_buffer as _amb  # viser's own module: no public hook


class LoopEvent(asyncio.Event):
    """An ``asyncio.Event`` of one loop whose ``set`` may be called from any thread.

    Off the loop, one wake-up is in flight at a time: ``push`` calls ``set`` for every
    message, and each hand-over is a write to the loop's self-pipe (a class server's 31
    tabs drawing 256 labels each spent more time in that write than in the drawing).  A
    set that finds a wake-up pending adds nothing: the pending one runs after the message
    it announces was buffered, so the window generator sees it.

    Inside the buffer's atomic block nothing is handed over at all: viser's window
    generator takes no message while the block is open, and ``atomic_end`` wakes it.  A
    tab's frame is one block of about 60 messages; each hand-over to an idle loop was a
    self-pipe write that woke it for nothing (a third of an iteration change's frame)."""

    def __init__(self, loop: AbstractEventLoop, buffer: Any = None) -> None:
        super().__init__()
        self.owner_loop = loop
        self._buffer = buffer  # the AsyncMessageBuffer this is the message event of
        self._wake_pending = False

    def set(self) -> None:
        try:
            on_loop = asyncio.get_running_loop() is self.owner_loop
        except RuntimeError:  # no loop runs in this thread
            on_loop = False
        if on_loop:
            super().set()
            return
        if self._wake_pending:
            return
        buffer = self._buffer
        if buffer is not None and buffer.atomic_counter > 0:
            return  # atomic_end wakes the loop (viser's own call_soon_threadsafe)
        self._wake_pending = True
        try:
            self.owner_loop.call_soon_threadsafe(self._set_on_loop)
        except RuntimeError:
            self._wake_pending = False  # the loop is closed (a write after stop)

    def _set_on_loop(self) -> None:
        self._wake_pending = False  # first: a set from now on schedules its own wake-up
        super().set()


def install() -> None:
    """Give every AsyncMessageBuffer made from now on a LoopEvent (idempotent)."""
    cls = _amb.AsyncMessageBuffer
    if getattr(cls.__init__, "sfc_loop_events", False):
        return
    original = cls.__init__

    @functools.wraps(original)
    def __init__(self, *args, **kwargs) -> None:
        original(self, *args, **kwargs)
        if not isinstance(self.message_event, LoopEvent):
            self.message_event = LoopEvent(self.event_loop, self)

    __init__.sfc_loop_events = True  # type: ignore[attr-defined]
    cls.__init__ = __init__  # type: ignore[method-assign]


def installed(buffer) -> bool:
    """True when ``buffer`` (an AsyncMessageBuffer) wakes its loop only from its thread."""
    return isinstance(buffer.message_event, LoopEvent)

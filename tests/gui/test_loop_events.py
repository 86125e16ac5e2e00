"""viser's message wake-up from other threads (issue 25, the soak's "deque mutated during
iteration"): ``AsyncMessageBuffer.push`` called ``asyncio.Event.set`` from the pushing
thread while the event loop thread added and removed the event's waiters.

The race test pushes from this thread while 64 tasks on the loop's thread wait on the
buffer's event, as viser's window generators do.  Without ``app.loop_events.install`` it
raised ``RuntimeError: deque mutated during iteration`` after about 12,000 pushes here."""

from __future__ import annotations

import asyncio
import sys
import threading
import time

from viser import _messages
from viser.infra._async_message_buffer import AsyncMessageBuffer

from app import loop_events
from app.viewer import build_app

PUSHES = 100_000


def _race(pushes: int = PUSHES) -> tuple[list[str], int]:
    """Push ``pushes`` messages from this thread into a buffer whose loop runs 64 waiters;
    the errors raised by ``push``, and how many times the waiters were woken."""
    loop = asyncio.new_event_loop()
    made: dict[str, AsyncMessageBuffer] = {}
    ready = threading.Event()
    woken = [0]

    def run() -> None:
        asyncio.set_event_loop(loop)
        made["buffer"] = buf = AsyncMessageBuffer(loop, persistent_messages=False)

        async def waiter() -> None:
            while True:
                buf.message_event.clear()
                try:
                    await asyncio.wait_for(buf.message_event.wait(), 0.001)
                    woken[0] += 1
                except asyncio.TimeoutError:
                    pass

        tasks = [loop.create_task(waiter()) for _ in range(64)]
        loop.call_soon(ready.set)
        loop.run_forever()
        for t in tasks:
            t.cancel()
        loop.run_until_complete(asyncio.gather(*tasks, return_exceptions=True))
        loop.close()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert ready.wait(60)
    buf = made["buffer"]
    message = _messages.SetSceneNodeVisibilityMessage("/x", True)
    errors: list[str] = []
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)  # switch threads often: the race shows in a second or two
    try:
        for i in range(pushes):
            try:
                buf.push(message)
            except RuntimeError as e:
                errors.append(f"push {i}: {e}")
                break
    finally:
        sys.setswitchinterval(interval)
        time.sleep(0.05)  # the last wake-ups run
        loop.call_soon_threadsafe(loop.stop)
        thread.join(30)
    return errors, woken[0]


def test_pushing_from_another_thread_never_breaks_the_buffer_and_still_wakes_it() -> None:
    loop_events.install()
    errors, woken = _race()
    assert errors == []
    assert woken > 0  # the waiters were woken: the wake-up still works from this thread


def test_the_viewer_installs_it_before_any_buffer_is_made(tmp_path, monkeypatch) -> None:
    # viser's own constructor back (an earlier test may have installed the shim already):
    # it is build_app that must put it in place.
    init = AsyncMessageBuffer.__init__
    monkeypatch.setattr(AsyncMessageBuffer, "__init__", getattr(init, "__wrapped__", init))
    app = build_app("127.0.0.1", 0, None, tmp_path / "last.json")
    try:
        assert loop_events.installed(app.server._websock_server._broadcast_buffer)
    finally:
        app.stop()


def test_inside_an_atomic_block_no_wake_up_is_handed_over_and_its_end_wakes() -> None:
    """A frame is one atomic block of many messages: none of them wakes the loop (its
    window generator takes nothing while the block is open), and the block's end does."""
    loop_events.install()
    loop = asyncio.new_event_loop()
    made: dict[str, AsyncMessageBuffer] = {}
    ready, woken = threading.Event(), threading.Event()

    def run() -> None:
        asyncio.set_event_loop(loop)
        made["buffer"] = buf = AsyncMessageBuffer(loop, persistent_messages=False)

        async def waiter() -> None:
            while True:
                await buf.message_event.wait()
                buf.message_event.clear()
                if buf.message_counter >= 50:
                    woken.set()

        task = loop.create_task(waiter())
        loop.call_soon(ready.set)
        loop.run_forever()
        task.cancel()
        loop.run_until_complete(asyncio.gather(task, return_exceptions=True))
        loop.close()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert ready.wait(60)
    buf = made["buffer"]
    handed = [0]
    real = loop.call_soon_threadsafe

    def counted(*args, **kw):
        handed[0] += 1
        return real(*args, **kw)

    loop.call_soon_threadsafe = counted  # type: ignore[method-assign]
    try:
        buf.atomic_start()
        for i in range(50):
            buf.push(_messages.SetSceneNodeVisibilityMessage(f"/x{i}", True))
            time.sleep(0.001)  # the loop runs in between, as under a tab's frame
        assert handed[0] == 0, f"{handed[0]} wake-ups handed over inside the block"
        assert not woken.is_set()
        buf.atomic_end()
        assert woken.wait(30), "the block's end did not wake the loop"
        assert handed[0] >= 1
    finally:
        loop.call_soon_threadsafe = real  # type: ignore[method-assign]
        real(loop.stop)
        thread.join(30)

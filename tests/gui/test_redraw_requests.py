"""A redraw asked for while a frame is being drawn is not lost: the loop draws once more.

A run to end's thread ends by marking itself done and asking for a redraw, so that the Run to
end button comes back.  When that request fell inside a frame that had already read the
buttons' state, the frame's own "drawn" mark overwrote it, and the button stayed disabled
until something else changed (a clean CI's run-to-end browser test waited 90 s for it)."""

from __future__ import annotations

import threading
import time

from app.viewer import build_app


def test_a_redraw_asked_for_during_a_frame_brings_one_more_frame(tmp_path) -> None:
    app = build_app("127.0.0.1", 0, None, tmp_path / "last.json")
    try:
        asked = threading.Event()

        def request_mid_frame() -> None:  # as a worker thread finishing during the frame
            if not asked.is_set():
                asked.set()
                app.request_redraw()

        deadline = time.monotonic() + 30
        while app.frames == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # idle: the loop draws nothing new
        before = app.frames
        app.before_draw = request_mid_frame
        app.request_redraw()
        deadline = time.monotonic() + 30  # a wait, not a timing bound
        while app.frames < before + 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert asked.is_set()
        assert app.frames >= before + 2, \
            f"{app.frames - before} frame(s): the redraw asked for during the frame was lost"
    finally:
        app.before_draw = None
        app.stop()

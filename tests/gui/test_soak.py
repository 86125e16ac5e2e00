"""The soak test of the live server (issue 25): 8 scripted websocket tabs upload valid and
invalid files and send malformed messages while a driver clicks cells, changes curves and
iterations, steps, plays, runs to the end and cancels, at random, for 10 minutes
($SFC_SOAK_SECONDS).  Marked ``soak``: ``make test`` skips it, ``make soak`` runs it.

Passes when the server's RSS at the end is within 10 % of its value after the first minute,
no exception reaches the log beyond the expected one-line refusals, every tab has the
server's last frame, and the autosave loads back to the final map.  (The issue's watching
Chromium tab is not part of it yet.)"""

from __future__ import annotations

import json
import logging
import os
import random
import threading
import time

import pytest
from test_uploads_per_tab import Tab, ros_pair, scenario

from app.session import Controller, UserError
from app.viewer import build_app

pytestmark = [pytest.mark.soak,
              pytest.mark.skipif(not os.environ.get("SFC_SOAK"), reason="make soak runs it")]

SECONDS = float(os.environ.get("SFC_SOAK_SECONDS", "600"))
TABS = 8


def _rss() -> int:
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


class Errors(logging.Handler):
    """Every record with a traceback, and every error, from any logger."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.bad: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info or record.levelno >= logging.ERROR:
            import traceback

            where = ""
            if isinstance(record.exc_info, tuple):
                where = " | ".join(traceback.format_exception(*record.exc_info)[-3:])
            self.bad.append(f"{record.name}: {record.getMessage()[:200]} {where[-600:]}")


def test_the_server_holds_up_for_ten_minutes(tmp_path) -> None:
    errors = Errors()
    logging.getLogger().addHandler(errors)
    autosave = tmp_path / "last.json"
    app = build_app("127.0.0.1", 0, None, autosave)
    stop = threading.Event()
    done: dict[str, int] = {}
    problems: list[str] = []

    def uploader(k: int) -> None:
        rng = random.Random(k)
        tab = Tab(app, answers=True)
        tabs.append(tab)
        r = 0
        while not stop.is_set():
            r += 1
            kind = rng.choice(["json", "bad", "ros", "junk"])
            try:
                if kind == "json":
                    name = f"t{k}_{r}.json"
                    tab.upload(name, scenario(name, k % 4))
                elif kind == "bad":
                    tab.upload(f"bad{k}.json", b'{"iteration": 99, "start": -1}')
                elif kind == "ros":
                    yaml, png = ros_pair(f"b{k}_{r}", k % 8)
                    tab.upload(f"b{k}_{r}.yaml", yaml, part=4096)
                    tab.upload_notice(timeout=120)
                    tab.upload(f"b{k}_{r}.png", png, part=4096)
                else:  # a junk upload: announced 10 parts for 5 bytes
                    tab.upload(f"junk{k}.json", b"xxxxx", part=1)
                    done["junk"] = done.get("junk", 0) + 1
                    time.sleep(rng.uniform(0.5, 2.0))
                    continue
                tab.upload_notice(timeout=120)
                done[kind] = done.get(kind, 0) + 1
            except Exception as e:  # a notice that never came
                problems.append(f"tab {k} {kind}: {e!r}")
            time.sleep(rng.uniform(0.2, 2.0))

    def driver() -> None:
        rng = random.Random(99)
        c = app.controller
        while not stop.is_set():
            action = rng.choice(["click", "curve", "iteration", "step", "play", "end",
                                 "cancel", "static"])
            try:
                snap = c.snapshot()
                side = int(getattr(snap, "side", 0) or 16)
                if action == "click":
                    c.toggle_cell(rng.randrange(side), rng.randrange(side))
                elif action == "curve":
                    c.set_curve(rng.choice(["hilbert", "moore", "zorder"]))
                elif action == "iteration":
                    c.set_iteration(rng.choice([3, 4, 5, 6]))
                elif action == "step":
                    c.step(rng.randrange(1, 50))
                elif action == "play":
                    c.set_speed(200)
                    c.play()
                    time.sleep(rng.uniform(0.2, 1.0))
                    c.pause()
                elif action in ("end", "cancel"):
                    app.panel.run.run_to_end(None) if hasattr(app.panel, "run") else None
                    time.sleep(rng.uniform(0.0, 0.5))
                    if action == "cancel":
                        app.panel.cancel_run(wait=5.0)
                else:
                    c.load_static(rng.choice(["example1", "sparse_100", "door"]))
                done[action] = done.get(action, 0) + 1
            except UserError:
                pass  # an expected refusal (a run already going, say)
            except Exception as e:
                problems.append(f"driver {action}: {e!r}")
            time.sleep(rng.uniform(0.05, 0.5))

    tabs: list = []
    threads = [threading.Thread(target=uploader, args=(k,), daemon=True) for k in range(TABS)]
    threads.append(threading.Thread(target=driver, daemon=True))
    try:
        t0 = time.time()
        for t in threads:
            t.start()
        time.sleep(min(60.0, SECONDS / 2))
        rss_first = _rss()
        time.sleep(max(0.0, SECONDS - (time.time() - t0)))
        stop.set()
        for t in threads:
            t.join(180)
        app.panel.cancel_run(wait=10.0)
        app.controller.pause_if_running()
        time.sleep(2.0)  # the last frame goes out
        app.request_redraw()
        time.sleep(2.0)
        rss_end = _rss()
        final = app.controller.scenario_json()
        frame = app.sync.frame
        acked = app.sync.acked()
    finally:
        stop.set()
        for tab in tabs:
            tab.close()
        app.stop()  # flushes the autosave
        logging.getLogger().removeHandler(errors)
    assert (problems, errors.bad) == ([], []), (problems[:10], errors.bad[:10])
    assert done.get("json", 0) > 0 and done.get("click", 0) > 0, done
    assert abs(rss_end - rss_first) <= 0.10 * rss_first, (rss_first >> 20, rss_end >> 20)
    assert len(acked) == TABS and all(f == frame for f in acked.values()), (frame, acked)
    print(f"soak {SECONDS:.0f} s: RSS {rss_first >> 20} -> {rss_end >> 20} MB, frame {frame}, "
          f"actions {done}")
    back = Controller(autosave_path=autosave)
    try:
        assert json.loads(back.scenario_json()) == json.loads(final)
    finally:
        back.close()

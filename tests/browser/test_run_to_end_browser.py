"""Run to end in the browser (issue 9 item 5): while a long run to end is being planned the
page still answers, another control's change reaches the server at once, and Cancel pauses
the run where it is, with the status saying so.

The scene is small (iteration 7, 30 % random obstacles); the planner is slowed in-process,
a few milliseconds per chunk of events, so the run lasts long enough to click during it."""

from __future__ import annotations

import time

import numpy as np
import pytest

import app.session.bulk as controller_mod
from sfc_core.grid import graph_for
from sfc_core.planner import OnlineEvasionPlanner

pytestmark = pytest.mark.browser


@pytest.fixture
def slow_planner(monkeypatch, page):
    """The planner slowed, and held after its first chunks until the page's Cancel has
    reached the server (at most 60 s): on a busy machine the clicks can take seconds, and
    the run must still be going when they arrive."""
    monkeypatch.setattr(controller_mod, "BULK_CHUNK_MIN", 64)
    monkeypatch.setattr(controller_mod, "BULK_CHUNK_MAX", 64)
    real = OnlineEvasionPlanner.advance
    panel = page.app.panel
    chunks = [0]

    def advance(self, k):
        time.sleep(0.01)  # outside any lock, as the planner itself runs
        chunks[0] += 1
        if chunks[0] > 20:
            panel.run.cancel_event.wait(60)  # the event of the run to end in progress
        return real(self, k)

    monkeypatch.setattr(OnlineEvasionPlanner, "advance", advance)

    def full_speed() -> None:
        monkeypatch.setattr(OnlineEvasionPlanner, "advance", real)
        monkeypatch.setattr(controller_mod, "BULK_CHUNK_MAX", 1 << 18)

    return full_speed


def test_the_page_answers_during_run_to_end_and_cancel_pauses(page, slow_planner):
    c = page.app.controller
    c.load_static("example1")
    c.set_iteration(7)
    c.set_random(0.3, 0.0, 3)
    page.wait_server(lambda s: s.iteration == 7 and s.t == 0, what="iteration 7 at t = 0")
    p = page.page
    p.get_by_role("tab", name="Run").click()
    p.get_by_role("button", name="Run to end").click()
    cancel = p.get_by_role("button", name="Cancel run")
    cancel.wait_for(state="visible")
    page.wait_server(lambda s: s.busy, what="the run to end to start")

    # Another control, during the run: the server takes it while the plan goes on.
    box = p.get_by_label("Speed, steps/s", exact=True)
    box.fill("77")
    box.press("Enter")
    snap = page.wait_server(lambda s: s.speed == 77, what="the speed change")
    assert snap.busy and not snap.finished, "the run ended before the page was answered"

    cancel.click()
    snap = page.wait_server(lambda s: not s.busy, what="the cancel")
    assert getattr(snap.mode, "value", snap.mode) == "paused"
    assert not snap.finished and 0 < snap.t == snap.total
    p.wait_for_function("(t) => document.body.innerText.includes(t)",
                        arg=f"step {snap.clock:,} / {snap.clock_total:,}")
    assert "paused" in p.inner_text("body")
    # Run to end goes on from the pause, to the end.
    slow_planner()
    p.get_by_role("button", name="Run to end").click()
    snap = page.wait_server(lambda s: getattr(s.mode, "value", s.mode) == "finished",
                            timeout=120, what="the run to finish")
    assert snap.t == snap.total
    # Lemma 1: the finished run visited every free cell reachable from the start, no more
    # (the reachable set from igraph on the map the run ended on, not the run's own count).
    truth = graph_for(snap.curve, snap.iteration).reachable(snap.start, snap.blocked)
    np.testing.assert_array_equal(np.asarray(snap.visit_count) > 0, truth)
    assert snap.metrics["unique"] == snap.metrics["reachable"] == int(truth.sum())

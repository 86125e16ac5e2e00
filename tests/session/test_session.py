"""Issue 10: the session layer's declared mode table and its typed snapshot records."""

from __future__ import annotations

import dataclasses
import json

import pytest

from app.session import Controller, HandoverMark, Mode, RegionView, SnapshotMetrics
from app.session.mode import TRANSITIONS, check


def test_the_mode_table_declares_every_mode_and_refuses_the_rest() -> None:
    assert set(TRANSITIONS) == set(Mode)
    assert [m.value for m in Mode] == ["ready", "running", "paused", "finished"]
    assert check(Mode.READY, Mode.RUNNING) is Mode.RUNNING
    with pytest.raises(RuntimeError, match="from finished to running"):
        check(Mode.FINISHED, Mode.RUNNING)


def test_a_session_walks_the_table(ctl: Controller) -> None:
    """Ready, playing, paused, finished, scrubbed back, reset: each move is in the table,
    and play at the end stays finished (the one move the table refuses)."""
    assert ctl.mode == Mode.READY
    ctl.play()
    assert ctl.mode == Mode.RUNNING
    ctl.tick(0.1)
    ctl.pause()
    assert ctl.mode == Mode.PAUSED
    assert ctl.run_to_end() == "finished" and ctl.mode == Mode.FINISHED
    ctl.play()
    assert ctl.mode == Mode.FINISHED
    ctl.scrub(3)
    assert ctl.mode == Mode.PAUSED
    ctl.toggle_cell(7, 0)  # an edit while paused: online, still paused
    assert ctl.mode == Mode.PAUSED
    ctl.reset()
    assert ctl.mode == Mode.READY


def test_snapshot_metrics_are_typed_and_read_as_a_mapping(ctl: Controller) -> None:
    ctl.step(10)
    m = ctl.snapshot().metrics
    assert isinstance(m, SnapshotMetrics)
    assert m.events == 10 == m["events"] and m.coverage == m["coverage"] > 0
    assert dict(m) == m.as_dict() and list(m)[:3] == ["moves", "unique", "revisits"]
    with pytest.raises(KeyError):
        m["no such metric"]
    assert json.loads(ctl.run_json())["metrics"]["moves"] == ctl.snapshot().metrics.moves


def test_regions_and_handovers_are_named_records(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    ctl.set_crossing("handover")
    ctl.run_to_end()
    s = ctl.snapshot()
    assert all(isinstance(r, RegionView) for r in s.regions)
    r = s.regions[0]
    assert dataclasses.is_dataclass(r) and 0 <= r.x0 < r.x1 <= 1 and 0 <= r.y0 < r.y1 <= 1
    assert [q.iteration for q in s.regions] == [q["iteration"] for q in ctl.regions()]
    assert s.handovers and all(isinstance(h, HandoverMark) for h in s.handovers)
    h = s.handovers[0]
    assert h.t_a <= h.t_b < h.t_c <= s.total
    doc = json.loads(ctl.run_json())
    assert doc["handovers"][0] == dataclasses.asdict(h)

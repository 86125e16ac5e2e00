"""Issue 12 in the viewer's session: a scenario whose obstacles appear, vanish and move runs
on the team planner; the snapshot at the cursor's step shows the obstacles of that step;
the "from now" edits and a mover drawn by clicks are entries of the scenario."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from app.session import Controller, UserError
from app.session.agents import AgentsRun
from app.session.snapshot import MOVER_TRAIL
from sfc_core.grid import graph_for
from sfc_core.planner.agents import MultiAgentPlanner
from sfc_core.scenario import load_scenario, parse_scenario

DOOR = [(4, 4), (5, 4)]


def wp(ctl: Controller, x: int, y: int) -> int:
    return ctl.waypoint_at(x, y)


def test_scrubbing_the_door_shows_it_shut_before_40_and_open_after(ctl) -> None:
    ctl.load_static("door")
    assert isinstance(ctl.run, AgentsRun) and ctl.run.dynamic
    ctl.run_to_end()
    assert ctl.run.total > 40
    door = [wp(ctl, x, y) for x, y in DOOR]
    for t in (0, 20, 39):
        ctl.scrub(t)
        s = ctl.snapshot()
        assert s.t == t and s.dynamic
        assert s.spans[door].all(), t
        assert s.spans.sum() == 2  # nothing else has a span
    for t in (40, 41, 100, ctl.run.total):
        ctl.scrub(t)
        assert not ctl.snapshot().spans[door].any(), t
    ctl.scrub(10)  # and back again
    assert ctl.snapshot().spans[door].all()
    # The static wall is the static truth throughout.
    assert ctl.snapshot().blocked[wp(ctl, 0, 4)] and not ctl.snapshot().blocked[door].any()


def test_the_agent_never_stands_on_a_cell_blocked_then(ctl) -> None:
    ctl.load_static("crossing_movers")
    ctl.run_to_end()
    run = ctl.run
    pos = run.rec.pos[: run.total + 1, 0]
    movers = run.planner.mover_positions
    for t in range(run.total + 1):
        assert pos[t] not in movers[t]
        assert not run.spans_at(t)[pos[t]]


def test_movers_drawn_are_the_planners_mover_positions(ctl) -> None:
    ctl.load_static("crossing_movers")
    ctl.run_to_end()
    run = ctl.run
    # The same run planned without the viewer: the scenario's own schedule, one agent.
    sc = load_scenario(ctl.static_dir / "crossing_movers.json")
    graph = graph_for(sc.curve, sc.iteration)
    ref = MultiAgentPlanner(graph, sc.blocked_mask(), [sc.start],
                            [(0, graph.n - 1)], schedule=sc.schedule())
    ref.run_to_end()
    assert np.array_equal(ref.mover_positions, run.planner.mover_positions)
    total = run.total
    for t in (0, 1, 17, 216, 217, total // 2, total - MOVER_TRAIL - 1, total):
        ctl.scrub(t)
        s = ctl.snapshot()
        assert np.array_equal(s.movers, ref.mover_positions[t]), t
        if t + MOVER_TRAIL <= total:  # the trail: where each mover really is next
            assert np.array_equal(s.mover_trail,
                                  ref.mover_positions[t + 1: t + 1 + MOVER_TRAIL].T), t
    # Past the run's end the trail follows the scheduled walk (a loop of 26 cells).
    walk = sc.schedule().walk(0)
    trail = s.mover_trail[0]
    i = int(np.flatnonzero(walk == s.movers[0])[0])
    assert all(c in walk for c in trail) and trail[0] in (walk[(i + 1) % 26], walk[i - 1])


def test_the_log_says_what_blocked_the_agent_and_how_long_it_waits(ctl) -> None:
    ctl.load_static("crossing_movers")
    ctl.run_to_end()
    ctl.scrub(ctl.run.total)
    lines = []
    for t in range(0, ctl.run.total + 1, 150):
        ctl.scrub(t)
        lines += ctl.snapshot().log
    waits = [ln for ln in lines if "waiting" in ln]
    assert waits and all(re.fullmatch(r"at \d+: \d+ is blocked \((a mover|a static obstacle|"
                                      r"an obstacle (until|from) step \d+)\); waiting [123]/3",
                                      ln) for ln in waits), waits[:5]
    assert any("(a mover); waiting 1/3" in ln for ln in waits)
    assert any(re.fullmatch(r"at \d+: \d+ goes back into the frontier, to be sensed again "
                            r"\(retry [123]/3\)", ln) for ln in lines)
    ctl.load_static("door")
    ctl.run_to_end()
    ctl.scrub(45)
    assert any(re.fullmatch(r"at 3\d: from \d+: \d+ is blocked \(an obstacle until step 40\); "
                            r"detected", ln) for ln in ctl.snapshot().log)


def test_a_static_scenario_is_the_classic_run(ctl) -> None:
    ctl.load_static("example1")
    assert not isinstance(ctl.run, AgentsRun)
    s = ctl.snapshot()
    assert not s.dynamic and s.spans is None and s.movers is None


def test_dynamic_entries_round_trip_through_the_scenario_json_and_the_autosave(tmp_path) -> None:
    path = tmp_path / "autosave.json"
    c = Controller(autosave_path=path)
    c.load_static("crossing_movers")
    written = json.loads(load_scenario(c.static_dir / "crossing_movers.json").to_json())
    assert json.loads(c.scenario_json())["dynamic"] == written["dynamic"]
    c.flush_autosave()
    c.close()
    d = Controller(autosave_path=path)
    try:
        assert [dict(e) for e in d.maps.dynamic] == written["dynamic"]
        assert isinstance(d.run, AgentsRun) and d.run.dynamic
    finally:
        d.close()


def test_obstacle_from_now_adds_a_span_from_the_paused_step(ctl) -> None:
    ctl.load_static("example1")
    ctl.step(12)
    before = ctl.snapshot().path.tolist()
    note = ctl.obstacle_from_now(6, 6)
    assert "(6, 6) is blocked from step 12 on" in note and "dynamic[0]" in note
    assert [dict(e) for e in ctl.maps.dynamic] == [{"cells": [[6, 6]], "appear": 12}]
    assert isinstance(ctl.run, AgentsRun) and ctl.snapshot().t == 12
    assert ctl.snapshot().path.tolist() == before  # the steps up to the cursor are kept
    v = wp(ctl, 6, 6)
    assert ctl.snapshot().spans[v]
    ctl.scrub(11)
    assert not ctl.snapshot().spans[v]
    ctl.run_to_end()
    pos = ctl.run.rec.pos[: ctl.run.total + 1, 0]
    assert v not in pos[12:]
    # Part of the scenario, saved with it: the JSON loads back with it.
    back = parse_scenario(ctl.scenario_json())
    assert [dict(e) for e in back.to_dict()["dynamic"]] == [{"cells": [[6, 6]], "appear": 12}]
    assert ctl.undo().startswith("obstacle (6, 6) from step 12")
    assert ctl.maps.dynamic == () and not isinstance(ctl.run, AgentsRun)


def test_vanish_from_now_ends_the_door_span_and_a_static_cell(ctl) -> None:
    ctl.load_static("door")
    ctl.step(20)
    ctl.vanish_from_now(4, 4)
    assert {"cells": [[4, 4]], "appear": 0, "vanish": 20} in ctl.maps.dynamic
    assert {"cells": [[5, 4]], "appear": 0, "vanish": 40} in ctl.maps.dynamic
    a, b = wp(ctl, 4, 4), wp(ctl, 5, 4)
    assert not ctl.snapshot().spans[a] and ctl.snapshot().spans[b]
    ctl.scrub(19)
    assert ctl.snapshot().spans[a]
    # A static wall cell: off the static map, an obstacle for 0 <= t < 20 instead.
    ctl.scrub(20)
    note = ctl.vanish_from_now(0, 4)
    assert "(0, 4) is free from step 20 on" in note
    w = wp(ctl, 0, 4)
    assert not ctl.snapshot().blocked[w] and not ctl.snapshot().spans[w]
    assert {"cells": [[0, 4]], "appear": 0, "vanish": 20} in ctl.maps.dynamic
    ctl.scrub(5)
    assert ctl.snapshot().spans[w]
    ctl.scrub(20)
    ctl.run_to_end()
    assert ctl.snapshot().visit_count[w] > 0  # the agent goes through the gap it made


def test_a_mover_from_clicks_walks_from_the_paused_step(ctl) -> None:
    ctl.load_static("example1")
    ctl.step(5)
    note = ctl.add_mover([(3, 6), (4, 6), (5, 6)], loop=False)
    assert "a mover walks 3 cells from step 5 on" in note
    assert ctl.maps.dynamic[-1] == {"mover": [[3, 6], [4, 6], [5, 6]], "start": 5,
                                    "loop": False}
    ctl.run_to_end()
    ctl.scrub(5)
    assert ctl.snapshot().movers.tolist() == [wp(ctl, 3, 6)]
    ctl.scrub(4)
    assert ctl.snapshot().movers.tolist() == [-1]


@pytest.mark.parametrize("call, message", [
    (lambda c: c.obstacle_from_now(99, 0), "obstacle from now: cell (99, 0) is outside the 8x8"),
    (lambda c: c.vanish_from_now(-1, 2), "vanish from now: cell (-1, 2) is outside the 8x8"),
    (lambda c: c.add_mover([(1, 1), (9, 1)]), "mover: cells[1]: cell (9, 1) is outside"),
    (lambda c: c.add_mover([(1, 1), (3, 1)]), "mover: cells[1]: (3, 1) is not next to (1, 1)"),
    (lambda c: c.add_mover([]), "mover: click at least one cell first"),
    (lambda c: c.vanish_from_now(1, 1), "vanish from now: (1, 1) is free at step 3"),
])
def test_bad_dynamic_edits_get_one_message_naming_the_action(ctl, call, message) -> None:
    ctl.load_static("example1")
    ctl.step(3)
    before = (ctl.maps.dynamic, ctl.snapshot().t, type(ctl.run))
    with pytest.raises(UserError) as e:
        call(ctl)
    assert str(e.value).startswith(message), str(e.value)
    assert (ctl.maps.dynamic, ctl.snapshot().t, type(ctl.run)) == before


def test_from_now_edits_wait_for_a_pause(ctl) -> None:
    ctl.load_static("door")
    ctl.play()
    with pytest.raises(UserError, match=r"^obstacle from now: pause first"):
        ctl.obstacle_from_now(1, 1)


def test_another_strategy_is_refused_on_a_map_that_changes(ctl) -> None:
    ctl.load_static("door")
    with pytest.raises(UserError, match=r"^strategy: this map's obstacles change with time"):
        ctl.set_strategy("ba-star")
    assert ctl.strategy == "paper"


def test_past_the_last_step_the_trail_goes_on_the_way_the_mover_goes(ctl) -> None:
    """A walk that passes a cell twice (out along row 10 and back): the trail ahead of the
    recording follows the mover's place in its walk, not the cell's first place."""
    ctl.load_static("crossing_movers")
    sch = ctl.run.schedule
    walks = [sch.walk(j) for j in range(sch.movers)]
    for n in (3, 12, 16, 20, 30, 45):  # out, at the turn, back, round again
        ctl.step(n - ctl.snapshot().t)
        s = ctl.snapshot()
        assert s.t == ctl.run.total == n  # the cursor on the last recorded step
        ctl.step(6)
        got = ctl.run.planner.mover_positions[n + 1: n + 7].T
        for j, walk in enumerate(walks):
            scheduled = walk[np.arange(n + 1, n + 7) % len(walk)]
            assert np.array_equal(got[j], scheduled)  # no waits so early: the agent is far
            assert np.array_equal(s.mover_trail[j], scheduled), (n, j)
        ctl.scrub(n)
        ctl.run.truncate(n)


def test_the_log_says_when_an_agent_can_never_move_again(ctl) -> None:
    """A dead end at (1, 0) and a mover that takes the exit behind the agent and wants in:
    the run ends there, and the log says why, not that A(V, G) - O is empty."""
    spec = {"name": "dead end", "curve": "hilbert", "iteration": 3, "start": 0, "retry": 8,
            "obstacles": {"cells": [[2, 0], [1, 1]]},
            "dynamic": [{"mover": [[0, 1], [0, 0], [1, 0]], "loop": False}]}
    ctl.load_upload("dead_end.json", json.dumps(spec).encode())
    ctl.run_to_end()
    snap = ctl.snapshot()
    assert snap.finished and snap.current == wp(ctl, 1, 0)
    last = snap.log[-1]
    assert re.fullmatch(rf"at {ctl.run.total - 1}: at cell {wp(ctl, 1, 0)}: each way out is an "
                        r"obstacle or a mover that waits for it; it can never move again; "
                        r"finished", last), snap.log[-3:]
    assert "A(V, G) - O is empty" not in " ".join(snap.log)

"""Issue 22 §3, the words on screen: counts agree with their number ("1 agent", "1 step/s"),
the path length has its unit and the sealed area says what it is, a curve's checkbox label
fits its column, and a map drawn anew (random clutter, a maze, cleared) is no longer titled
with the scenario it replaced.  The whole viewer on 127.0.0.1 (the ``app`` fixture)."""

from __future__ import annotations

import re

from app.gui.experiments_tab import curve_label
from app.gui.words import count, rate
from sfc_core.curves import CURVES


def test_counts_and_rates_in_words() -> None:
    assert count(1, "agent") == "1 agent" and count(4, "agent") == "4 agents"
    assert count(0, "agent") == "0 agents" and count(1_200, "cell") == "1,200 cells"
    assert rate(1) == "1 step/s" and rate(30) == "30 steps/s" and rate(2.5) == "2.5 steps/s"


def test_status_and_agent_table_say_one_agent_one_step(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("door")  # one agent, drawn as agents: the table shows
    c.set_speed(1)
    c.step(3)
    app.refresh()
    status = panel.status.content
    assert "1 step/s" in status and "1 steps/s" not in status
    table = panel.run.agents_text(c.snapshot())
    assert "1 agent (" in table and "1 agents" not in table
    c.set_speed(30)
    app.refresh()
    assert "30 steps/s" in panel.status.content


def test_metrics_give_the_path_length_its_unit_and_explain_sealed(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("example1")
    c.step(10)
    app.refresh()
    text = panel.run.metrics_text(c.snapshot())
    row = next(line for line in text.splitlines() if line.startswith("| path length"))
    assert re.search(r"\| \d+\.\d{3} L \|$", row), row
    assert "sealed area¹" in text and "% of the region" in text
    assert "Sealed: free cells no route from the start reaches" in text
    assert "L, the side of the region" in text


def test_curve_labels_fit_their_column() -> None:
    # the longest label a 2D curve has, "boustrophedon", fits; "boustrophedon3d" wrapped
    longest = max(len(n) for n, cv in CURVES.items() if cv.dim == 2)
    for name, cv in CURVES.items():
        assert len(curve_label(name, cv.dim)) <= longest, name
    assert curve_label("boustrophedon3d", 3) == "boustrophedon"


def test_a_random_map_is_not_titled_example_1(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.set_iteration(6)
    app.refresh()
    assert c.snapshot().scenario_name.startswith("Example 1")  # the same map, finer
    c.set_random(0.2, 0.0, 3)
    s = c.snapshot()
    assert "Example 1" not in s.scenario_name and not s.edited
    assert s.scenario_name == "Random map: 20 % obstacles, clustering 0, seed 3 (64×64)"
    assert s.static_name == ""  # no longer the static scenario (the Scenario list says so)
    app.refresh()
    assert "Random map: 20 %" in app.panel.status.content
    assert "(edited)" not in app.panel.status.content
    c.toggle_cell(40, 40)  # an edit of the random map: now it is edited
    assert c.snapshot().edited
    c.undo()
    c.undo()  # back to Example 1, its name and origin with it
    s = c.snapshot()
    assert s.scenario_name.startswith("Example 1") and s.static_name == "example1"
    c.set_generated("maze", 2, 1)
    assert c.snapshot().scenario_name == "Maze: seed 2, corridor 1 (64×64)"
    c.clear_obstacles()
    assert c.snapshot().scenario_name == "Empty map (64×64)"

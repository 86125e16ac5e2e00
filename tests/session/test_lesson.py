"""The lesson's texts (app.session.lesson), read off a run's own events: the paper's
Example 1 as Sec. V tells it, and an edited map whose numbers are its own."""

from __future__ import annotations

from helpers import graph_for, mask

from app.session.lesson import decisions, fmt_set, lesson_steps
from sfc_core.planner import plan

EXAMPLE1 = [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]


def _steps(obstacles, start=0):
    g = graph_for("hilbert", 3)
    p = plan(g, mask(g.n, obstacles), start)
    lg = p.log
    return p, lesson_steps(lg.kind, lg.cell, lg.source, lg.target, g, start)


def test_fmt_set_writes_runs_as_the_paper_does():
    assert fmt_set([]) == "{}"
    assert fmt_set([0]) == "{0}"
    assert fmt_set([3, 1, 2]) == "{1, 2, 3}"
    assert fmt_set([*range(22), 29]) == "{0, 1, …, 21, 29}"
    assert fmt_set(range(0, 100, 2), shown=4).endswith("… (50 cells)}")


def test_example1_first_three_steps_tell_the_papers_first_decisions():
    p, steps = _steps(EXAMPLE1)
    one, two, three = steps[1:4]
    # At 0: A(V, G) - O (the paper: {1, 2, 3}, 2 touching 0 at a corner only); p = 1.
    assert "V = {0}  " in one.text and "A(V, G) − O = {1, 3}" in one.text
    assert "p = 1**" in one.text and "from 0, 1 is **free**" in one.text
    assert "{2} touches V only at a corner" in one.text
    # V = {0, 1}: the agent goes to 2.
    assert "V = {0, 1}  " in two.text and "p = 2**" in two.text
    # Then it follows the curve till 21, and detects 22 from 21 (the paper's words).
    assert three.title.startswith("Decisions 3–22")
    assert "{3, 4, …, 21}" in three.text
    assert "V = {0, 1, …, 21}" in three.text
    assert "from 21, 22 is **blocked**" in three.text
    # the paper's set after 22, but 32 (diagonal to 10) is not next to V in G
    assert "Now A(V, G) − O = {23, 29, 30, 31, 53, 54, 57, 58}" in three.text
    # the cursor: just before 22 is sensed, the agent on 21
    assert p.log.cell[three.t] == 22 and p.log.source[three.t] == 21
    four, five = steps[4:6]
    assert "p = 23**" in four.text and "from 20, 23 is **blocked**" in four.text
    assert "R = [21, 20, 23]" in four.text
    assert "p = 29**" in five.text and "R = [20, 19, 18, 29]" in five.text
    assert four.highlight["target"] == (23,) and four.highlight["sensed_from"] == (20,)


def test_every_decision_matches_the_planners_log():
    p, _ = _steps(EXAMPLE1)
    g = graph_for("hilbert", 3)
    lg = p.log
    ds = decisions(lg.kind, lg.cell, lg.source, lg.target, g, 0)
    det = p.detections.tolist()
    assert [[d.target, d.sensed_from] for d in ds if d.blocked] == det
    assert [d.target for d in ds if not d.blocked] == p.first_visits[1:].tolist()
    for d in ds:  # the paper's rule: p is the least member of A(V, G) - O
        assert d.target == min(d.frontier)
        assert d.route[0] == d.current and d.route[-1] == d.target


def test_an_edited_map_tells_its_own_numbers():
    # 5 blocked as well: at c = 4 the agent cannot take the curve's next waypoint
    p, steps = _steps([5, *EXAMPLE1])
    text = "\n".join(s.text for s in steps)
    assert "from 4, 5 is **blocked**" in text
    assert "from 21, 22 is **blocked**" in text
    end = steps[-1]
    assert end.title == "The end" and f"**{p.moves} moves**" in end.text
    assert end.t == len(p.log)
    assert f"**{int(p.visited.sum())} cells**" in end.text

"""Issue 9, items 3, 4 (imports, uploads, random clutter, restarts) and 6: the controls
show the state they control, and the viewer says what it did.  Server level: the whole
viewer on 127.0.0.1 (the ``app`` fixture), driven as its callbacks drive it."""

from __future__ import annotations

import numpy as np


from app.gui.edit_tab import CLICK_START
from app.gui.files_tab import CURRENT_MAP
from app.gui.run_tab import SAME_AS_A


def movingai(width: int, height: int, blocked_bottom_left: int = 0) -> bytes:
    """A MovingAI map, free but for the first cells of its bottom row (the curve's start)."""
    rows = ["." * width for _ in range(height)]
    rows[-1] = "@" * blocked_bottom_left + "." * (width - blocked_bottom_left)
    return (f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows)
            + "\n").encode()


def start_boxes(panel) -> tuple[int, int]:
    return int(panel.start_x.value), int(panel.start_y.value)


# --------------------------------------------------------------------------- item 3


def test_start_boxes_show_the_start_an_upload_moved_and_set_start_then_works(app) -> None:
    c, panel = app.controller, app.panel
    panel.files.upload_file(None, "AR0607SR.map", movingai(60, 46, blocked_bottom_left=3))
    app.refresh()
    s = c.snapshot()
    assert s.start != 0 and s.side == 64
    x, y = (int(v) for v in s.cells[s.start])
    assert start_boxes(panel) == (x, y)
    # "Set start cell" with what the boxes show is the start itself: no error.
    panel.guard("Start", lambda: c.set_start(*start_boxes(panel)), None)
    assert panel.errors == []
    assert c.snapshot().start == s.start


def test_start_boxes_follow_a_start_set_by_click(app) -> None:
    c, panel = app.controller, app.panel
    panel.click_mode.value = CLICK_START
    app.refresh()
    c.set_start(3, 6)  # what a click in "Set start" mode does
    app.refresh()
    assert start_boxes(panel) == (3, 6)
    c.set_iteration(4)  # the start keeps its place on the finer grid
    app.refresh()
    s = c.snapshot()
    assert start_boxes(panel) == tuple(int(v) for v in s.cells[s.start])


def test_refine_table_goes_when_another_scenario_is_loaded_or_the_map_changes(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("tight_space")
    app.refresh()
    panel.refine_max.value = 5
    panel.edit.refine()
    app.refresh()
    assert "| iteration | sealed area |" in panel.refine_md.content
    c.step(3)  # running on the refined map keeps it
    app.refresh()
    assert "| iteration | sealed area |" in panel.refine_md.content
    c.load_static("annulus")
    app.refresh()
    assert panel.refine_md.content == ""
    c.load_static("tight_space")
    app.refresh()
    panel.edit.refine()
    app.refresh()
    assert panel.refine_md.content
    c.toggle_cell(15, 15)
    app.refresh()
    assert panel.refine_md.content == ""


def test_compare_b_defaults_to_a_own_choices_and_gives_405_against_421(app) -> None:
    c, panel = app.controller, app.panel
    assert panel.compare_strategy.value == SAME_AS_A
    c.load_static("nonuniform_mosaic")
    app.refresh()
    panel.compare_crossing.value = "handover"  # the README's example: only the crossing
    panel.compare_on.value = True
    panel.run.apply_compare()  # what the checkbox's callback does
    c.run_to_end()
    app.refresh()
    assert c.compare == (None, None, "handover")
    assert "| moves | 405 | 421 |" in panel.metrics_md.content
    assert panel.compare_strategy.value == SAME_AS_A


def test_compare_b_same_as_a_follows_a_strategy_on_a_plain_grid(app) -> None:
    c, panel = app.controller, app.panel
    panel.compare_curve.value = "peano"
    panel.compare_on.value = True
    panel.run.apply_compare()
    assert c.compare == ("peano", None)
    c.set_strategy("nearest")
    app.refresh()
    s = c.snapshot()
    assert s.compare.strategy == "nearest" and panel.compare_strategy.value == SAME_AS_A
    panel.compare_strategy.value = "ba-star"
    panel.run.apply_compare()
    app.refresh()
    assert c.snapshot().compare.strategy == "ba-star"
    assert panel.compare_strategy.value == "ba-star"


def test_controls_follow_changes_made_from_another_tab(app) -> None:
    """The GUI is shared by every tab; a change from any of them (here straight on the
    controller, as another tab's callback does) shows in every control it touches."""
    c, panel = app.controller, app.panel
    c.set_curve("peano")
    c.set_strategy("ba-star")
    c.set_compare("hilbert", "nearest")
    c.set_speed(250)
    c.set_start(2, 1)
    c.step(4)
    app.refresh()
    s = c.snapshot()
    assert panel.curve.value == "peano" and panel.iteration.value == s.iteration
    assert panel.strategy.value == "ba-star"
    assert panel.compare_on.value is True and panel.compare_curve.value == "hilbert"
    assert panel.compare_strategy.value == "nearest"
    assert panel.speed_num.value == 250 and panel.timeline.value == 4
    assert start_boxes(panel) == (2, 1)
    c.load_static("tight_space")
    app.refresh()
    assert panel.static.value == "tight_space"


def test_choosing_the_scenario_shown_loads_it(app) -> None:
    """The dropdown shows the scenario loaded while the map is still that scenario, and
    "(the map shown)" once it is edited, so choosing any scenario is a change and loads."""
    c, panel = app.controller, app.panel
    assert panel.static.value == "example1"  # the default scenario, not the list's first
    assert CURRENT_MAP not in panel.static.options
    c.toggle_cell(4, 4)
    app.refresh()
    assert panel.static.value == CURRENT_MAP
    panel.static.value = "example1"  # the user chooses it again
    panel.files.load_static(None, chosen=True)  # what the dropdown's callback does
    app.refresh()
    s = c.snapshot()
    assert int(s.blocked.sum()) == 13 and panel.static.value == "example1"
    panel.files.upload_file(None, "tiny.map", movingai(8, 8))
    app.refresh()
    assert panel.static.value == CURRENT_MAP


# --------------------------------------------------------------------------- item 4


def test_map_import_notification_says_padding_and_the_moved_start(app) -> None:
    c, panel = app.controller, app.panel
    panel.files.upload_file(None, "AR0607SR.map", movingai(60, 46, blocked_bottom_left=3))
    s = c.snapshot()
    x, y = (int(v) for v in s.cells[s.start])
    assert panel.notices[-1] == (
        "Upload: AR0607SR.map: 60×46 placed on 64×64, 4 columns and 18 rows padded as "
        f"blocked; start moved from 0 (blocked) to {s.start} ({x}, {y})")
    panel.files.upload_file(None, "wide.map", movingai(70, 5))  # iteration 7's 128: padded only
    assert panel.notices[-1] == (
        "Upload: wide.map: 70×5 placed on 128×128, 58 columns and 123 rows padded as blocked")
    assert c.snapshot().start == 0
    panel.files.upload_file(None, "exact.map", movingai(16, 16))
    assert panel.notices[-1] == "Upload: loaded exact.map"


def test_map_import_notification_says_cropping(app) -> None:
    c = app.controller
    assert c.load_upload("big.map", movingai(1030, 1024)) == (
        "big.map: 1030×1024 placed on 1024×1024, 6 columns cropped")  # iteration 10's 1024


def test_a_bad_upload_is_only_the_red_error(app) -> None:
    panel = app.panel
    panel.guard("Upload", lambda: panel.files.upload_file(None, "bad.map", b"hello"), None)
    assert len(panel.errors) == 1 and panel.errors[0].startswith("Upload: upload bad.map:")
    assert panel.notices == []


def test_random_clutter_that_walls_in_the_start_is_explained_with_the_next_seed(app) -> None:
    c, panel = app.controller, app.panel
    c.set_iteration(4)
    panel.rand_fraction.value, panel.rand_cluster.value, panel.rand_seed.value = 0.3, 0.3, 0
    panel.edit.random(None)  # the Apply button
    app.refresh()
    s = c.snapshot()
    assert s.metrics["reachable"] == 1 and round(s.metrics["sealed_area"], 2) == 0.70
    assert panel.notices[-1].startswith(
        "Random obstacles: seed 0 at 30% walls the start in: 1 of ")
    assert "sealed area 69.5 % of the region" in panel.notices[-1]
    assert "next seed (1)" in panel.notices[-1]
    assert panel.btn_next_seed.visible and panel.btn_next_seed.label.endswith("(1)")
    n = len(panel.notices)
    panel.edit.random(None, next_seed=True)  # the offered button: one click
    app.refresh()
    s = c.snapshot()
    assert panel.rand_seed.value == 1 and s.metrics["reachable"] > 0.5 * (~s.blocked).sum()
    assert not panel.btn_next_seed.visible and len(panel.notices) == n


def test_an_edit_after_the_run_finished_says_it_restarts_at_t0(app) -> None:
    c, panel = app.controller, app.panel
    c.run_to_end()
    app.refresh()
    total = c.snapshot().clock
    panel.edit.edit_action(None, lambda: c.toggle_cell(4, 4))  # a click's toggle
    assert c.snapshot().clock == 0
    assert panel.notices[-1] == (f"Edit: the run had finished at step {total:,}, so the "
                                 "edited map starts a new run at t = 0")
    n = len(panel.notices)
    c.step(5)  # paused: the edit takes effect online, at t = 5, without a word
    panel.edit.edit_action(None, lambda: c.toggle_cell(4, 4))
    assert c.snapshot().clock == 5 and len(panel.notices) == n


# --------------------------------------------------------------------------- item 6


def test_log_lines_name_cells_not_steps_in_both_narrations(ctl) -> None:
    """"at 19: 20 is free" read like step 19; both narrations (the viewer's log and
    sfc_core's Event.describe) say "from 19: 20 is free" and agree word for word."""
    from sfc_core.grid import graph_for
    from sfc_core.planner import OnlineEvasionPlanner

    ctl.run_to_end()
    s = ctl.snapshot()
    p = OnlineEvasionPlanner(graph_for("hilbert", 3), s.blocked, 0)
    p.advance(s.total)
    assert len(p.log) == s.total == len(s.log) + s.log_first
    for i, line in enumerate(s.log, start=s.log_first):
        said = p.log[i].describe()
        assert line == said or line.startswith(said + "; frontier"), (i, line, said)
        assert not line.startswith("at ") or line.startswith("at cell ")
    assert s.log[0].startswith("from 0: 1 is free; moved to 1")
    assert s.log[-1] == f"at cell {s.current}: A(V, G) - O is empty; finished"


def test_legend_has_the_ochre_frontier_cell_that_is_blocked(app) -> None:
    from app.scene.palette import FRONTIER_TRUTH, PALETTE
    from app.scene.palette import hex_rgb as _hex

    c, view = app.controller, app.view
    ochre = _hex(PALETTE[FRONTIER_TRUTH])
    c.step(20)  # Example 1 at 20: the frontier holds 22, blocked but not yet sensed
    app.refresh()
    states = view.cell_states(c.snapshot())
    assert (states == FRONTIER_TRUTH).any()  # the shade the legend now names is drawn
    shown = app.panel.now.html.content
    assert f"background:{ochre}" in shown and 'data-role="frontier_truth"' in shown


def test_iteration_8_says_the_curve_is_hidden_not_drawn(app) -> None:
    c, panel = app.controller, app.panel
    c.set_iteration(8)
    app.refresh()
    notice = app.view.notice or ""
    assert "The original curve is hidden at iteration 8: its lines are drawn only up to " \
        "iteration 7 (128×128)." in notice
    assert "is drawn up to iteration" not in notice
    assert "hidden at iteration 8" in panel.status.content


def test_handover_labels_on_one_waypoint_do_not_overlap(app) -> None:
    """On the static mosaic C1 is A2 (waypoint 270): the two labels go above and below."""
    c, view = app.controller, app.view
    c.load_static("nonuniform_mosaic")
    c.set_crossing("handover")
    c.run_to_end()
    app.refresh()
    s = c.snapshot()
    assert s.handovers[0].c == s.handovers[1].a  # C of the first is A of the second
    c1, a2 = view.handover_nodes[(0, "C")][1], view.handover_nodes[(1, "A")][1]
    assert tuple(c1.position) == tuple(a2.position)
    assert {c1.anchor, a2.anchor} == {"bottom-center", "top-center"}
    b1 = view.handover_nodes[(0, "B")][1]
    assert b1.anchor == "center-center"  # alone on its waypoint


def test_3d_view_keeps_the_waypoint_numbers_over_the_blocks(app) -> None:
    view = app.view

    def numbers():
        labels = [h for h in view._curve_nodes if h.name.startswith("/curve/labels/")]
        mesh = [h for h in view._curve_nodes if h.name == "/curve/numbers"]
        return labels, mesh

    # 2D: the 64 numbers are one mesh (app.scene.numbers), no label nodes
    labels, mesh = numbers()
    assert not labels and len(mesh) == 1 and mesh[0].visible
    view.set_3d(True)
    app.refresh()
    labels, mesh = numbers()
    assert not mesh and len(labels) == 64 and all(h.visible for h in labels)  # iteration <= 4
    # None is buried in a block: a block's number on its top, the others on the floor of
    # their cells (issue 22: lifting them all put them a row up from the camera).
    blocks = view.blocks3d.shown
    assert blocks is not None and blocks.any()
    for h in labels:
        i = int(h.name.rsplit("/", 1)[1])
        z = float(view._frame_labels.position[2]) + float(h.position[2])
        assert (z > view._block_height()) == bool(blocks[i]), i
    view.set_3d(False)
    app.refresh()
    assert view._frame_labels.position[2] == 0.0
    assert all(h.removed for h in (x._impl for x in labels))
    labels, mesh = numbers()
    assert not labels and len(mesh) == 1 and mesh[0].visible


def test_compare_shows_b_in_the_plot_and_the_log_and_beside_a(app) -> None:
    from app.gui.run_tab import PLOT_SERIES_AB
    from app.scene.geometry import WORLD
    from app.scene.path import COMPARE_OFFSET

    c, view, panel = app.controller, app.view, app.panel
    view.set_compare_layout("overlay")  # B over A's grid (side by side: test_compare_grid)
    c.set_compare(None, "ba-star")
    c.run_to_end()
    app.refresh()
    s = c.snapshot()
    # Both event logs, each in its own block, B's lines its own run's.
    assert "Event log, run A" in panel.log_md.content
    assert "Event log, run B" in panel.log_md.content
    assert s.compare.log and s.compare.log[-1].endswith("finished")
    assert s.compare.log[-1] in panel.log_md.content and s.log[-1] in panel.log_md.content
    # The coverage plot: A's and B's (dashed) on one moves axis, each to 100 %.
    assert panel.uplot.visible and tuple(panel.uplot.series) == PLOT_SERIES_AB
    xs, ya, yb = panel.uplot.data
    assert xs[-1] == max(s.metrics["moves"], s.compare.metrics["moves"]) == 69
    assert ya[-1] == yb[-1] == 100.0 and not np.array_equal(ya, yb)
    assert panel.uplot.padding[0] > 0 and panel.uplot.height  # "100" not clipped, no squash
    # Where both take the same first step (0 -> 1), B's line sits beside A's, not on it.
    a0 = view._centres[s.path[:2], :2]
    b0 = view.compare.centres[s.compare.path[:2], :2]
    assert list(s.path[:2]) == list(s.compare.path[:2])
    np.testing.assert_allclose(b0 - a0, COMPARE_OFFSET * WORLD / 8, atol=1e-6)
    c.set_compare(None, None)  # off: one log and one series again
    app.refresh()
    assert "run B" not in panel.log_md.content and len(panel.uplot.series) == 2

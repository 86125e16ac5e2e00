"""Compare side by side (issue 22 §4), at server level: run B is drawn as its own grid to the
right of A's, its cells shaded by B's own state (checked texel by texel against a planner
run directly on B's curve, and against A's grid where the runs differ), B's path and agent
on that grid, the camera framing both, overlay still an option, and the event log saying
whose numbering each line's cells are in."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from PIL import Image

from app.scene.compare_grid import OFFSET
from app.scene.geometry import WORLD
from app.scene.palette import DETECTED, FRONTIER, FRONTIER_TRUTH, HEAT, VISIT0
from app.scene.texture import TEXTURE_TARGET
from app.session import UserError
from sfc_core.grid import graph_for
from sfc_core.layout import lattice_layout
from sfc_core.planner import OnlineEvasionPlanner

STEPS = 30  # Example 1, hilbert against moore: by step 30 their visited cells differ


def texels(png: bytes, side: int) -> np.ndarray:
    """(side, side) [y, x] palette index at each cell's centre of a cell texture."""
    img = np.asarray(Image.open(io.BytesIO(png)))
    f = img.shape[0] // side
    assert img.shape == (side * f, side * f) and f == max(1, TEXTURE_TARGET // side)
    return img[f // 2::f, f // 2::f]


def drawn(layer, cells, side: int) -> np.ndarray:
    """(side, side) [y, x] palette index a tab draws in each cell: the layer's shown base
    with its overlay over it (``cells.CellLayer.drawn_states``); the base's own texels
    where the overlay leaves a cell alone."""
    states = layer.drawn_states()
    out = np.zeros((side, side), np.int64)
    cells = np.asarray(cells)
    out[cells[:, 1], cells[:, 0]] = states
    base = texels(layer.shown.node._data, side)  # the base image as sent
    same = states == layer.shown.states
    assert (base[cells[same, 1], cells[same, 0]] == states[same]).all()
    return out


def agent_xy(node) -> np.ndarray:
    """Where a marker stands: its pose plus its one point (one of them moves it)."""
    return (np.asarray(node.position, float) + np.asarray(node.points, float)[0])[:2]


def moore_reference(snap, t: int) -> tuple[OnlineEvasionPlanner, np.ndarray]:
    """Run B (moore, the paper's rule) planned directly on A's map, from A's start cell,
    after t events; and moore's (n, 2) cells."""
    lay = lattice_layout("moore", snap.iteration)
    grid = np.zeros((snap.side, snap.side), bool)
    blocked = snap.cells[np.flatnonzero(snap.blocked)]
    grid[blocked[:, 1], blocked[:, 0]] = True
    cells = np.asarray(lay.cells)
    mask = grid[cells[:, 1], cells[:, 0]]
    x, y = snap.cells[snap.start]
    start = int(np.flatnonzero((cells[:, 0] == x) & (cells[:, 1] == y))[0])
    p = OnlineEvasionPlanner(graph_for("moore", snap.iteration), mask, start, "paper")
    p.advance(t)
    return p, cells


def on_example1_hilbert_vs_moore(app, steps: int = STEPS):
    c = app.controller
    c.load_static("example1")
    c.set_compare("moore", None)
    c.step(steps)
    app.refresh()
    return c.snapshot()


def test_b_grid_is_drawn_with_b_own_state_beside_a(app) -> None:
    view = app.view
    assert view.compare_layout == "side by side"  # the default
    s = on_example1_hilbert_vs_moore(app)
    cmp = s.compare
    assert (s.curve, cmp.curve, s.side, cmp.side) == ("hilbert", "moore", 8, 8)
    grid = view.compare_grid
    assert view.side_by_side() and grid.root.visible
    assert tuple(grid.root.position) == (OFFSET, 0.0, 0.0) and OFFSET > WORLD

    # B's texture, texel by texel, against moore planned directly (not the controller).
    p, cells = moore_reference(s, STEPS)
    assert cmp.t == len(p.log) == STEPS
    tb = texels(grid.last_png, 8)
    ta = np.zeros((8, 8), np.int64)  # A's cells as drawn: its base under its overlay
    ta[s.cells[:, 1], s.cells[:, 0]] = view.cell_layer.drawn_states()
    at_b = tb[cells[:, 1], cells[:, 0]]  # B's texel of each of B's waypoints
    visited = np.asarray(p.visit_count) > 0
    np.testing.assert_array_equal((at_b >= VISIT0) & (at_b < VISIT0 + HEAT), visited)
    np.testing.assert_array_equal(at_b == DETECTED, np.asarray(p.detected, bool))
    in_front = np.zeros(len(cells), bool)
    in_front[np.asarray(p.frontier, np.int64)] = True
    np.testing.assert_array_equal(np.isin(at_b, (FRONTIER, FRONTIER_TRUTH)), in_front)

    # Where the runs differ, each grid shows its own run: cells B visited and A did not.
    a_vis = np.zeros((8, 8), bool)
    a_cells = s.cells[np.asarray(s.visit_count) > 0]
    a_vis[a_cells[:, 1], a_cells[:, 0]] = True
    b_vis = np.zeros((8, 8), bool)
    b_vis[cells[visited, 1], cells[visited, 0]] = True
    only_b = b_vis & ~a_vis
    only_a = a_vis & ~b_vis
    assert only_b.any() and only_a.any(), "the runs should differ by step 30"
    is_vis = lambda t: (t >= VISIT0) & (t < VISIT0 + HEAT)  # noqa: E731
    assert is_vis(tb[only_b]).all() and not is_vis(ta[only_b]).any()
    assert is_vis(ta[only_a]).all() and not is_vis(tb[only_a]).any()

    # B's path and agent on B's grid: its cell centres, shifted by OFFSET.
    c = WORLD / 8
    x, y = cells[p.current]
    np.testing.assert_allclose(agent_xy(view.agent_b), (OFFSET + (x + 0.5) * c, (y + 0.5) * c),
                               atol=1e-5)
    assert view.path_b.count == len(p.path) - 1
    assert view.path_b.style["thickness"] == view.path.style["thickness"]

    # Each grid's title carries its run's numbers.
    assert grid.title_a.text.startswith("A (hilbert numbering, paper)")
    assert grid.numbers_a.text.startswith(f"step {s.t} · moves {s.metrics['moves']} ")
    assert grid.title_b.text.startswith("B (moore numbering, paper)")
    assert grid.numbers_b.text.startswith(f"step {cmp.t} · moves {p.moves} ")

    # The camera frames both grids (and is back on one when compare goes off).
    pose = view.camera_pose()
    assert pose["look_at"][0] == pytest.approx((OFFSET + WORLD) / 2, abs=0.2)
    assert pose["position"][2] > view.camera_pose_for(False)["position"][2] * 1.5
    app.controller.set_compare(None, None)
    app.refresh()
    assert not grid.root.visible and not view.side_by_side()
    assert view.camera_pose()["look_at"][0] == pytest.approx(WORLD / 2)


def test_b_grid_follows_the_shared_clock_and_scrubs_back(app) -> None:
    s = on_example1_hilbert_vs_moore(app, 10)
    grid = app.view.compare_grid
    before = grid.cell_layer.drawn_states().copy()
    app.controller.step(15)
    app.refresh()
    p, cells = moore_reference(s, 25)
    tb = drawn(grid.cell_layer, cells, 8)[cells[:, 1], cells[:, 0]]
    assert (tb != before).any()
    np.testing.assert_array_equal((tb >= VISIT0) & (tb < VISIT0 + HEAT),
                                  np.asarray(p.visit_count) > 0)
    app.controller.scrub(10)
    app.refresh()
    np.testing.assert_array_equal(grid.cell_layer.drawn_states(), before)  # the same state


def test_overlay_is_an_option_and_bad_layouts_are_one_line(app) -> None:
    view, panel = app.view, app.panel
    assert tuple(panel.run.compare_layout.options) == ("side by side", "overlay")
    on_example1_hilbert_vs_moore(app)
    panel.run.compare_layout.value = "overlay"
    panel.run.set_compare_layout()  # what the dropdown's callback does
    app.refresh()
    assert view.compare_layout == "overlay"
    assert not view.compare_grid.root.visible and not view.side_by_side()
    assert view.compare.centres[:, 0].max() < WORLD  # B's path over A's grid
    assert view.camera_pose()["look_at"][0] == pytest.approx(WORLD / 2)
    with pytest.raises(UserError, match=r"^compare layout: 'sideways' is not one of "
                                        r"side by side, overlay$"):
        view.set_compare_layout("sideways")


def test_event_log_says_whose_numbering_each_line_uses(app) -> None:
    c = app.controller
    c.load_static("example1")
    c.set_compare("moore", None)
    c.run_to_end()
    app.refresh()
    s = c.snapshot()
    cmp = s.compare
    html = app.panel.run.log_md.content
    a_lines = re.findall(r"<div>(A \([^<]*)</div>", html)
    b_lines = re.findall(r"<div>(B \([^<]*)</div>", html)
    assert a_lines and b_lines
    assert all(line.startswith("A (hilbert numbering): ") for line in a_lines)
    assert all(line.startswith("B (moore numbering): ") for line in b_lines)
    # The newest line of each names its run's own last cell, in its own numbering.
    assert a_lines[0] == f"A (hilbert numbering): at cell {s.current}: A(V, G) - O is empty; " \
                         "finished"
    assert b_lines[0] == f"B (moore numbering): at cell {cmp.current}: A(V, G) - O is " \
                         "empty; finished"
    assert s.current != cmp.current  # the same words would name two different numbers
    assert "Event log, run B (moore numbering)" in html


def _steps_shown(app) -> tuple[tuple[int, int], tuple[int, int]]:
    """(A, B): the step the panel's metrics show, and the step the scene's title under that
    grid shows."""
    html = app.panel.now.html.content
    panel = [int(re.search(rf'data-run="{r}"><div><span>step \({r}\)</span><b>([\d,]+)</b>',
                           html).group(1).replace(",", "")) for r in "AB"]
    grid = app.view.compare_grid
    scene = [int(re.match(r"step ([\d,]+) ", n.text).group(1).replace(",", ""))
             for n in (grid.numbers_a, grid.numbers_b)]
    return (panel[0], scene[0]), (panel[1], scene[1])


def test_the_panel_and_the_scene_titles_show_one_step_in_each_frame(app) -> None:
    """Issue 22 §1: A's title in the scene said "step 66" (A's own step: it had finished)
    while the panel said "step (A) 74" (the shared clock, which runs on while B goes); and
    while playing the titles moved every frame, the panel's metrics at its text rate.  Now
    in every frame both show one step per run: A's own, min(clock, A's total)."""
    c = app.controller
    c.load_static("example1")
    c.set_compare("moore", None)
    app.refresh()
    c.set_speed(40)
    c.play()
    frames, moved = 0, set()
    while c.snapshot().mode.value == "running" and frames < 2000:
        c.tick(1 / 60)
        app.refresh()
        frames += 1
        (pa, sa), (pb, sb) = _steps_shown(app)
        assert pa == sa and pb == sb, f"frame {frames}: panel A {pa} B {pb}, scene A {sa} B {sb}"
        moved.add(pa)
    assert len(moved) > 1, "the metrics never moved while playing"
    s = c.snapshot()
    assert s.clock == s.compare.total > s.total, "this case wants A to finish first"
    (pa, sa), (pb, sb) = _steps_shown(app)
    assert pa == sa == s.total and pb == sb == s.compare.total

"""The viewer on mosaics (project issue 5, viewer part): a scenario with regions loads, runs
the unified crossing (Algorithm 1 on the whole mosaic graph) through the normal timeline,
and the Regions controls split, merge and re-iterate regions with the map carried by area."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest
from helpers import STATIC

from app.session import Controller, Mode, UserError
from sfc_core.mosaic import Region, build_mosaic
from sfc_core.planner import plan
from sfc_core.scenario import load_scenario, parse_scenario


def blocked_area(snap) -> float:
    size = snap.cell_block / snap.side
    return float((size[snap.blocked] ** 2).sum())


def test_static_mosaic_runs_to_the_planners_end(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    s = ctl.snapshot()
    assert s.side == 32 and len(s.cells) == sc.mosaic.graph.n == 340
    assert [r.iteration for r in s.regions] == [4, 2, 1, 3]
    assert s.cell_block.tolist()[:1] == [1] and int(s.cell_block[-1]) == 2
    np.testing.assert_array_equal(s.cell_region, sc.mosaic.region)
    # every finest cell is covered by the waypoint whose block holds it
    x, y = s.cells[300]
    k = int(s.cell_block[300])
    assert (s.order[y:y + k, x:x + k] == 300).all()
    ctl.run_to_end()
    s = ctl.snapshot()
    p = plan(sc.mosaic.graph, sc.blocked_mask(), 0)
    assert s.mode == Mode.FINISHED and s.metrics["moves"] == p.moves
    np.testing.assert_array_equal(s.path, np.asarray(p.path))
    # scrub and step through the recorded events
    ctl.scrub(10)
    ctl.step(3)
    assert ctl.snapshot().t == 13
    # the scenario JSON loads back to the same map
    back = parse_scenario(ctl.scenario_json())
    assert back.mosaic is not None
    np.testing.assert_array_equal(back.blocked_mask(), sc.blocked_mask())


def test_lattice_only_actions_are_refused_on_a_mosaic(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    for call in (lambda: ctl.set_iteration(4), lambda: ctl.set_curve("peano"),
                 lambda: ctl.set_compare("peano", None)):
        with pytest.raises(UserError, match="not for a mosaic"):
            call()
    assert ctl.compare is None


def test_split_doubles_the_resolution_and_keeps_the_blocked_area(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    before = ctl.snapshot()
    area = blocked_area(before)
    ctl.split_region(3)  # the iteration-3 quadrant, 1/16 cells
    s = ctl.snapshot()
    assert len(s.regions) == 7
    assert [(r.x0, r.y0, r.x1, r.y1) for r in s.regions[3:7]] == [
        (0.5, 0.0, 0.75, 0.25, 3, "hilbert")[:4], (0.5, 0.25, 0.75, 0.5),
        (0.75, 0.25, 1.0, 0.5), (0.75, 0.0, 1.0, 0.25)]
    assert all(r.iteration == 3 for r in s.regions[3:7])
    assert len(s.cells) == 340 + 3 * 64
    assert blocked_area(s) == pytest.approx(area)
    with pytest.raises(UserError, match="merge: region 0 has no three siblings"):
        ctl.merge_region(0)  # one of its size-0.5 siblings is split now
    # merge undoes the split (any one of the four siblings)
    ctl.merge_region(5)
    m = ctl.snapshot()
    assert m.regions == before.regions
    np.testing.assert_array_equal(m.blocked, before.blocked)


def test_split_a_lattice_into_a_4_region_mosaic_and_region_iteration(ctl: Controller) -> None:
    # example1: hilbert 3, 8 x 8
    before = ctl.snapshot()
    area = float(before.blocked.sum()) / 64
    ctl.split_region(0)
    s = ctl.snapshot()
    assert len(s.regions) == 4 and s.side == 16 and len(s.cells) == 256
    assert blocked_area(s) == pytest.approx(area)
    ctl.set_region_iteration(2, 1)
    s = ctl.snapshot()
    assert [r.iteration for r in s.regions] == [3, 3, 1, 3] and len(s.cells) == 196
    ctl.merge_region(0)  # back to one region, at the coarser iteration (1)
    s = ctl.snapshot()
    assert len(s.regions) == 1 and s.regions[0].iteration == 1 and len(s.cells) == 4


def test_toggle_acts_at_each_regions_resolution(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    m = sc.mosaic
    side = 32
    # a finest-lattice cell in each region; the toggled waypoint is Mosaic.cell_at's
    for fx, fy in [(3, 5), (5, 20), (20, 28), (18, 2)]:
        s0 = ctl.snapshot()
        v = m.cell_at((fx + 0.5) / side, (fy + 0.5) / side)
        if v == s0.start or s0.blocked[v]:
            continue
        ctl.toggle_cell(fx, fy)
        s = ctl.snapshot()
        changed = np.flatnonzero(s.blocked != s0.blocked).tolist()
        assert changed == [v]
        k = int(s.cell_block[v])
        assert k == round(m.size[v] * side)
    # a whole coarse cell of the iteration-1 region (16 x 16 finest cells) is one waypoint
    assert int(ctl.snapshot().cell_block[m.cell_at(0.6, 0.6)]) == 8
    with pytest.raises(UserError, match="outside the 32x32 grid"):
        ctl.toggle_cell(40, 3)


def test_view_draws_region_borders_and_blocks(tmp_path) -> None:
    from app.viewer import build_app

    app = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    try:
        c, view, panel = app.controller, app.view, app.panel
        c.load_static("nonuniform_mosaic")
        app.refresh()
        assert view.region_lines is not None
        assert len(view.region_lines.points) == 4 * 4
        s = c.snapshot()
        img = view.image_index(s)
        f = img.shape[0] // 32
        # the iteration-1 quadrant's cells are 8 finest cells wide: one value inside a block
        block = img[16 * f + 2:24 * f - 2, 16 * f + 2:24 * f - 2]
        assert (block == block[0, 0]).all()
        assert panel.region.visible and len(panel.region.options) == 4
        # the faint curve: each region's own, no jump from one region to the next
        curve = next(h for h in view._curve_nodes if h.name == "/curve/lines")
        assert len(curve.points) == len(s.cells) - 4
        cen = view._centres[:, :2]
        unit = float(np.linalg.norm(cen[1] - cen[0]))  # region 0 is the finest, block 1
        step = np.linalg.norm(curve.points[:, 1, :2] - curve.points[:, 0, :2], axis=1)
        assert step.max() <= s.cell_block.max() * unit + 1e-6  # at most one coarsest cell
        c.run_to_end()
        app.refresh()
        assert view.path.count == len(c.snapshot().path) - 1
        c.split_region(2)
        app.refresh()
        assert len(panel.region.options) == 7 and len(view.region_lines.points) == 7 * 4
        assert "mosaic of 7 regions" in panel.status.content
        # 3D: each obstacle block as wide as its (maybe coarse) cell
        view.set_3d(True)
        app.refresh()
        s = c.snapshot()
        shown = np.flatnonzero(s.blocked)
        assert len(view.blocks.batched_positions) == len(shown)
        np.testing.assert_allclose(np.asarray(view.blocks.batched_scales)[:, 0],
                                   s.cell_block[shown])
    finally:
        app.stop()


def test_mosaic_layout_matches_build_mosaic() -> None:
    from sfc_core.layout import mosaic_layout

    m = build_mosaic([Region((0, 0, 0.5, 0.5), 2), Region((0, 0.5, 0.5, 1), 1),
                      Region((0.5, 0.5, 1, 1), 3), Region((0.5, 0, 1, 0.5), 1)])
    lay = mosaic_layout(m)
    assert lay.side == 16 and lay.is_mosaic
    assert sorted(np.unique(lay.order).tolist()) == list(range(m.graph.n))
    for v in range(m.graph.n):
        assert lay.order[lay.cells[v][1], lay.cells[v][0]] == v


def test_a_mosaic_survives_the_autosave(tmp_path) -> None:
    path = tmp_path / "autosave.json"
    c = Controller(autosave_path=path)
    try:
        c.load_static("nonuniform_mosaic")
        c.split_region(1)
        c.toggle_cell(20, 3)
        want = c.snapshot()
    finally:
        c.close()
    d = Controller(autosave_path=path)
    try:
        got = d.snapshot()
        assert got.regions == want.regions
        np.testing.assert_array_equal(got.blocked, want.blocked)
    finally:
        d.close()


def test_an_uploaded_mosaic_may_not_name_a_map_outside_static(ctl: Controller) -> None:
    doc = (b'{"regions": [{"rect": [0, 0, 1, 1], "iteration": 2,'
           b' "obstacles": {"map": "../../etc/passwd"}}]}')
    with pytest.raises(UserError, match=r"regions\[0\]\.obstacles\.map: .* is outside"):
        ctl.load_upload("m.json", doc)


def test_handover_crossing_runs_on_the_timeline_and_marks_abc_as_reached(tmp_path) -> None:
    from app.viewer import build_app
    from sfc_core.planner import plan_handover

    app = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    try:
        c, view, panel = app.controller, app.view, app.panel
        with pytest.raises(UserError, match="crossing: the scenario is not a mosaic"):
            c.set_crossing("handover")
        with pytest.raises(UserError, match="crossing: 'x' is not one of unified, handover"):
            c.set_crossing("x")
        c.load_static("nonuniform_mosaic")
        sc = load_scenario(STATIC / "nonuniform_mosaic.json")
        h = plan_handover(sc.mosaic, sc.blocked_mask(), 0)
        assert len(h.handovers) == 2  # into regions 1 and 3; the sweep-up covers 2
        c.set_crossing("handover")
        app.refresh()
        s = c.snapshot()
        assert (s.crossing, s.t, s.mode) == ("handover", 0, Mode.READY)
        assert panel.crossing.visible and panel.crossing.value == "handover"
        assert view.handover_nodes == {}
        # the timeline plays the handover run, event for event
        c.run_to_end()
        s = c.snapshot()
        np.testing.assert_array_equal(s.path, h.path)
        assert s.metrics["moves"] == h.moves and s.total == len(h.log)
        assert [(m.region, m.a, m.b, m.c, m.t_a, m.t_b, m.t_c) for m in s.handovers] == [
            (x.region, x.a, x.b, x.c, x.t_a, x.t_b, x.t_c) for x in h.handovers]
        app.refresh()
        assert set(view.handover_nodes) == {(j, k) for j in range(2)
                                            for k in ("A", "B", "C", "BC")}
        assert "2 of 2 handovers" in panel.regions_md.content
        assert s.sweep_from is not None and s.sweep_from > s.handovers[-1].t_c
        assert f"since step {s.sweep_from:,} the closing sweep-up" in panel.regions_md.content
        # scrub to the first handover: A and B reached, C not yet
        first = h.handovers[0]
        c.scrub(first.t_b)
        app.refresh()
        s = c.snapshot()
        assert s.current == first.b and set(view.handover_nodes) == {(0, "A"), (0, "B")}
        assert s.target == first.c  # about to sense C from B
        c.step()
        app.refresh()
        s = c.snapshot()
        assert s.current == first.c and (0, "C") in view.handover_nodes
        assert "1 of 2 handovers" in panel.regions_md.content
        # an edit while paused at B goes online: block C, and the agent senses it blocked
        c.scrub(first.t_b)
        x, y = (int(v) for v in s.cells[first.c])
        c.toggle_cell(x, y)
        c.step()
        s = c.snapshot()
        assert s.detected[first.c] and s.current == first.b
        c.run_to_end()
        s = c.snapshot()
        assert s.mode == Mode.FINISHED and s.metrics["coverage"] == pytest.approx(100.0)
        # the run JSON records the crossing and its handovers
        doc = msgspec.json.decode(c.run_json())
        assert doc["crossing"] == "handover" and doc["handovers"][0]["region"] == 1
        assert doc["sweep_from"] == c.snapshot().sweep_from
        assert [hh["c"] for hh in doc["handovers"]] == [hh.c for hh in s.handovers]
        # back to unified: a fresh run of Algorithm 1 on the whole mosaic
        c.set_crossing("unified")
        c.run_to_end()
        app.refresh()
        s = c.snapshot()
        assert s.handovers == () and view.handover_nodes == {}
        assert s.metrics["moves"] == plan(sc.mosaic.graph, s.blocked).moves
    finally:
        app.stop()


def test_compare_on_a_mosaic_runs_both_crossings_side_by_side(ctl: Controller) -> None:
    from sfc_core.planner import plan_handover

    ctl.load_static("nonuniform_mosaic")
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    with pytest.raises(UserError, match="compare: crossing 'x' is not one of"):
        ctl.set_compare(None, None, "x")
    ctl.set_compare(None, None, "handover")
    assert ctl.compare == (None, None, "handover")
    ctl.run_to_end()
    s = ctl.snapshot()
    b = s.compare
    assert (b.crossing, b.follows_crossing, b.follows_curve) == ("handover", False, True)
    # A: the unified run; B: the handover, on the same cells (the README's table)
    assert s.metrics["moves"] == plan(sc.mosaic.graph, sc.blocked_mask()).moves == 405
    h = plan_handover(sc.mosaic, sc.blocked_mask(), 0)
    assert b.metrics["moves"] == h.moves == 421
    np.testing.assert_array_equal(b.path, h.path)
    np.testing.assert_array_equal(b.cell_block, s.cell_block)
    assert s.clock_total == max(s.total, b.total)
    # B follows A's strategy when left "same as A"
    ctl.set_strategy("nearest")
    ctl.run_to_end()
    s = ctl.snapshot()
    assert s.compare.strategy == "nearest" and s.compare.crossing == "handover"
    # a split keeps compare on (B's choice fits any mosaic) ...
    ctl.split_region(1)
    assert ctl.compare == (None, None, "handover") and ctl.snapshot().compare is not None
    # ... and the run JSON records B's crossing
    doc = msgspec.json.decode(ctl.run_json())
    assert doc["compare"]["crossing"] == "handover" and doc["crossing"] == "unified"


def test_compare_choices_that_do_not_fit_turn_compare_off(ctl: Controller) -> None:
    # a lattice compare with its own curve: splitting into a mosaic turns it off
    ctl.set_compare("moore", None)
    ctl.split_region(0)
    assert ctl.compare is None and ctl.snapshot().compare is None
    # a strategy compare fits both
    ctl.load_static("example1")
    ctl.set_compare(None, "ba-star")
    ctl.split_region(0)
    assert ctl.compare == (None, "ba-star", None)
    assert ctl.snapshot().compare.strategy == "ba-star"
    # a crossing compare does not fit a plain grid: loading one turns it off
    ctl.set_compare(None, None, "handover")
    ctl.load_static("example1")
    assert ctl.compare is None
    with pytest.raises(UserError, match="compare: crossing: the scenario is not a mosaic"):
        ctl.set_compare(None, None, "handover")


def test_panel_compare_on_a_mosaic_offers_the_crossing(tmp_path) -> None:
    from app.viewer import build_app

    app = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    try:
        c, view, panel = app.controller, app.view, app.panel
        app.refresh()
        assert panel.compare_curve.visible and not panel.compare_crossing.visible
        c.load_static("nonuniform_mosaic")
        app.refresh()
        assert panel.compare_crossing.visible and not panel.compare_curve.visible
        panel.compare_crossing.value = "handover"
        panel.compare_strategy.value = "paper"
        panel.compare_on.value = True
        panel.run.apply_compare()  # what the checkbox's callback does
        view.set_compare_layout("overlay")  # side by side is the default (test_compare_grid.py)
        c.run_to_end()
        app.refresh()
        s = c.snapshot()
        assert c.compare == (None, "paper", "handover")
        assert "**A**: unified crossing, paper · **B**: handover crossing, paper" in \
            panel.metrics_md.content
        assert "| moves | 405 | 421 |" in panel.metrics_md.content
        assert "B: the same regions, handover crossing" in panel.status.content
        # B's path is drawn on the mosaic's own cell centres (coarse cells included)
        assert view.path_b.count == len(s.compare.path) - 1
        # (a fifth of a finest cell up and right, so the lines show side by side)
        from app.scene.geometry import WORLD
        from app.scene.path import COMPARE_OFFSET
        np.testing.assert_allclose(view.compare.centres[:, :2] - COMPARE_OFFSET * WORLD / s.side,
                                   view._centres[:, :2], atol=1e-5)
    finally:
        app.stop()


def test_sensing_on_a_mosaic_raises_the_regions_too_coarse_for_the_sensor(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("nonuniform_mosaic")  # iterations 4, 2, 1, 3 in quadrants of side L/2
    info = c.suggest_iteration(16.0, 1.0)
    # a quadrant has side 8: 8 / (2^k sqrt 2) <= 1 needs k = 3
    assert [r["least"] for r in info["regions"]] == [3, 3, 3, 3]
    assert [r["suggested"] for r in info["regions"]] == [4, 3, 3, 3]
    panel.sense_side.value, panel.sense_radius.value = 16.0, 1.0
    panel.edit.apply_sensing()
    assert "least iterations 3/3/3/3 (now 4/2/1/3)" in panel.sense_md.content
    assert "raises them to **4/3/3/3**" in panel.sense_md.content
    c.use_suggested_iteration(16.0, 1.0)
    assert [r.iteration for r in c.snapshot().regions] == [4, 3, 3, 3]  # region 0 stays finer
    panel.edit.apply_sensing()
    assert "changes nothing" in panel.sense_md.content
    with pytest.raises(UserError, match="sensing radius s"):
        c.use_suggested_iteration(16.0, -1.0)

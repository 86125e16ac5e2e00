"""A mosaic's map in the viewer keeps its shapes (``MapLayers.on_blocks``): each region's
cells rasterised at the region's own resolution, hand cells one value per (maybe coarser)
cell.  So a split re-rasterises a shape finer and can open the paper's tight-space pocket,
Refine on a mosaic raises only the regions that hold sealed area (``refine_mosaic``), and a
painted rectangle sets a coarse cell by area, not by one corner."""

from __future__ import annotations

import json

import msgspec
import numpy as np
import pytest
from helpers import STATIC

from app.session import Controller, UserError
from sfc_core.experiments.refine import refine
from sfc_core.map import MapLayers, Rect, block_mean
from sfc_core.mosaic import Region, build_mosaic
from sfc_core.scenario import load_scenario, parse_scenario

TIGHT = msgspec.json.decode((STATIC / "tight_space.json").read_bytes())


def tight_mosaic(iterations=(2, 2, 2, 2), own: bool = False) -> dict:
    """tight_space's walls over four quadrants: at iteration 2 per quadrant (the 8 x 8
    resolution of the lattice scenario at iteration 3) the pocket is sealed."""
    quads = [[0, 0, .5, .5], [0, .5, .5, 1], [.5, .5, 1, 1], [.5, 0, 1, .5]]
    regions = [{"rect": q, "iteration": k} for q, k in zip(quads, iterations)]
    doc = {"name": "tight mosaic", "start": 0, "regions": regions}
    shapes = TIGHT["obstacles"]["shapes"]
    if own:  # the walls given as the upper-right quadrant's own shapes
        regions[2]["obstacles"] = {"shapes": shapes}
    else:
        doc["obstacles"] = {"shapes": shapes}
    return doc


def load(ctl: Controller, doc: dict) -> None:
    ctl.load_upload("m.json", msgspec.json.encode(doc))


def test_shape_mask_is_the_scenarios_mask() -> None:
    for own in (False, True):
        sc = parse_scenario(msgspec.json.encode(tight_mosaic((2, 3, 2, 4), own)))
        from sfc_core.mosaic import mosaic_shapes

        np.testing.assert_array_equal(sc.mosaic.shape_mask(mosaic_shapes(sc)),
                                      sc.blocked_mask())


def test_a_regions_own_shape_stays_in_its_region() -> None:
    # a rect across the whole square, given as region 0's own: only region 0 is blocked
    m = build_mosaic([Region((0, 0, .5, .5), 2), Region((0, .5, .5, 1), 2),
                      Region((.5, .5, 1, 1), 2), Region((.5, 0, 1, .5), 2)])
    wall = Rect(rect=(0.0, 0.0, 1.0, 1.0))
    mask = m.shape_mask([(wall, (0, 0, .5, .5))])
    assert mask[m.offsets[0]:m.offsets[1]].all() and not mask[m.offsets[1]:].any()
    # merged into one region, the clip still holds: the lower-left quarter only
    one = build_mosaic([Region((0, 0, 1, 1), 3)])
    mask = one.shape_mask([(wall, (0, 0, .5, .5))])
    centres = one.graph.centres
    np.testing.assert_array_equal(mask, (centres[:, 0] < .5) & (centres[:, 1] < .5))


def test_cell_at_is_the_covering_waypoint() -> None:
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    m = sc.mosaic
    rng = np.random.default_rng(3)
    for x, y in rng.random((200, 2)):
        inside = ((m.lo[:, 0] <= x) & (x < m.lo[:, 0] + m.size)
                  & (m.lo[:, 1] <= y) & (y < m.lo[:, 1] + m.size))
        assert m.cell_at(x, y) == int(np.flatnonzero(inside)[0])
    assert m.cell_at(1.0, 0.5) == -1 and m.cell_at(-0.1, 0.5) == -1


def test_split_re_rasterises_the_shapes_and_opens_the_pocket(ctl: Controller) -> None:
    load(ctl, tight_mosaic())
    sealed = ctl.snapshot().metrics["sealed_area"]
    assert sealed == pytest.approx(9 / 64)  # as the lattice scenario at iteration 3
    ctl.split_region(2)  # the quadrant with the gap, now four regions at iteration 2
    s = ctl.snapshot()
    assert len(s.regions) == 7
    assert s.metrics["sealed_area"] == 0.0
    # the map is the walls rasterised at each region's resolution, not the coarse blocks
    sc = parse_scenario(ctl.scenario_json())
    assert sc.obstacles.shapes and not any(
        r.obstacles.indices for r in sc.spec.regions)
    np.testing.assert_array_equal(s.blocked, sc.blocked_mask())
    # merging back seals it again: the shapes at the coarser resolution
    ctl.merge_region(2)
    assert ctl.snapshot().metrics["sealed_area"] == pytest.approx(sealed)


def test_refine_on_a_mosaic_raises_only_the_sealed_regions(ctl: Controller) -> None:
    doc = tight_mosaic((2, 2, 2, 2))
    load(ctl, doc)
    rows = ctl.refine(5)
    # the table is sfc_core.experiments.refine.refine_mosaic's on the same scenario
    ref = refine(parse_scenario(msgspec.json.encode(doc)), 5)
    assert rows == [r.as_dict() for r in ref]
    assert rows[0]["iteration"] == [2, 2, 2, 2] and rows[0]["sealed_area"] == pytest.approx(9 / 64)
    assert rows[1]["iteration"] == [2, 2, 3, 2] and rows[1]["sealed_area"] == 0.0
    s = ctl.snapshot()
    assert [r.iteration for r in s.regions] == [2, 2, 3, 2]  # the row the minimum came first in
    assert s.metrics["sealed_area"] == 0.0 and s.t == 0


def test_refine_on_a_mosaic_keeps_hand_cells(ctl: Controller) -> None:
    load(ctl, tight_mosaic())
    ctl.toggle_cell(1, 6)  # a cell of region 1 blocked by hand (the finest lattice is 8 x 8)
    before = ctl.snapshot()
    assert before.side == 8 and before.blocked[int(before.order[6, 1])]
    ctl.refine(5)
    s = ctl.snapshot()
    # region 2 went to iteration 3, so the finest lattice is 16 x 16; region 1 was not
    # raised and its cell over [1/8, 2/8] x [6/8, 7/8] is still blocked by hand
    assert s.side == 16 and s.regions[1].iteration == 2
    v = int(s.order[12, 2])
    assert int(s.cell_block[v]) == 2 and s.blocked[v]


def test_refine_bad_max_iteration_on_a_mosaic(ctl: Controller) -> None:
    load(ctl, tight_mosaic())
    with pytest.raises(UserError, match=r"refine: max_iteration 1 is outside 2\.\."):
        ctl.refine(1)


def test_rectangle_paint_sets_a_coarse_cell_by_area(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    s0 = ctl.snapshot()
    # the iteration-1 quadrant [0.5, 1]^2: cells of 8 x 8 finest cells on the 32 lattice
    v = int(s0.order[16, 24])  # the cell over finest x 24..31, y 16..23
    x, y = (int(c) for c in s0.cells[v])
    k = int(s0.cell_block[v])
    assert (k, x, y) == (8, 24, 16) and not s0.blocked[v]
    ctl.paint_rect(x, y, x + k - 1, y + 2, True)  # 3 of its 8 rows: under half
    assert not ctl.snapshot().blocked[v]
    ctl.paint_rect(x + 1, y + 3, x + k - 1, y + k - 1, True)  # the rest but one column
    s = ctl.snapshot()
    assert s.blocked[v]
    # the lower-left finest cell alone no longer decides: painted only it, nothing changes
    ctl.paint_rect(x, y, x + k - 1, y + k - 1, False)
    ctl.paint_rect(x, y, x, y, True)
    assert not ctl.snapshot().blocked[v]


def test_block_mean_on_a_mosaic_layout() -> None:
    from sfc_core.layout import mosaic_layout

    lay = mosaic_layout(load_scenario(STATIC / "nonuniform_mosaic.json").mosaic)
    grid = np.zeros((lay.side, lay.side))
    grid[16:24, 24:28] = 1  # half of the coarse cell at (24, 16)
    mean = block_mean(grid, lay)
    v = int(lay.order[16, 24])
    assert mean[v] == pytest.approx(0.5)
    assert mean.sum() == pytest.approx(0.5)
    layers = MapLayers((), np.zeros_like(grid, bool), grid.astype(np.int8)).on_blocks(
        lay, np.zeros(lay.n, bool))
    assert (layers.hand[16:24, 24:32] == 1).all()  # at least half: the whole cell


def test_panel_refine_on_a_mosaic(app) -> None:
    c, panel = app.controller, app.panel
    load(c, tight_mosaic())
    app.refresh()
    assert panel.refine_max.min == 2 and panel.refine_max.value == 5
    rows = panel.edit.refine()
    app.refresh()
    # no region holds sealed area after the second row: nothing left to raise
    assert [r["iteration"] for r in rows] == [[2, 2, 2, 2], [2, 2, 3, 2]]
    md = panel.refine_md.content
    assert "mosaic, regions' iterations 2/2/2/2 .. 2/2/3/2" in md
    assert "| **2/2/3/2** | 0 % |" in md and "regions at **2/2/3/2**" in md
    assert [r.iteration for r in c.snapshot().regions] == [2, 2, 3, 2]


MIXED = {"regions": [{"rect": [0, 0, .5, .5], "iteration": 1, "curve": "peano"},
                     {"rect": [0, .5, .5, 1], "iteration": 2},
                     {"rect": [.5, .5, 1, 1], "iteration": 2},
                     {"rect": [.5, 0, 1, .5], "iteration": 2}]}


def test_a_mosaic_with_peano_and_hilbert_regions(ctl: Controller) -> None:
    sc = parse_scenario(msgspec.json.encode(MIXED))
    m = sc.mosaic
    # no common lattice: cell_at still answers, by a scan
    assert m.cell_at(0.1, 0.1) == 0 and m.region[m.cell_at(0.6, 0.6)] == 2
    assert refine(sc, 2)[0].iteration == [1, 2, 2, 2]  # the CLI's refine works on it
    # the viewer cannot draw it: one message naming the regions, the old map kept
    before = ctl.snapshot()
    with pytest.raises(UserError, match=r"^scenario: regions: .*peano.*sfc-viewer run"):
        ctl.load_upload("mixed.json", msgspec.json.encode(MIXED))
    assert ctl.snapshot().scenario_name == before.scenario_name


def test_overlapping_blocks_of_mixed_sides_are_refused(ctl: Controller) -> None:
    # hilbert 1 and peano 1 quadrants: a finest side of 6 would give hilbert cells 1.5 wide
    doc = {"regions": [{"rect": [0, 0, .5, .5], "iteration": 1},
                       {"rect": [0, .5, .5, 1], "iteration": 1, "curve": "peano"},
                       {"rect": [.5, .5, 1, 1], "iteration": 1},
                       {"rect": [.5, 0, 1, .5], "iteration": 1}]}
    with pytest.raises(UserError, match=r"^scenario: regions: .*one finest lattice"):
        ctl.load_upload("m.json", msgspec.json.encode(doc))


def test_the_finest_lattice_is_capped(ctl: Controller) -> None:
    for _ in range(4):
        ctl.split_region(0)  # region 0: side 1/16 at iteration 3
    before = ctl.snapshot()
    with pytest.raises(UserError, match=r"^region iteration: regions: the smallest cell would "
                                        r"be 1/16384 .* up to a 2048x2048 finest lattice"):
        ctl.set_region_iteration(0, 10)
    s = ctl.snapshot()
    assert s.regions == before.regions and s.side == before.side == 128
    ctl.set_region_iteration(0, 7)  # 1/2048: allowed
    assert ctl.snapshot().side == 2048


def test_erasing_what_was_just_painted_undoes_it(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    s0 = ctl.snapshot()
    v = int(s0.order[16, 24])  # a coarse cell of 8 x 8 finest cells at (24, 16)
    assert not s0.blocked[v]
    ctl.paint_rect(24, 16, 31, 19, True)  # its lower half
    assert ctl.snapshot().blocked[v]
    ctl.paint_rect(24, 16, 31, 19, False)  # erase that same half
    assert not ctl.snapshot().blocked[v]
    ctl.paint_rect(24, 20, 31, 23, True)  # the upper half now
    ctl.paint_rect(24, 16, 31, 19, False)  # erasing the other half frees it too
    s = ctl.snapshot()
    assert not s.blocked[v]
    np.testing.assert_array_equal(s.blocked, s0.blocked)


def test_random_clutter_on_a_mosaic_is_drawn_region_by_region(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    ctl.set_start(20, 20)  # in the iteration-1 quadrant (region 2)
    for clustering in (0.0, 0.5):
        ctl.set_random(0.25, clustering, 9)
        s = ctl.snapshot()
        m = load_scenario(STATIC / "nonuniform_mosaic.json").mosaic
        counts = [int(s.blocked[a:b].sum()) for a, b in zip(m.offsets[:-1], m.offsets[1:])]
        sizes = np.diff(m.offsets)
        assert counts == [min(round(0.25 * n), n - (i == 2)) for i, n in enumerate(sizes)]
        assert not s.blocked[s.start]
        ctl.run_to_end()
        assert ctl.snapshot().metrics["coverage"] == pytest.approx(100.0)
    # the same seed, the same map
    ctl.set_random(0.25, 0.5, 9)
    np.testing.assert_array_equal(ctl.snapshot().blocked, s.blocked)


def test_refine_on_a_mosaic_follows_the_crossing(ctl: Controller, tmp_path) -> None:
    import json

    from helpers import run_cli

    doc = tight_mosaic()
    load(ctl, doc)
    ctl.set_crossing("handover")
    rows = ctl.refine(5)
    sc = parse_scenario(msgspec.json.encode(doc))
    assert rows == [r.as_dict() for r in refine(sc, 5, "paper", "handover")]
    assert rows != [r.as_dict() for r in refine(sc, 5)]  # the moves differ, unified
    with pytest.raises(ValueError, match="crossing: 'x' must be unified or handover"):
        refine(sc, 5, "paper", "x")
    # the CLI's refine takes --strategy and --crossing too
    path = tmp_path / "tight_mosaic.json"
    path.write_text(json.dumps(doc))
    out = run_cli("refine", str(path), "--max-iteration", "5", "--crossing", "handover",
                  "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == rows


def test_a_mosaic_with_region_shapes_survives_the_autosave(tmp_path) -> None:
    path = tmp_path / "autosave.json"
    c = Controller(autosave_path=path)
    try:
        load(c, tight_mosaic(own=True))  # the walls as the upper-right quadrant's own
        c.split_region(2)
        c.toggle_cell(5, 1)  # a hand cell too
        before = c.snapshot()
        c.flush_autosave()
    finally:
        c.close()
    d = Controller(autosave_path=path)
    try:
        s = d.snapshot()
        assert s.regions == before.regions
        np.testing.assert_array_equal(s.blocked, before.blocked)
        # the walls came back as shapes of the four sub-regions, so merging re-rasterises
        sc = parse_scenario(d.scenario_json())
        assert [bool(r.obstacles.shapes) for r in sc.spec.regions] == [
            False, False, True, True, True, True, False]
        d.merge_region(2)
        assert d.snapshot().metrics["sealed_area"] == pytest.approx(9 / 64)
    finally:
        d.close()


def test_an_autosave_the_viewer_cannot_show_starts_the_default_with_a_warning(tmp_path):
    # a mosaic finer than the viewer's cap, as an older version could have saved it
    path = tmp_path / "autosave.json"
    deep = {"start": 0, "regions": [
        {"rect": [0, 0, .25, .25], "iteration": 10}, {"rect": [0, .25, .25, .5], "iteration": 1},
        {"rect": [.25, .25, .5, .5], "iteration": 1}, {"rect": [.25, 0, .5, .25], "iteration": 1},
        {"rect": [0, .5, .5, 1], "iteration": 1}, {"rect": [.5, .5, 1, 1], "iteration": 1},
        {"rect": [.5, 0, 1, .5], "iteration": 1}]}
    path.write_text(json.dumps(deep))
    c = Controller(autosave_path=path)
    try:
        s = c.snapshot()
        assert s.regions is None and s.scenario_name.startswith("Example 1")
        assert any(w.startswith("autosave: ignored") and "1/4096" in w for w in s.warnings)
    finally:
        c.close()
    # a scenario given by the user is refused with one message, not ignored
    scen = tmp_path / "deep.json"
    scen.write_text(json.dumps(deep))
    with pytest.raises(UserError, match=r"^scenario: regions: the smallest cell would be "
                                        r"1/4096 .* \(lower that region's iteration\)$"):
        Controller(scen, autosave=False)


def test_suggestions_and_refine_stay_within_the_viewers_lattice(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    ctl.split_region(0)  # four regions of side 1/4 at iteration 4
    info = ctl.suggest_iteration(1000.0, 0.3)
    quarter = [r for r in info["regions"] if r["region"] < 4]
    # 1/4 of the square can go to iteration 9 (cells 1/2048), not the 10 Eq. (1) asks for
    assert all(r["least"] >= 10 and r["iteration"] == 9 and r["capped"] for r in quarter)
    # and so many cells over the whole square are more than the viewer runs: one message
    before = ctl.snapshot()
    with pytest.raises(UserError, match=r"^sensing: regions: 4,194,304 cells; the viewer "
                                        r"runs mosaics of up to 1,100,000"):
        ctl.use_suggested_iteration(1000.0, 0.3)
    assert ctl.snapshot().regions == before.regions
    # refine_mosaic keeps to the cap it is given
    sc = parse_scenario(msgspec.json.encode(tight_mosaic((2, 2, 2, 2))))
    rows = refine(sc, 10, max_side=8)  # cells of 1/8: the quadrants stay at iteration 2
    assert [r.iteration for r in rows] == [[2, 2, 2, 2]]


def test_the_run_json_carries_run_bs_handovers(ctl: Controller) -> None:
    ctl.load_static("nonuniform_mosaic")
    ctl.set_compare(None, None, "handover")
    ctl.run_to_end()
    doc = msgspec.json.decode(ctl.run_json())
    assert "handovers" not in doc  # A is unified
    b = doc["compare"]
    assert [h["region"] for h in b["handovers"]] == [1, 3] and b["sweep_from"] > 0

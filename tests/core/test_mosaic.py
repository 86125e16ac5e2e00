"""Mosaics: regions with their own iterations, and G across their borders."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import STATIC

from sfc_core.mosaic import Region, build_mosaic, check_regions
from sfc_core.planner import plan

QUADS = [(0, 0, .5, .5), (0, .5, .5, 1), (.5, .5, 1, 1), (.5, 0, 1, .5)]


def shares_side(m, u, v) -> bool:
    """Independent check: the two squares share a side segment of positive length."""
    (ax, ay), sa = m.lo[u], m.size[u]
    (bx, by), sb = m.lo[v], m.size[v]
    ox = min(ax + sa, bx + sb) - max(ax, bx)
    oy = min(ay + sa, by + sb) - max(ay, by)
    return (abs(ox) < 1e-9 and oy > 1e-9) or (abs(oy) < 1e-9 and ox > 1e-9)


def test_numbering_is_region_by_region_along_each_curve():
    m = build_mosaic([Region(q, k) for q, k in zip(QUADS, (4, 2, 1, 3))])
    assert m.offsets.tolist() == [0, 256, 272, 276, 340]
    assert m.graph.n == 340
    assert np.allclose(m.lo[0], [0, 0]) and np.allclose(m.size[:256], 1 / 32)
    assert np.allclose(m.lo[256], [0, 0.5])  # region 2 starts at its own curve's start


def test_neighbours_are_exactly_the_cells_sharing_a_side():
    m = build_mosaic([Region(q, k) for q, k in zip(QUADS, (3, 1, 2, 1))])
    g = m.graph
    for u in range(g.n):
        nbrs = set(g.neighbours(u).tolist())
        expected = {v for v in range(g.n) if v != u and shares_side(m, u, v)}
        assert nbrs == expected
    # A fine cell and a coarse one across a border; a corner-only pair is not an edge.
    fine = m.cell_at(0.49, 0.49)  # top-right corner cell of the iteration-3 quadrant
    coarse_right = m.cell_at(0.6, 0.45)  # iteration-1 quadrant, its upper-left cell
    coarse_diag = m.cell_at(0.6, 0.6)  # iteration-2 quadrant, touches `fine` at a corner
    assert coarse_right in g.neighbours(fine)
    assert coarse_diag not in g.neighbours(fine)


def test_one_coarse_cell_has_many_fine_neighbours():
    m = build_mosaic([Region((0, 0, .5, .5), 4), Region((0, .5, .5, 1), 1),
                      Region((.5, .5, 1, 1), 1), Region((.5, 0, 1, .5), 1)])
    coarse = m.cell_at(0.6, 0.1)  # side 1/4, next to eight iteration-4 cells (side 1/32)
    fine_nbrs = [v for v in m.graph.neighbours(coarse) if m.region[v] == 0]
    assert len(fine_nbrs) == 8


@pytest.mark.parametrize("seed", range(12))
def test_lemma1_on_random_mosaics(seed):
    rng = np.random.default_rng(seed)
    iters = rng.integers(1, 5, size=4)
    m = build_mosaic([Region(q, int(k), str(rng.choice(["hilbert", "moore", "zorder"])))
                      for q, k in zip(QUADS, iters)])
    blocked = rng.random(m.graph.n) < rng.uniform(0, 0.4)
    blocked[0] = False
    for strategy in ("paper", "nearest", "ba-star"):
        p = plan(m.graph, blocked, 0, strategy)
        assert np.array_equal(p.visited, m.graph.reachable(0, blocked))
        path = p.path
        assert not blocked[path].any()
        assert all(b in m.graph.neighbours(a) for a, b in zip(path[:-1], path[1:]))


@pytest.mark.parametrize("regions,message", [
    ([Region((0, 0, .5, .5), 2)] * 4, r"regions\[1\].rect: overlaps regions\[0\]"),
    ([Region(q, 2) for q in QUADS[:3]], r"regions: they cover 0.75"),
    ([Region((0, 0, .5, 1), 2)], r"regions\[0\].rect: .* is not a square"),
    ([Region((0, 0, 1.5, 1.5), 2)], r"regions\[0\].rect: .* not inside the unit square"),
    ([Region((0, 0, 1, 1), 11)], r"regions\[0\].iteration: 11 is outside"),
    ([Region((0, 0, 1, 1), 2, "snake")], r"regions\[0\].curve: 'snake'"),
    ([], r"regions: give at least one region"),
])
def test_bad_regions_are_named(regions, message):
    with pytest.raises(ValueError, match=message):
        check_regions(regions)


# --------------------------------------------------------------------------- scenarios
# (the handover crossing's own tests are in test_handover.py)

import json  # noqa: E402

from sfc_core.run import run_scenario  # noqa: E402
from sfc_core.scenario import ScenarioError, load_scenario, parse_scenario  # noqa: E402


def test_static_mosaic_combines_the_authors_non_uniform_maps():
    sc = load_scenario(STATIC / "nonuniform_mosaic.json")
    m = sc.mosaic
    assert [r.iteration for r in m.regions] == [4, 2, 1, 3]
    blocked = sc.blocked_mask()
    # Each quadrant carries its own obstacle list in its own numbering.
    assert blocked[m.offsets[1] + 12] and blocked[m.offsets[1] + 15]
    assert blocked[m.offsets[2] + 1] and blocked[m.offsets[0] + 164]
    for crossing in ("unified", "handover"):
        r = run_scenario(sc, crossing=crossing)
        assert r.metrics.coverage == 100.0 and r.metrics.unique == r.metrics.reachable
        assert not blocked[r.planner.path].any()


def regions_json(**extra):
    d = {"start": 0, "regions": [{"rect": list(q), "iteration": 2} for q in QUADS]}
    d.update(extra)
    return json.dumps(d)


@pytest.mark.parametrize("change,message", [
    (lambda d: d["regions"].pop(), "regions: they cover 0.75"),
    (lambda d: d["regions"][2].update(rect=[0, 0, 0.5, 0.5]),
     r"regions\[2\].rect: overlaps regions\[0\]"),
    (lambda d: d["regions"][1].update(iteration=0), r"regions\[1\].iteration: 0 is outside"),
    (lambda d: d["regions"][1].update(obstacles={"indices": [16]}),
     r"regions\[1\].obstacles.indices\[0\]: 16 is outside 0..15"),
    (lambda d: d["regions"][0].update(obstacles={"shapes": [
        {"type": "circle", "center": [0.2, 0.2], "radius": -1}]}),
     r"regions\[0\].obstacles.shapes\[0\].radius"),
    (lambda d: d.update(obstacles={"cells": [[0, 0]]}), "obstacles.cells: a mosaic has no"),
    (lambda d: d["regions"][0].update(wat=1), r"regions\[0\]: unknown field 'wat'"),
])
def test_bad_mosaic_scenarios_name_the_field(change, message):
    d = json.loads(regions_json())
    change(d)
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(json.dumps(d))


def test_shapes_are_rasterised_per_region_at_its_own_resolution():
    d = json.loads(regions_json())
    d["regions"][0]["iteration"] = 4
    d["obstacles"] = {"shapes": [{"type": "rect", "rect": [0.4, 0.1, 0.6, 0.2]}]}
    sc = parse_scenario(json.dumps(d))
    m, blocked = sc.mosaic, sc.blocked_mask()
    fine = blocked[m.offsets[0]:m.offsets[1]].sum()
    coarse = blocked[m.offsets[3]:m.offsets[4]].sum()
    # x 0.4-0.5, y 0.1-0.2 meets 4 x 4 cells of side 1/32; x 0.5-0.6 meets 1 x 2 of 1/8.
    assert fine == 16 and coarse == 2
    assert sc.to_dict()["regions"][0]["iteration"] == 4
    assert "regions" not in parse_scenario('{"iteration": 2}').to_dict()
